// Many connections: idle keep-alive clients must not starve new ones. httplib serves a
// connection on one thread for its whole life, so with a fixed pool of N threads, N idle
// keep-alive clients make every new client wait out the keep-alive timeout. The server's
// ConnectionPool gives each connection its own thread (bounded by --max-connections) and
// bounds the CPU-heavy routes separately.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "net_util.h"
#include "server/connection_pool.h"
#include "server/stopwatch.h"
#include "server_test_support.h"

namespace pdeface::server::testing {
namespace {

using namespace std::chrono_literals;

TEST(Connections, FiveHundredIdleKeepAliveClientsDoNotStarveANewClient) {
  constexpr int kIdle = 500;
  ASSERT_GE(hardening::raise_fd_limit(), 2 * kIdle + 64);
  TestServer::Config config;
  config.http.threads = 2;
  // Idle connections stay open far longer than this test runs: a starved client would wait
  // for them to time out, far past the 5 s read timeout it is given below.
  config.http.keep_alive_timeout_s = 60;
  TestServer server(config);

  // Each idle client makes one request (so its connection is a real keep-alive connection
  // with a server thread behind it), then sends nothing more.
  std::vector<int> idle;
  const auto opened = std::chrono::steady_clock::now();
  for (int i = 0; i < kIdle; ++i) {
    const int fd = connect_loopback(server.port());
    ASSERT_GE(fd, 0) << "connection " << i;
    ASSERT_TRUE(send_all(fd, get_request("/healthz")));
    idle.push_back(fd);
  }
  for (int i = 0; i < kIdle; ++i) ASSERT_EQ(read_reply(idle[size_t(i)], 30s).status, 200) << "idle client " << i;
  const double open_ms = ms_since(opened);

  // A new client, while all 500 are held open and idle.
  httplib::Client c("127.0.0.1", server.port());
  c.set_connection_timeout(5);
  c.set_read_timeout(5);
  auto t0 = std::chrono::steady_clock::now();
  auto health = c.Get("/healthz");
  const double health_ms = ms_since(t0);
  ASSERT_TRUE(health) << "no /healthz reply within 5 s: starved by idle connections";
  EXPECT_EQ(health->status, 200);

  const std::string body =
      R"({"aus": {"AU12": 0.8}, "format": "glb", "compression": "draco", "resolution": {"u_per_patch": 4, "v_samples": 25}})";
  t0 = std::chrono::steady_clock::now();
  auto synth = c.Post("/v1/synthesize", body, "application/json");
  const double synth_ms = ms_since(t0);
  ASSERT_TRUE(synth) << "no /v1/synthesize reply within 5 s: starved by idle connections";
  EXPECT_EQ(synth->status, 200);
  // The same request again: the reply cache answers (the latency of the route, not the solve).
  t0 = std::chrono::steady_clock::now();
  auto cached = c.Post("/v1/synthesize", body, "application/json");
  const double cached_ms = ms_since(t0);
  ASSERT_TRUE(cached);
  EXPECT_EQ(cached->status, 200);

  // The target is 100 ms each; on a shared 2-core machine the test only reports the figures
  // (and the idle connections are still alive afterwards).
  std::printf("%d keep-alive connections opened and served in %.0f ms; with them idle: /healthz %.1f ms, "
              "/v1/synthesize %.1f ms (cached %.1f ms)\n",
              kIdle, open_ms, health_ms, synth_ms, cached_ms);
  RecordProperty("open_500_ms", std::to_string(open_ms));
  RecordProperty("healthz_ms", std::to_string(health_ms));
  RecordProperty("synthesize_ms", std::to_string(synth_ms));
  RecordProperty("synthesize_cached_ms", std::to_string(cached_ms));
  EXPECT_LT(health_ms, 2000) << "far beyond the 100 ms target";
  EXPECT_LT(synth_ms, 4000) << "far beyond the 100 ms target";

  for (int i = 0; i < kIdle; i += 50) {
    ASSERT_TRUE(send_all(idle[size_t(i)], get_request("/healthz")));
    EXPECT_EQ(read_reply(idle[size_t(i)], 10s).status, 200) << "idle client " << i << " was dropped";
  }
  for (int fd : idle) ::close(fd);
}

TEST(ConnectionPool, GivesEveryJobAThreadUpToTheCapThenQueues) {
  ConnectionPool pool(1, 4, 50ms);
  std::mutex m;
  std::condition_variable cv;
  int running = 0;
  bool release = false;
  std::atomic<int> done{0};
  for (int i = 0; i < 6; ++i) {
    pool.enqueue([&] {
      std::unique_lock<std::mutex> lock(m);
      ++running;
      cv.notify_all();
      cv.wait(lock, [&] { return release; });
      ++done;
    });
  }
  {
    // Four jobs block at once (the cap); the other two wait in the queue.
    std::unique_lock<std::mutex> lock(m);
    ASSERT_TRUE(cv.wait_for(lock, 10s, [&] { return running == 4; }));
    EXPECT_EQ(pool.threads(), 4u);
    release = true;
    cv.notify_all();
  }
  pool.shutdown();  // runs the queued jobs, then joins
  EXPECT_EQ(done.load(), 6);
  EXPECT_EQ(pool.threads(), 0u);
}

TEST(ConnectionPool, IdleThreadsAboveTheMinimumExit) {
  ConnectionPool pool(1, 8, 20ms);
  std::atomic<int> done{0};
  for (int i = 0; i < 8; ++i) {
    pool.enqueue([&] {
      std::this_thread::sleep_for(30ms);
      ++done;
    });
  }
  const auto deadline = std::chrono::steady_clock::now() + 10s;
  while ((done < 8 || pool.threads() > 1) && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(10ms);
  }
  EXPECT_EQ(done.load(), 8);
  EXPECT_EQ(pool.threads(), 1u);
}

}  // namespace
}  // namespace pdeface::server::testing
