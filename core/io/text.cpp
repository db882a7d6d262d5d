// Text events, one "t x y p" line each (the Event Camera Dataset format): t in seconds with any
// number of decimals, rounded exactly to the nearest microsecond; p 1 = ON, 0 or -1 = OFF.
// noctua writes a first comment line "# sensor WxH", which its reader takes as the sensor size;
// other tools see a comment.

#include <charconv>
#include <cstdio>
#include <cstring>

#include "core/io/byte_source.hpp"
#include "core/io/readers.hpp"

namespace noctua::io::detail {

std::optional<Resolution> ParseTextSensorComment(std::string_view line) {
  constexpr std::string_view kPrefix = "# sensor ";
  if (line.substr(0, kPrefix.size()) != kPrefix) return std::nullopt;
  line.remove_prefix(kPrefix.size());
  while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.remove_suffix(1);
  Resolution r;
  const auto w = std::from_chars(line.data(), line.data() + line.size(), r.width);
  if (w.ec != std::errc{} || w.ptr == line.data() + line.size() || *w.ptr != 'x') {
    return std::nullopt;
  }
  const auto h = std::from_chars(w.ptr + 1, line.data() + line.size(), r.height);
  if (h.ec != std::errc{} || h.ptr != line.data() + line.size() || !r.valid()) {
    return std::nullopt;
  }
  return r;
}

namespace {

/// Parses seconds given as decimal digits into microseconds, rounding half up on the exact
/// decimal value (no floating point: "13.595874999000001" is 13595875 us).
const char* ParseSecondsToMicros(const char* p, const char* end, int64_t& us) {
  int64_t whole = 0;
  const char* start = p;
  // The largest whole seconds whose microseconds, plus one for rounding, fit in int64.
  constexpr int64_t kMaxWhole = (INT64_MAX - 1'000'000) / 1'000'000;
  while (p < end && *p >= '0' && *p <= '9') {
    whole = whole * 10 + (*p - '0');
    if (whole > kMaxWhole) return nullptr;
    ++p;
  }
  int64_t frac = 0;
  int digits = 0;
  bool round_up = false;
  if (p < end && *p == '.') {
    ++p;
    while (p < end && *p >= '0' && *p <= '9') {
      if (digits < 6) {
        frac = frac * 10 + (*p - '0');
      } else if (digits == 6) {
        round_up = *p >= '5';
      }
      ++digits;
      ++p;
    }
  }
  if (p == start || (p == start + 1 && *start == '.')) return nullptr;
  for (int d = digits; d < 6; ++d) frac *= 10;
  us = whole * 1'000'000 + frac + (round_up ? 1 : 0);
  return p;
}

const char* SkipBlanks(const char* p, const char* end) {
  while (p < end && (*p == ' ' || *p == '\t' || *p == ',')) ++p;
  return p;
}

class TextReader final : public EventReader {
 public:
  TextReader(const std::filesystem::path& path, const ReaderOptions& options)
      : EventReader(path, Format::kText, Resolution{}), src_(path) {
    // A first comment line may be noctua's "# sensor WxH"; a comment is skipped either way.
    std::optional<Resolution> from_file;
    if (src_.Peek() == '#' && src_.ReadLine(line_)) {
      ++line_number_;
      from_file = ParseTextSensorComment(line_);
    }
    resolution_ = ResolveResolution(path, from_file, options, kDavis240);
  }

  std::size_t Read(std::vector<Event>& out, std::size_t max_events) override {
    std::size_t n = 0;
    while (n < max_events && src_.ReadLine(line_)) {
      ++line_number_;
      const char* p = SkipBlanks(line_.data(), line_.data() + line_.size());
      const char* end = line_.data() + line_.size();
      if (p == end || *p == '#') continue;
      Event e;
      if (src_.last_line_terminated()) {
        e = ParseLine(p, end);
      } else {
        // The file ends inside this line: a whole event is kept, a cut one is a partial read.
        try {
          e = ParseLine(p, end);
        } catch (const FormatError&) {
          Warn(path_.string() + ":" + std::to_string(line_number_) +
               ": the file ends inside this line ('" + detail::Printable(line_) +
               "'), which is skipped (truncated?)");
          break;
        }
      }
      CheckOnSensor(e, "line " + std::to_string(line_number_));
      out.push_back(e);
      ++n;
    }
    return n;
  }

 private:
  [[noreturn]] void Fail(const std::string& what) const {
    throw FormatError(path_.string() + ":" + std::to_string(line_number_) + ": " + what +
                      " (expected 't x y p' with t in seconds, x and y in pixels, p 0 or 1)");
  }

  Event ParseLine(const char* p, const char* end) const {
    Event e;
    p = ParseSecondsToMicros(p, end, e.t);
    if (p == nullptr) Fail("bad time '" + detail::Printable(line_) + "'");
    unsigned x = 0;
    unsigned y = 0;
    p = SkipBlanks(p, end);
    auto r = std::from_chars(p, end, x);
    if (r.ec != std::errc{} || x > 65535) Fail("bad x in '" + detail::Printable(line_) + "'");
    p = SkipBlanks(r.ptr, end);
    r = std::from_chars(p, end, y);
    if (r.ec != std::errc{} || y > 65535) Fail("bad y in '" + detail::Printable(line_) + "'");
    p = SkipBlanks(r.ptr, end);
    int pol = 0;
    r = std::from_chars(p, end, pol);
    if (r.ec != std::errc{} || (pol != 0 && pol != 1 && pol != -1)) {
      Fail("bad polarity in '" + detail::Printable(line_) + "'");
    }
    p = SkipBlanks(r.ptr, end);
    if (p != end && *p != '#')
      Fail("extra text after the polarity in '" + detail::Printable(line_) + "'");
    e.x = static_cast<uint16_t>(x);
    e.y = static_cast<uint16_t>(y);
    e.on = pol == 1;
    return e;
  }

  ByteSource src_;
  std::string line_;
  uint64_t line_number_ = 0;
};

class TextWriter final : public EventWriter {
 public:
  TextWriter(const std::filesystem::path& path, Resolution resolution)
      : path_(path), tmp_(TemporaryPathFor(path)), file_(std::fopen(tmp_.c_str(), "wb")) {
    if (file_ == nullptr) {
      throw Error(path.string() + ": cannot create " + tmp_.string() + ": " + std::strerror(errno));
    }
    const std::string header = "# sensor " + resolution.ToString() + "\n";
    if (std::fwrite(header.data(), 1, header.size(), file_) != header.size()) {
      const int error = errno;
      std::fclose(file_);
      std::error_code ec;
      std::filesystem::remove(tmp_, ec);
      throw Error(path.string() + ": write failed: " + std::strerror(error));
    }
  }
  ~TextWriter() override {
    if (file_ != nullptr) {
      std::fclose(file_);
      std::error_code ec;
      std::filesystem::remove(tmp_, ec);
    }
  }

  void Write(EventSpan events) override {
    char line[64];
    for (const Event& e : events) {
      NOCTUA_THROW_UNLESS(e.t >= 0, path_.string() << ": negative event time " << e.t << " us");
      const int n = std::snprintf(
          line, sizeof line, "%lld.%06lld %u %u %d\n", static_cast<long long>(e.t / 1'000'000),
          static_cast<long long>(e.t % 1'000'000), static_cast<unsigned>(e.x),
          static_cast<unsigned>(e.y), e.on ? 1 : 0);
      if (std::fwrite(line, 1, static_cast<std::size_t>(n), file_) != static_cast<std::size_t>(n)) {
        throw Error(path_.string() + ": write failed: " + std::strerror(errno));
      }
    }
  }

  void Close() override {
    if (file_ == nullptr) return;
    const bool flushed = std::fflush(file_) == 0;
    const bool closed = std::fclose(file_) == 0;
    file_ = nullptr;
    std::error_code ec;
    if (!flushed || !closed) {
      std::filesystem::remove(tmp_, ec);
      throw Error(path_.string() + ": write failed: " + std::strerror(errno));
    }
    try {
      MoveIntoPlace(tmp_, path_);
    } catch (...) {
      std::filesystem::remove(tmp_, ec);
      throw;
    }
  }

 private:
  std::filesystem::path path_;
  std::filesystem::path tmp_;
  std::FILE* file_;
};

}  // namespace

std::unique_ptr<EventReader> OpenText(const std::filesystem::path& path, const ReaderOptions& o) {
  return std::make_unique<TextReader>(path, o);
}

std::unique_ptr<EventWriter> CreateTextWriter(const std::filesystem::path& path,
                                              Resolution resolution) {
  return std::make_unique<TextWriter>(path, resolution);
}

}  // namespace noctua::io::detail
