// Rendering plus emulation along the default night scenario (CPNA, 40 km/h, oracle braking):
// its whole run (BM_NightCamera_CpnaWhole) and its first 3 s, before the pedestrian comes near
// (BM_NightCamera_Cpna); the world, the renderer at adaptive times, the DAVIS-240
// emulator with the davis240-night noise and the conventional frames, as the real-time factor
// (simulated seconds per wall second), with the render rate and events per second beside it.
// Cases: the sensor defaults (one threshold, at most 500 Hz, 2 px), the finer sampling that was
// the default before (half a threshold, at most 1 kHz), and a coarser one. The
// baselines in the same process: the same run without the camera (BM_ClosedLoop/cpna_oracle)
// and the emulator alone on ready images (BM_Emulator_Night_240x180_1kHz).

#include <benchmark/benchmark.h>

#include <filesystem>
#include <memory>
#include <string>

#include "sim/closed_loop.hpp"
#include "sim/gl_context.hpp"
#include "sim/night_camera.hpp"
#include "sim/scenario.hpp"

namespace noctua::bench {
namespace {

// duration_s 0 runs the scenario as its file has it: until the ego, braking for the pedestrian,
// has stopped (6.49 s of at most 9 s).
void BM_NightCamera(benchmark::State& state, double duration_s, double threshold_fraction,
                    double max_rate_hz, double max_flow_px) {
  std::vector<sim::Override> overrides = {
      sim::ParseOverride("sensor.sampling.threshold_fraction=" +
                         std::to_string(threshold_fraction)),
      sim::ParseOverride("sensor.sampling.max_rate_hz=" + std::to_string(max_rate_hz)),
      sim::ParseOverride("sensor.sampling.max_flow_px=" + std::to_string(max_flow_px))};
  if (duration_s > 0.0) {
    overrides.push_back(sim::ParseOverride("sim.duration_s=" + std::to_string(duration_s)));
  }
  const sim::ScenarioFile file = sim::LoadScenarioFile(
      std::filesystem::path(NOCTUA_SCENARIOS_DIR) / "ncap/cpna.yaml", overrides);
  const sim::Scenario scenario = sim::ResolveSingle(file, 1);
  const sim::SensorConfig config = sim::ResolveSensor(scenario);
  std::unique_ptr<sim::GlContext> context = sim::GlContext::Create(
      sim::GlBackend::kAuto, scenario.ego.camera.width_px, scenario.ego.camera.height_px, 0);
  double simulated_s = 0.0;
  double samples = 0.0;
  double events = 0.0;
  std::vector<Event> out;
  std::vector<sim::EventLabel> labels;
  sim::ApsFrame frame;
  for (auto _ : state) {
    sim::NightCamera camera(scenario, *context, config, scenario.seed);
    sim::RunOptions options;
    options.observer = [&](const sim::World& world, bool last) {
      if (!camera.Observe(world, last)) return;
      camera.TakeEvents(out, labels);
      events += static_cast<double>(out.size());
      while (camera.PopFrame(frame)) benchmark::DoNotOptimize(frame.pixels.data());
    };
    const sim::RunResult r = sim::Run(scenario, options);
    camera.Finish();
    camera.TakeEvents(out, labels);
    events += static_cast<double>(out.size());
    simulated_s += r.sim_time_s;
    samples += static_cast<double>(camera.counters().samples);
  }
  state.counters["real_time_factor"] = benchmark::Counter(simulated_s, benchmark::Counter::kIsRate);
  state.counters["render_rate_hz"] = samples / simulated_s;
  state.counters["simulated_s"] = simulated_s / static_cast<double>(state.iterations());
  state.counters["events_per_sim_s"] = events / simulated_s;
  state.counters["events_per_s"] = benchmark::Counter(events, benchmark::Counter::kIsRate);
  state.SetLabel(std::string(sim::ToString(context->backend())) + ", " + context->renderer());
}

void BM_NightCamera_Cpna(benchmark::State& state, double threshold_fraction, double max_rate_hz,
                         double max_flow_px) {
  BM_NightCamera(state, 3.0, threshold_fraction, max_rate_hz, max_flow_px);
}

void BM_NightCamera_CpnaWhole(benchmark::State& state, double threshold_fraction,
                              double max_rate_hz, double max_flow_px) {
  BM_NightCamera(state, 0.0, threshold_fraction, max_rate_hz, max_flow_px);
}

BENCHMARK_CAPTURE(BM_NightCamera_CpnaWhole, defaults,
                  sim::DefaultRenderSampling().threshold_fraction,
                  sim::DefaultRenderSampling().max_rate_hz,
                  sim::DefaultRenderSampling().max_flow_px)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(1);
BENCHMARK_CAPTURE(BM_NightCamera_Cpna, defaults, sim::DefaultRenderSampling().threshold_fraction,
                  sim::DefaultRenderSampling().max_rate_hz,
                  sim::DefaultRenderSampling().max_flow_px)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(1);
BENCHMARK_CAPTURE(BM_NightCamera_Cpna, half_threshold_max1000, 0.5, 1000.0, 2.0)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(1);
BENCHMARK_CAPTURE(BM_NightCamera_Cpna, fraction2_max250_flow4, 2.0, 250.0, 4.0)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(1);

}  // namespace
}  // namespace noctua::bench
