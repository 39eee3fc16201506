// Raw loopback HTTP for the hardening tests: requests exactly as written (no client-side path
// normalisation, deliberate malformations), kept-open connections, and the real server
// binary as a child process.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <map>
#include <string>
#include <vector>

#include "server_process.h"

namespace pdeface::hardening {

using server::testing::connect_loopback;
using server::testing::send_all;

struct RawReply {
  int status = 0;  // 0: no (complete) reply
  std::map<std::string, std::string> headers;  // names lower-cased
  std::string body;
};
// Reads one reply (Content-Length bodies) within `timeout`; status 0 on timeout or close.
RawReply read_reply(int fd, std::chrono::milliseconds timeout);
// One request on a fresh connection (closed afterwards).
RawReply raw_request(int port, const std::string& request, std::chrono::milliseconds timeout = std::chrono::seconds(10));
std::string get_request(const std::string& target, const std::string& extra_headers = {});

// Raises RLIMIT_NOFILE's soft limit to the hard limit; returns the new soft limit.
long raise_fd_limit();

// pdeface-server as a child process (tests/server/server_process.h).
using server::testing::ServerProcess;

// Debian's nginx on loopback with docker/nginx.conf (the production edge), its marked
// @replicas-sh lines rewritten as scripts/replicas.sh does, proxying to `upstream_port`.
// available() is false where nginx is not installed or would not start (the caller skips).
class EdgeProxy {
 public:
  EdgeProxy(int upstream_port, const std::string& scratch_dir);
  ~EdgeProxy();
  EdgeProxy(const EdgeProxy&) = delete;
  EdgeProxy& operator=(const EdgeProxy&) = delete;
  bool available() const { return port_ > 0; }
  int port() const { return port_; }
  pid_t pid() const { return pid_; }
  const std::string& error() const { return error_; }

 private:
  pid_t pid_ = -1;
  int port_ = 0;
  std::string error_;
};

}  // namespace pdeface::hardening

// The server suites of this folder live in pdeface::server::testing and call these unqualified.
namespace pdeface::server::testing {
using hardening::get_request;
using hardening::raw_request;
using hardening::RawReply;
using hardening::read_reply;
}  // namespace pdeface::server::testing
