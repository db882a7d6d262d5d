#pragma once
/// Seeded noise injection into real recordings, for denoising ROC curves (the DND21 method).

#include <cstdint>
#include <vector>

#include "core/types.hpp"

namespace noctua::synth {

/// Events with a label per event: 1 for the recording's own (signal) events, 0 for injected noise.
struct LabeledEvents {
  std::vector<Event> events;
  std::vector<uint8_t> is_signal;
};

/// Adds to signal a homogeneous Poisson shot noise of rate_hz per pixel over the signal's time
/// span, with ON events at on_fraction; the result is sorted by time, signal first on ties.
/// The noise depends only on (seed, resolution, time span, rate, on_fraction).
LabeledEvents InjectShotNoise(EventSpan signal, Resolution resolution, double rate_hz,
                              uint64_t seed, double on_fraction = 0.5);

}  // namespace noctua::synth
