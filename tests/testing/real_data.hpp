#pragma once
/// Paths to the real recordings in ../shared/data/real, read in place.

#include <filesystem>
#include <string_view>

namespace noctua::testing {

/// The recording at rel under the real-data folder; fails the test if it is missing.
std::filesystem::path RealData(std::string_view rel);

}  // namespace noctua::testing
