#pragma once
/// Wall-time measurement for the stages' counters and the tools' summaries.

#include <chrono>

namespace noctua {

using SteadyClock = std::chrono::steady_clock;

/// Seconds from a to b.
inline double SecondsBetween(SteadyClock::time_point a, SteadyClock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

/// Seconds elapsed since start.
inline double SecondsSince(SteadyClock::time_point start) {
  return SecondsBetween(start, SteadyClock::now());
}

}  // namespace noctua
