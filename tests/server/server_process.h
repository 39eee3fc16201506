// The real pdeface-server binary as a child process, for the tests that need a process of its
// own (signals, start-up faults, reloads). Every wait has a deadline: a server that never
// prints the line, or never exits, fails the test with its log instead of hanging it.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <string>
#include <vector>

namespace pdeface::server::testing {

// A connected loopback TCP socket to `port`, or -1. `receive_buffer` > 0: SO_RCVBUF set to
// it before connecting (a slow reader: a large reply cannot all be sent at once).
int connect_loopback(int port, int receive_buffer = 0);
// Sends all of `bytes` (no SIGPIPE); false when the peer is gone.
bool send_all(int fd, const std::string& bytes);

class ServerProcess {
 public:
  // argv[0] is the binary; `env` entries (NAME=value) are added to this process's environment.
  // stdout (the access log) goes to `stdout_path` (truncated), or /dev/null when it is empty;
  // stderr is collected.
  explicit ServerProcess(const std::vector<std::string>& args, const std::vector<std::string>& env = {},
                         std::chrono::milliseconds deadline = std::chrono::seconds(120),
                         const std::string& stdout_path = "");
  ~ServerProcess();  // SIGKILLs a child still running
  ServerProcess(const ServerProcess&) = delete;
  ServerProcess& operator=(const ServerProcess&) = delete;

  // Reads stderr until it contains `needle` after the previous match (true), or the child
  // closes it or the deadline passes (false; the log then says which).
  bool wait_for_log(const std::string& needle);
  // Port from "listening on http://127.0.0.1:PORT" (waits for that line); 0 if none came.
  int port();
  int signal(int sig);
  // Waits for exit within the deadline and reads the rest of stderr. The exit status,
  // 128 + signal when killed, -1 on error, -2 when it had not exited by then (then SIGKILLed).
  int wait_exit();
  const std::string& log() const { return log_; }
  pid_t pid() const { return pid_; }

 private:
  // Appends what stderr has within `wait` (0: only what is there); false at EOF.
  bool read_some(std::chrono::milliseconds wait);

  pid_t pid_ = -1;
  int err_fd_ = -1;
  std::chrono::milliseconds deadline_;
  std::string log_;
  size_t scanned_ = 0;
  int port_ = 0;
  bool exited_ = false;
};

}  // namespace pdeface::server::testing
