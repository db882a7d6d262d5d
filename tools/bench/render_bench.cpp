// The night renderer alone, with and without the headlights' shadow maps: one 240 x 180 DAVIS
// frame (E_equiv, depth and object id, read back as floats) of a night street, llvmpipe
// rasterising on the calling thread (LP_NUM_THREADS=0, as `noctua render` does), as frames per
// second. The street: low or high beam, the sixteen street lamps of a 400 m
// road, two walking pedestrians and two parked cars; the ego drives at 50 km/h, 10 ms of physics
// between frames (not timed), over the first 6 s of the run. One case samples each pixel at
// 2 x 2 points (supersampling).

#include <benchmark/benchmark.h>

#include <array>
#include <memory>
#include <string>

#include "sim/gl_context.hpp"
#include "sim/renderer.hpp"
#include "sim/world.hpp"
#include "tools/bench/street_scene.hpp"

namespace noctua::bench {
namespace {

void RenderNightStreet(benchmark::State& state, sim::Headlights beam, bool shadows,
                       int supersample = 1) {
  const sim::Scenario scenario = NightStreetScenario(beam, false);
  std::unique_ptr<sim::GlContext> context =
      sim::GlContext::Create(sim::GlBackend::kAuto, 240, 180, 0);
  auto world = std::make_unique<sim::World>(scenario);
  sim::Renderer::Options options;
  options.headlight_shadows = shadows;
  options.supersample = supersample;
  sim::Renderer renderer(scenario, *context, options);
  // One frame before the clock starts: llvmpipe compiles each shader variant at its first draw
  // (about 1 s for all of them, once per machine with Mesa's shader cache; `noctua render`
  // counts it in its wall time). With shadows the first frame must look them up in a part of the
  // image only, so that it draws with every variant the drive uses.
  renderer.Render(*world);
  // The rendered image's pixels, in which the shadow window is given.
  const int rendered_pixels = 240 * 180 * supersample * supersample;
  const std::array<int, 4> first_window = renderer.shadow_window();
  if (shadows && (first_window[2] * first_window[3] == 0 ||
                  first_window[2] * first_window[3] == rendered_pixels)) {
    state.SkipWithError("the first frame's shadow window is not a part of the image");
    return;
  }
  int64_t frames = 0;
  double window_share = 0.0;
  const int64_t cache_passes_before = renderer.headlight_cache_passes();
  const int64_t cache_reads_before = renderer.headlight_cache_reads();
  for (auto _ : state) {
    state.PauseTiming();
    // The first 6 s of the drive over and over (the crossing pedestrian arrives at 6 s).
    if (world->time_s() >= 6.0) world = std::make_unique<sim::World>(scenario);
    for (int i = 0; i < 10; ++i) world->Step();
    state.ResumeTiming();
    const sim::Frame& frame = renderer.Render(*world);
    benchmark::DoNotOptimize(frame.lux.data());
    const std::array<int, 4> window = renderer.shadow_window();
    window_share += window[2] * window[3] / static_cast<double>(rendered_pixels);
    ++frames;
  }
  // The share of the frames that filled the headlight cache again.
  state.counters["headlight_cache_passes_per_frame"] =
      frames > 0 ? static_cast<double>(renderer.headlight_cache_passes() - cache_passes_before) /
                       static_cast<double>(frames)
                 : 0.0;
  // The share of the frames that read the cache (the others computed the light per fragment).
  state.counters["headlight_cache_reads_per_frame"] =
      frames > 0 ? static_cast<double>(renderer.headlight_cache_reads() - cache_reads_before) /
                       static_cast<double>(frames)
                 : 0.0;
  // The share of the image in which the frames looked the shadow maps up.
  state.counters["shadow_window_share"] =
      frames > 0 ? window_share / static_cast<double>(frames) : 0.0;
  state.counters["frames_per_s"] =
      benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
  state.SetLabel(std::string(sim::ToString(context->backend())) + ", " + context->renderer());
}

BENCHMARK_CAPTURE(RenderNightStreet, low_beam, sim::Headlights::kLowBeam, true)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(RenderNightStreet, low_beam_no_shadows, sim::Headlights::kLowBeam, false)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(RenderNightStreet, high_beam, sim::Headlights::kHighBeam, true)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
// Each pixel's area sampled at 2 x 2 points (Options::supersample), against low_beam.
BENCHMARK_CAPTURE(RenderNightStreet, low_beam_supersample2, sim::Headlights::kLowBeam, true, 2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
}  // namespace noctua::bench
