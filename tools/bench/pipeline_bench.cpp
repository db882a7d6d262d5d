// The whole pipeline (filter, slicer, Hough detection, LC-Harris) on real recordings, in input
// events/s, with the slice latency (a slice's closure to its objects) as counters.

#include <benchmark/benchmark.h>

#include "core/pipeline.hpp"
#include "tools/bench/bench_data.hpp"

namespace noctua::bench {
namespace {

void RunPipeline(benchmark::State& state, const char* rel) {
  const Recording& rec = LoadRecording(rel);
  double max_latency = 0.0;
  double sum_latency = 0.0;
  uint64_t slices = 0;
  for (auto _ : state) {
    Pipeline pipeline(rec.resolution, PipelineParams{});
    for (std::size_t i = 0; i < rec.events.size(); i += 4096) {
      pipeline.Process(
          EventSpan(rec.events).subspan(i, std::min<std::size_t>(4096, rec.events.size() - i)),
          nullptr);
    }
    pipeline.Finish(nullptr);
    const PipelineCounters c = pipeline.counters();
    max_latency = std::max(max_latency, c.max_latency_seconds);
    sum_latency += c.sum_latency_seconds;
    slices += c.slices;
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(rec.events.size()));
  state.counters["slices"] = static_cast<double>(slices) / static_cast<double>(state.iterations());
  state.counters["max_latency_us"] = max_latency * 1e6;
  state.counters["mean_latency_us"] =
      slices > 0 ? sum_latency / static_cast<double>(slices) * 1e6 : 0.0;
}

void BM_Pipeline_DynamicRotation(benchmark::State& state) {
  RunPipeline(state, "davis240c_ecd_rotation_chunks/dynamic_rotation/events.txt");
}
void BM_Pipeline_SliderDepth(benchmark::State& state) {
  RunPipeline(state, "davis240c_ecd_slider_depth_chunk/events.txt");
}
void BM_Pipeline_HandPlace(benchmark::State& state) {
  RunPipeline(state, "davis240c_edat24_hand_tasks_npy/place_example_events.npy");
}
void BM_Pipeline_WalkingPeople(benchmark::State& state) {
  RunPipeline(state, "dvs128_walking_people_aedat2/neal_walking.aedat");
}

BENCHMARK(BM_Pipeline_DynamicRotation)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Pipeline_SliderDepth)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Pipeline_HandPlace)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Pipeline_WalkingPeople)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace noctua::bench
