// 16 threads x 200 mixed requests against one server (small cache: hits, misses and
// evictions interleave) give bodies byte-identical to the same requests made one at a time
// against a server without a cache.
#include <atomic>
#include <thread>

#include <gtest/gtest.h>

#include "server_test_support.h"

namespace pdeface::server::testing {
namespace {

struct Call {
  std::string method, target, body;
};

std::vector<Call> mixed_calls() {
  std::vector<Call> calls = {
      {"GET", "/v1/models", ""},
      {"GET", "/v1/models/six-patch", ""},
      {"GET", "/v1/aus", ""},
      {"GET", "/v1/expressions", ""},
      {"GET", "/v1/storage", ""},
      {"GET", "/healthz", ""},
      {"GET", "/v1/face?aus=AU99:1", ""},                     // error bodies are deterministic too
      {"POST", "/v1/synthesize", R"({"aus": {"AU12": 2}})"},
      {"GET", "/no/such/route", ""},
      {"GET", "/v1/face?expression=happy", ""},               // default resolution, Draco glb
      {"POST", "/v1/synthesize", R"({"expression": "sad", "format": "gltf"})"},
  };
  const char* formats[] = {"format=glb&compression=draco", "format=glb&compression=none",
                           "format=gltf&compression=draco", "format=obj"};
  const char* faces[] = {"aus=AU12:0.8", "aus=L12:C,AU4:0.3", "expression=surprise:0.7", "aus=AU1:B&expression=fear",
                         "aus="};
  for (int f = 0; f < 4; ++f) {
    for (int k = 0; k < 5; ++k) {
      // Small grids keep the test fast; two resolutions exercise the on-demand bases.
      const std::string res = k % 2 ? "&u_per_patch=3&v_samples=17" : "&u_per_patch=4&v_samples=21";
      calls.push_back({"GET", std::string("/v1/face?") + faces[k] + "&" + formats[f] + res, ""});
    }
  }
  calls.push_back({"GET", "/v1/face?model=six-patch&u_per_patch=3&v_samples=17&format=obj", ""});
  calls.push_back({"POST", "/v1/synthesize",
                   R"({"model": "six-patch", "resolution": {"u_per_patch": 2, "v_samples": 16}, "compression": "none"})"});
  return calls;
}

struct Reply {
  int status = 0;
  std::string body, etag;
};

Reply call(httplib::Client& c, const Call& k) {
  auto r = k.method == "GET" ? c.Get(k.target) : c.Post(k.target, k.body, "application/json");
  if (!r) return {-1, "transport error " + httplib::to_string(r.error()), ""};
  return {r->status, r->body, r->get_header_value("ETag")};
}

TEST(ServerConcurrency, SixteenThreadsGiveTheBodiesOfOneAtATime) {
  const std::vector<Call> calls = mixed_calls();
  std::vector<Reply> expected;
  {
    TestServer::Config config;
    config.service.reply_cache_bytes = 0;
    TestServer one(config);
    auto c = one.client();
    for (const Call& k : calls) expected.push_back(call(c, k));
  }
  for (size_t i = 0; i < calls.size(); ++i) ASSERT_GT(expected[i].status, 0) << calls[i].target;

  TestServer::Config config;
  config.service.reply_cache_bytes = 256 << 10;
  config.service.basis_cache_bytes = 4 << 20;  // room for about one small on-demand basis pair
  TestServer s(config);
  constexpr int kThreads = 16, kPerThread = 200;
  std::atomic<int> mismatches{0}, done{0};
  std::vector<std::string> first_error(kThreads);
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      httplib::Client c = s.client();
      c.set_keep_alive(t % 2 == 0);  // half the clients reuse their connection
      for (int i = 0; i < kPerThread; ++i) {
        const size_t k = size_t(t * 7 + i * 13) % calls.size();
        const Reply r = call(c, calls[k]);
        if (r.status != expected[k].status || r.body != expected[k].body || r.etag != expected[k].etag) {
          if (mismatches++ == 0 || first_error[size_t(t)].empty()) {
            first_error[size_t(t)] = calls[k].method + " " + calls[k].target + " -> " + std::to_string(r.status) +
                                     " " + r.body.substr(0, 200);
          }
        }
        ++done;
      }
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(done.load(), kThreads * kPerThread);
  EXPECT_EQ(mismatches.load(), 0);
  for (const std::string& e : first_error) {
    if (!e.empty()) ADD_FAILURE() << e;
  }
  const CacheStats st = s.service()->cache_stats();
  EXPECT_GT(st.hits, 0u);
  EXPECT_GT(st.misses, 0u);
  EXPECT_LE(st.bytes, size_t(256 << 10));
}

}  // namespace
}  // namespace pdeface::server::testing
