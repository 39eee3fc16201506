#include "server_process.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <regex>
#include <thread>

extern char** environ;

namespace pdeface::server::testing {

using Clock = std::chrono::steady_clock;

int connect_loopback(int port, int receive_buffer) {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return -1;
  if (receive_buffer > 0) ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &receive_buffer, sizeof receive_buffer);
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

bool send_all(int fd, const std::string& bytes) {
  size_t at = 0;
  while (at < bytes.size()) {
    const ssize_t n = ::send(fd, bytes.data() + at, bytes.size() - at, MSG_NOSIGNAL);
    if (n <= 0) return false;
    at += size_t(n);
  }
  return true;
}

ServerProcess::ServerProcess(const std::vector<std::string>& args, const std::vector<std::string>& env,
                             std::chrono::milliseconds deadline, const std::string& stdout_path)
    : deadline_(deadline) {
  // Everything the child needs is built before fork: in a multi-threaded parent the child may
  // only make async-signal-safe calls (no malloc) until it execs.
  std::vector<char*> argv;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  std::vector<char*> envp;
  for (char** e = environ; *e; ++e) envp.push_back(*e);
  for (const std::string& e : env) envp.push_back(const_cast<char*>(e.c_str()));
  envp.push_back(nullptr);
  const char* out_path = stdout_path.empty() ? "/dev/null" : stdout_path.c_str();
  int p[2];
  if (::pipe2(p, O_CLOEXEC) != 0) return;
  pid_ = ::fork();
  if (pid_ == 0) {
    ::dup2(p[1], 2);
    const int out = ::open(out_path, O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(out, 1);
    ::execve(argv[0], argv.data(), envp.data());
    ::_exit(127);
  }
  ::close(p[1]);
  if (pid_ < 0) {
    ::close(p[0]);
    return;
  }
  err_fd_ = p[0];
}

ServerProcess::~ServerProcess() {
  if (pid_ > 0 && !exited_) {
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, nullptr, 0);
  }
  if (err_fd_ >= 0) ::close(err_fd_);
}

bool ServerProcess::read_some(std::chrono::milliseconds wait) {
  if (err_fd_ < 0) return false;
  pollfd p{err_fd_, POLLIN, 0};
  const int ready = ::poll(&p, 1, int(wait.count()));
  if (ready < 0) return errno == EINTR;
  if (ready == 0) return true;
  char buf[8192];
  const ssize_t n = ::read(err_fd_, buf, sizeof buf);
  if (n < 0) return errno == EINTR || errno == EAGAIN;
  if (n == 0) {
    ::close(err_fd_);
    err_fd_ = -1;
    return false;
  }
  log_.append(buf, size_t(n));
  if (port_ == 0) {
    std::smatch m;
    if (std::regex_search(log_, m, std::regex(R"(listening on http://[0-9.]+:(\d+))"))) port_ = std::stoi(m[1].str());
  }
  return true;
}

bool ServerProcess::wait_for_log(const std::string& needle) {
  // Each wait looks only at what arrived after the previous match.
  const auto end = Clock::now() + deadline_;
  for (;;) {
    const size_t at = log_.find(needle, scanned_);
    if (at != std::string::npos) {
      scanned_ = at + needle.size();
      return true;
    }
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now());
    if (left.count() <= 0) {
      log_ += "\n[test: no \"" + needle + "\" in the server's log within the deadline]\n";
      return false;
    }
    if (!read_some(std::min(left, std::chrono::milliseconds(1000))) && err_fd_ < 0) {
      log_ += "\n[test: the server closed stderr before printing \"" + needle + "\"]\n";
      return false;
    }
  }
}

int ServerProcess::port() {
  if (port_ == 0) wait_for_log("listening on http://");
  return port_;
}

int ServerProcess::signal(int sig) { return pid_ > 0 && !exited_ ? ::kill(pid_, sig) : -1; }

int ServerProcess::wait_exit() {
  if (pid_ <= 0) return -1;
  const auto end = Clock::now() + deadline_;
  int status = 0;
  for (;;) {
    // Drain stderr meanwhile: a child blocked writing a full pipe would never exit.
    while (err_fd_ >= 0) {
      pollfd p{err_fd_, POLLIN, 0};
      if (::poll(&p, 1, 0) <= 0) break;
      read_some(std::chrono::milliseconds(0));
    }
    const pid_t r = ::waitpid(pid_, &status, WNOHANG);
    if (r == pid_) break;
    if (r < 0 && errno != EINTR) return -1;
    if (Clock::now() >= end) {
      log_ += "\n[test: the server had not exited within the deadline; killed]\n";
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
      exited_ = true;
      return -2;
    }
    if (err_fd_ >= 0) {
      read_some(std::chrono::milliseconds(20));
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
  exited_ = true;
  // The rest of its stderr (EOF comes at once unless something inherited the pipe).
  const auto drained = Clock::now() + std::chrono::seconds(2);
  while (err_fd_ >= 0 && Clock::now() < drained) read_some(std::chrono::milliseconds(100));
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return -1;
}

}  // namespace pdeface::server::testing
