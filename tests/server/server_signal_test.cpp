// The real pdeface-server binary as a child process: SIGTERM stops accepting, lets the
// in-flight request finish (its reply arrives whole), and the process exits 0.
#include <signal.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <filesystem>
#include <regex>
#include <string>

#include <gtest/gtest.h>

#include "core/formats/model_io.h"
#include "core/model/synthetic_models.h"
#include "server_process.h"

namespace pdeface::server::testing {
namespace {

// A loopback connection whose reads give up after 60 s: a reply that never comes fails the
// test instead of hanging it.
int connect_to(int port) {
  const int fd = connect_loopback(port);
  if (fd < 0) return -1;
  timeval limit{60, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &limit, sizeof limit);
  return fd;
}

// Reads until `needle` has arrived or the peer closes.
std::string recv_until(int fd, const std::string& needle) {
  std::string got;
  char buf[65536];
  while (got.find(needle) == std::string::npos) {
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    if (n <= 0) break;
    got.append(buf, size_t(n));
  }
  return got;
}

TEST(ServerSignal, SigtermFinishesInFlightRequestsAndExitsZero) {
  std::filesystem::create_directories(PDEFACE_TEST_TMP);
  const std::string model = std::string(PDEFACE_TEST_TMP) + "/signal-head.pdef";
  auto bytes = save_pdef(make_analytic_head_model());
  ASSERT_TRUE(bytes.has_value());
  ASSERT_TRUE(write_file_atomic(model, *bytes).is_ok());

  const std::string access_log = std::string(PDEFACE_TEST_TMP) + "/signal-access.log";
  ServerProcess server({PDEFACE_SERVER_BINARY, "--port", "0", "--model", model, "--web-root", "", "--threads", "2"},
                       {}, std::chrono::seconds(120), access_log);
  const int port = server.port();
  ASSERT_GT(port, 0) << server.log();
  ASSERT_TRUE(server.wait_for_log("ready:")) << server.log();

  // An in-flight request: headers with Expect: 100-continue; the server's "100 Continue"
  // proves a worker has parsed them and now waits for the body.
  const std::string body = R"({"aus": {"AU12": 0.8}, "format": "obj"})";
  const int fd = connect_to(port);
  ASSERT_GE(fd, 0);
  ASSERT_TRUE(send_all(fd, "POST /v1/synthesize HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
               "Expect: 100-continue\r\nContent-Length: " + std::to_string(body.size()) + "\r\n\r\n"));
  const std::string cont = recv_until(fd, "\r\n\r\n");
  ASSERT_EQ(cont.rfind("HTTP/1.1 100 Continue", 0), 0u) << cont;

  ASSERT_EQ(server.signal(SIGTERM), 0);
  ASSERT_TRUE(server.wait_for_log("stopped accepting")) << server.log();
  // No new connections once it has stopped accepting...
  const int late = connect_to(port);
  EXPECT_LT(late, 0);
  if (late >= 0) ::close(late);
  // ...but the request in flight completes with its whole reply.
  ASSERT_TRUE(send_all(fd, body));
  const std::string reply = recv_until(fd, "\r\n\r\n");
  ASSERT_EQ(reply.rfind("HTTP/1.1 200 OK", 0), 0u) << reply.substr(0, 300);
  std::smatch len;
  ASSERT_TRUE(std::regex_search(reply, len, std::regex("Content-Length: (\\d+)")));
  const size_t want = std::stoul(len[1].str());
  std::string rest = reply.substr(reply.find("\r\n\r\n") + 4);
  char buf[65536];
  while (rest.size() < want) {
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    if (n <= 0) break;
    rest.append(buf, size_t(n));
  }
  EXPECT_EQ(rest.size(), want);
  EXPECT_EQ(rest.rfind("# pdeface: model analytic-head", 0), 0u);
  ::close(fd);

  EXPECT_EQ(server.wait_exit(), 0) << server.log();
  EXPECT_TRUE(server.wait_for_log("stopped")) << server.log();
  // The access log is buffered: its lines, the in-flight request's last, are written by exit.
  const auto written = read_file(access_log, 1u << 20);
  ASSERT_TRUE(written.has_value());
  EXPECT_NE(written->find("\"POST /v1/synthesize HTTP/1.1\" 200 " + std::to_string(want) + " "), std::string::npos)
      << *written;
  EXPECT_EQ(written->back(), '\n');
}

}  // namespace
}  // namespace pdeface::server::testing
