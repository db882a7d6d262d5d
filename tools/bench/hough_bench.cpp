// Randomized-Hough object detection per slice: slices/s (counter slices_per_s), events/s (items),
// and the detection latency per slice (p99_us, max_us: the time from a slice's last event to its
// objects). Slices hold 2000 events: synthetic moving objects with shot noise, and two real
// DAVIS240C recordings (EDAT24 "pick", a hand reaching; ECD dynamic_rotation, a rotating camera
// where the whole scene moves). The adaptive slicer's own throughput is measured too.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <string>
#include <vector>

#include "core/check.hpp"
#include "core/hough_detector.hpp"
#include "core/slicer.hpp"
#include "core/synth/objects.hpp"
#include "tools/bench/bench_data.hpp"

namespace noctua::bench {
namespace {

using Clock = std::chrono::steady_clock;
constexpr uint32_t kSliceEvents = 2000;

struct SliceSet {
  std::vector<std::vector<Event>> slices;
  Resolution resolution;
  std::string label;
};

/// Cuts events into consecutive slices of exactly kSliceEvents (the remainder is dropped).
SliceSet Cut(const std::vector<Event>& events, Resolution resolution, std::string label) {
  SliceSet set;
  set.resolution = resolution;
  set.label = std::move(label);
  for (std::size_t at = 0; at + kSliceEvents <= events.size(); at += kSliceEvents) {
    set.slices.emplace_back(events.begin() + static_cast<std::ptrdiff_t>(at),
                            events.begin() + static_cast<std::ptrdiff_t>(at + kSliceEvents));
  }
  return set;
}

/// Eight seeded scenes of 2 to 4 moving objects with 0.2 Hz/pixel shot noise.
const SliceSet& SyntheticSlices() {
  static const SliceSet set = [] {
    std::vector<Event> all;
    int64_t offset = 0;
    synth::SceneParams scene_params;
    for (uint64_t seed = 1; seed <= 8; ++seed) {
      const synth::Scene scene = synth::RandomScene(scene_params, seed);
      const auto data = synth::GenerateEvents(scene, {}, seed);
      for (Event e : data.events) {
        e.t += offset;
        all.push_back(e);
      }
      offset += scene.duration_us;
    }
    return Cut(all, kDavis240, "synthetic");
  }();
  return set;
}

const SliceSet& RecordingSlices(const char* rel, const char* fallback) {
  static std::vector<std::pair<std::string, SliceSet>> cache;
  for (const auto& [key, set] : cache) {
    if (key == rel) return set;
  }
  SliceSet set;
  try {
    const Recording& rec = LoadRecording(rel);
    set = Cut(rec.events, rec.resolution, rel);
  } catch (const Error&) {
    // The reader for this format may not be available: measure the fallback recording instead.
    const Recording& rec = LoadRecording(fallback);
    set = Cut(rec.events, rec.resolution, std::string("fallback ") + fallback);
  }
  cache.emplace_back(rel, std::move(set));
  return cache.back().second;
}

void RunHough(benchmark::State& state, const SliceSet& set, HoughDetector::Params params) {
  params.resolution = set.resolution;
  HoughDetector detector(params);
  std::vector<Object> objects;
  objects.reserve(64);
  std::vector<double> times_us;
  times_us.reserve(1 << 16);
  uint64_t slices = 0;
  uint64_t found = 0;
  for (auto _ : state) {
    for (const auto& slice : set.slices) {
      const auto start = Clock::now();
      detector.Detect(slice, objects);
      const auto stop = Clock::now();
      benchmark::DoNotOptimize(objects.data());
      if (times_us.size() < times_us.capacity()) {
        times_us.push_back(std::chrono::duration<double, std::micro>(stop - start).count());
      }
      found += objects.size();
      ++slices;
    }
  }
  state.SetItemsProcessed(static_cast<int64_t>(slices) * kSliceEvents);
  state.counters["slices_per_s"] =
      benchmark::Counter(static_cast<double>(slices), benchmark::Counter::kIsRate);
  state.counters["objects_per_slice"] =
      slices > 0 ? static_cast<double>(found) / static_cast<double>(slices) : 0.0;
  if (!times_us.empty()) {
    std::sort(times_us.begin(), times_us.end());
    state.counters["p99_us"] = times_us[(times_us.size() - 1) * 99 / 100];
    state.counters["max_us"] = times_us.back();
  }
  state.SetLabel(set.label + ", " + std::to_string(set.slices.size()) + " slices");
}

HoughDetector::Params Literal() {
  HoughDetector::Params p;
  p.local_sampling = false;
  p.grow = false;
  p.merge_fragments = false;
  p.velocity = VelocityMethod::kPlaneNormal;
  return p;
}

void BM_Hough_Synthetic2000(benchmark::State& state) { RunHough(state, SyntheticSlices(), {}); }
void BM_Hough_Synthetic2000_Literal(benchmark::State& state) {
  RunHough(state, SyntheticSlices(), Literal());
}
void BM_Hough_PickExample2000(benchmark::State& state) {
  RunHough(state,
           RecordingSlices("davis240c_edat24_hand_tasks_npy/pick_example_events.npy",
                           "davis240c_ecd_rotation_chunks/shapes_rotation/events.txt"),
           {});
}
void BM_Hough_DynamicRotation2000(benchmark::State& state) {
  RunHough(state,
           RecordingSlices("davis240c_ecd_rotation_chunks/dynamic_rotation/events.txt",
                           "davis240c_ecd_rotation_chunks/dynamic_rotation/events.txt"),
           {});
}

// The adaptive slicer alone on the synthetic stream, fed in 4096-event batches.
void BM_HoughSlicer_Feed(benchmark::State& state) {
  std::vector<Event> stream;
  for (const auto& s : SyntheticSlices().slices) stream.insert(stream.end(), s.begin(), s.end());
  Slicer slicer;
  uint64_t slices = 0;
  for (auto _ : state) {
    slicer.Reset();
    for (std::size_t at = 0; at < stream.size(); at += 4096) {
      slicer.Feed(EventSpan(stream).subspan(at, std::min<std::size_t>(4096, stream.size() - at)));
      slices += slicer.completed().size();
    }
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(stream.size()));
  state.counters["slices_per_s"] =
      benchmark::Counter(static_cast<double>(slices), benchmark::Counter::kIsRate);
}

BENCHMARK(BM_Hough_Synthetic2000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Hough_Synthetic2000_Literal)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Hough_PickExample2000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Hough_DynamicRotation2000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_HoughSlicer_Feed)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace noctua::bench
