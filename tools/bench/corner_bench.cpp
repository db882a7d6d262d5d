// Corner detectors in events/s: LC-Harris with the paper's literal score and with the corrected
// score, against the eHarris reference, run in the same process on the same input (real
// recordings and a synthetic polygon scene). The portable build of the LC-Harris kernel runs too,
// to show what the AVX2 build adds. The paired cases alternate LC-Harris and eHarris within each
// iteration, so that the ratio of their rates does not depend on the machine's speed drifting
// between two benchmarks.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>

#include "core/lc_harris.hpp"
#include "core/synth/polygons.hpp"
#include "core/timing.hpp"
#include "tools/bench/bench_data.hpp"

namespace noctua::bench {
namespace {

constexpr const char* kShapes = "davis240c_ecd_rotation_chunks/shapes_rotation/events.txt";
constexpr const char* kDynamic = "davis240c_ecd_rotation_chunks/dynamic_rotation/events.txt";

// Four polygons for one second with 0.5 Hz/pixel noise (seed 1).
const Recording& Polygons() {
  static const Recording rec = [] {
    synth::PolygonSceneParams sp;
    sp.polygons = 4;
    sp.duration_s = 1.0;
    synth::PolygonEventParams ep;
    ep.noise_rate_hz = 0.5;
    Recording r;
    r.resolution = sp.resolution;
    r.events = synth::GeneratePolygonEvents(synth::RandomPolygonScene(sp, 1), ep);
    return r;
  }();
  return rec;
}

template <class Detector, class Params>
void RunDetector(benchmark::State& state, const Recording& rec, const Params& params) {
  Detector detector(rec.resolution, params);
  std::vector<Event> corners;
  corners.reserve(rec.events.size());
  for (auto _ : state) {
    state.PauseTiming();
    detector.Reset();
    corners.clear();
    state.ResumeTiming();
    detector.Process(rec.events, corners);
    benchmark::DoNotOptimize(corners.data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(rec.events.size()));
  state.counters["corners"] =
      static_cast<double>(corners.size()) / static_cast<double>(rec.events.size());
}

/// One iteration: LC-Harris passes over the input for about as long as one eHarris pass (their
/// count set from the previous iteration's times), then that eHarris pass; each pass times its
/// Process alone. Counters: each detector's events/s over all its passes, and their ratio.
void RunPaired(benchmark::State& state, const Recording& rec, const LcHarris::Params& params) {
  LcHarris lc(rec.resolution, params);
  EHarris eharris(rec.resolution, EHarris::Params{});
  std::vector<Event> corners;
  corners.reserve(rec.events.size());
  double lc_seconds = 0.0;
  double eharris_seconds = 0.0;
  uint64_t lc_passes = 0;
  uint64_t eharris_passes = 0;
  int lc_per_iteration = 1;
  auto pass = [&](auto& detector) {
    detector.Reset();
    corners.clear();
    const auto start = SteadyClock::now();
    detector.Process(rec.events, corners);
    benchmark::DoNotOptimize(corners.data());
    return SecondsSince(start);
  };
  for (auto _ : state) {
    double lc_this = 0.0;
    for (int k = 0; k < lc_per_iteration; ++k) lc_this += pass(lc);
    const double eharris_this = pass(eharris);
    lc_seconds += lc_this;
    eharris_seconds += eharris_this;
    lc_passes += static_cast<uint64_t>(lc_per_iteration);
    ++eharris_passes;
    const double lc_pass = std::max(lc_this / lc_per_iteration, 1e-9);
    lc_per_iteration =
        static_cast<int>(std::clamp(std::round(eharris_this / lc_pass), 1.0, 1000.0));
  }
  const auto n = static_cast<double>(rec.events.size());
  const double lc_eps = static_cast<double>(lc_passes) * n / lc_seconds;
  const double eharris_eps = static_cast<double>(eharris_passes) * n / eharris_seconds;
  state.counters["lcharris_eps"] = lc_eps;
  state.counters["eharris_eps"] = eharris_eps;
  state.counters["ratio"] = lc_eps / eharris_eps;
}

LcHarris::Params Literal(LcKernelIsa kernel = LcKernelIsa::kFastest) {
  LcHarris::Params p;
  p.kernel = kernel;
  return p;
}
LcHarris::Params Corrected(LcKernelIsa kernel = LcKernelIsa::kFastest) {
  LcHarris::Params p = LcHarris::CorrectedParams();
  p.kernel = kernel;
  return p;
}

void BM_Corner_LcHarrisPaper_Shapes(benchmark::State& s) {
  RunDetector<LcHarris>(s, LoadRecording(kShapes), Literal());
}
void BM_Corner_LcHarrisCorrected_Shapes(benchmark::State& s) {
  RunDetector<LcHarris>(s, LoadRecording(kShapes), Corrected());
}
void BM_Corner_LcHarrisPaperPortable_Shapes(benchmark::State& s) {
  RunDetector<LcHarris>(s, LoadRecording(kShapes), Literal(LcKernelIsa::kPortable));
}
void BM_Corner_EHarris_Shapes(benchmark::State& s) {
  RunDetector<EHarris>(s, LoadRecording(kShapes), EHarris::Params{});
}
void BM_Corner_LcHarrisPaper_Dynamic(benchmark::State& s) {
  RunDetector<LcHarris>(s, LoadRecording(kDynamic), Literal());
}
void BM_Corner_LcHarrisCorrected_Dynamic(benchmark::State& s) {
  RunDetector<LcHarris>(s, LoadRecording(kDynamic), Corrected());
}
void BM_Corner_LcHarrisCorrectedPortable_Dynamic(benchmark::State& s) {
  RunDetector<LcHarris>(s, LoadRecording(kDynamic), Corrected(LcKernelIsa::kPortable));
}
void BM_Corner_EHarris_Dynamic(benchmark::State& s) {
  RunDetector<EHarris>(s, LoadRecording(kDynamic), EHarris::Params{});
}
void BM_Corner_LcHarrisPaper_Polygons(benchmark::State& s) {
  RunDetector<LcHarris>(s, Polygons(), Literal());
}
void BM_Corner_LcHarrisCorrected_Polygons(benchmark::State& s) {
  RunDetector<LcHarris>(s, Polygons(), Corrected());
}
void BM_Corner_EHarris_Polygons(benchmark::State& s) {
  RunDetector<EHarris>(s, Polygons(), EHarris::Params{});
}
void BM_Corner_Paired_Paper_Shapes(benchmark::State& s) {
  RunPaired(s, LoadRecording(kShapes), Literal());
}
void BM_Corner_Paired_Paper_Dynamic(benchmark::State& s) {
  RunPaired(s, LoadRecording(kDynamic), Literal());
}
void BM_Corner_Paired_Paper_Polygons(benchmark::State& s) { RunPaired(s, Polygons(), Literal()); }
void BM_Corner_Paired_Corrected_Shapes(benchmark::State& s) {
  RunPaired(s, LoadRecording(kShapes), Corrected());
}
void BM_Corner_Paired_Corrected_Dynamic(benchmark::State& s) {
  RunPaired(s, LoadRecording(kDynamic), Corrected());
}
void BM_Corner_Paired_Corrected_Polygons(benchmark::State& s) {
  RunPaired(s, Polygons(), Corrected());
}

BENCHMARK(BM_Corner_LcHarrisPaper_Shapes);
BENCHMARK(BM_Corner_LcHarrisCorrected_Shapes);
BENCHMARK(BM_Corner_LcHarrisPaperPortable_Shapes);
BENCHMARK(BM_Corner_EHarris_Shapes);
BENCHMARK(BM_Corner_LcHarrisPaper_Dynamic);
BENCHMARK(BM_Corner_LcHarrisCorrected_Dynamic);
BENCHMARK(BM_Corner_LcHarrisCorrectedPortable_Dynamic);
BENCHMARK(BM_Corner_EHarris_Dynamic);
BENCHMARK(BM_Corner_LcHarrisPaper_Polygons);
BENCHMARK(BM_Corner_LcHarrisCorrected_Polygons);
BENCHMARK(BM_Corner_EHarris_Polygons);
BENCHMARK(BM_Corner_Paired_Paper_Shapes)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Corner_Paired_Paper_Dynamic)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Corner_Paired_Paper_Polygons)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Corner_Paired_Corrected_Shapes)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Corner_Paired_Corrected_Dynamic)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Corner_Paired_Corrected_Polygons)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace noctua::bench
