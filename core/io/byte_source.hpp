#pragma once
/// Buffered binary file input with positions in error messages.

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

namespace noctua::io {

/// Throws FormatError unless path names something that exists: "no such file" when it does not,
/// and the system's reason (e.g. "Permission denied" for a folder that may not be entered) when
/// it cannot be looked up.
void RequireExisting(const std::filesystem::path& path);

/// Reads a file through a fixed-size buffer; memory stays bounded whatever the file's size.
class ByteSource {
 public:
  explicit ByteSource(const std::filesystem::path& path, std::size_t buffer_bytes = 1 << 20);
  ~ByteSource();
  ByteSource(const ByteSource&) = delete;
  ByteSource& operator=(const ByteSource&) = delete;

  /// Copies up to dst.size() bytes; returns how many were copied (fewer only at end of file).
  std::size_t ReadSome(std::span<std::byte> dst);
  /// Copies exactly dst.size() bytes or returns false (and copies what is left) at end of file.
  bool ReadExact(std::span<std::byte> dst);
  /// Reads the next line (without the trailing "\n" or "\r\n"); false at end of file.
  bool ReadLine(std::string& line);
  /// Whether the line ReadLine read last ended with "\n" (false: the file ended inside it).
  [[nodiscard]] bool last_line_terminated() const { return last_line_terminated_; }
  /// Peeks at the next byte without consuming it; -1 at end of file.
  int Peek();
  void Skip(uint64_t bytes);
  void Seek(uint64_t offset);
  [[nodiscard]] uint64_t Tell() const { return file_offset_ - (end_ - pos_); }
  [[nodiscard]] uint64_t Size() const { return size_; }
  [[nodiscard]] bool AtEnd() { return Peek() < 0; }
  [[nodiscard]] const std::filesystem::path& path() const { return path_; }

 private:
  bool Fill();

  std::filesystem::path path_;
  bool last_line_terminated_ = true;
  std::FILE* file_ = nullptr;
  std::vector<std::byte> buffer_;
  std::size_t pos_ = 0;
  std::size_t end_ = 0;
  uint64_t file_offset_ = 0;  ///< File offset just past the buffered bytes.
  uint64_t size_ = 0;
};

/// Reads the first n bytes of a file (fewer if it is shorter); throws FormatError if unreadable.
std::vector<std::byte> ReadPrefix(const std::filesystem::path& path, std::size_t n);

inline uint32_t LoadLe32(const std::byte* p) {
  return static_cast<uint32_t>(p[0]) | static_cast<uint32_t>(p[1]) << 8 |
         static_cast<uint32_t>(p[2]) << 16 | static_cast<uint32_t>(p[3]) << 24;
}
inline uint16_t LoadLe16(const std::byte* p) {
  return static_cast<uint16_t>(static_cast<uint32_t>(p[0]) | static_cast<uint32_t>(p[1]) << 8);
}
inline uint64_t LoadLe64(const std::byte* p) {
  return static_cast<uint64_t>(LoadLe32(p)) | static_cast<uint64_t>(LoadLe32(p + 4)) << 32;
}
inline uint32_t LoadBe32(const std::byte* p) {
  return static_cast<uint32_t>(p[3]) | static_cast<uint32_t>(p[2]) << 8 |
         static_cast<uint32_t>(p[1]) << 16 | static_cast<uint32_t>(p[0]) << 24;
}

}  // namespace noctua::io
