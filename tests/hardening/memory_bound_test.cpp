// The server's resident memory stays within the bound it states at start-up
// (server/main.cpp memory_bound_bytes; README, docs/BENCHMARKS.md (5)), for the defaults
// under 96 MB. The real binary with its defaults (both bundled models, --cache-mb 16,
// --work-mb 24, --buffer-mb 2, --max-connections 1024) takes a small hostile mix: a crowd of
// 1,000 idle keep-alive connections, the largest requests the budgets admit in each format
// (meshes at 24 x 146 per patch, the default rig of every target, the avatar's, glTF JSON, OBJ the client
// may have compressed), uncached faces, JSON documents, 64 KiB bodies, bodies over the cap,
// header floods, long paths and multi-range requests, from 12 clients at once. Then VmHWM
// (the peak resident set, from /proc) must be within the stated bound, and the server healthy.
#include <signal.h>
#include <sys/types.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "net_util.h"

namespace pdeface::hardening {
namespace {

using namespace std::chrono_literals;

// VmHWM or VmRSS of `pid` in bytes (0 when unreadable).
size_t proc_status_bytes(pid_t pid, const std::string& key) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(key + ":", 0) == 0) return size_t(std::strtoull(line.c_str() + key.size() + 1, nullptr, 10)) * 1024;
  }
  return 0;
}

std::string post(const std::string& target, const std::string& body, const std::string& extra = "") {
  return "POST " + target + " HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: " +
         std::to_string(body.size()) + "\r\n" + extra + "\r\n" + body;
}

// gcc defines __SANITIZE_ADDRESS__ under -fsanitize=address; clang 14 (the sanitizer build)
// only answers __has_feature(address_sanitizer).
#if defined(__SANITIZE_ADDRESS__)
#define PDEFACE_TEST_UNDER_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define PDEFACE_TEST_UNDER_ASAN 1
#endif
#endif

// The growth of the resident set (VmHWM after less VmRSS before) of a fresh server for one
// request.
size_t growth_of(const std::string& request, RawReply* reply) {
  ServerProcess server({PDEFACE_SERVER_BINARY, "--port", "0", "--web-root", ""});
  if (server.port() <= 0 || !server.wait_for_log("ready:")) return 0;
  raw_request(server.port(), get_request("/healthz"), 20s);
  std::this_thread::sleep_for(300ms);
  const size_t before = proc_status_bytes(server.pid(), "VmRSS");
  *reply = raw_request(server.port(), request, 120s);
  const size_t peak = proc_status_bytes(server.pid(), "VmHWM");
  server.signal(SIGTERM);
  server.wait_exit();
  return peak > before ? peak - before : 0;
}

// The default rig (58 targets, 19.1 MB) to a client that takes gzip: too large for its
// compressed copy to fit the work budget beside it, so it is compressed as it is sent, and
// costs what the plain rig costs plus zlib's state, never a second copy (7 MB, and 19 MB
// more while deflateBound's buffer is filled with zeros).
TEST(MemoryBound, GzipOfTheDefaultRigCostsNoSecondCopy) {
#if defined(PDEFACE_TEST_UNDER_ASAN)
  GTEST_SKIP() << "resident memory under ASan says nothing of the release build's";
#endif
  RawReply plain, zipped;
  const size_t plain_growth = growth_of(get_request("/v1/rig"), &plain);
  const size_t gzip_growth = growth_of(get_request("/v1/rig", "Accept-Encoding: gzip\r\n"), &zipped);
  ASSERT_EQ(plain.status, 200);
  ASSERT_EQ(zipped.status, 200);
  EXPECT_EQ(zipped.headers["content-encoding"], "gzip");
  EXPECT_GT(plain.body.size(), size_t(10) << 20);
  // gzip takes the bundled ict-hifi's dense float deltas to 0.53 of the plain bytes (N = 24).
  EXPECT_LT(zipped.body.size(), plain.body.size() * 6 / 10);
  std::printf("default rig: %zu B plain, %zu B gzip; growth %.1f MiB plain, %.1f MiB gzip\n", plain.body.size(),
              zipped.body.size(), double(plain_growth) / double(1 << 20), double(gzip_growth) / double(1 << 20));
  EXPECT_GT(plain_growth, plain.body.size());
  // zlib's state, and the 4 MiB of free heap the trimmer lets grow (the bound's own allowance).
  EXPECT_LE(gzip_growth, plain_growth + (size_t(4) << 20)) << "gzip took more than zlib's state beside the plain rig";
}

// The mix: request i of client c (deterministic; weights vary so that faces are built).
std::string mix_request(int c, int i) {
  const std::string w = "0." + std::to_string(10 + (c * 37 + i * 11) % 89);
  switch ((c * 3 + i) % 18) {
    case 0: return get_request("/v1/face?aus=AU12:" + w + "&u_per_patch=24&v_samples=146");
    case 1: return get_request("/v1/face?aus=AU4:" + w + "&u_per_patch=24&v_samples=146&format=obj");
    case 2: return get_request("/v1/rig", i % 2 ? "Accept-Encoding: gzip\r\n" : "");
    case 3: return get_request("/v1/rig?model=ict-thesis&compression=meshopt");
    case 4: return get_request("/v1/face?aus=AU1:" + w + "&format=gltf&compression=none");
    case 5: return get_request("/v1/face?aus=AU6:" + w + "&format=obj", "Accept-Encoding: gzip\r\n");
    case 6: return post("/v1/synthesize", "{\"aus\": {\"AU12\": " + w + ", \"AU25\": 0.5}}");
    case 7: return get_request(i % 2 ? "/v1/models" : "/v1/storage");
    case 8: return post("/nowhere", std::string(65536, ' '));
    case 9: return post("/v1/synthesize", "[" + std::string(65000, '[') );
    case 10: {
      std::string flood = "GET /healthz HTTP/1.1\r\nHost: x\r\n";
      for (int k = 0; k < 60; ++k) flood += "X-Pad-" + std::to_string(k) + ": " + std::string(500, 'p') + "\r\n";
      return flood + "\r\n";
    }
    case 11: return get_request("/v1/models/" + std::string(8000, 'a'));
    case 12: {
      std::string ranges = "bytes=0-";
      for (int k = 0; k < 800; ++k) ranges += ",0-";
      return get_request("/v1/face?aus=AU9:" + w, "Range: " + ranges + "\r\n");
    }
    case 13: return get_request("/v1/face?aus=AU15:" + w + "&expression=happy:0.5");
    case 14: return post("/v1/animate", "{\"preset\": \"thesis\"}");
    // The avatar's rig of every target, plain and gzipped, and its animation.
    case 15: return get_request("/v1/rig?part=avatar", i % 2 ? "Accept-Encoding: gzip\r\n" : "");
    case 16: return post("/v1/animate", "{\"preset\": \"thesis\", \"part\": \"avatar\", \"compression\": \"meshopt\"}");
    default: return get_request("/v1/aus");
  }
}

TEST(MemoryBound, HostileMixStaysWithinTheStatedBound) {
#if defined(PDEFACE_TEST_UNDER_ASAN)
  GTEST_SKIP() << "resident memory under ASan (shadow memory, quarantine) says nothing of the release build's";
#endif
  ASSERT_GE(raise_fd_limit(), 2200);
  std::filesystem::create_directories(PDEFACE_TEST_TMP);
  ServerProcess server({PDEFACE_SERVER_BINARY, "--port", "0", "--web-root", ""});
  const int port = server.port();
  ASSERT_GT(port, 0) << server.log();
  ASSERT_TRUE(server.wait_for_log("ready:")) << server.log();
  std::smatch m;
  ASSERT_TRUE(std::regex_search(server.log(), m, std::regex(R"(memory bound ([0-9.]+) MiB \(([0-9.]+) MB\))")))
      << server.log();
  const double bound_mib = std::stod(m[1]);
  EXPECT_LE(std::stod(m[2]), 96.0) << "the defaults' bound is over 96 MB";
  const size_t bound = size_t(bound_mib * double(1 << 20));

  // 1,000 connections that asked once and stay open (each holds a connection thread).
  std::vector<int> crowd;
  for (int i = 0; i < 1000; ++i) {
    const int fd = connect_loopback(port);
    ASSERT_GE(fd, 0);
    ASSERT_TRUE(send_all(fd, get_request("/healthz")));
    crowd.push_back(fd);
  }
  for (int fd : crowd) EXPECT_EQ(read_reply(fd, 20s).status, 200);

  constexpr int kClients = 12, kEach = 8;
  std::atomic<int> answered{0}, ok{0};
  std::vector<std::thread> clients;
  for (int c = 0; c < kClients; ++c) {
    clients.emplace_back([&, c] {
      for (int i = 0; i < kEach; ++i) {
        const RawReply r = raw_request(port, mix_request(c, i), 60s);
        if (r.status != 0) ++answered;
        if (r.status == 200) ++ok;
      }
    });
  }
  for (std::thread& t : clients) t.join();
  const size_t peak = proc_status_bytes(server.pid(), "VmHWM");
  const size_t now = proc_status_bytes(server.pid(), "VmRSS");
  std::printf("memory bound %.1f MiB; VmHWM %.1f MiB, VmRSS %.1f MiB after %d requests (%d answered, %d with 200)\n",
              bound_mib, double(peak) / double(1 << 20), double(now) / double(1 << 20), kClients * kEach,
              answered.load(), ok.load());
  EXPECT_GT(peak, 0u);
  EXPECT_LE(peak, bound) << "peak resident memory over the stated bound";
  EXPECT_GE(ok.load(), kClients * kEach / 3) << "the mix's ordinary requests were not served";
  EXPECT_EQ(raw_request(port, get_request("/healthz"), 20s).status, 200);
  for (int fd : crowd) ::close(fd);
  ASSERT_EQ(server.signal(SIGTERM), 0);
  EXPECT_EQ(server.wait_exit(), 0) << server.log();
}


// Reloads under load: three clients fetch rigs (plain and gzip, the default and the avatar's)
// and uncached faces while the models are reloaded every 0.4 s, by POST /admin/reload and
// SIGHUP in turn. The peak resident set stays within the stated bound (a reload reserves its
// models in the work budget, and the reply cache, bases and trimmer are the server's, not a
// generation's), and once the load ends the free heap goes back: within 10 s the resident set
// is back near its start-up figure plus what the reply cache holds. Through the edge the
// clients go through nginx (which refuses /admin/: reloads go to the server itself).
class ReloadStorm : public ::testing::TestWithParam<std::string> {};

size_t metric_value(const std::string& text, const std::string& name) {
  const size_t at = text.find("\n" + name + " ");
  return at == std::string::npos ? 0 : size_t(std::strtoull(text.c_str() + at + name.size() + 2, nullptr, 10));
}

// Where a process's resident memory is, from /proc/PID/smaps: kB per mapping name (anonymous
// mappings by size class), for the failure message of an idle figure that stays high.
std::string resident_breakdown(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/smaps");
  std::map<std::string, size_t> kb;
  std::string line, name;
  const std::regex head(R"(^[0-9a-f]+-([0-9a-f]+)\s\S+\s\S+\s\S+\s\S+\s*(.*)$)");
  std::smatch m;
  while (std::getline(in, line)) {
    if (std::regex_match(line, m, head)) {
      name = m[2].str().empty() ? "anonymous" : m[2].str();
    } else if (line.rfind("Rss:", 0) == 0) {
      kb[name] += size_t(std::strtoull(line.c_str() + 4, nullptr, 10));
    }
  }
  {
    std::ifstream raw("/proc/" + std::to_string(pid) + "/smaps");
    std::ofstream(std::string(PDEFACE_TEST_TMP) + "/idle-smaps.txt") << raw.rdbuf();
  }
  std::string out;
  for (const auto& [n, k] : kb)
    if (k >= 512) out += n + " " + std::to_string(k) + " kB; ";
  return out;
}

TEST_P(ReloadStorm, TheBoundHoldsThroughReloadsAndIdleMemoryReturns) {
#if defined(PDEFACE_TEST_UNDER_ASAN)
  GTEST_SKIP() << "resident memory under ASan says nothing of the release build's";
#endif
  std::filesystem::create_directories(PDEFACE_TEST_TMP);
  ServerProcess server({PDEFACE_SERVER_BINARY, "--port", "0", "--web-root", "", "--admin-token", "storm-token"});
  const int port = server.port();
  ASSERT_GT(port, 0) << server.log();
  ASSERT_TRUE(server.wait_for_log("ready:")) << server.log();
  std::smatch m;
  ASSERT_TRUE(std::regex_search(server.log(), m, std::regex(R"(memory bound ([0-9.]+) MiB)"))) << server.log();
  const size_t bound = size_t(std::stod(m[1]) * double(1 << 20));
  std::unique_ptr<EdgeProxy> edge;
  if (GetParam() == "edge") {
    edge = std::make_unique<EdgeProxy>(port, std::string(PDEFACE_TEST_TMP) + "/edge-reload-storm");
    if (!edge->available()) GTEST_SKIP() << edge->error();
  }
  const int load_port = edge ? edge->port() : port;
  ASSERT_EQ(raw_request(load_port, get_request("/healthz"), 20s).status, 200);
  std::this_thread::sleep_for(500ms);
  const size_t start_rss = proc_status_bytes(server.pid(), "VmRSS");
  const size_t start_bases = metric_value(raw_request(port, get_request("/metrics"), 20s).body, "pdeface_basis_bytes");

  std::atomic<bool> done{false};
  std::atomic<int> ok{0}, answered{0};
  std::vector<std::thread> clients;
  for (int c = 0; c < 3; ++c) {
    clients.emplace_back([&, c] {
      for (int i = 0; !done; ++i) {
        std::string request;
        switch ((c + i) % 4) {
          case 0: request = get_request("/v1/rig", "Accept-Encoding: gzip\r\n"); break;
          case 1: request = get_request("/v1/rig?part=avatar", i % 2 ? "Accept-Encoding: gzip\r\n" : ""); break;
          case 2: request = get_request("/v1/rig"); break;
          default: request = get_request("/v1/face?aus=AU12:0." + std::to_string(10 + (c * 31 + i) % 89)); break;
        }
        const RawReply r = raw_request(load_port, request, 60s);
        if (r.status != 0) ++answered;
        if (r.status == 200) ++ok;
      }
    });
  }
  int reloaded = 0, refused = 0;
  const auto until = std::chrono::steady_clock::now() + 8s;
  for (int i = 0; std::chrono::steady_clock::now() < until; ++i) {
    if (i % 2 == 0) {
      const RawReply r = raw_request(port,
                                     "POST /admin/reload HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer storm-token\r\n"
                                     "Content-Type: application/json\r\nContent-Length: 0\r\n\r\n",
                                     60s);
      if (r.status == 200) ++reloaded;
      if (r.status == 503) ++refused;
    } else {
      server.signal(SIGHUP);
    }
    std::this_thread::sleep_for(400ms);
  }
  done = true;
  for (std::thread& t : clients) t.join();
  const size_t peak = proc_status_bytes(server.pid(), "VmHWM");
  const auto ended = std::chrono::steady_clock::now();
  // Idle: the resident set, polled for up to 10 s until it is back within kSettled of the
  // start-up figure plus what the caches hold, and then within kIdleSlack (the trimmer hands the
  // free heap back at most 2 s after memory came free, though these /metrics polls go on;
  // 23.4-28.0 MiB against 22.0 at start-up over 10 runs; before the trimmer waited for the
  // requests to stop, which the polls never let happen, and 9 of 16 runs stayed at 27-40 MiB).
  constexpr size_t kSettled = size_t(2) << 20, kIdleSlack = size_t(6) << 20;
  size_t cache_bytes = 0, trims = 0, idle_rss = 0, in_use = 0, heap_free = 0;
  double settled_s = 0;
  while (std::chrono::steady_clock::now() < ended + 10s) {
    std::this_thread::sleep_for(500ms);
    const RawReply metrics = raw_request(port, get_request("/metrics"), 20s);
    // What the caches hold now: replies, and the bases built since start-up.
    const size_t bases = metric_value(metrics.body, "pdeface_basis_bytes");
    cache_bytes = metric_value(metrics.body, "pdeface_cache_bytes") + (bases > start_bases ? bases - start_bases : 0);
    trims = metric_value(metrics.body, "pdeface_allocator_trims_total");
    in_use = metric_value(metrics.body, "pdeface_allocator_in_use_bytes");
    heap_free = metric_value(metrics.body, "pdeface_allocator_free_bytes");
    idle_rss = proc_status_bytes(server.pid(), "VmRSS");
    settled_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - ended).count();
    if (idle_rss <= start_rss + cache_bytes + kSettled) break;
  }
  std::printf("reload storm (%s): bound %.1f MiB, VmHWM %.1f MiB; start %.1f MiB, idle %.1f MiB after %.1f s (caches %.1f MiB), "
              "%d POST reloads (%d refused), %d replies (%d with 200), %zu trims\n",
              GetParam().c_str(), double(bound) / double(1 << 20), double(peak) / double(1 << 20),
              double(start_rss) / double(1 << 20), double(idle_rss) / double(1 << 20), settled_s,
              double(cache_bytes) / double(1 << 20), reloaded, refused, answered.load(), ok.load(), trims);
  EXPECT_LE(peak, bound) << "peak resident memory over the stated bound with reloads";
  EXPECT_GT(reloaded, 0) << "no reload went through";
  EXPECT_GE(ok.load(), answered.load() / 2) << "the clients' requests were not served";
  EXPECT_LE(idle_rss, start_rss + cache_bytes + kIdleSlack)
      << "the resident set did not return near its start-up figure within 10 s of the load's end: "
      << resident_breakdown(server.pid()) << "allocator in use " << in_use << " B, free " << heap_free << " B";
  EXPECT_GT(trims, 0u);
  EXPECT_EQ(raw_request(port, get_request("/healthz"), 20s).status, 200);
  ASSERT_EQ(server.signal(SIGTERM), 0);
  EXPECT_EQ(server.wait_exit(), 0) << server.log();
}

// The bundled model's plain default rig (19 MB: over the reply cache, so never cached) read
// by eight clients that read nothing, then an uncached default face beside them: with the
// defaults it is built and served (200), not 503 after 30 s. The readers' one body is sent to
// all of them from the send part, and the default work budget keeps a face's build beside it
// (with the earlier --work-mb 24 it did not: 19 MB of sends and a face's 10 MB build).
class PlainRigReaders : public ::testing::TestWithParam<std::string> {};

TEST_P(PlainRigReaders, LeaveTheDefaultBudgetForAnUncachedFace) {
  std::filesystem::create_directories(PDEFACE_TEST_TMP);
  // The readers are kept (no minimum rate, a write time-out past the face's 30 s wait for
  // budget), so the face cannot be served by their being dropped: only the budgets are tested.
  ServerProcess server({PDEFACE_SERVER_BINARY, "--port", "0", "--web-root", "", "--min-send-kib", "0",
                        "--write-timeout-s", "90"});
  const int port = server.port();
  ASSERT_GT(port, 0) << server.log();
  ASSERT_TRUE(server.wait_for_log("ready:")) << server.log();
  std::unique_ptr<EdgeProxy> edge;
  if (GetParam() == "edge") {
    edge = std::make_unique<EdgeProxy>(port, std::string(PDEFACE_TEST_TMP) + "/edge-plain-rig-readers");
    if (!edge->available()) GTEST_SKIP() << edge->error();
  }
  const int load_port = edge ? edge->port() : port;
  const RawReply whole = raw_request(load_port, get_request("/v1/rig"), 60s);
  ASSERT_EQ(whole.status, 200) << whole.body.substr(0, 300);
  ASSERT_GT(whole.body.size(), size_t(16) << 20) << "the plain default rig is not over the reply cache";
  std::vector<int> readers;
  for (int i = 0; i < 8; ++i) {
    const int fd = connect_loopback(port, 4096);  // the server's own send part, not nginx's buffers
    ASSERT_GE(fd, 0);
    ASSERT_TRUE(send_all(fd, get_request("/v1/rig")));
    readers.push_back(fd);
  }
  std::this_thread::sleep_for(2s);  // the rig is built and being sent to them
  const RawReply face = raw_request(load_port, get_request("/v1/face?aus=AU12:0.41,AU6:0.23"), 60s);
  EXPECT_EQ(face.status, 200) << "an uncached face beside 8 readers of the plain rig: " << face.body.substr(0, 300);
  for (int fd : readers) ::close(fd);
  EXPECT_EQ(raw_request(port, get_request("/healthz"), 20s).status, 200);
  ASSERT_EQ(server.signal(SIGTERM), 0);
  EXPECT_EQ(server.wait_exit(), 0) << server.log();
}

INSTANTIATE_TEST_SUITE_P(Topologies, PlainRigReaders, ::testing::Values("bare", "edge"),
                         [](const ::testing::TestParamInfo<std::string>& p) { return p.param; });

INSTANTIATE_TEST_SUITE_P(Topologies, ReloadStorm, ::testing::Values("bare", "edge"),
                         [](const ::testing::TestParamInfo<std::string>& p) { return p.param; });

}  // namespace
}  // namespace pdeface::hardening
