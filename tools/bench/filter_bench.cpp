// Background-activity filters on real recordings, in events/s: the paper's 9x9 kNN filter (k = 2)
// and noctua's default (9x9, k = 4, polarity-aware) against the BAF and STCF baselines, run in the
// same process on the same input.

#include <benchmark/benchmark.h>

#include "core/ba_filter.hpp"
#include "core/synth/noise.hpp"
#include "tools/bench/bench_data.hpp"

namespace noctua::bench {
namespace {

// slider_depth with 5 Hz/pixel shot noise injected: the filter sees signal and noise, as at night.
const Recording& NoisySliderDepth() {
  static const Recording rec = [] {
    const Recording& clean = LoadRecording("davis240c_ecd_slider_depth_chunk/events.txt");
    Recording noisy;
    noisy.resolution = clean.resolution;
    noisy.events = synth::InjectShotNoise(clean.events, clean.resolution, 5.0, 1).events;
    return noisy;
  }();
  return rec;
}

void RunFilter(benchmark::State& state, const Recording& rec,
               const CorrelationFilter::Params& params) {
  CorrelationFilter filter(rec.resolution, params);
  std::vector<Event> out;
  out.reserve(rec.events.size());
  for (auto _ : state) {
    state.PauseTiming();
    filter.Reset();
    out.clear();
    state.ResumeTiming();
    filter.Process(rec.events, out);
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(rec.events.size()));
  state.counters["kept"] = static_cast<double>(out.size()) / static_cast<double>(rec.events.size());
}

void BM_Filter_Knn9(benchmark::State& state) {
  RunFilter(state, NoisySliderDepth(), CorrelationFilter::PaperParams());
}
void BM_Filter_Knn9_PolarityK4(benchmark::State& state) {
  RunFilter(state, NoisySliderDepth(), CorrelationFilter::Params{});
}
void BM_Filter_Stcf3(benchmark::State& state) {
  RunFilter(state, NoisySliderDepth(), CorrelationFilter::StcfParams(2, 10'000));
}
void BM_Filter_Baf3(benchmark::State& state) {
  RunFilter(state, NoisySliderDepth(), CorrelationFilter::BafParams(10'000));
}
void BM_Filter_Knn9_DynamicRotation(benchmark::State& state) {
  RunFilter(state, LoadRecording("davis240c_ecd_rotation_chunks/dynamic_rotation/events.txt"),
            CorrelationFilter::PaperParams());
}
void BM_Filter_Stcf3_DynamicRotation(benchmark::State& state) {
  RunFilter(state, LoadRecording("davis240c_ecd_rotation_chunks/dynamic_rotation/events.txt"),
            CorrelationFilter::StcfParams(2, 10'000));
}

BENCHMARK(BM_Filter_Knn9);
BENCHMARK(BM_Filter_Knn9_PolarityK4);
BENCHMARK(BM_Filter_Stcf3);
BENCHMARK(BM_Filter_Baf3);
BENCHMARK(BM_Filter_Knn9_DynamicRotation);
BENCHMARK(BM_Filter_Stcf3_DynamicRotation);

}  // namespace
}  // namespace noctua::bench
