#include "tests/testing/real_data.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <stdexcept>
#include <string>

namespace noctua::testing {

std::filesystem::path RealData(std::string_view rel) {
  const char* env = std::getenv("NOCTUA_REAL_DATA_DIR");
  const std::filesystem::path root = env != nullptr ? env : NOCTUA_REAL_DATA_DIR;
  std::filesystem::path path = root / rel;
  if (!std::filesystem::exists(path)) {
    throw std::runtime_error("real recording missing: " + path.string() +
                             " (set NOCTUA_REAL_DATA_DIR to the shared data/real folder)");
  }
  return path;
}

}  // namespace noctua::testing
