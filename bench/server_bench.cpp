// Whole requests, side by side with the Draco encode they contain (Google Benchmark):
//   BM_EncodeDraco         encode_draco of the request's mesh alone (the floor of an uncached reply)
//   BM_InProcess/cached    FaceService::synthesize, reply cache hit (parse excluded)
//   BM_InProcess/uncached  FaceService::synthesize with the reply cache off: fast path, normals,
//                          Draco, glb, ETag
//   BM_Loopback/cached     GET /v1/face through httplib on loopback to an in-process HttpServer
//   BM_Loopback/uncached   the same against a server whose reply cache is off
// then prints the ratios (uncached / encode, loopback / in-process) measured in this run.
//   build/bench/pdeface_server_bench [--model FILE] [Google Benchmark flags]
// Without --model: models/ict-hifi.pdef when present, else the synthetic head.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <thread>

#include <spdlog/sinks/null_sink.h>
#include <spdlog/spdlog.h>

#include "bench/bench_model.h"
#include "core/export/gltf_writer.h"
#include "core/surface/tessellate.h"
#include "server/face_service.h"
#include "server/http.h"  // httplib, after Eigen (resolv.h's _res macro breaks Eigen otherwise)
#include "server/http_server.h"
#include "server/model_registry.h"

namespace pdeface {
namespace {

using server::FaceService;
using server::HttpServer;

FaceModel g_model;
const char* kAus = "AU6:0.5,AU12:0.5";

server::SynthesisRequest sample_request() {
  server::SynthesisRequest r;
  r.face.aus = {{"AU6", 0.5}, {"AU12", 0.5}};
  return r;
}

std::shared_ptr<FaceService> make_service(size_t cache_bytes) {
  server::ModelRegistry registry;
  if (!registry.add_model(g_model).is_ok()) std::abort();
  server::ServiceOptions o;
  o.reply_cache_bytes = cache_bytes;
  auto s = FaceService::create(std::move(registry), o);
  if (!s) {
    std::fprintf(stderr, "%s\n", s.status().to_string().c_str());
    std::abort();
  }
  return std::shared_ptr<FaceService>(std::move(s).value());
}

// An in-process server on an ephemeral loopback port, logging nowhere.
struct LoopbackServer {
  std::shared_ptr<FaceService> service;
  std::unique_ptr<HttpServer> http;
  std::thread thread;
  int port = 0;
  explicit LoopbackServer(size_t cache_bytes) : service(make_service(cache_bytes)) {
    auto sink = std::make_shared<spdlog::sinks::null_sink_mt>();
    server::ServerOptions o;
    o.port = 0;
    http = std::make_unique<HttpServer>(o, std::make_shared<spdlog::logger>("access", sink), std::make_shared<spdlog::logger>("log", sink));
    auto p = http->bind();
    if (!p) std::abort();
    port = *p;
    thread = std::thread([this] { http->listen(); });
    http->set_service(service);
  }
  ~LoopbackServer() {
    http->stop();
    thread.join();
  }
};

void BM_EncodeDraco(benchmark::State& state) {
  auto basis = FaceBasis::create(g_model, Resolution{});
  auto service = make_service(0);
  auto prepared = service->prepare(sample_request());
  const Mesh mesh = build_mesh(basis->evaluate(prepared->resolved.weights), g_model.metres_per_unit(), Resolution{}.u_per_patch);
  for (auto _ : state) {
    auto e = encode_draco(mesh, DracoOptions{});
    benchmark::DoNotOptimize(e);
  }
}
BENCHMARK(BM_EncodeDraco)->Unit(benchmark::kMicrosecond)->UseRealTime();

void BM_InProcess(benchmark::State& state) {
  const bool cached = state.range(0) == 1;
  auto service = make_service(cached ? (32u << 20) : 0);
  const auto request = sample_request();
  size_t bytes = 0;
  for (auto _ : state) {
    auto reply = service->synthesize(request);
    if (!reply) state.SkipWithError("synthesize failed");
    else bytes = (*reply)->body.size();
  }
  state.counters["bytes"] = double(bytes);
  state.SetLabel(cached ? "cached" : "uncached");
}
BENCHMARK(BM_InProcess)->ArgName("cached")->Arg(1)->Arg(0)->Unit(benchmark::kMicrosecond)->UseRealTime();

void BM_Loopback(benchmark::State& state) {
  const bool cached = state.range(0) == 1;
  LoopbackServer srv(cached ? (32u << 20) : 0);
  httplib::Client client("127.0.0.1", srv.port);
  client.set_keep_alive(true);
  client.set_tcp_nodelay(true);
  const std::string path = std::string("/v1/face?aus=") + kAus + "&format=glb&compression=draco";
  size_t bytes = 0;
  for (auto _ : state) {
    auto r = client.Get(path);
    if (!r || r->status != 200) {
      state.SkipWithError("request failed");
      break;
    }
    bytes = r->body.size();
  }
  state.counters["bytes"] = double(bytes);
  state.SetLabel(cached ? "cached" : "uncached");
}
BENCHMARK(BM_Loopback)->ArgName("cached")->Arg(1)->Arg(0)->Unit(benchmark::kMicrosecond)->UseRealTime();

// Keeps every run's real time per iteration (us) for the ratios printed at the end.
class RatioReporter : public benchmark::ConsoleReporter {
 public:
  std::map<std::string, double> us;
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs)
      if (r.run_type == Run::RT_Iteration && !r.error_occurred) us[r.benchmark_name()] = r.GetAdjustedRealTime();  // in us
    ConsoleReporter::ReportRuns(runs);
  }
};

}  // namespace
}  // namespace pdeface

int main(int argc, char** argv) {
  pdeface::g_model = pdeface::bench::start_bench(
      &argc, argv, std::string(", request aus=") + pdeface::kAus + ", default resolution and Draco options");
  pdeface::RatioReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  auto& us = reporter.us;
  auto show = [&](const char* what, const char* a, const char* b) {
    if (us.count(a) && us.count(b) && us[b] > 0) std::printf("ratio %-52s %7.3f  (%.1f us / %.1f us)\n", what, us[a] / us[b], us[a], us[b]);
  };
  show("in-process uncached request / Draco encode alone", "BM_InProcess/cached:0/real_time", "BM_EncodeDraco/real_time");
  show("loopback uncached request / Draco encode alone", "BM_Loopback/cached:0/real_time", "BM_EncodeDraco/real_time");
  show("loopback cached / in-process cached", "BM_Loopback/cached:1/real_time", "BM_InProcess/cached:1/real_time");
  show("loopback uncached / in-process uncached", "BM_Loopback/cached:0/real_time", "BM_InProcess/cached:0/real_time");
  return 0;
}
