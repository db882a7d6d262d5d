#include "core/io/byte_source.hpp"

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "core/io/event_reader.hpp"

namespace noctua::io {

void RequireExisting(const std::filesystem::path& path) {
  std::error_code ec;
  const std::filesystem::file_status status = std::filesystem::status(path, ec);
  if (std::filesystem::exists(status)) return;
  if (ec && ec != std::errc::no_such_file_or_directory) {
    throw FormatError(path.string() + ": cannot open: " + ec.message());
  }
  throw FormatError(path.string() + ": no such file");
}

ByteSource::ByteSource(const std::filesystem::path& path, std::size_t buffer_bytes)
    : path_(path), buffer_(buffer_bytes) {
  RequireExisting(path);
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    throw FormatError(path.string() + ": is a directory, expected an event file");
  }
  file_ = std::fopen(path.c_str(), "rb");
  if (file_ == nullptr) {
    throw FormatError(path.string() + ": cannot open: " + std::strerror(errno));
  }
  size_ = std::filesystem::file_size(path, ec);
  if (ec) size_ = 0;
}

ByteSource::~ByteSource() {
  if (file_ != nullptr) std::fclose(file_);
}

bool ByteSource::Fill() {
  if (pos_ < end_) return true;
  const std::size_t n = std::fread(buffer_.data(), 1, buffer_.size(), file_);
  if (n == 0 && std::ferror(file_)) {
    throw FormatError(path_.string() + ": read error at byte " + std::to_string(file_offset_) +
                      ": " + std::strerror(errno));
  }
  pos_ = 0;
  end_ = n;
  file_offset_ += n;
  return n > 0;
}

std::size_t ByteSource::ReadSome(std::span<std::byte> dst) {
  std::size_t copied = 0;
  while (copied < dst.size() && Fill()) {
    const std::size_t n = std::min(dst.size() - copied, end_ - pos_);
    std::memcpy(dst.data() + copied, buffer_.data() + pos_, n);
    pos_ += n;
    copied += n;
  }
  return copied;
}

bool ByteSource::ReadExact(std::span<std::byte> dst) { return ReadSome(dst) == dst.size(); }

bool ByteSource::ReadLine(std::string& line) {
  line.clear();
  bool any = false;
  while (Fill()) {
    any = true;
    const auto* begin = buffer_.data() + pos_;
    const auto* stop = buffer_.data() + end_;
    const auto* nl = std::find(begin, stop, std::byte{'\n'});
    line.append(reinterpret_cast<const char*>(begin), static_cast<std::size_t>(nl - begin));
    if (nl != stop) {
      pos_ += static_cast<std::size_t>(nl - begin) + 1;
      if (!line.empty() && line.back() == '\r') line.pop_back();
      last_line_terminated_ = true;
      return true;
    }
    pos_ = end_;
  }
  if (!line.empty() && line.back() == '\r') line.pop_back();
  last_line_terminated_ = !any;
  return any;
}

int ByteSource::Peek() {
  if (!Fill()) return -1;
  return static_cast<int>(buffer_[pos_]);
}

void ByteSource::Skip(uint64_t bytes) { Seek(Tell() + bytes); }

void ByteSource::Seek(uint64_t offset) {
  const uint64_t buffer_start = file_offset_ - end_;
  if (offset >= buffer_start && offset <= file_offset_) {
    pos_ = static_cast<std::size_t>(offset - buffer_start);
    return;
  }
  if (std::fseek(file_, static_cast<long>(offset), SEEK_SET) != 0) {
    throw FormatError(path_.string() + ": cannot seek to byte " + std::to_string(offset));
  }
  file_offset_ = offset;
  pos_ = end_ = 0;
}

std::vector<std::byte> ReadPrefix(const std::filesystem::path& path, std::size_t n) {
  ByteSource src(path, std::max<std::size_t>(n, 16));
  std::vector<std::byte> out(n);
  out.resize(src.ReadSome(out));
  return out;
}

}  // namespace noctua::io
