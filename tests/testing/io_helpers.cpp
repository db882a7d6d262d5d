#include "tests/testing/io_helpers.hpp"

#include <fstream>

namespace noctua::testing {

std::filesystem::path TempFile(std::string_view name, std::string_view content) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::string prefix = info != nullptr ? std::string(info->test_suite_name()) + "_" : "";
  const std::filesystem::path path =
      std::filesystem::path(::testing::TempDir()) / (prefix + std::string(name));
  std::ofstream(path, std::ios::binary | std::ios::trunc)
      .write(content.data(), static_cast<std::streamsize>(content.size()));
  return path;
}

std::string Slurp(const std::filesystem::path& path) {
  std::string bytes(static_cast<std::size_t>(std::filesystem::file_size(path)), '\0');
  std::ifstream(path, std::ios::binary)
      .read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  return bytes;
}

std::vector<Event> ReadInChunks(const std::filesystem::path& path, std::size_t chunk,
                                const io::ReaderOptions& options) {
  auto reader = io::OpenEvents(path, options);
  std::vector<Event> out;
  std::size_t n = 0;
  while ((n = reader->Read(out, chunk)) > 0) {
    EXPECT_LE(n, chunk);
    if (n > chunk) break;
  }
  return out;
}

}  // namespace noctua::testing
