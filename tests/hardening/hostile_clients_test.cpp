// Hostile clients against the bare server (the real HttpServer in-process on a
// loopback port). Each case asserts the status, the JSON error shape, that the server still
// answers /healthz afterwards, and is bounded in time: where "answered at once" matters the
// server's read timeout is set far longer (60 s) than the wait the test allows (20 s), so a
// reply that only came after the timeout fails the test without a wall-clock assertion.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "net_util.h"
#include "server/http_front.h"
#include "server_test_support.h"

namespace pdeface::server::testing {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

// The ETag of a GET of `target`; empty (and a test failure) when the reply is not a 200.
std::string etag_of(int port, const std::string& target) {
  const RawReply first = raw_request(port, get_request(target));
  EXPECT_EQ(first.status, 200) << target;
  return first.status == 200 ? first.headers.at("etag") : "";
}

// The project's one error shape: {"error": {"code", "message", "field"}}.
void expect_error(const RawReply& r, int status, const std::string& code, const std::string& what) {
  EXPECT_EQ(r.status, status) << what;
  EXPECT_EQ(r.headers.count("content-type") ? r.headers.at("content-type") : "", "application/json") << what;
  auto j = nlohmann::json::parse(r.body, nullptr, false);
  ASSERT_TRUE(j.is_object() && j.contains("error")) << what << ": " << r.body;
  EXPECT_EQ(j["error"].value("code", ""), code) << what << ": " << r.body;
  EXPECT_TRUE(j["error"]["message"].is_string()) << what;
  EXPECT_TRUE(j["error"].contains("field")) << what;
}

void expect_healthy(int port) {
  const RawReply r = raw_request(port, get_request("/healthz"), 10s);
  EXPECT_EQ(r.status, 200) << "server unhealthy afterwards";
}

TestServer::Config slow_timeout_config() {
  TestServer::Config config;
  config.http.read_timeout_s = 60;  // replies must come long before this (tests wait 20 s)
  return config;
}

// True when the peer closed the connection within `wait` (reads and drops what comes first).
bool closed_within(int fd, std::chrono::milliseconds wait) {
  const auto until = std::chrono::steady_clock::now() + wait;
  char buf[4096];
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(until - std::chrono::steady_clock::now());
    if (left.count() <= 0) return false;
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, int(left.count())) <= 0) return false;
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    if (n <= 0) return true;
  }
}

// `n` replies read from one stream (pipelined replies may arrive in one segment; read_reply
// reads one and drops what follows it).
std::vector<RawReply> read_replies(int fd, size_t n, std::chrono::milliseconds timeout) {
  std::vector<RawReply> out;
  std::string got;
  const auto until = std::chrono::steady_clock::now() + timeout;
  char buf[65536];
  while (out.size() < n) {
    const size_t end = got.find("\r\n\r\n");
    if (end != std::string::npos) {
      RawReply r;
      std::sscanf(got.c_str(), "HTTP/1.%*d %d", &r.status);
      size_t want = 0;
      std::string head = got.substr(0, end);
      for (char& c : head) c = char(std::tolower(static_cast<unsigned char>(c)));
      const size_t cl = head.find("\r\ncontent-length:");
      if (cl != std::string::npos) want = std::strtoull(head.c_str() + cl + 17, nullptr, 10);
      const size_t ct = head.find("\r\ncontent-type:");
      if (ct != std::string::npos) {
        size_t v = ct + 15;
        while (v < head.size() && head[v] == ' ') ++v;
        r.headers["content-type"] = got.substr(v, head.find("\r\n", v) - v);
      }
      if (got.size() >= end + 4 + want) {
        r.body = got.substr(end + 4, want);
        got.erase(0, end + 4 + want);
        out.push_back(r);
        continue;
      }
    }
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(until - std::chrono::steady_clock::now());
    pollfd p{fd, POLLIN, 0};
    if (left.count() <= 0 || ::poll(&p, 1, int(left.count())) <= 0) break;
    const ssize_t k = ::recv(fd, buf, sizeof buf, 0);
    if (k <= 0) break;
    got.append(buf, size_t(k));
  }
  out.resize(n);
  return out;
}

std::string post_request(const std::string& target, const std::string& body, const std::string& headers = "") {
  return "POST " + target + " HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\nContent-Length: " +
         std::to_string(body.size()) + "\r\n" + headers + "\r\n" + body;
}

// A topology: the bare server, or the server behind docker/nginx.conf's nginx (the edge).
class Topology {
 public:
  Topology(bool edge, const TestServer::Config& config, const std::string& name)
      : server_(std::make_unique<TestServer>(config)) {
    if (edge) edge_ = std::make_unique<hardening::EdgeProxy>(server_->port(), std::string(PDEFACE_TEST_TMP) + "/edge-" + name);
  }
  bool ok() const { return !edge_ || edge_->available(); }
  std::string error() const { return edge_ ? edge_->error() : ""; }
  int port() const { return edge_ ? edge_->port() : server_->port(); }
  TestServer& server() { return *server_; }

 private:
  std::unique_ptr<TestServer> server_;
  std::unique_ptr<hardening::EdgeProxy> edge_;
};

std::string test_name() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = std::string(info->test_suite_name()) + "-" + info->name();
  for (char& c : name) {
    if (c == '/') c = '-';
  }
  return name;
}

class Hostile : public ::testing::TestWithParam<std::string> {
 protected:
  bool edge() const { return GetParam() == "edge"; }
  std::unique_ptr<Topology> start(const TestServer::Config& config = {}) {
    auto t = std::make_unique<Topology>(edge(), config, test_name());
    if (!t->ok()) {
      skip_ = t->error();
      return nullptr;
    }
    return t;
  }
  std::string skip_;
};
#define START(config)                        \
  auto t = start(config);                    \
  if (!t) GTEST_SKIP() << skip_;             \
  const int port = t->port()

// ---- 1. Range ---------------------------------------------------------------------------

TEST_P(Hostile, RangeNeverMultipliesOrCutsAMeshReply) {
  START(TestServer::Config{});
  const std::string target = "/v1/face?aus=AU12:0.5&compression=none";
  const RawReply whole = raw_request(port, get_request(target));
  ASSERT_EQ(whole.status, 200);
  std::string ranges = "bytes=0-";
  for (int i = 0; i < 2700; ++i) ranges += ",0-";
  // 2,700 ranges would not fit the 8 KiB header line: as many as do.
  ranges.resize(8000);
  ranges = ranges.substr(0, ranges.rfind(','));
  for (const std::string& range : {ranges, std::string("bytes=10-20,30-40")}) {
    const RawReply r = raw_request(port, get_request(target, "Range: " + range + "\r\n"));
    EXPECT_EQ(r.status, 200) << range.substr(0, 40);
    EXPECT_EQ(r.headers.count("content-range"), 0u) << range.substr(0, 40);
    EXPECT_EQ(r.body.size(), whole.body.size()) << range.substr(0, 40);
  }
  // One range: 206 and exactly its bytes.
  const RawReply part = raw_request(port, get_request(target, "Range: bytes=0-99\r\n"));
  EXPECT_EQ(part.status, 206);
  EXPECT_EQ(part.body, whole.body.substr(0, 100));
  EXPECT_EQ(part.headers.count("content-range") ? part.headers.at("content-range") : "",
            "bytes 0-99/" + std::to_string(whole.body.size()));
  const RawReply past = raw_request(port, get_request(target, "Range: bytes=900000000-\r\n"));
  expect_error(past, 416, "range_not_satisfiable", "range past the end of a mesh");
  std::string rig_ranges = "bytes=0-";
  for (int i = 0; i < 20; ++i) rig_ranges += ",0-";
  const RawReply rig = raw_request(port, get_request("/v1/rig?aus=AU12,AU4", "Range: " + rig_ranges + "\r\n"));
  EXPECT_EQ(rig.status, 200);
  EXPECT_EQ(rig.headers.count("content-range"), 0u);
  EXPECT_GT(rig.body.size(), 0u);
  expect_healthy(port);
}

class WebRoot : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    scratch_ = fs::path(PDEFACE_TEST_TMP) / ("hostile-" + test_name());
    fs::remove_all(scratch_);
    fs::create_directories(scratch_ / "web");
    std::ofstream(scratch_ / "web" / "index.html") << "<h1>pdeface</h1>";
    std::ofstream(scratch_ / "web" / "file.txt") << std::string(1000, 'x');
    std::ofstream(scratch_ / "outside.txt") << "TOP-SECRET";
    fs::create_symlink(scratch_ / "outside.txt", scratch_ / "web" / "link.txt");
    fs::create_symlink(scratch_ / "web" / "file.txt", scratch_ / "web" / "inside.txt");
    TestServer::Config config;
    config.http.web_root = (scratch_ / "web").string();
    server_ = std::make_unique<Topology>(GetParam() == "edge", config, test_name());
    if (!server_->ok()) GTEST_SKIP() << server_->error();
  }
  fs::path scratch_;
  std::unique_ptr<Topology> server_;
};

TEST_P(WebRoot, SingleRangeIsServedSeveralAreServedWholeOnePastTheEndIs416InTheErrorShape) {
  const RawReply one = raw_request(server_->port(), get_request("/file.txt", "Range: bytes=0-9\r\n"));
  EXPECT_EQ(one.status, 206);
  EXPECT_EQ(one.body, std::string(10, 'x'));
  const RawReply many = raw_request(server_->port(), get_request("/file.txt", "Range: bytes=0-,0-,0-,0-\r\n"));
  EXPECT_EQ(many.status, 200);
  EXPECT_EQ(many.body.size(), 1000u);
  const RawReply past = raw_request(server_->port(), get_request("/file.txt", "Range: bytes=5000-6000\r\n"));
  expect_error(past, 416, "range_not_satisfiable", "range past the end");
  EXPECT_EQ(past.headers.count("content-range") ? past.headers.at("content-range") : "", "bytes */1000");
  expect_healthy(server_->port());
}

// ---- 11. Static files: symlinks out of the root, %00 --------------------------------------

TEST_P(WebRoot, SymlinkLeadingOutsideTheRootIsNotServed) {
  const RawReply out = raw_request(server_->port(), get_request("/link.txt"));
  expect_error(out, 404, "route_not_found", "symlink outside the root");
  EXPECT_EQ(out.body.find("TOP-SECRET"), std::string::npos);
  EXPECT_EQ(raw_request(server_->port(), get_request("/inside.txt")).status, 200);
  expect_healthy(server_->port());
}

TEST_P(WebRoot, PathsWithNulAreRefused) {
  expect_error(raw_request(server_->port(), get_request("/index.html%00.png")), 400, "bad_request", "%00");
  expect_error(raw_request(server_->port(), get_request("/v1/face%00")), 400, "bad_request", "%00 on a route");
  expect_healthy(server_->port());
}

// ---- 2. Bodies: chunked, no Content-Length, Content-Encoding, 413 at once -----------------

TEST_P(Hostile, ChunkedBodiesAreCappedLikeOthers) {
  START(slow_timeout_config());
  for (const std::string target : {"/nowhere", "/v1/synthesize"}) {
    const int fd = connect_loopback(port);
    ASSERT_GE(fd, 0);
    std::string head = "POST " + target +
                       " HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\nTransfer-Encoding: chunked\r\n\r\n";
    ASSERT_TRUE(send_all(fd, head));
    // 1 MiB in 64 KiB chunks; the server stops reading after its cap (64 KiB).
    const std::string chunk = "10000\r\n" + std::string(65536, ' ') + "\r\n";
    for (int i = 0; i < 16; ++i) {
      if (!send_all(fd, chunk)) break;  // the server closed: fine
    }
    const RawReply r = read_reply(fd, 20s);
    expect_error(r, 413, "payload_too_large", "chunked POST " + target);
    ::close(fd);
  }
  // Under the cap, chunked is still served.
  const std::string body = R"({"aus": {"AU12": 0.5}})";
  char size[16];
  std::snprintf(size, sizeof size, "%zx", body.size());
  const RawReply ok = raw_request(port,
                                  "POST /v1/synthesize HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                                  "Transfer-Encoding: chunked\r\n\r\n" +
                                      std::string(size) + "\r\n" + body + "\r\n0\r\n\r\n",
                                  20s);
  EXPECT_EQ(ok.status, 200);
  expect_healthy(port);
}

TEST_P(Hostile, ContentLengthOverTheCapIs413AtOnce) {
  START(slow_timeout_config());
  const int fd = connect_loopback(port);
  ASSERT_GE(fd, 0);
  ASSERT_TRUE(send_all(fd, "POST /v1/synthesize HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                           "Content-Length: 300000000\r\n\r\n{"));
  expect_error(read_reply(fd, 20s), 413, "payload_too_large", "Content-Length 300 MB");
  EXPECT_TRUE(closed_within(fd, 20s));
  ::close(fd);
  expect_healthy(port);
}

TEST_P(Hostile, PostWithoutContentLengthIsAnEmptyBodyAnsweredAtOnce) {
  START(slow_timeout_config());
  const int fd = connect_loopback(port);
  ASSERT_GE(fd, 0);
  ASSERT_TRUE(send_all(fd, "POST /v1/synthesize HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n\r\n"));
  const RawReply r = read_reply(fd, 20s);
  expect_error(r, 400, "invalid_argument", "POST without Content-Length");
  ::close(fd);
  expect_healthy(port);
}

TEST_P(Hostile, AClientThatHalfClosesAfterItsRequestGetsItsReply) {
  START(slow_timeout_config());
  const int fd = connect_loopback(port);
  ASSERT_GE(fd, 0);
  ASSERT_TRUE(send_all(fd, post_request("/v1/synthesize", R"({"aus": {"AU12": 0.5}})")));
  ::shutdown(fd, SHUT_WR);
  EXPECT_EQ(read_reply(fd, 20s).status, 200);
  ::close(fd);
  const int fd2 = connect_loopback(port);
  ASSERT_TRUE(send_all(fd2, "POST /v1/synthesize HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n\r\n"));
  ::shutdown(fd2, SHUT_WR);
  EXPECT_EQ(read_reply(fd2, 20s).status, 400);
  ::close(fd2);
  expect_healthy(port);
}

TEST_P(Hostile, CompressedRequestBodiesAre415) {
  START(slow_timeout_config());
  for (const char* encoding : {"gzip", "deflate", "br", "x-custom"}) {
    const RawReply r = raw_request(port,
                                   post_request("/v1/synthesize", std::string(64, 'x'),
                                                std::string("Content-Encoding: ") + encoding + "\r\n"),
                                   20s);
    expect_error(r, 415, "unsupported_media_type", encoding);
  }
  expect_healthy(port);
}

// ---- 3. Header count and size, request line ---------------------------------------------

TEST_P(Hostile, HeadOverItsLimitsIsRefusedWithoutBeingHeld) {
  START(slow_timeout_config());
  std::string many;
  for (int i = 0; i < 200; ++i) many += "X-H" + std::to_string(i) + ": v\r\n";
  expect_error(raw_request(port, get_request("/healthz", many), 20s), 431, "header_fields_too_large",
               "200 headers");
  // nginx answers a header over its 8 KiB buffers with its 400 (in the JSON shape).
  const int too_large = edge() ? 400 : 431;
  const char* too_large_code = edge() ? "bad_request" : "header_fields_too_large";
  expect_error(raw_request(port, get_request("/healthz", "X-Big: " + std::string(9000, 'a') + "\r\n"), 20s),
               too_large, too_large_code, "9 KB header");
  std::string big;
  for (int i = 0; i < 8; ++i) big += "X-B" + std::to_string(i) + ": " + std::string(6000, 'a') + "\r\n";
  expect_error(raw_request(port, get_request("/healthz", big), 20s), too_large, too_large_code, "48 KB of headers");
  {
    // A request line that never ends: refused once it passes 8 KiB, without reading the rest.
    const int fd = connect_loopback(port);
    ASSERT_TRUE(send_all(fd, "GET /" + std::string(20000, 'a')));
    expect_error(read_reply(fd, 20s), 414, "uri_too_long", "20 KB request line");
    ::close(fd);
  }
  {
    // 25,000 headers of 8 KB: refused after the first 32 KiB; the client may see a reset
    // while it is still sending, but the server holds no more than that.
    const int fd = connect_loopback(port);
    ASSERT_TRUE(send_all(fd, "GET /healthz HTTP/1.1\r\nHost: x\r\n"));
    const std::string header = "X-Pad: " + std::string(8000, 'p') + "\r\n";
    for (int i = 0; i < 25000; ++i) {
      if (!send_all(fd, header)) break;
    }
    EXPECT_TRUE(closed_within(fd, 20s));
    ::close(fd);
  }
  expect_healthy(port);
}

// ---- 4. Slowloris ---------------------------------------------------------------------------

TEST_P(Hostile, ARequestTrickledInIsDroppedAtTheReadTimeout) {
  TestServer::Config config;
  config.http.read_timeout_s = 2;
  START(config);
  const int fd = connect_loopback(port);
  ASSERT_GE(fd, 0);
  const std::string request = get_request("/healthz", "X-Slow: " + std::string(400, 's') + "\r\n");
  // One byte every 50 ms would take over 20 s; the head's deadline (the server's 2 s, nginx's
  // client_header_timeout 10 s) cuts it: 408 or a close.
  bool closed = false;
  RawReply r;
  for (size_t i = 0; i < request.size() && !closed; ++i) {
    if (!send_all(fd, request.substr(i, 1))) {
      closed = true;
      break;
    }
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 50) > 0) {
      r = read_reply(fd, 5s);
      closed = true;
    }
  }
  ASSERT_TRUE(closed) << "the whole trickled request was accepted";
  if (r.status != 0) expect_error(r, 408, "request_timeout", "trickled head");
  ::close(fd);
  expect_healthy(port);
}

// 1,030 connections, more than the server's 1,024 connection threads, every one of them
// holding a thread: trickling a head a byte a second (slowloris), or idle after a request.
// A new client must still get its /healthz while they are open. The bare server's request
// and keep-alive timeouts are set to 60 s, so without shedding the probe would wait that
// long: it must be answered within the test's own 20 s. nginx (the edge) reads heads itself.
constexpr int kCrowd = 1030;

std::vector<int> open_crowd(int port, const std::string& first_bytes, bool read_reply_first) {
  std::vector<int> fds;
  for (int i = 0; i < kCrowd; ++i) {
    const int fd = connect_loopback(port);
    if (fd < 0) break;
    fds.push_back(fd);
    if (!send_all(fd, first_bytes)) break;
  }
  if (read_reply_first) {
    for (int fd : fds) read_reply(fd, 20s);
  }
  return fds;
}

size_t still_open(const std::vector<int>& fds) {
  size_t open = 0;
  for (int fd : fds) {
    pollfd p{fd, POLLIN, 0};
    char c;
    if (::poll(&p, 1, 0) == 0 || ::recv(fd, &c, 1, MSG_PEEK | MSG_DONTWAIT) > 0) ++open;
  }
  return open;
}

TestServer::Config crowd_config() {
  TestServer::Config config;
  config.http.read_timeout_s = 60;
  config.http.keep_alive_timeout_s = 60;
  return config;
}

TEST_P(Hostile, SlowlorisCrowdDoesNotBlockANewClient) {
  ASSERT_GE(hardening::raise_fd_limit(), 3 * kCrowd + 64);
  START(crowd_config());
  std::vector<int> slow = open_crowd(port, "GET /healthz HTTP/1.1\r\nHost: x\r\nX-Slow: ", false);
  ASSERT_EQ(slow.size(), size_t(kCrowd));
  // Two rounds of one more header byte on every connection, a second apart, then the probe
  // while they keep trickling.
  for (int round = 0; round < 2; ++round) {
    for (int fd : slow) send_all(fd, "s");
    std::this_thread::sleep_for(1s);
  }
  const RawReply probe = raw_request(port, get_request("/healthz"), 20s);
  EXPECT_EQ(probe.status, 200) << "a new client was not served while " << kCrowd << " heads trickled in";
  for (int fd : slow) send_all(fd, "s");
  // The crowd is still there (the server closes only as many as it needs threads for).
  EXPECT_GT(still_open(slow), size_t(kCrowd / 2));
  for (int fd : slow) ::close(fd);
  expect_healthy(port);
}

TEST_P(Hostile, MoreIdleConnectionsThanThreadsDoNotBlockANewClient) {
  ASSERT_GE(hardening::raise_fd_limit(), 3 * kCrowd + 64);
  START(crowd_config());
  std::vector<int> idle = open_crowd(port, get_request("/healthz"), true);
  ASSERT_EQ(idle.size(), size_t(kCrowd));
  const RawReply probe = raw_request(port, get_request("/v1/face?aus=AU12:0.5"), 20s);
  EXPECT_EQ(probe.status, 200) << "a new client was not served beside " << kCrowd << " idle keep-alive connections";
  EXPECT_GT(still_open(idle), size_t(kCrowd / 2));
  for (int fd : idle) ::close(fd);
  expect_healthy(port);
}

// A client that asks for a large reply and then reads nothing: the bare server gives up after
// its write timeout without progress (set to 2 s here; 10 s by default), nginx after its
// send_timeout (10 s). Either way the connection is closed with the reply cut short, so
// reading whatever is left afterwards must end before the whole body: a server that kept
// waiting would send it all. The same request read normally is then served whole.
int connect_slow_reader(int port);

TEST_P(Hostile, AClientThatStopsReadingIsDroppedAtTheWriteTimeout) {
  TestServer::Config config;
  config.http.read_timeout_s = 60;
  config.http.write_timeout_s = 2;
  START(config);
  const std::string request = get_request("/v1/face?u_per_patch=24&v_samples=146&format=obj");  // about 7 MB
  const int fd = connect_slow_reader(port);
  ASSERT_GE(fd, 0);
  ASSERT_TRUE(send_all(fd, request));
  pollfd p{fd, POLLIN, 0};
  ASSERT_GT(::poll(&p, 1, 20000), 0) << "no reply head";
  // Wait past the timeout of the side that writes to the client (+3 s), reading nothing.
  std::this_thread::sleep_for(edge() ? 13s : 5s);
  std::string got;
  char buf[65536];
  bool closed = false;
  for (;;) {
    pollfd q{fd, POLLIN, 0};
    if (::poll(&q, 1, 5000) <= 0) break;
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    if (n <= 0) {
      closed = true;
      break;
    }
    got.append(buf, size_t(n));
  }
  ::close(fd);
  EXPECT_TRUE(closed) << "the connection was still open after the write timeout";
  const size_t head_end = got.find("\r\n\r\n");
  ASSERT_NE(head_end, std::string::npos);
  std::string head = got.substr(0, head_end);
  for (char& c : head) c = char(std::tolower(static_cast<unsigned char>(c)));
  const size_t cl = head.find("\r\ncontent-length:");
  ASSERT_NE(cl, std::string::npos) << head;
  const size_t want = std::strtoull(head.c_str() + cl + 17, nullptr, 10);
  EXPECT_GT(want, size_t(4) << 20);
  EXPECT_LT(got.size() - head_end - 4, want) << "the whole reply was written to a client that stopped reading";
  const RawReply whole = raw_request(port, request, 30s);
  EXPECT_EQ(whole.status, 200);
  EXPECT_EQ(whole.body.size(), want) << "the same request read normally";
  expect_healthy(port);
}

// ---- Budgets and timeouts of the bare server (README "Limits", docs/BENCHMARKS.md (5)) --------

// A connected socket with a tiny receive buffer, so that a large reply cannot all be sent.
int connect_slow_reader(int port) { return connect_loopback(port, 4096); }

TEST(Budgets, ARequestOverTheWholeWorkBudgetIs400NamingTheResolution) {
  TestServer::Config config;
  config.http.work_budget_bytes = size_t(8) << 20;
  TestServer server(config);
  // The analytic head at 32 x 146 per patch: 46,866 vertices, about 20 MiB to build as Draco.
  const RawReply big = raw_request(server.port(), get_request("/v1/face?u_per_patch=32&v_samples=146"), 20s);
  expect_error(big, 400, "out_of_range", "over the work budget");
  auto j = nlohmann::json::parse(big.body, nullptr, false);
  ASSERT_TRUE(j.is_object());
  EXPECT_EQ(j["error"]["field"], "resolution");
  EXPECT_NE(j["error"]["message"].get<std::string>().find("--work-mb"), std::string::npos);
  const RawReply rig = raw_request(server.port(), get_request("/v1/rig?u_per_patch=32&v_samples=146"), 20s);
  expect_error(rig, 400, "out_of_range", "rig over the work budget");
  EXPECT_EQ(raw_request(server.port(), get_request("/v1/face"), 20s).status, 200) << "the default face fits";
  expect_healthy(server.port());
}

// A reply its client has not read yet holds its bytes of the work budget; a request that
// cannot fit meanwhile gets 503 with Retry-After after compute_wait_ms, and once the reader
// has its reply the bytes are back and the same request is served.
TEST(Budgets, AReplyHoldsItsBytesUntilWrittenAndTheRestWaitsThen503) {
  TestServer::Config config;
  config.http.compute_wait_ms = 500;
  config.http.work_budget_bytes = size_t(24) << 20;  // the figures below are against 24 MiB
  TestServer server(config);
  const int port = server.port();
  // About 7 MB of OBJ (35,186 vertices) to a client that reads nothing for now.
  const int reader = connect_slow_reader(port);
  ASSERT_GE(reader, 0);
  ASSERT_TRUE(send_all(reader, get_request("/v1/face?u_per_patch=24&v_samples=146&format=obj")));
  // Its head comes once it is built (the bytes are held from before the build on).
  pollfd p{reader, POLLIN, 0};
  ASSERT_GT(::poll(&p, 1, 20000), 0);
  // 46,866 vertices as OBJ: about 19.8 MiB to build, with the held 6.7 MiB over 24 MiB.
  const std::string second = get_request("/v1/face?u_per_patch=32&v_samples=146&format=obj");
  const RawReply busy = raw_request(port, second, 20s);
  expect_error(busy, 503, "busy", "work budget taken");
  EXPECT_EQ(busy.headers.count("retry-after") ? busy.headers.at("retry-after") : "", "1");
  EXPECT_EQ(read_reply(reader, 20s).status, 200);
  ::close(reader);
  EXPECT_EQ(raw_request(port, second, 30s).status, 200) << "the budget came back";
  expect_healthy(port);
}

TEST(Budgets, RequestBuffersOverTheirBudgetAre503NotMultipliedByConnections) {
  TestServer::Config config;
  config.http.request_buffer_bytes = size_t(1) << 20;
  config.http.read_timeout_s = 30;
  TestServer server(config);
  const int port = server.port();
  // 40 bodies of 64 KiB on their way at once (each but its last byte): httplib's copy of each
  // is reserved, 128 KiB; a 1 MiB budget takes 8 of them.
  const std::string head = "POST /nowhere HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: 65536\r\n\r\n";
  std::vector<int> fds;
  for (int i = 0; i < 40; ++i) {
    const int fd = connect_loopback(port);
    ASSERT_GE(fd, 0);
    ASSERT_TRUE(send_all(fd, head + std::string(65535, ' ')));
    fds.push_back(fd);
  }
  int refused = 0;
  for (int fd : fds) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 300) <= 0) continue;  // still reading: within the budget
    const RawReply r = read_reply(fd, 5s);
    if (r.status == 503) {
      expect_error(r, 503, "busy", "request buffers full");
      ++refused;
    }
  }
  EXPECT_GE(refused, 40 - 8 - 2) << "bodies beyond the buffer budget were taken";
  EXPECT_LT(refused, 40) << "none was taken";
  for (int fd : fds) ::close(fd);
  expect_healthy(port);
}

TEST(Budgets, IdleKeepAliveConnectionsCloseAtTheirTimeoutAndAfterTheirLastRequest) {
  TestServer::Config config;
  config.http.keep_alive_timeout_s = 1;
  config.http.keep_alive_max_requests = 3;
  TestServer server(config);
  const int port = server.port();
  const int idle = connect_loopback(port);
  ASSERT_TRUE(send_all(idle, get_request("/healthz")));
  EXPECT_EQ(read_reply(idle, 20s).status, 200);
  EXPECT_TRUE(closed_within(idle, 20s)) << "an idle keep-alive connection stayed open";
  ::close(idle);
  const int fd = connect_loopback(port);
  ASSERT_TRUE(send_all(fd, get_request("/healthz") + get_request("/healthz") + get_request("/healthz") +
                               get_request("/healthz")));
  const std::vector<RawReply> r = read_replies(fd, 4, 20s);
  EXPECT_EQ(r[0].status, 200);
  EXPECT_EQ(r[2].status, 200);
  EXPECT_EQ(r[3].status, 0) << "a fourth request was served on a connection of at most 3";
  ::close(fd);
  expect_healthy(port);
}

// ---- 5. SIGTERM under load: every reply in flight arrives whole -------------------------------

TEST(HostileDrain, SigtermUnderLoadWritesEveryReplyInFlightWhole) {
  fs::create_directories(PDEFACE_TEST_TMP);
  hardening::ServerProcess server({PDEFACE_SERVER_BINARY, "--port", "0", "--web-root", "", "--threads", "2"});
  const int port = server.port();
  ASSERT_GT(port, 0) << server.log();
  ASSERT_TRUE(server.wait_for_log("ready:")) << server.log();
  // 12 distinct uncached glb faces (sent from the cached bytes by a content provider, the
  // replies httplib's stop() cut to 0 body bytes), then SIGTERM while they are computed.
  std::vector<int> fds;
  for (int i = 0; i < 12; ++i) {
    const int fd = connect_loopback(port);
    ASSERT_GE(fd, 0);
    ASSERT_TRUE(send_all(fd, get_request("/v1/face?aus=AU12:0." + std::to_string(10 + i) + ",AU6:0.5")));
    fds.push_back(fd);
  }
  std::this_thread::sleep_for(200ms);
  ASSERT_EQ(server.signal(SIGTERM), 0);
  for (size_t i = 0; i < fds.size(); ++i) {
    const RawReply r = read_reply(fds[i], 60s);
    EXPECT_EQ(r.status, 200) << "reply " << i;
    ASSERT_TRUE(r.headers.count("content-length")) << "reply " << i;
    EXPECT_EQ(std::to_string(r.body.size()), r.headers.at("content-length")) << "reply " << i;
    EXPECT_EQ(r.body.substr(0, 4), "glTF") << "reply " << i;
    ::close(fds[i]);
  }
  EXPECT_EQ(server.wait_exit(), 0) << server.log();
}

// ---- 6. Idle keep-alive connections cost no CPU ---------------------------------------------

TEST(Hostile, IdleKeepAliveConnectionsCostNoCpu) {
  constexpr int kIdle = 300;
  ASSERT_GE(hardening::raise_fd_limit(), 2 * kIdle + 64);
  TestServer::Config config;
  config.http.keep_alive_timeout_s = 60;
  TestServer server(config);
  const int port = server.port();
  std::vector<int> idle;
  for (int i = 0; i < kIdle; ++i) {
    const int fd = connect_loopback(port);
    ASSERT_GE(fd, 0);
    ASSERT_TRUE(send_all(fd, get_request("/healthz")));
    ASSERT_EQ(read_reply(fd, 20s).status, 200);
    idle.push_back(fd);
  }
  // The server runs in this process: its CPU time is ours. httplib's own loop polled every
  // idle connection each 10 ms (1,000 idle took 1.5 cores); poll() with the keep-alive
  // timeout takes none. 2 s idle may cost well under 0.3 s of CPU.
  rusage before{}, after{};
  ::getrusage(RUSAGE_SELF, &before);
  std::this_thread::sleep_for(2s);
  ::getrusage(RUSAGE_SELF, &after);
  auto cpu = [](const rusage& u) {
    return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
  };
  EXPECT_LT(cpu(after) - cpu(before), 0.3) << "CPU seconds spent by " << kIdle << " idle connections in 2 s";
  for (int fd : idle) ::close(fd);
  expect_healthy(port);
}

// ---- 8. Framing: smuggling, pipelining, conflicting lengths, Host ---------------------------

TEST_P(Hostile, AGetWithABodyIsRefusedNotRunAsASecondRequest) {
  START(TestServer::Config{});
  const std::string smuggled = get_request("/v1/face?aus=AU12:0.33");
  const int fd = connect_loopback(port);
  ASSERT_TRUE(send_all(fd, "GET /healthz HTTP/1.1\r\nHost: x\r\nContent-Length: " + std::to_string(smuggled.size()) +
                               "\r\n\r\n"));
  std::this_thread::sleep_for(100ms);  // the body in a later packet
  send_all(fd, smuggled);
  const RawReply r = read_reply(fd, 20s);
  expect_error(r, 400, "bad_request", "GET with a body");
  EXPECT_EQ(read_reply(fd, 2s).status, 0) << "a second reply came: the body ran as a request";
  ::close(fd);
  for (const auto& line : t->server().access_lines()) EXPECT_EQ(line.find("AU12:0.33"), std::string::npos) << line;
  expect_healthy(port);
}

TEST_P(Hostile, PipelinedRequestsAreAllAnsweredInOrder) {
  START(TestServer::Config{});
  const int fd = connect_loopback(port);
  ASSERT_TRUE(send_all(fd, get_request("/healthz") + get_request("/readyz") + get_request("/nowhere") +
                               post_request("/v1/synthesize", R"({"aus": {"AU12": 0.5}})")));
  const std::vector<RawReply> r = read_replies(fd, 4, 20s);
  EXPECT_EQ(r[0].status, 200);
  EXPECT_EQ(r[1].status, 200);
  expect_error(r[2], 404, "route_not_found", "third pipelined");
  EXPECT_EQ(r[3].status, 200);
  ::close(fd);
  expect_healthy(port);
}

TEST_P(Hostile, AmbiguousFramingAndMissingHostAre400) {
  START(slow_timeout_config());
  const std::string body = R"({"aus": {"AU12": 0.5}})";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"POST /v1/synthesize HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: 5\r\n"
       "Content-Length: " + std::to_string(body.size()) + "\r\n\r\n" + body, "Content-Length"},
      {"POST /v1/synthesize HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: " +
           std::to_string(body.size()) + "\r\nTransfer-Encoding: chunked\r\n\r\n" + body, "Transfer-Encoding"},
      {"GET /healthz HTTP/1.1\r\n\r\n", "Host"},
      {"GET /healthz HTTP/1.1\r\nHost: a\r\nHost: b\r\n\r\n", "Host"},
      {"GET /healthz HTTP/1.1\r\nHost: x\r\nContent-Length: abc\r\n\r\n", "Content-Length"},
  };
  for (const auto& [request, field] : cases) {
    const RawReply r = raw_request(port, request, 20s);
    expect_error(r, 400, "bad_request", request.substr(0, 60));
    auto j = nlohmann::json::parse(r.body, nullptr, false);
    if (j.is_object() && !edge()) {
      EXPECT_EQ(j["error"]["field"], field) << request.substr(0, 60);
    }
  }
  expect_error(raw_request(port, "POST /v1/synthesize HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: gzip\r\n\r\n", 20s),
               501, "not_implemented", "Transfer-Encoding: gzip");
  EXPECT_EQ(raw_request(port, "GET /healthz HTTP/1.0\r\n\r\n", 20s).status, 200) << "HTTP/1.0 needs no Host";
  expect_healthy(port);
}

// ---- 9. Weights ---------------------------------------------------------------------------

TEST_P(Hostile, RepeatedAusCannotAddUpPastTheWeightRange) {
  START(TestServer::Config{});
  std::string aus = "AU12:1";
  for (int i = 0; i < 127; ++i) aus += ",AU12:1";
  for (const std::string& target : {"/v1/face?aus=" + aus, std::string("/v1/face?aus=AU12:0.8,12:0.8")}) {
    const RawReply r = raw_request(port, get_request(target));
    expect_error(r, 400, "out_of_range", target.substr(0, 40));
    auto j = nlohmann::json::parse(r.body, nullptr, false);
    if (j.is_object()) {
      EXPECT_EQ(j["error"]["field"].get<std::string>().rfind("aus.", 0), 0u) << r.body;
    }
  }
  EXPECT_EQ(raw_request(port, get_request("/v1/face?aus=AU12:0.5,12:0.5")).status, 200) << "a sum of 1 is fine";
  expect_healthy(port);
}

// ---- 11. Smaller: 304, 412, content types ---------------------------------------------------

TEST_P(Hostile, NotModifiedHasNoContentLengthAndAPostWithAMatchingEtagIs412) {
  START(TestServer::Config{});
  const std::string etag = etag_of(port, "/v1/face?aus=AU12:0.4");
  ASSERT_FALSE(etag.empty());
  const RawReply again = raw_request(port, get_request("/v1/face?aus=AU12:0.4", "If-None-Match: " + etag + "\r\n"));
  EXPECT_EQ(again.status, 304);
  EXPECT_EQ(again.headers.count("content-length"), 0u);
  const RawReply synth = raw_request(port, post_request("/v1/synthesize", R"({"aus": {"AU12": 0.4}})"));
  ASSERT_EQ(synth.status, 200);
  const RawReply post = raw_request(port, post_request("/v1/synthesize", R"({"aus": {"AU12": 0.4}})",
                                                                "If-None-Match: " + synth.headers.at("etag") + "\r\n"));
  expect_error(post, 412, "precondition_failed", "POST with a matching If-None-Match");
  expect_healthy(port);
}

TEST_P(Hostile, JsonRoutesRefuseOtherContentTypes) {
  START(TestServer::Config{});
  const std::string body = R"({"aus": {"AU12": 0.5}})";
  for (const char* type : {"text/plain", "application/x-www-form-urlencoded", "multipart/form-data; boundary=x", ""}) {
    std::string request = "POST /v1/synthesize HTTP/1.1\r\nHost: x\r\n";
    if (*type) request += std::string("Content-Type: ") + type + "\r\n";
    request += "Content-Length: " + std::to_string(body.size()) + "\r\n\r\n" + body;
    expect_error(raw_request(port, request), 415, "unsupported_media_type", type);
  }
  const std::string animate = R"({"preset": "thesis"})";
  expect_error(raw_request(port, "POST /v1/animate HTTP/1.1\r\nHost: x\r\nContent-Type: text/plain\r\n"
                                          "Content-Length: " + std::to_string(animate.size()) + "\r\n\r\n" + animate),
               415, "unsupported_media_type", "animate text/plain");
  EXPECT_EQ(raw_request(port, post_request("/v1/synthesize", body, "")).status, 200);
  std::string charset = post_request("/v1/synthesize", body);
  charset.replace(charset.find("application/json"), 16, "Application/JSON; charset=utf-8");
  EXPECT_EQ(raw_request(port, charset).status, 200);
  expect_healthy(port);
}

// ---- HTTP to the letter: HTTP/1.0, content codings, methods, If-None-Match, absolute form -----

// Everything the peer sends until it closes (or `wait` passes), split into the head's fields
// (names lower-cased; repeated ones joined with ", ") and the body.
struct WholeReply {
  int status = 0;
  bool closed = false;
  std::map<std::string, std::string> headers;
  std::string body;
  bool has(const std::string& name) const { return headers.count(name) != 0; }
  std::string get(const std::string& name) const { return has(name) ? headers.at(name) : ""; }
};

WholeReply split_reply(const std::string& got) {
  WholeReply r;
  const size_t end = got.find("\r\n\r\n");
  if (end == std::string::npos) return r;
  std::sscanf(got.c_str(), "HTTP/1.%*d %d", &r.status);
  size_t at = got.find("\r\n") + 2;
  while (at < end) {
    const size_t eol = got.find("\r\n", at);
    const std::string line = got.substr(at, eol - at);
    at = eol + 2;
    const size_t colon = line.find(':');
    if (colon == std::string::npos) continue;
    std::string name = line.substr(0, colon);
    for (char& c : name) c = char(std::tolower(static_cast<unsigned char>(c)));
    std::string value = line.substr(colon + 1);
    while (!value.empty() && value.front() == ' ') value.erase(0, 1);
    r.headers[name] = r.headers.count(name) ? r.headers[name] + ", " + value : value;
  }
  r.body = got.substr(end + 4);
  return r;
}

WholeReply read_until_close(int fd, std::chrono::milliseconds wait) {
  std::string got;
  const auto until = std::chrono::steady_clock::now() + wait;
  char buf[65536];
  bool closed = false;
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(until - std::chrono::steady_clock::now());
    pollfd p{fd, POLLIN, 0};
    if (left.count() <= 0 || ::poll(&p, 1, int(left.count())) <= 0) break;
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    if (n <= 0) {
      closed = true;
      break;
    }
    got.append(buf, size_t(n));
  }
  WholeReply r = split_reply(got);
  r.closed = closed;
  return r;
}

WholeReply whole_exchange(int port, const std::string& request, std::chrono::milliseconds wait = 30s) {
  const int fd = connect_loopback(port);
  if (fd < 0 || !send_all(fd, request)) return {};
  WholeReply r = read_until_close(fd, wait);
  ::close(fd);
  return r;
}

TEST_P(Hostile, Http10GetsContentLengthNeverChunkedAndCloseWithoutKeepAlive) {
  // A work budget too small for the default rig's gzip copy beside its plain body: an HTTP/1.1
  // client gets its gzip streamed (chunked); a 1.0 client must get a Content-Length body
  // (the gzip copy when it fits the budget, else identity).
  TestServer::Config config;
  config.http.work_budget_bytes = size_t(6) << 20;
  START(config);
  if (!edge()) {
    const WholeReply chunked = whole_exchange(port, get_request("/v1/rig", "Accept-Encoding: gzip\r\nConnection: close\r\n"));
    ASSERT_EQ(chunked.status, 200) << chunked.body.substr(0, 300);
    ASSERT_EQ(chunked.get("transfer-encoding"), "chunked") << "the case needs the streamed gzip";
  }
  for (const char* encoding : {"gzip", "identity"}) {
    const WholeReply r = whole_exchange(port, std::string("GET /v1/rig HTTP/1.0\r\nAccept-Encoding: ") + encoding + "\r\n\r\n");
    ASSERT_EQ(r.status, 200) << encoding;
    EXPECT_TRUE(r.closed) << encoding;
    EXPECT_FALSE(r.has("transfer-encoding")) << encoding << ": " << r.get("transfer-encoding");
    // nginx (the edge) takes the server's streamed gzip over HTTP/1.1 and ends the 1.0 reply
    // by closing instead (RFC 9112 6.3 item 8); the bare server sends a Content-Length.
    if (!edge() || r.has("content-length")) {
      ASSERT_TRUE(r.has("content-length")) << encoding;
      EXPECT_EQ(r.get("content-length"), std::to_string(r.body.size())) << encoding;
    }
    EXPECT_FALSE(r.has("keep-alive")) << encoding << ": Keep-Alive sent while closing";
    EXPECT_EQ(r.get("connection"), "close") << encoding;
    if (r.get("content-encoding") == "gzip") {
      EXPECT_EQ(r.body.substr(0, 2), "\x1f\x8b") << encoding;
    } else {
      EXPECT_EQ(r.body.substr(0, 4), "glTF") << encoding;
    }
  }
  // A 1.0 client that asks to keep the connection gets it kept, and says so.
  const int fd = connect_loopback(port);
  ASSERT_TRUE(send_all(fd, "GET /healthz HTTP/1.0\r\nConnection: keep-alive\r\n\r\n"));
  const std::vector<RawReply> first = read_replies(fd, 1, 20s);
  EXPECT_EQ(first[0].status, 200);
  ASSERT_TRUE(send_all(fd, "GET /healthz HTTP/1.0\r\nConnection: keep-alive\r\n\r\n"));
  EXPECT_EQ(read_replies(fd, 1, 20s)[0].status, 200) << "a 1.0 keep-alive connection was closed after one reply";
  ::close(fd);
  const WholeReply kept = whole_exchange(port, "GET /healthz HTTP/1.0\r\nConnection: keep-alive\r\n\r\n", 2s);
  EXPECT_EQ(kept.status, 200);
  EXPECT_EQ(kept.get("connection"), "keep-alive");
  expect_healthy(port);
}

TEST_P(Hostile, AcceptEncodingWithQZeroIsHonouredOnApiReplies) {
  START(TestServer::Config{});
  auto coding = [&](const std::string& target, const std::string& accept) {
    const WholeReply r = whole_exchange(port, get_request(target, "Accept-Encoding: " + accept + "\r\nConnection: close\r\n"));
    EXPECT_EQ(r.status, 200) << target << " " << accept;
    EXPECT_FALSE(r.has("transfer-encoding") && r.get("content-encoding").empty()) << target;
    return r.get("content-encoding");
  };
  EXPECT_EQ(coding("/v1/models", "gzip;q=0"), "");
  EXPECT_EQ(coding("/v1/models", "br;q=0, gzip"), "gzip");
  EXPECT_EQ(coding("/v1/models", "gzip;q=0, br;q=0, *;q=0.1"), "");
  EXPECT_EQ(coding("/v1/models", "GZIP"), "gzip");
  EXPECT_EQ(coding("/v1/rig?aus=AU12,AU4", "gzip;q=0"), "");
  EXPECT_EQ(coding("/v1/rig?aus=AU12,AU4", "gzip;q=1.0"), "gzip");
  EXPECT_EQ(coding("/v1/face?aus=AU12:0.5&format=obj", "gzip;q=0, br;q=0"), "");
  // Two Accept-Encoding lines are one list.
  EXPECT_EQ(coding("/v1/models", "br;q=0\r\nAccept-Encoding: gzip"), "gzip");
  expect_healthy(port);
}

TEST_P(Hostile, MethodsOutsideTheRoutesAre405WithAllowOr501InTheErrorShape) {
  START(TestServer::Config{});
  for (const char* method : {"TRACE", "DELETE", "PUT"}) {
    const WholeReply r = whole_exchange(port, std::string(method) + " /v1/face HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n");
    RawReply raw{r.status, r.headers, r.body};
    expect_error(raw, 405, "method_not_allowed", method);
    EXPECT_NE(r.get("allow").find("GET"), std::string::npos) << method << ": Allow " << r.get("allow");
  }
  for (const char* method : {"FOO", "PROPFIND"}) {
    const WholeReply r = whole_exchange(port, std::string(method) + " /healthz HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n");
    RawReply raw{r.status, r.headers, r.body};
    expect_error(raw, 501, "not_implemented", method);
  }
  expect_healthy(port);
}

TEST_P(Hostile, IfNoneMatchOnSeveralLinesIsOneList) {
  START(TestServer::Config{});
  const std::string etag = etag_of(port, "/v1/face?aus=AU12:0.45");
  ASSERT_FALSE(etag.empty());
  const RawReply again =
      raw_request(port, get_request("/v1/face?aus=AU12:0.45", "If-None-Match: \"other\"\r\nIf-None-Match: " + etag + "\r\n"));
  if (edge()) {
    // nginx 1.22 refuses a repeated If-None-Match itself (400, in the error shape).
    expect_error(again, 400, "bad_request", "two If-None-Match lines through nginx");
  } else {
    EXPECT_EQ(again.status, 304) << "the matching tag on the second If-None-Match line was not seen";
    const RawReply neither =
        raw_request(port, get_request("/v1/face?aus=AU12:0.45", "If-None-Match: \"a\"\r\nIf-None-Match: \"b\"\r\n"));
    EXPECT_EQ(neither.status, 200);
  }
  expect_healthy(port);
}

TEST_P(Hostile, AbsoluteFormTargetsAreServedAsTheirPath) {
  START(TestServer::Config{});
  EXPECT_EQ(raw_request(port, "GET http://127.0.0.1/healthz HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n").status, 200);
  EXPECT_EQ(raw_request(port, "GET HTTP://example.test:8080/v1/face?aus=AU12:0.5 HTTP/1.1\r\nHost: x\r\n\r\n").status, 200);
  const RawReply root = raw_request(port, "GET http://x HTTP/1.1\r\nHost: x\r\n\r\n");
  EXPECT_EQ(root.status, 200) << root.body.substr(0, 200);
  expect_healthy(port);
}

// ---- Slow readers: the replies they read hold the send part of the budget, once a body ------

// The analytic head's rig of every target on a finer grid: about 7 MB of glb, more than the
// kernel's socket buffers take, so a client that reads slowly holds it.
constexpr const char* kLargeRig = "/v1/rig?u_per_patch=24&v_samples=146";

// Eight clients ask for the default rig (about 7 MB, cached after the first) and read nothing;
// an uncached face must still be built and served (not 503 after compute_wait_ms): a cached
// body counts once however many connections send it, and builds keep the budget beyond the
// send part. (With the bytes held per connection, three such readers filled the 24 MiB.)
TEST_P(Hostile, SlowReadersOfALargeRigLeaveTheBudgetForOthers) {
  TestServer::Config config;
  config.http.compute_wait_ms = 2000;
  config.http.min_send_rate = 0;  // the readers stay; only the budget is tested
  config.http.write_timeout_s = 60;
  START(config);
  const RawReply warm = raw_request(port, get_request(kLargeRig), 30s);
  ASSERT_EQ(warm.status, 200) << warm.body.substr(0, 300);
  ASSERT_GT(warm.body.size(), size_t(6) << 20);
  std::vector<int> readers;
  for (int i = 0; i < 8; ++i) {
    const int fd = connect_slow_reader(port);
    ASSERT_GE(fd, 0);
    ASSERT_TRUE(send_all(fd, get_request(kLargeRig)));
    pollfd p{fd, POLLIN, 0};
    ASSERT_GT(::poll(&p, 1, 20000), 0) << "reader " << i << " got no reply head";
    readers.push_back(fd);
  }
  const RawReply face = raw_request(port, get_request("/v1/face?aus=AU12:0.37,AU6:0.21"), 30s);
  EXPECT_EQ(face.status, 200) << "an uncached face beside 8 slow readers: " << face.body.substr(0, 200);
  for (int fd : readers) ::close(fd);
  expect_healthy(port);
}

// A reader slower than the minimum rate (64 KiB/s over 1 s here; 16 KiB/s over 10 s by
// default) is dropped with its reply cut short, and the access log says how many body bytes
// it got and why.
TEST(SlowReaders, AReaderUnderTheMinimumRateIsDroppedAndLoggedWithTheBytesSent) {
  TestServer::Config config;
  config.http.min_send_rate = 64u << 10;
  config.http.min_rate_window_s = 1;
  config.http.write_timeout_s = 60;
  TestServer server(config);
  const int port = server.port();
  const int fd = connect_slow_reader(port);
  ASSERT_GE(fd, 0);
  ASSERT_TRUE(send_all(fd, get_request(kLargeRig)));
  pollfd p{fd, POLLIN, 0};
  ASSERT_GT(::poll(&p, 1, 20000), 0);
  // Read 1 KB a 100 ms (10 KB/s) until the server gives up.
  std::string got;
  bool closed = false;
  char buf[1024];
  for (int i = 0; i < 300 && !closed; ++i) {
    std::this_thread::sleep_for(100ms);
    const ssize_t n = ::recv(fd, buf, sizeof buf, MSG_DONTWAIT);
    if (n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK)) closed = true;
    if (n > 0) got.append(buf, size_t(n));
  }
  ::close(fd);
  EXPECT_TRUE(closed) << "a reader at 10 KB/s was not dropped within 30 s";
  std::this_thread::sleep_for(200ms);
  bool logged = false;
  for (const std::string& line : server.access_lines()) {
    if (line.find("GET " + std::string(kLargeRig)) == std::string::npos || line.find("aborted:slow_reader") == std::string::npos) continue;
    logged = true;
    unsigned long long bytes = 0;
    ASSERT_EQ(std::sscanf(line.c_str() + line.find("\" 200 ") + 6, "%llu", &bytes), 1) << line;
    EXPECT_LT(bytes, 6000000ull) << "the full size logged for a cut reply: " << line;
  }
  std::string lines;
  for (const std::string& line : server.access_lines()) lines += line + "\n";
  EXPECT_TRUE(logged) << "no access line says the reply was aborted:\n" << lines << "got " << got.size();
  EXPECT_EQ(raw_request(port, get_request(kLargeRig), 30s).status, 200) << "a normal reader afterwards";
  expect_healthy(port);
}

TEST_P(WebRoot, StaticRepliesHonourQZeroAndIfNoneMatchOnSeveralLines) {
  const int port = server_->port();
  const WholeReply plain = whole_exchange(port, get_request("/index.html", "Accept-Encoding: gzip;q=0\r\nConnection: close\r\n"));
  EXPECT_EQ(plain.status, 200);
  EXPECT_EQ(plain.get("content-encoding"), "");
  EXPECT_EQ(plain.body, "<h1>pdeface</h1>");
  const WholeReply gz = whole_exchange(port, get_request("/index.html", "Accept-Encoding: br;q=0, gzip\r\nConnection: close\r\n"));
  EXPECT_EQ(gz.get("content-encoding"), "gzip");
  const RawReply first = raw_request(port, get_request("/file.txt"));
  ASSERT_EQ(first.status, 200);
  const std::string etag = first.headers.at("etag");
  const RawReply again = raw_request(port, get_request("/file.txt", "If-None-Match: \"x\"\r\nIf-None-Match: " + etag + "\r\n"));
  EXPECT_EQ(again.status, GetParam() == "edge" ? 400 : 304) << "(nginx 1.22 refuses a repeated If-None-Match)";
  expect_healthy(port);
}

INSTANTIATE_TEST_SUITE_P(Topologies, Hostile, ::testing::Values("bare", "edge"),
                         [](const ::testing::TestParamInfo<std::string>& p) { return p.param; });
INSTANTIATE_TEST_SUITE_P(Topologies, WebRoot, ::testing::Values("bare", "edge"),
                         [](const ::testing::TestParamInfo<std::string>& p) { return p.param; });

// ---- the head check alone ---------------------------------------------------------------------

TEST(HeadCheck, RewritesOnlyWhatItMust) {
  FrontLimits limits;
  std::string plain = "GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n";
  const std::string before = plain;
  EXPECT_EQ(check_request_head(plain, limits).status, 0);
  EXPECT_EQ(plain, before);
  std::string post = "POST /v1/synthesize HTTP/1.1\r\nHost: x\r\n\r\n";
  EXPECT_EQ(check_request_head(post, limits).status, 0);
  EXPECT_NE(post.find("Content-Length: 0\r\n\r\n"), std::string::npos);
  std::string ranges = "GET /f HTTP/1.1\r\nHost: x\r\nRange: bytes=0-1,2-3\r\n\r\n";
  EXPECT_EQ(check_request_head(ranges, limits).status, 0);
  EXPECT_EQ(ranges.find("Range"), std::string::npos);
  std::string one = "GET /f HTTP/1.1\r\nHost: x\r\nRange: bytes=0-1\r\n\r\n";
  EXPECT_EQ(check_request_head(one, limits).status, 0);
  EXPECT_NE(one.find("Range: bytes=0-1"), std::string::npos);
  std::string lf = "GET /healthz HTTP/1.1\nHost: x\n\n";
  EXPECT_EQ(check_request_head(lf, limits).status, 0);
  EXPECT_EQ(lf, "GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n");
}

}  // namespace
}  // namespace pdeface::server::testing
