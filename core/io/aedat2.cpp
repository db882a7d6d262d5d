// jAER AEDAT 2.0: '#' header lines ("#!AER-DAT2.0" first), then big-endian int32 address +
// int32 timestamp [us] words, 8 bytes each.
//
// The address layout comes from the header's "# AEChip:" line:
//  - DAVIS240A/B/C (jAER eu.seebetter.ini.chips.davis.DAVIS240*): 240x180. bit31 set = APS or IMU
//    word (IMU when bits 10-11 are both set, sample code in bits 28-30), bit10 = external/special
//    event; otherwise a DVS event with polarity bit11 (1 = ON), raw x bits 12-21, raw y bits
//    22-30. jAER's raw y points up and raw x is mirrored, so the upright top-left image is
//    (239 - raw_x, 179 - raw_y).
//  - DVS128 (ch.unizh.ini.jaer.chip.retina.DVS128): 128x128. bit0 raw polarity (0 = ON), raw x
//    bits 1-7, raw y bits 8-14, bit15 special; upright = (127 - raw_x, 127 - raw_y).
//  - Any other chip whose class name contains "davis" (DAVIS346, DAVIS640, ...) uses the DAVIS
//    layout when the sensor size is given in ReaderOptions::resolution, flipped the same way
//    (W-1-raw_x, H-1-raw_y). Without a size, and for every other chip (or a header without an
//    AEChip line), opening fails with a FormatError naming the chip: the address layout cannot
//    be guessed safely.
//
// Timestamps are read as unsigned 32-bit values, so jAER's signed overflow at 2^31 is continuous;
// a jump back by more than 2^31 us (half the 32-bit range) is a wrap-around and adds 2^32 to all
// later times. Smaller jumps back are kept as they are.
//
// Partial reads, reported through warnings() and not as errors: a file whose data is not a
// multiple of 8 bytes is read up to its last whole word; an IMU sample cut short (fewer than its 7
// words) is noted. Skipped APS, IMU and special words are counted in one summary warning.

#include <algorithm>
#include <array>
#include <cctype>
#include <cstring>
#include <string>

#include "core/io/byte_source.hpp"
#include "core/io/readers.hpp"

namespace noctua::io::detail {
namespace {

constexpr std::size_t kWordBytes = 8;
constexpr std::size_t kBufferWords = 8192;
constexpr int kImuWordsPerSample = 7;
constexpr std::size_t kMaxHeaderLine = 1 << 16;

enum class Layout { kDavis, kDvs128 };

std::string Lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

std::string Trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return std::string(s);
}

/// True when a '#' line holds only text (no control bytes but tab), i.e. is a header line.
bool IsTextLine(const std::string& line) {
  return std::all_of(line.begin(), line.end(), [](char c) {
    const auto u = static_cast<unsigned char>(c);
    return u == '\t' || u >= 0x20;
  });
}

class Aedat2Reader final : public EventReader {
 public:
  Aedat2Reader(const std::filesystem::path& path, const ReaderOptions& options)
      : EventReader(path, Format::kAedat2, Resolution{}),
        src_(path),
        buffer_(kBufferWords * kWordBytes) {
    ReadHeader(options);
  }

  std::size_t Read(std::vector<Event>& out, std::size_t max_events) override {
    std::size_t n = 0;
    while (n < max_events) {
      if (pos_ + kWordBytes > len_ && !Refill()) break;
      const std::byte* w = buffer_.data() + pos_;
      const uint32_t address = LoadBe32(w);
      const uint32_t raw_ts = LoadBe32(w + 4);
      const uint64_t word_offset = buffer_offset_ + pos_;
      pos_ += kWordBytes;
      const int64_t t = Unwrap(raw_ts);
      if (layout_ == Layout::kDavis ? DecodeDavis(address, t, word_offset, out)
                                    : DecodeDvs128(address, t, word_offset, out)) {
        ++n;
      }
    }
    return n;
  }

 private:
  void ReadHeader(const ReaderOptions& options) {
    std::string line;
    if (src_.Peek() != '#' || !src_.ReadLine(line) || line.rfind("#!AER-DAT", 0) != 0) {
      throw FormatError(path_.string() +
                        ": bad magic: expected an AEDAT 2.0 file starting with '#!AER-DAT2.0'");
    }
    if (Trim(line) != "#!AER-DAT2.0") {
      throw FormatError(path_.string() + ": unsupported version line '" + Trim(line) +
                        "' (noctua reads '#!AER-DAT2.0' here)");
    }
    std::string chip;
    bool have_chip = false;
    bool end_marker = false;
    uint64_t line_start = 0;
    while (src_.Peek() == '#') {
      line_start = src_.Tell();
      if (!src_.ReadLine(line)) break;
      // A data word may begin with the byte '#': a line with binary bytes is data, not header.
      if (line.size() > kMaxHeaderLine || !IsTextLine(line)) {
        src_.Seek(line_start);
        break;
      }
      const std::string_view body = std::string_view(line).substr(1);
      const std::string trimmed = Trim(body);
      if (trimmed.rfind("AEChip:", 0) == 0) {
        chip = Trim(std::string_view(trimmed).substr(7));
        have_chip = true;
      }
      // jAER writes this as the last header line.
      if (trimmed == "End of Preferences for this AEChip") {
        end_marker = true;
        break;
      }
    }
    if (src_.AtEnd()) {
      // Nothing after the header: a file cut short (a cut header line would otherwise be read as
      // a wrong chip name), or one without events.
      if (!end_marker && !src_.last_line_terminated()) {
        throw FormatError(
            path_.string() + ": the file ends inside its header, in the line at byte " +
            std::to_string(line_start) + " ('" + detail::Printable(line) + "'): truncated?");
      }
      Warn(path_.string() + ": the file ends after its header: no event data (truncated?)");
    }
    buffer_offset_ = src_.Tell();

    // The chip's class name without its Java package ("DAVIS240C", "DVS128").
    const std::size_t dot = chip.find_last_of('.');
    const std::string lower = Lower(dot == std::string::npos ? chip : chip.substr(dot + 1));
    std::optional<Resolution> from_chip;
    if (lower.rfind("davis240", 0) == 0) {
      layout_ = Layout::kDavis;
      from_chip = kDavis240;
    } else if (lower == "dvs128") {
      layout_ = Layout::kDvs128;
      from_chip = Resolution{128, 128};
    } else if (have_chip && lower.find("davis") != std::string::npos && options.resolution) {
      layout_ = Layout::kDavis;
      const Resolution r = *options.resolution;
      if (!r.valid() || r.width > 1024 || r.height > 512) {
        throw FormatError(path_.string() + ": sensor size " + r.ToString() + " for AEChip '" +
                          chip + "' does not fit the DAVIS address fields (at most 1024x512)");
      }
    } else {
      const std::string what =
          have_chip ? "unsupported AEChip '" + chip + "'" : "no '# AEChip:' line in the header";
      throw FormatError(path_.string() + ": " + what +
                        ": noctua decodes the DAVIS240 and DVS128 address layouts, and other "
                        "DAVIS chips when the sensor size is given (--sensor WxH)");
    }
    resolution_ = ResolveResolution(path_, from_chip, options, std::nullopt);
    chip_ = chip;
  }

  /// Moves the unread tail to the front and fills the buffer; false at end of data.
  bool Refill() {
    const std::size_t tail = len_ - pos_;
    std::memmove(buffer_.data(), buffer_.data() + pos_, tail);
    buffer_offset_ += pos_;
    pos_ = 0;
    len_ = tail + src_.ReadSome(std::span(buffer_).subspan(tail));
    if (len_ >= kWordBytes) return true;
    Finish();
    return false;
  }

  /// Reports the partial reads and skipped words, once, at end of data.
  void Finish() {
    if (finished_) return;
    finished_ = true;
    if (len_ > 0) {
      Warn(path_.string() + ": the file ends with " + std::to_string(len_) +
           " bytes of a partial 8-byte word at byte " + std::to_string(buffer_offset_) +
           "; read up to the last whole word");
    }
    if (imu_in_sample_ > 0 && imu_in_sample_ < kImuWordsPerSample) ++imu_incomplete_;
    if (imu_incomplete_ > 0) {
      const bool last_cut = imu_in_sample_ > 0 && imu_in_sample_ < kImuWordsPerSample;
      Warn(path_.string() + ": " + std::to_string(imu_incomplete_) +
           " incomplete IMU sample(s) (fewer than 7 words)" +
           (last_cut ? "; the last sample is cut at end of data after " +
                           std::to_string(imu_in_sample_) + " words"
                     : std::string()));
    }
    if (imu_words_ + aps_words_ + special_words_ > 0) {
      Warn(path_.string() + ": skipped " + Thousands(imu_words_) + " IMU words, " +
           Thousands(aps_words_) + " APS words and " + Thousands(special_words_) +
           " special/external events (chip " + chip_ + ")");
    }
  }

  int64_t Unwrap(uint32_t raw) noexcept {
    if (have_last_ts_ && raw < last_ts_ && last_ts_ - raw > (uint32_t{1} << 31)) {
      wrap_offset_ += int64_t{1} << 32;
    }
    have_last_ts_ = true;
    last_ts_ = raw;
    return wrap_offset_ + static_cast<int64_t>(raw);
  }

  bool DecodeDavis(uint32_t a, int64_t t, uint64_t word_offset, std::vector<Event>& out) {
    if ((a & 0x80000000u) != 0) {
      if ((a & 0xC00u) == 0xC00u) {
        ++imu_words_;
        const uint32_t code = (a >> 28) & 0x7u;
        if (code == 0) {
          if (imu_in_sample_ > 0 && imu_in_sample_ < kImuWordsPerSample) ++imu_incomplete_;
          imu_in_sample_ = 1;
        } else {
          ++imu_in_sample_;
        }
      } else {
        ++aps_words_;
      }
      return false;
    }
    if ((a & 0x400u) != 0) {
      ++special_words_;
      return false;
    }
    const uint32_t raw_x = (a >> 12) & 0x3FFu;
    const uint32_t raw_y = (a >> 22) & 0x1FFu;
    return Emit(raw_x, raw_y, (a & 0x800u) != 0, t, word_offset, out);
  }

  bool DecodeDvs128(uint32_t a, int64_t t, uint64_t word_offset, std::vector<Event>& out) {
    if ((a & 0x8000u) != 0) {
      ++special_words_;
      return false;
    }
    const uint32_t raw_x = (a >> 1) & 0x7Fu;
    const uint32_t raw_y = (a >> 8) & 0x7Fu;
    return Emit(raw_x, raw_y, (a & 0x1u) == 0, t, word_offset, out);
  }

  bool Emit(uint32_t raw_x, uint32_t raw_y, bool on, int64_t t, uint64_t word_offset,
            std::vector<Event>& out) {
    const auto w = static_cast<uint32_t>(resolution_.width);
    const auto h = static_cast<uint32_t>(resolution_.height);
    if (raw_x >= w || raw_y >= h) {
      const Event raw{t, static_cast<uint16_t>(raw_x), static_cast<uint16_t>(raw_y), on};
      CheckOnSensor(raw, "word at byte " + std::to_string(word_offset) + " (raw address)");
    }
    out.push_back(
        Event{t, static_cast<uint16_t>(w - 1 - raw_x), static_cast<uint16_t>(h - 1 - raw_y), on});
    return true;
  }

  ByteSource src_;
  std::vector<std::byte> buffer_;
  std::size_t pos_ = 0;
  std::size_t len_ = 0;
  uint64_t buffer_offset_ = 0;  ///< File offset of buffer_[0].
  Layout layout_ = Layout::kDavis;
  std::string chip_;
  bool have_last_ts_ = false;
  uint32_t last_ts_ = 0;
  int64_t wrap_offset_ = 0;
  uint64_t imu_words_ = 0;
  uint64_t aps_words_ = 0;
  uint64_t special_words_ = 0;
  int imu_in_sample_ = 0;
  uint64_t imu_incomplete_ = 0;
  bool finished_ = false;
};

}  // namespace

std::unique_ptr<EventReader> OpenAedat2(const std::filesystem::path& path, const ReaderOptions& o) {
  return std::make_unique<Aedat2Reader>(path, o);
}

}  // namespace noctua::io::detail
