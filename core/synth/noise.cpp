#include "core/synth/noise.hpp"

#include <algorithm>
#include <cmath>

#include "core/check.hpp"
#include "core/random.hpp"

namespace noctua::synth {

LabeledEvents InjectShotNoise(EventSpan signal, Resolution resolution, double rate_hz,
                              uint64_t seed, double on_fraction) {
  NOCTUA_THROW_UNLESS(rate_hz >= 0.0 && std::isfinite(rate_hz),
                      "noise rate_hz: expected >= 0, got " << rate_hz);
  NOCTUA_THROW_UNLESS(on_fraction >= 0.0 && on_fraction <= 1.0,
                      "noise on_fraction: expected 0..1, got " << on_fraction);
  LabeledEvents out;
  if (signal.empty()) return out;
  const int64_t t0 = signal.front().t;
  const int64_t t1 = signal.back().t;
  std::vector<Event> noise;
  if (rate_hz > 0.0) {
    Rng rng(seed, "shot-noise-injection");
    const double mean_per_pixel = rate_hz * static_cast<double>(t1 - t0) * 1e-6;
    noise.reserve(
        static_cast<std::size_t>(mean_per_pixel * static_cast<double>(resolution.pixels()) * 1.1) +
        16);
    const double rate_per_us = rate_hz * 1e-6;
    for (int y = 0; y < resolution.height; ++y) {
      for (int x = 0; x < resolution.width; ++x) {
        double t = static_cast<double>(t0) + rng.Exponential(rate_per_us);
        while (t <= static_cast<double>(t1)) {
          noise.push_back({static_cast<int64_t>(std::floor(t)), static_cast<uint16_t>(x),
                           static_cast<uint16_t>(y), rng.Bernoulli(on_fraction)});
          t += rng.Exponential(rate_per_us);
        }
      }
    }
    std::stable_sort(noise.begin(), noise.end(),
                     [](const Event& a, const Event& b) { return a.t < b.t; });
  }
  out.events.reserve(signal.size() + noise.size());
  out.is_signal.reserve(signal.size() + noise.size());
  std::size_t i = 0;
  std::size_t j = 0;
  while (i < signal.size() || j < noise.size()) {
    if (j == noise.size() || (i < signal.size() && signal[i].t <= noise[j].t)) {
      out.events.push_back(signal[i++]);
      out.is_signal.push_back(1);
    } else {
      out.events.push_back(noise[j++]);
      out.is_signal.push_back(0);
    }
  }
  return out;
}

}  // namespace noctua::synth
