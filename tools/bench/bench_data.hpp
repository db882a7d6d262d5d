#pragma once
/// Real recordings loaded once per process for the benchmarks.

#include <string_view>
#include <vector>

#include "core/types.hpp"

namespace noctua::bench {

struct Recording {
  std::vector<Event> events;
  Resolution resolution;
};

/// The recording at rel under the real-data folder (NOCTUA_REAL_DATA_DIR, overridable by the
/// environment variable of the same name), read once and cached for the process.
const Recording& LoadRecording(std::string_view rel);

}  // namespace noctua::bench
