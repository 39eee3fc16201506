#include "net_util.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <thread>

namespace pdeface::hardening {

RawReply read_reply(int fd, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  std::string got;
  RawReply r;
  size_t header_end = std::string::npos;
  size_t want = 0;
  char buf[65536];
  for (;;) {
    if (header_end == std::string::npos) {
      header_end = got.find("\r\n\r\n");
      if (header_end != std::string::npos) {
        const std::string head = got.substr(0, header_end);
        if (std::sscanf(head.c_str(), "HTTP/1.%*d %d", &r.status) != 1) r.status = -1;
        size_t pos = head.find("\r\n");
        while (pos != std::string::npos) {
          const size_t next = head.find("\r\n", pos + 2);
          const std::string line = head.substr(pos + 2, next == std::string::npos ? std::string::npos : next - pos - 2);
          const size_t colon = line.find(':');
          if (colon != std::string::npos) {
            std::string name = line.substr(0, colon);
            std::transform(name.begin(), name.end(), name.begin(), [](unsigned char c) { return std::tolower(c); });
            size_t v = colon + 1;
            while (v < line.size() && line[v] == ' ') ++v;
            r.headers[name] = line.substr(v);
          }
          pos = next;
        }
        want = r.headers.count("content-length") ? std::strtoull(r.headers["content-length"].c_str(), nullptr, 10) : 0;
      }
    }
    if (header_end != std::string::npos && r.headers.count("transfer-encoding") &&
        r.headers["transfer-encoding"] == "chunked") {
      // Chunked: sizes in hex, each chunk followed by CRLF, a zero-size chunk and CRLF last.
      std::string body;
      size_t at = header_end + 4;
      bool complete = false;
      for (;;) {
        const size_t eol = got.find("\r\n", at);
        if (eol == std::string::npos) break;
        const size_t size = std::strtoull(got.c_str() + at, nullptr, 16);
        if (size == 0) {
          complete = got.find("\r\n\r\n", eol) != std::string::npos;  // after trailers, if any
          break;
        }
        if (got.size() < eol + 2 + size + 2) break;
        body.append(got, eol + 2, size);
        at = eol + 2 + size + 2;
      }
      if (complete) {
        r.body = std::move(body);
        return r;
      }
    } else if (header_end != std::string::npos && got.size() >= header_end + 4 + want) {
      r.body = got.substr(header_end + 4, want);
      return r;
    }
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return {};
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, int(left.count())) <= 0) return {};
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    if (n <= 0) return {};
    got.append(buf, size_t(n));
  }
}

RawReply raw_request(int port, const std::string& request, std::chrono::milliseconds timeout) {
  const int fd = connect_loopback(port);
  if (fd < 0) return {};
  RawReply r;
  if (send_all(fd, request)) r = read_reply(fd, timeout);
  ::close(fd);
  return r;
}

std::string get_request(const std::string& target, const std::string& extra_headers) {
  return "GET " + target + " HTTP/1.1\r\nHost: 127.0.0.1\r\n" + extra_headers + "\r\n";
}

long raise_fd_limit() {
  rlimit r{};
  if (::getrlimit(RLIMIT_NOFILE, &r) != 0) return -1;
  r.rlim_cur = r.rlim_max;
  ::setrlimit(RLIMIT_NOFILE, &r);
  ::getrlimit(RLIMIT_NOFILE, &r);
  return long(r.rlim_cur);
}

namespace {

// The nginx binary, or empty.
std::string nginx_binary() {
  for (const char* p : {"/usr/sbin/nginx", "/usr/bin/nginx", "/usr/local/sbin/nginx"}) {
    if (::access(p, X_OK) == 0) return p;
  }
  return "";
}

// A port that was free a moment ago (bound, then released).
int free_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  socklen_t len = sizeof a;
  int port = 0;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0 &&
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) == 0) {
    port = ntohs(a.sin_port);
  }
  ::close(fd);
  return port;
}

}  // namespace

EdgeProxy::EdgeProxy(int upstream_port, const std::string& scratch_dir) {
  const std::string nginx = nginx_binary();
  if (nginx.empty()) {
    error_ = "nginx is not installed";
    return;
  }
  namespace fs = std::filesystem;
  fs::remove_all(scratch_dir);
  fs::create_directories(fs::path(scratch_dir) / "tmp");
  std::ifstream in(PDEFACE_NGINX_CONF);
  if (!in) {
    error_ = std::string("cannot read ") + PDEFACE_NGINX_CONF;
    return;
  }
  for (int attempt = 0; attempt < 5 && port_ == 0; ++attempt) {
    const int port = free_port();
    std::ostringstream conf;
    in.clear();
    in.seekg(0);
    std::string line;
    while (std::getline(in, line)) {
      if (line.find("@replicas-sh pid") != std::string::npos) {
        conf << "pid " << scratch_dir << "/nginx.pid;\n";
      } else if (line.find("@replicas-sh error_log") != std::string::npos) {
        conf << "error_log " << scratch_dir << "/nginx-error.log warn;\n";
      } else if (line.find("@replicas-sh access_log") != std::string::npos) {
        conf << "  access_log " << scratch_dir << "/nginx-access.log combined;\n";
      } else if (line.find("@replicas-sh temp") != std::string::npos) {
        line = std::regex_replace(line, std::regex("/tmp/"), scratch_dir + "/tmp/");
        conf << line.substr(0, line.find('#')) << "\n";
      } else if (line.find("@replicas-sh upstream") != std::string::npos) {
        conf << "    server 127.0.0.1:" << upstream_port << " max_fails=1 fail_timeout=5s;\n";
      } else if (line.find("@replicas-sh listen") != std::string::npos) {
        conf << "    listen 127.0.0.1:" << port << ";\n";
      } else {
        conf << line << "\n";
      }
    }
    const std::string conf_path = scratch_dir + "/nginx.conf";
    std::ofstream(conf_path) << conf.str();
    const pid_t pid = ::fork();
    if (pid == 0) {
      const int null = ::open("/dev/null", O_RDWR);
      ::dup2(null, 0);
      ::dup2(null, 1);
      const int err = ::open((scratch_dir + "/nginx-start.log").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      ::dup2(err, 2);
      ::execl(nginx.c_str(), nginx.c_str(), "-p", scratch_dir.c_str(), "-e", (scratch_dir + "/nginx-error.log").c_str(), "-c",
              conf_path.c_str(), "-g", "daemon off;", static_cast<char*>(nullptr));
      ::_exit(127);
    }
    pid_ = pid;
    for (int i = 0; i < 100; ++i) {
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        break;
      }
      const RawReply r = raw_request(port, get_request("/healthz"), std::chrono::seconds(1));
      if (r.status == 200) {
        port_ = port;
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    if (port_ == 0 && pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
      pid_ = -1;
    }
  }
  if (port_ == 0) {
    std::ifstream log(scratch_dir + "/nginx-start.log");
    std::stringstream ss;
    ss << log.rdbuf();
    error_ = "nginx did not start: " + ss.str();
  }
}

EdgeProxy::~EdgeProxy() {
  if (pid_ > 0) {
    ::kill(pid_, SIGQUIT);  // graceful: finish what is in flight
    for (int i = 0; i < 100; ++i) {
      if (::waitpid(pid_, nullptr, WNOHANG) == pid_) return;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, nullptr, 0);
  }
}

}  // namespace pdeface::hardening
