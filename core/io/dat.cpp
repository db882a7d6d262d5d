// Prophesee / Chronocam .dat (Event2D, version 2) files.
//
// Layout: an ASCII header of lines starting with '%', then one byte giving the event type (0x00
// Event2D, the ATIS "TD" event, or 0x0C EventCD, which shares its layout) and one byte giving the
// event size (8), then 8-byte records: little-endian uint32 t [us] and uint32 data with
// x = d & 0x3FFF, y = (d >> 14) & 0x3FFF, p = d >> 28 (1 = ON, 0 = OFF). The 32-bit time wraps
// after 71.6 minutes: a time that falls back by more than half of that range starts a new loop and
// times are unwrapped into int64. A file that ends inside a record yields every complete record and
// a warning.
//
// Sensor size: "% Width W" and "% Height H" header lines where present; else
// ReaderOptions::resolution; else the 304x240 ATIS sensor for an Event2D "% Version 2" file (the
// N-CARS and N-MNIST era of the format, which did not record the size). The ATIS size is an
// inference, not something the file states, so an explicit size in the options takes precedence
// over it.

#include <algorithm>
#include <array>
#include <charconv>

#include "core/io/byte_source.hpp"
#include "core/io/readers.hpp"

namespace noctua::io::detail {
namespace {

constexpr std::size_t kRecordBytes = 8;
constexpr std::size_t kBlockRecords = 8192;
constexpr Resolution kAtis{304, 240};

struct DatHeader {
  std::optional<int> width;
  std::optional<int> height;
  bool event2d = false;
  int version = 0;
  uint64_t data_offset = 0;  ///< Offset of the first record (after the type and size bytes).
};

std::string Lower(std::string_view s) {
  std::string out(s);
  std::transform(out.begin(), out.end(), out.begin(),
                 [](char c) { return (c >= 'A' && c <= 'Z') ? static_cast<char>(c + 32) : c; });
  return out;
}

std::optional<int> ParseInt(std::string_view text) {
  while (!text.empty() && (text.front() == ' ' || text.front() == '\t')) text.remove_prefix(1);
  while (!text.empty() && (text.back() == ' ' || text.back() == '\t')) text.remove_suffix(1);
  int value = 0;
  const auto r = std::from_chars(text.data(), text.data() + text.size(), value);
  if (r.ec != std::errc{} || r.ptr != text.data() + text.size()) return std::nullopt;
  return value;
}

DatHeader ReadDatHeader(ByteSource& src) {
  const std::filesystem::path& path = src.path();
  DatHeader header;
  std::string line;
  while (src.Peek() == '%') {
    src.ReadLine(line);
    const std::string lower = Lower(line);
    const auto field = [&](std::string_view key) -> std::optional<std::string_view> {
      // "% Key value": the key, case-insensitive, then the value.
      std::string_view rest = std::string_view(lower).substr(1);
      while (!rest.empty() && rest.front() == ' ') rest.remove_prefix(1);
      if (!rest.starts_with(key)) return std::nullopt;
      rest.remove_prefix(key.size());
      if (!rest.empty() && rest.front() != ' ' && rest.front() != '\t') return std::nullopt;
      return rest;
    };
    if (lower.find("event2d") != std::string::npos) header.event2d = true;
    for (const auto& [key, slot] :
         {std::pair{"width", &header.width}, std::pair{"height", &header.height}}) {
      if (auto v = field(key)) {
        const auto n = ParseInt(*v);
        if (!n || *n <= 0 || *n > 65535) {
          throw FormatError(path.string() + ": bad header line '" + line + "' (expected '% " + key +
                            " <positive integer>')");
        }
        *slot = *n;
      }
    }
    if (auto v = field("version")) {
      const auto n = ParseInt(*v);
      if (!n) {
        throw FormatError(path.string() + ": bad header line '" + line +
                          "' (expected '% Version <integer>')");
      }
      header.version = *n;
    }
  }
  if (header.width.has_value() != header.height.has_value()) {
    throw FormatError(path.string() + ": the header gives the sensor " +
                      (header.width ? "width" : "height") + " but not the " +
                      (header.width ? "height" : "width"));
  }
  const uint64_t at = src.Tell();
  std::array<std::byte, 2> type_size{};
  if (!src.ReadExact(type_size)) {
    throw FormatError(path.string() + ": the file ends at byte " + std::to_string(src.Tell()) +
                      " before the event type and size bytes that follow the '%' header");
  }
  const auto type = static_cast<unsigned>(type_size[0]);
  const auto size = static_cast<unsigned>(type_size[1]);
  if (type != 0x00 && type != 0x0C) {
    throw FormatError(path.string() + ": byte " + std::to_string(at) + ": event type " +
                      std::to_string(type) +
                      " (expected 0 for Event2D or 12 for EventCD; noctua reads CD events only)");
  }
  if (size != kRecordBytes) {
    throw FormatError(path.string() + ": byte " + std::to_string(at + 1) + ": event size " +
                      std::to_string(size) + " (expected 8 bytes per CD event)");
  }
  header.data_offset = src.Tell();
  return header;
}

class DatReader final : public EventReader {
 public:
  DatReader(const std::filesystem::path& path, Resolution resolution,
            std::unique_ptr<ByteSource> src, uint64_t data_offset)
      : EventReader(path, Format::kDat, resolution),
        src_(std::move(src)),
        block_(kBlockRecords * kRecordBytes),
        block_offset_(data_offset) {}

  /// The sensor size by the precedence in the file comment.
  static Resolution Resolve(const std::filesystem::path& path, const DatHeader& header,
                            const ReaderOptions& o) {
    std::optional<Resolution> from_file;
    if (header.width) from_file = Resolution{*header.width, *header.height};
    std::optional<Resolution> fallback;
    if (header.event2d && header.version == 2) fallback = kAtis;
    return ResolveResolution(path, from_file, o, fallback);
  }

  std::size_t Read(std::vector<Event>& out, std::size_t max_events) override {
    std::size_t n = 0;
    while (n < max_events && RecordAvailable()) {
      const std::byte* rec = block_.data() + block_pos_;
      const uint32_t t = LoadLe32(rec);
      const uint32_t d = LoadLe32(rec + 4);
      if (has_last_ && last_t_ > t && last_t_ - t > (uint32_t{1} << 31)) ++loops_;
      has_last_ = true;
      last_t_ = t;
      Event e;
      e.t = (loops_ << 32) + static_cast<int64_t>(t);
      e.x = static_cast<uint16_t>(d & 0x3FFF);
      e.y = static_cast<uint16_t>((d >> 14) & 0x3FFF);
      const uint32_t p = d >> 28;
      if (p > 1) {
        throw FormatError(path_.string() + ": record at byte " + std::to_string(Offset()) +
                          ": polarity " + std::to_string(p) + " (expected 0 or 1)");
      }
      e.on = p == 1;
      if (!resolution_.Contains(e)) {
        CheckOnSensor(e, "record at byte " + std::to_string(Offset()));
      }
      out.push_back(e);
      block_pos_ += kRecordBytes;
      ++n;
    }
    return n;
  }

 private:
  [[nodiscard]] uint64_t Offset() const { return block_offset_ + block_pos_; }

  bool RecordAvailable() {
    if (block_end_ - block_pos_ >= kRecordBytes) return true;
    if (!at_eof_) {
      const std::size_t rest = block_end_ - block_pos_;
      std::copy(block_.begin() + static_cast<std::ptrdiff_t>(block_pos_),
                block_.begin() + static_cast<std::ptrdiff_t>(block_end_), block_.begin());
      block_offset_ += block_pos_;
      block_pos_ = 0;
      block_end_ = rest + src_->ReadSome(std::span(block_).subspan(rest));
      if (block_end_ < block_.size()) at_eof_ = true;  // ReadSome is short only at the end
      if (block_end_ >= kRecordBytes) return true;
    }
    if (block_end_ > block_pos_) {
      Warn(path_.string() + ": the file ends inside an event record at byte " +
           std::to_string(Offset()) + " (" + std::to_string(block_end_ - block_pos_) +
           " trailing byte(s) ignored; a cut recording?)");
      block_pos_ = block_end_;
    }
    return false;
  }

  std::unique_ptr<ByteSource> src_;
  std::vector<std::byte> block_;
  std::size_t block_pos_ = 0;
  std::size_t block_end_ = 0;
  uint64_t block_offset_;  ///< File offset of block_[0].
  bool at_eof_ = false;
  bool has_last_ = false;
  uint32_t last_t_ = 0;
  int64_t loops_ = 0;
};

}  // namespace

std::unique_ptr<EventReader> OpenDat(const std::filesystem::path& path, const ReaderOptions& o) {
  auto src = std::make_unique<ByteSource>(path, kBlockRecords * kRecordBytes);
  const DatHeader header = ReadDatHeader(*src);
  const Resolution resolution = DatReader::Resolve(path, header, o);
  return std::make_unique<DatReader>(path, resolution, std::move(src), header.data_offset);
}

}  // namespace noctua::io::detail
