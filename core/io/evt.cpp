// Prophesee EVT 2.0 and EVT 3.0 .raw streams.
//
// A .raw file is an ASCII header of lines starting with '%' (it ends at "% end" or at the first
// line that does not start with '%'), then little-endian words: 32-bit for EVT 2.0, 16-bit for
// EVT 3.0. Both are decoded as the format specifications and OpenEB's decoders define them:
//
//  - EVT 2.0 word: type = w >> 28. CD_OFF 0x0 / CD_ON 0x1 carry t low 6 bits [27:22], x [21:11],
//    y [10:0]; TIME_HIGH 0x8 carries bits [33:6] of the time (t = high << 6 | low). EXT_TRIGGER
//    0xA, OTHERS 0xE and CONTINUED 0xF are skipped.
//  - EVT 3.0 word: type = w >> 12. ADDR_Y 0x0 sets y (bits [10:0]); ADDR_X 0x2 is one event at x
//    (bits [10:0]) with polarity bit 11; VECT_BASE_X 0x3 sets the base x and polarity of the
//    vectors that follow; VECT_12 0x4 / VECT_8 0x5 carry a 12 / 8-bit mask of events at base x +
//    bit, then move the base by 12 / 8; TIME_LOW 0x6 and TIME_HIGH 0x8 each carry 12 bits of a
//    24-bit time (t = high << 12 | low). EXT_TRIGGER 0xA, OTHERS 0xE and CONTINUED 0x7 / 0xF are
//    skipped.
//
// Time: the stream's time counter wraps (24 bits in EVT 3.0, 34 bits in EVT 2.0). As in OpenEB, a
// TIME_HIGH that falls back by at least half of its range starts a new loop, and times are
// unwrapped into int64 microseconds. Times are absolute (not shifted to start at zero). As OpenEB's
// decoders do, every word before the first TIME_HIGH is skipped (its events have no known time);
// the count of events dropped that way is reported with Warn(). Words of a type neither format
// defines are skipped and counted in a warning. A file that ends inside a word (a cut recording)
// yields every complete word and a warning naming the byte offset of the partial one.
//
// Sensor size: a "% geometry WxH" or "% format EVT3;height=H;width=W" header line; else the camera
// plugin named in "% plugin_name" (hal_plugin_gen3* is the 640x480 Gen3 VGA sensor,
// hal_plugin_gen4* and IMX636 plugins the 1280x720 HD sensor); else ReaderOptions::resolution; else
// FormatError.

#include <algorithm>
#include <array>
#include <bit>
#include <charconv>
#include <cstring>

#include "core/io/byte_source.hpp"
#include "core/io/readers.hpp"

namespace noctua::io::detail {
namespace {

constexpr std::size_t kBlockBytes = std::size_t{1} << 16;

/// What the '%' header says.
struct RawHeader {
  uint64_t data_offset = 0;
  std::optional<Format> format;         ///< From "% evt X.Y" or "% format EVTn".
  std::string version;                  ///< The version as written, for messages.
  std::optional<Resolution> geometry;   ///< From "% geometry" or "% format ...;width=;height=".
  std::optional<Resolution> by_plugin;  ///< Inferred from "% plugin_name".
};

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r'))
    s.remove_suffix(1);
  return s;
}

bool ParseDimension(std::string_view text, int& value) {
  text = Trim(text);
  const auto r = std::from_chars(text.data(), text.data() + text.size(), value);
  return r.ec == std::errc{} && r.ptr == text.data() + text.size() && value > 0 && value <= 65535;
}

[[noreturn]] void HeaderError(const std::filesystem::path& path, const std::string& line,
                              const std::string& expected) {
  throw FormatError(path.string() + ": bad header line '" + line + "' (expected " + expected + ")");
}

/// Maps "EVT2", "EVT21", "EVT3" (the "% format" spelling) or "2.0", "2.1", "3.0" (the "% evt"
/// spelling) to a format; nullopt for versions noctua does not read.
std::optional<Format> FormatOfVersion(std::string_view v) {
  if (v == "2.0" || v == "EVT2" || v == "evt2") return Format::kEvt2;
  if (v == "3.0" || v == "EVT3" || v == "evt3") return Format::kEvt3;
  return std::nullopt;
}

void SetGeometry(const std::filesystem::path& path, const std::string& line, RawHeader& header,
                 Resolution r) {
  if (header.geometry && *header.geometry != r) {
    throw FormatError(path.string() + ": header line '" + line + "' gives the sensor as " +
                      r.ToString() + " but an earlier line said " + header.geometry->ToString());
  }
  header.geometry = r;
}

void ParseHeaderLine(const std::filesystem::path& path, const std::string& line,
                     RawHeader& header) {
  std::string_view body = Trim(std::string_view(line).substr(1));
  const std::size_t space = body.find_first_of(" \t");
  const std::string_view key = body.substr(0, space);
  const std::string_view value = space == std::string_view::npos ? "" : Trim(body.substr(space));
  if (key == "evt") {
    header.version = std::string(value);
    header.format = FormatOfVersion(value);
    if (!header.format) {
      throw FormatError(path.string() + ": the header says 'evt " + std::string(value) +
                        "'; noctua reads EVT 2.0 and EVT 3.0");
    }
  } else if (key == "geometry") {
    const std::size_t x = value.find('x');
    Resolution r;
    if (x == std::string_view::npos || !ParseDimension(value.substr(0, x), r.width) ||
        !ParseDimension(value.substr(x + 1), r.height)) {
      HeaderError(path, line, "'% geometry WxH' with positive integers");
    }
    SetGeometry(path, line, header, r);
  } else if (key == "format") {
    // "EVT3;height=720;width=1280": the encoding, then key=value fields.
    std::string_view rest = value;
    const std::size_t semi = rest.find(';');
    const std::string_view name = Trim(rest.substr(0, semi));
    const auto format = FormatOfVersion(name);
    if (!format) {
      throw FormatError(path.string() + ": the header says 'format " + std::string(name) +
                        "'; noctua reads EVT2 and EVT3");
    }
    if (header.format && *header.format != *format) {
      throw FormatError(path.string() + ": header line '" + line +
                        "' contradicts the earlier 'evt " + header.version + "'");
    }
    header.format = format;
    if (header.version.empty()) header.version = std::string(name);
    Resolution r;
    bool has_w = false;
    bool has_h = false;
    rest = semi == std::string_view::npos ? std::string_view() : rest.substr(semi + 1);
    while (!rest.empty()) {
      const std::size_t next = rest.find(';');
      const std::string_view field = rest.substr(0, next);
      rest = next == std::string_view::npos ? std::string_view() : rest.substr(next + 1);
      const std::size_t eq = field.find('=');
      const std::string_view k = Trim(field.substr(0, eq));
      const std::string_view v = eq == std::string_view::npos ? "" : field.substr(eq + 1);
      if (k == "width") {
        if (!ParseDimension(v, r.width)) HeaderError(path, line, "width=<positive integer>");
        has_w = true;
      } else if (k == "height") {
        if (!ParseDimension(v, r.height)) HeaderError(path, line, "height=<positive integer>");
        has_h = true;
      }
    }
    if (has_w != has_h) HeaderError(path, line, "both width= and height=");
    if (has_w) SetGeometry(path, line, header, r);
  } else if (key == "plugin_name") {
    if (value.starts_with("hal_plugin_gen3")) {
      header.by_plugin = Resolution{640, 480};
    } else if (value.starts_with("hal_plugin_gen4") ||
               value.find("imx636") != std::string_view::npos) {
      header.by_plugin = Resolution{1280, 720};
    }
  }
}

RawHeader ReadRawHeader(ByteSource& src) {
  RawHeader header;
  std::string line;
  while (src.Peek() == '%') {
    src.ReadLine(line);
    if (Trim(line) == "% end") break;
    ParseHeaderLine(src.path(), line, header);
  }
  header.data_offset = src.Tell();
  return header;
}

class EvtReader final : public EventReader {
 public:
  EvtReader(const std::filesystem::path& path, Format format, Resolution resolution,
            std::unique_ptr<ByteSource> src, uint64_t data_offset)
      : EventReader(path, format, resolution),
        src_(std::move(src)),
        word_bytes_(format == Format::kEvt2 ? 4 : 2),
        block_(kBlockBytes),
        block_offset_(data_offset) {}

  /// The sensor size by the precedence in the file comment.
  static Resolution Resolve(const std::filesystem::path& path, const RawHeader& header,
                            const ReaderOptions& o) {
    return ResolveResolution(path, header.geometry ? header.geometry : header.by_plugin, o,
                             std::nullopt);
  }

  std::size_t Read(std::vector<Event>& out, std::size_t max_events) override {
    if (max_events == 0) return 0;
    std::size_t n = DrainPending(out, max_events);
    while (n < max_events && NextWordAvailable()) {
      if (format_ == Format::kEvt2) {
        n += DecodeEvt2(out);
      } else {
        DecodeEvt3();
        n += DrainPending(out, max_events - n);
      }
    }
    if (n == 0 && !end_reported_) ReportEnd();
    return n;
  }

 private:
  /// Ensures that a whole word is buffered; false at the end of the stream.
  bool NextWordAvailable() {
    if (block_end_ - block_pos_ >= word_bytes_) return true;
    if (!at_eof_) {
      const std::size_t rest = block_end_ - block_pos_;
      std::memmove(block_.data(), block_.data() + block_pos_, rest);
      block_offset_ += block_pos_;
      block_pos_ = 0;
      block_end_ = rest + src_->ReadSome(std::span(block_).subspan(rest));
      if (block_end_ < block_.size()) at_eof_ = true;  // ReadSome is short only at the end
      if (block_end_ >= word_bytes_) return true;
    }
    if (block_end_ > block_pos_) {
      Warn(path_.string() + ": the file ends inside a " + std::to_string(word_bytes_ * 8) +
           "-bit word at byte " + std::to_string(WordOffset()) + " (" +
           std::to_string(block_end_ - block_pos_) +
           " trailing byte(s) ignored; a cut recording?)");
      block_pos_ = block_end_;
    }
    return false;
  }

  [[nodiscard]] uint64_t WordOffset() const { return block_offset_ + block_pos_; }

  /// Checks e against the sensor; x_wide is the x before narrowing to 16 bits.
  void Check(Event& e, uint32_t x_wide) const {
    if (x_wide > 0xFFFF) e.x = 0xFFFF;
    if (!resolution_.Contains(e)) {
      CheckOnSensor(e, "word at byte " + std::to_string(WordOffset()));
    }
  }

  void NoteTimeHigh() {
    if (!has_time_high_) {
      has_time_high_ = true;
      if (dropped_before_time_ > 0) {
        Warn(path_.string() + ": " + std::to_string(dropped_before_time_) +
             " event(s) before the first TIME_HIGH word dropped (their time is unknown)");
      }
    }
  }

  /// Decodes one EVT 2.0 word; returns the number of events appended (0 or 1).
  std::size_t DecodeEvt2(std::vector<Event>& out) {
    const uint32_t w = LoadLe32(block_.data() + block_pos_);
    std::size_t appended = 0;
    switch (w >> 28) {
      case 0x0:
      case 0x1: {
        if (!has_time_high_) {
          ++dropped_before_time_;
          break;
        }
        Event e;
        e.t = time_base_ + static_cast<int64_t>((w >> 22) & 0x3F);
        const uint32_t x = (w >> 11) & 0x7FF;
        e.x = static_cast<uint16_t>(x);
        e.y = static_cast<uint16_t>(w & 0x7FF);
        e.on = (w >> 28) == 0x1;
        Check(e, x);
        out.push_back(e);
        appended = 1;
        break;
      }
      case 0x8: {
        constexpr int64_t kHighRange = int64_t{1} << 28;
        const auto high = static_cast<int64_t>(w & 0x0FFFFFFF);
        if (has_time_high_ && last_high_ - high >= kHighRange / 2) ++loops_;
        last_high_ = high;
        time_base_ = (loops_ * kHighRange + high) << 6;
        NoteTimeHigh();
        break;
      }
      case 0xA:
      case 0xE:
      case 0xF:
        break;
      default:
        ++unknown_words_;
        break;
    }
    block_pos_ += 4;
    return appended;
  }

  /// Decodes one EVT 3.0 word into pending_.
  void DecodeEvt3() {
    const uint16_t w = LoadLe16(block_.data() + block_pos_);
    const uint32_t v = w & 0xFFFu;
    switch (w >> 12) {
      case 0x0:  // ADDR_Y
        y_ = static_cast<uint16_t>(v & 0x7FF);
        break;
      case 0x2:  // ADDR_X: one event
        if (has_time_high_) {
          Push(v & 0x7FF, (v >> 11) != 0);
        } else {
          ++dropped_before_time_;
        }
        break;
      case 0x3:  // VECT_BASE_X
        base_x_ = v & 0x7FF;
        base_on_ = (v >> 11) != 0;
        break;
      case 0x4:  // VECT_12
        PushMask(v, 12);
        break;
      case 0x5:  // VECT_8
        PushMask(v & 0xFF, 8);
        break;
      case 0x6:  // TIME_LOW
        time_low_ = static_cast<int64_t>(v);
        break;
      case 0x8: {  // TIME_HIGH
        constexpr int64_t kHighRange = int64_t{1} << 12;
        const auto high = static_cast<int64_t>(v);
        if (has_time_high_) {
          if (last_high_ - high >= kHighRange / 2) ++loops_;
          // A new TIME_HIGH restarts the low part until the next TIME_LOW, as OpenEB does.
          if (high != last_high_) time_low_ = 0;
        }
        last_high_ = high;
        time_base_ = (loops_ * kHighRange + high) << 12;
        NoteTimeHigh();
        break;
      }
      case 0x7:  // CONTINUED_4
      case 0xA:  // EXT_TRIGGER
      case 0xE:  // OTHERS
      case 0xF:  // CONTINUED_12
        break;
      default:
        ++unknown_words_;
        break;
    }
    block_pos_ += 2;
  }

  void PushMask(uint32_t mask, uint32_t bits) {
    if (!has_time_high_) {
      dropped_before_time_ += static_cast<uint64_t>(std::popcount(mask));
    } else {
      for (uint32_t m = mask; m != 0; m &= m - 1) {
        Push(base_x_ + static_cast<uint32_t>(std::countr_zero(m)), base_on_);
      }
    }
    base_x_ += bits;
  }

  void Push(uint32_t x, bool on) {
    Event e;
    e.t = time_base_ + time_low_;
    e.x = static_cast<uint16_t>(x & 0xFFFF);
    e.y = y_;
    e.on = on;
    Check(e, x);
    pending_[pending_size_++] = e;
  }

  std::size_t DrainPending(std::vector<Event>& out, std::size_t room) {
    const std::size_t n = std::min(room, pending_size_ - pending_pos_);
    out.insert(out.end(), pending_.begin() + static_cast<std::ptrdiff_t>(pending_pos_),
               pending_.begin() + static_cast<std::ptrdiff_t>(pending_pos_ + n));
    pending_pos_ += n;
    if (pending_pos_ == pending_size_) pending_pos_ = pending_size_ = 0;
    return n;
  }

  void ReportEnd() {
    end_reported_ = true;
    if (!has_time_high_ && dropped_before_time_ > 0) {
      Warn(path_.string() + ": no TIME_HIGH word in the stream; " +
           std::to_string(dropped_before_time_) + " event(s) dropped (their time is unknown)");
    }
    if (unknown_words_ > 0) {
      Warn(path_.string() + ": " + std::to_string(unknown_words_) +
           " word(s) of a type the format does not define were skipped");
    }
  }

  std::unique_ptr<ByteSource> src_;
  std::size_t word_bytes_;
  std::vector<std::byte> block_;
  std::size_t block_pos_ = 0;
  std::size_t block_end_ = 0;
  uint64_t block_offset_;  ///< File offset of block_[0].
  bool at_eof_ = false;
  bool end_reported_ = false;

  bool has_time_high_ = false;
  int64_t last_high_ = 0;
  int64_t loops_ = 0;
  int64_t time_base_ = 0;  ///< Unwrapped time of the last TIME_HIGH, in microseconds.
  int64_t time_low_ = 0;   ///< EVT 3.0 TIME_LOW.
  uint16_t y_ = 0;
  uint32_t base_x_ = 0;
  bool base_on_ = false;
  uint64_t dropped_before_time_ = 0;
  uint64_t unknown_words_ = 0;

  std::array<Event, 12> pending_{};  ///< Events of the last EVT 3.0 word not yet handed out.
  std::size_t pending_pos_ = 0;
  std::size_t pending_size_ = 0;
};

}  // namespace

std::unique_ptr<EventReader> OpenEvt(const std::filesystem::path& path, Format format,
                                     const ReaderOptions& o) {
  NOCTUA_DEMAND(format == Format::kEvt2 || format == Format::kEvt3);
  auto src = std::make_unique<ByteSource>(path, kBlockBytes);
  const RawHeader header = ReadRawHeader(*src);
  if (header.format && *header.format != format) {
    throw FormatError(path.string() + ": the header says EVT " + header.version + " but " +
                      std::string(FormatName(format)) + " was requested");
  }
  const Resolution resolution = EvtReader::Resolve(path, header, o);
  return std::make_unique<EvtReader>(path, format, resolution, std::move(src), header.data_offset);
}

}  // namespace noctua::io::detail
