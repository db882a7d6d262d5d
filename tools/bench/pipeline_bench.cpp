// The whole pipeline (filter, slicer, Hough detection, LC-Harris) on real recordings, in input
// events/s, with the slice latency (a slice's closure to its objects) as counters.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <vector>

#include "core/pipeline.hpp"
#include "tools/bench/bench_data.hpp"

namespace noctua::bench {
namespace {

void RunPipeline(benchmark::State& state, const char* rel) {
  const Recording& rec = LoadRecording(rel);
  // Every slice's latency over all passes: the largest alone is at the mercy of one preemption
  // of a shared machine, so the 99th percentile is reported beside it.
  std::vector<double> latencies;
  latencies.reserve(1 << 16);
  const Pipeline::SliceCallback record = [&](const SliceReport& r, EventSpan) {
    latencies.push_back(r.latency_seconds);
  };
  for (auto _ : state) {
    Pipeline pipeline(rec.resolution, PipelineParams{});
    for (std::size_t i = 0; i < rec.events.size(); i += 4096) {
      pipeline.Process(
          EventSpan(rec.events).subspan(i, std::min<std::size_t>(4096, rec.events.size() - i)),
          record);
    }
    pipeline.Finish(record);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(rec.events.size()));
  const auto slices = static_cast<double>(latencies.size());
  state.counters["slices"] = slices / static_cast<double>(state.iterations());
  if (latencies.empty()) return;
  double sum = 0.0;
  for (const double l : latencies) sum += l;
  state.counters["mean_latency_us"] = sum / slices * 1e6;
  const auto p99 = latencies.begin() + static_cast<long>(0.99 * (slices - 1));
  std::nth_element(latencies.begin(), p99, latencies.end());
  state.counters["p99_latency_us"] = *p99 * 1e6;
  state.counters["max_latency_us"] = *std::max_element(latencies.begin(), latencies.end()) * 1e6;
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
