// The conventional frame camera (ApsCamera) at 240 x 180 on a night scene of ready illuminance
// images: 300 samples and 30 frames per simulated second, as noctua render feeds it at the sensor
// defaults, as frames per second and the real-time factor. The scene is a log-normal texture
// (about 0.1 to 30 lux) sliding at 100 px/s. The baseline in the same process draws the noise of
// a second's 30 frames as the camera did before it had a noise pass of its own: the shot noise
// from Rng::Poisson (whose normal approximation above a mean of 64 takes Marsaglia's polar method)
// and the read noise from the ziggurat, both over Rng's mt19937_64, on the same means. It does
// the frames' noise only, without the exposure's integration, which the camera's figure includes.

#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "core/random.hpp"
#include "core/types.hpp"
#include "sim/aps_camera.hpp"

namespace noctua::bench {
namespace {

constexpr Resolution kRes{240, 180};
constexpr int kSamplesPerS = 300;

// Illuminance of pixel i shifted by shift_px along x: exp of a sum of sinusoids, 0.1 to 30 lux.
std::vector<float> Scene(double shift_px) {
  std::vector<float> lux(kRes.pixels());
  for (int y = 0; y < kRes.height; ++y) {
    for (int x = 0; x < kRes.width; ++x) {
      const double u = (x + shift_px) / kRes.width;
      const double l = std::sin(6.283185307179586 * (3.0 * u + 0.01 * y)) +
                       0.5 * std::sin(6.283185307179586 * (11.0 * u + 0.03 * y));
      lux[static_cast<std::size_t>(y * kRes.width + x)] =
          static_cast<float>(std::exp(0.5 + 1.9 * l));
    }
  }
  return lux;
}

void BM_ApsCamera_Night_240x180(benchmark::State& state) {
  std::vector<std::vector<float>> scenes;
  for (int k = 0; k < 10; ++k) scenes.push_back(Scene(100.0 * k / kSamplesPerS));
  double simulated_s = 0.0;
  double frames = 0.0;
  sim::ApsFrame frame;
  for (auto _ : state) {
    sim::ApsCamera camera(kRes, sim::ApsCamera::Params{}, 1);
    for (int i = 0; i <= kSamplesPerS; ++i) {
      const int64_t t_ns = static_cast<int64_t>(i) * 1'000'000'000 / kSamplesPerS;
      camera.AddSample(t_ns, scenes[static_cast<std::size_t>(i) % scenes.size()]);
      while (camera.PopFrame(frame)) {
        benchmark::DoNotOptimize(frame.pixels.data());
        frames += 1.0;
      }
    }
    simulated_s += 1.0;
  }
  state.counters["frames_per_s"] = benchmark::Counter(frames, benchmark::Counter::kIsRate);
  state.counters["real_time_factor"] = benchmark::Counter(simulated_s, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ApsCamera_Night_240x180)->Unit(benchmark::kMillisecond)->UseRealTime();

// The baseline: 30 frames' noise as the camera drew it before (Rng::Poisson, the ziggurat over
// Rng), on the means of a 20 ms exposure of the scene above (with the default dark current),
// quantised as the camera does.
void BM_ApsNoise_RngPoisson_240x180(benchmark::State& state) {
  const sim::ApsCamera::Params params;
  const sim::ApsCamera camera(kRes, params, 1);
  const std::vector<float> lux = Scene(0.0);
  std::vector<double> mean(kRes.pixels());
  for (std::size_t i = 0; i < mean.size(); ++i) {
    mean[i] = camera.electrons_per_lux_s() * lux[i] * params.exposure_s +
              params.dark_current_eps * params.exposure_s;
  }
  Rng rng(1, "aps");
  std::vector<uint8_t> pixels(kRes.pixels());
  const double max_code = 255.0;
  double frames = 0.0;
  double simulated_s = 0.0;
  for (auto _ : state) {
    for (int f = 0; f < 30; ++f) {
      for (std::size_t i = 0; i < mean.size(); ++i) {
        const double electrons =
            std::min(static_cast<double>(rng.Poisson(mean[i])), params.full_well_electrons);
        const double signal = electrons + params.read_noise_electrons * ZigguratNormal(rng);
        pixels[i] = static_cast<uint8_t>(
            std::clamp(std::round(signal * params.gain_dn_per_electron + params.black_level_dn),
                       0.0, max_code));
      }
      benchmark::DoNotOptimize(pixels.data());
      frames += 1.0;
    }
    simulated_s += 1.0;
  }
  state.counters["frames_per_s"] = benchmark::Counter(frames, benchmark::Counter::kIsRate);
  state.counters["real_time_factor"] = benchmark::Counter(simulated_s, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ApsNoise_RngPoisson_240x180)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace noctua::bench
