// Corner detectors in events/s: LC-Harris with the paper's literal score and with the corrected
// score, against the eHarris reference, run in the same process on the same input (real
// recordings and a synthetic polygon scene). The portable build of the LC-Harris kernel runs too,
// to show what the AVX2 build adds.

#include <benchmark/benchmark.h>

#include "core/lc_harris.hpp"
#include "core/synth/polygons.hpp"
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

}  // namespace
}  // namespace noctua::bench
