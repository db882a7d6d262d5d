#pragma once
/// Helpers shared by the event-file tests: temporary files, whole-file reads, chunked reads and
/// checks on FormatError messages.

#include <gtest/gtest.h>

#include <cstddef>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "core/io/event_reader.hpp"

namespace noctua::testing {

/// Writes content to a file in the test temporary folder, its name prefixed by the running test
/// suite's so that test binaries running side by side never share a file.
std::filesystem::path TempFile(std::string_view name, std::string_view content);

/// The whole file's bytes.
std::string Slurp(const std::filesystem::path& path);

/// Reads path chunk events at a time, checking that no call returns more than asked.
std::vector<Event> ReadInChunks(const std::filesystem::path& path, std::size_t chunk,
                                const io::ReaderOptions& options = {});

/// The FormatError message of f(), or "" (and a test failure) if it does not throw one.
template <typename F>
std::string FormatErrorOf(F&& f) {
  try {
    f();
  } catch (const io::FormatError& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected a FormatError";
  return "";
}

}  // namespace noctua::testing

/// Expects word to occur in text.
#define EXPECT_HAS(text, word)                               \
  EXPECT_NE(std::string(text).find(word), std::string::npos) \
      << "'" << (word) << "' not in: " << (text)
