#pragma once
/// Wall-time measurement for the stages' counters and the tools' summaries.

#include <chrono>

namespace noctua {

using SteadyClock = std::chrono::steady_clock;

/// Seconds elapsed since start.
inline double SecondsSince(SteadyClock::time_point start) {
  return std::chrono::duration<double>(SteadyClock::now() - start).count();
}

}  // namespace noctua
