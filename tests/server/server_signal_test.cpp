// The real pdeface-server binary as a child process: SIGTERM stops accepting, lets the
// in-flight request finish (its reply arrives whole), and the process exits 0.
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <regex>
#include <string>

#include <gtest/gtest.h>

#include "core/model_io.h"
#include "core/synthetic_models.h"
#include "server_test_support.h"

namespace pdeface::server::testing {
namespace {

// Reads the child's stderr line by line until a line matches `pattern` (or EOF).
std::string read_until(FILE* f, const std::regex& pattern, std::smatch* m, std::string* all) {
  char buf[4096];
  while (std::fgets(buf, sizeof buf, f)) {
    std::string line(buf);
    *all += line;
    if (std::regex_search(line, *m, pattern)) return line;
  }
  return {};
}

int connect_to(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(uint16_t(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

void send_all(int fd, const std::string& s) {
  size_t at = 0;
  while (at < s.size()) {
    const ssize_t n = ::send(fd, s.data() + at, s.size() - at, MSG_NOSIGNAL);
    ASSERT_GT(n, 0);
    at += size_t(n);
  }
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

  int err_pipe[2];
  ASSERT_EQ(::pipe(err_pipe), 0);
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::dup2(err_pipe[1], 2);
    ::close(err_pipe[0]);
    ::close(err_pipe[1]);
    const int devnull = ::open("/dev/null", O_WRONLY);
    ::dup2(devnull, 1);
    ::execl(PDEFACE_SERVER_BINARY, PDEFACE_SERVER_BINARY, "--port", "0", "--model", model.c_str(), "--web-root", "",
            "--threads", "2", static_cast<char*>(nullptr));
    ::_exit(127);
  }
  ::close(err_pipe[1]);
  FILE* err = ::fdopen(err_pipe[0], "r");
  std::string log;
  std::smatch m;
  read_until(err, std::regex(R"(listening on http://127\.0\.0\.1:(\d+))"), &m, &log);
  ASSERT_FALSE(m.empty()) << log;
  const int port = std::stoi(m[1].str());
  read_until(err, std::regex("ready:"), &m, &log);
  ASSERT_FALSE(m.empty()) << log;

  // An in-flight request: headers with Expect: 100-continue; the server's "100 Continue"
  // proves a worker has parsed them and now waits for the body.
  const std::string body = R"({"aus": {"AU12": 0.8}, "format": "obj"})";
  const int fd = connect_to(port);
  ASSERT_GE(fd, 0);
  send_all(fd, "POST /v1/synthesize HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
               "Expect: 100-continue\r\nContent-Length: " + std::to_string(body.size()) + "\r\n\r\n");
  const std::string cont = recv_until(fd, "\r\n\r\n");
  ASSERT_EQ(cont.rfind("HTTP/1.1 100 Continue", 0), 0u) << cont;

  ASSERT_EQ(::kill(pid, SIGTERM), 0);
  read_until(err, std::regex("stopped accepting"), &m, &log);
  ASSERT_FALSE(m.empty()) << log;
  // No new connections once it has stopped accepting...
  const int late = connect_to(port);
  EXPECT_LT(late, 0);
  if (late >= 0) ::close(late);
  // ...but the request in flight completes with its whole reply.
  send_all(fd, body);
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

  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status)) << log;
  EXPECT_EQ(WEXITSTATUS(status), 0) << log;
  std::string tail;
  char line[4096];
  while (std::fgets(line, sizeof line, err)) tail += line;
  std::fclose(err);
  EXPECT_NE((log + tail).find("stopped"), std::string::npos);
}

}  // namespace
}  // namespace pdeface::server::testing
