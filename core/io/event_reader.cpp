#include "core/io/event_reader.hpp"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <limits>
#include <sstream>

#include "core/io/byte_source.hpp"
#include "core/io/readers.hpp"

namespace noctua::io {
namespace {

struct FormatEntry {
  Format format;
  std::string_view name;
};
constexpr std::array kFormats{
    FormatEntry{Format::kText, "text"},
    FormatEntry{Format::kAedat2, "aedat2"},
    FormatEntry{Format::kAedat4, "aedat4"},
    FormatEntry{Format::kHdf5Dsec, "h5"},
    FormatEntry{Format::kHdf5Mvsec, "h5-mvsec"},
    FormatEntry{Format::kEvt2, "evt2"},
    FormatEntry{Format::kEvt3, "evt3"},
    FormatEntry{Format::kDat, "dat"},
    FormatEntry{Format::kNpy, "npy"},
};

bool StartsWith(const std::vector<std::byte>& bytes, std::string_view prefix, std::size_t at = 0) {
  return bytes.size() >= at + prefix.size() &&
         std::memcmp(bytes.data() + at, prefix.data(), prefix.size()) == 0;
}

/// True when line holds four numbers, as a "t x y p" text line does.
bool LooksLikeTextEvent(std::string_view line) {
  std::istringstream in{std::string(line)};
  double t = 0;
  double x = 0;
  double y = 0;
  double p = 0;
  std::string rest;
  // Nothing may follow the polarity but a comment.
  return static_cast<bool>(in >> t >> x >> y >> p) && (!(in >> rest) || rest.front() == '#');
}

}  // namespace

std::string_view FormatName(Format format) {
  for (const auto& entry : kFormats) {
    if (entry.format == format) return entry.name;
  }
  return "unknown";
}

Format ParseFormat(std::string_view name) {
  std::string known;
  for (const auto& entry : kFormats) {
    if (entry.name == name) return entry.format;
    known += (known.empty() ? "" : ", ") + std::string(entry.name);
  }
  if (name == "txt") return Format::kText;
  if (name == "hdf5") return Format::kHdf5Dsec;
  throw Error("unknown event format '" + std::string(name) + "' (expected one of: " + known + ")");
}

Resolution EventReader::ResolveResolution(const std::filesystem::path& path,
                                          std::optional<Resolution> from_file,
                                          const ReaderOptions& options,
                                          std::optional<Resolution> fallback) {
  const auto check_size = [&path](const Resolution& r, const char* source) {
    if (r.width > kMaxSensorSide || r.height > kMaxSensorSide) {
      throw FormatError(path.string() + ": " + source + " a sensor of " + r.ToString() +
                        " pixels; expected at most " + std::to_string(kMaxSensorSide) + "x" +
                        std::to_string(kMaxSensorSide) + " (a damaged header?)");
    }
  };
  if (from_file && from_file->valid()) check_size(*from_file, "the file says");
  if (options.resolution) check_size(*options.resolution, "asked for");
  if (from_file && from_file->valid()) {
    if (options.resolution && *options.resolution != *from_file) {
      throw FormatError(path.string() + ": the file says the sensor is " + from_file->ToString() +
                        " but " + options.resolution->ToString() + " was requested");
    }
    return *from_file;
  }
  if (options.resolution) {
    if (!options.resolution->valid()) {
      throw FormatError(path.string() + ": invalid sensor size " + options.resolution->ToString());
    }
    return *options.resolution;
  }
  if (fallback) return *fallback;
  throw FormatError(path.string() +
                    ": the file does not carry the sensor size; give it (e.g. --sensor 640x480)");
}

void EventReader::CheckOnSensor(const Event& e, std::string_view where) const {
  if (!resolution_.Contains(e)) {
    throw FormatError(path_.string() + ": " + std::string(where) + ": event at (" +
                      std::to_string(e.x) + ", " + std::to_string(e.y) + ") lies outside the " +
                      resolution_.ToString() +
                      " sensor (corrupt file, or give the right size with --sensor WxH)");
  }
}

Format DetectFormat(const std::filesystem::path& path) {
  const std::vector<std::byte> head = ReadPrefix(path, 4096);
  if (head.empty()) throw FormatError(path.string() + ": empty file, expected an event file");
  if (StartsWith(head, "#!AER-DAT4")) return Format::kAedat4;
  if (StartsWith(head, "#!AER-DAT2")) return Format::kAedat2;
  if (StartsWith(head, "#!AER-DAT")) {
    throw FormatError(path.string() +
                      ": unsupported AEDAT version (noctua reads AEDAT 2.0 and 4.0)");
  }
  if (StartsWith(head, "\x93NUMPY")) return Format::kNpy;
  for (std::size_t at : {0u, 512u, 1024u, 2048u}) {
    if (StartsWith(head, "\x89HDF\r\n\x1a\n", at)) return detail::DetectHdf5Layout(path);
  }
  const std::string text(reinterpret_cast<const char*>(head.data()), head.size());
  if (text[0] == '%') {
    std::istringstream lines(text);
    std::string line;
    while (std::getline(lines, line) && !line.empty() && line[0] == '%') {
      if (line.rfind("% evt 2.0", 0) == 0 || line.find("format EVT2") != std::string::npos) {
        return Format::kEvt2;
      }
      if (line.rfind("% evt 3.0", 0) == 0 || line.find("format EVT3") != std::string::npos) {
        return Format::kEvt3;
      }
      if (line.rfind("% Data file containing", 0) == 0 || line.rfind("% Version", 0) == 0) {
        return Format::kDat;
      }
    }
    if (path.extension() == ".dat") return Format::kDat;
    throw FormatError(path.string() +
                      ": a '%' header without an 'evt 2.0', 'evt 3.0' or '.dat' marker; give the "
                      "format with --format");
  }
  std::istringstream lines(text);
  std::string line;
  int checked = 0;
  bool sensor_comment = false;  // noctua's own text files start with "# sensor WxH"
  for (int n = 0; std::getline(lines, line) && checked < 3; ++n) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (n == 0 && detail::ParseTextSensorComment(line)) sensor_comment = true;
    if (line.empty() || line[0] == '#') continue;
    if (!LooksLikeTextEvent(line)) break;
    ++checked;
  }
  if (checked > 0 || sensor_comment) return Format::kText;
  throw FormatError(path.string() +
                    ": unknown event-file format (expected text 't x y p', AEDAT 2.0/4.0, HDF5, "
                    "EVT 2.0/3.0 .raw, .dat or .npy)");
}

namespace {

std::unique_ptr<EventReader> OpenFormat(const std::filesystem::path& path,
                                        const ReaderOptions& options) {
  const Format format = options.format ? *options.format : DetectFormat(path);
  switch (format) {
    case Format::kText:
      return detail::OpenText(path, options);
    case Format::kAedat2:
      return detail::OpenAedat2(path, options);
    case Format::kAedat4:
      return detail::OpenAedat4(path, options);
    case Format::kHdf5Dsec:
    case Format::kHdf5Mvsec:
      return detail::OpenHdf5(path, options);
    case Format::kEvt2:
    case Format::kEvt3:
      return detail::OpenEvt(path, format, options);
    case Format::kDat:
      return detail::OpenDat(path, options);
    case Format::kNpy:
      return detail::OpenNpy(path, options);
  }
  throw FormatError(path.string() + ": unknown format");
}

/// Passes a reader's events through unchanged and, at the end of the stream, adds to its
/// warnings where time ran backwards or jumped implausibly far: damaged timestamps, which every
/// decoder otherwise takes as they come (the stages assume events in time order).
class TimeCheckedReader final : public EventReader {
 public:
  explicit TimeCheckedReader(std::unique_ptr<EventReader> inner)
      : EventReader(inner->path(), inner->format(), inner->resolution()),
        inner_(std::move(inner)) {}

  std::size_t Read(std::vector<Event>& out, std::size_t max_events) override {
    const std::size_t before = out.size();
    const std::size_t n = inner_->Read(out, max_events);
    for (std::size_t i = before; i < before + n; ++i) Check(out[i].t);
    const auto& inner_warnings = inner_->warnings();
    for (; copied_ < inner_warnings.size(); ++copied_) Warn(inner_warnings[copied_]);
    if (n == 0 && !reported_) Report();
    return n;
  }

 private:
  void Check(int64_t t) {
    ++index_;
    if (index_ > 1) {
      if (t < latest_) {
        if (backward_++ == 0) first_backward_ = {index_, t, latest_};
      } else if (static_cast<uint64_t>(t) - static_cast<uint64_t>(latest_) >
                 static_cast<uint64_t>(kImplausibleGapUs)) {
        if (gaps_++ == 0) first_gap_ = {index_, t, latest_};
      }
    }
    latest_ = std::max(latest_, t);
  }

  void Report() {
    using detail::Thousands;
    reported_ = true;
    if (backward_ > 0) {
      Warn(path_.string() + ": " + Thousands(backward_) +
           " event(s) earlier than an event before them (the first, event " +
           Thousands(first_backward_.index) + ", at t = " + std::to_string(first_backward_.t) +
           " us after t = " + std::to_string(first_backward_.before) +
           " us): the stream is not in time order, which the stages assume (damaged "
           "timestamps?)");
    }
    if (gaps_ > 0) {
      Warn(path_.string() + ": " + Thousands(gaps_) + " gap(s) of more than " +
           std::to_string(kImplausibleGapUs / 60'000'000) +
           " minutes between consecutive events (the first before event " +
           Thousands(first_gap_.index) + ", from t = " + std::to_string(first_gap_.before) +
           " to " + std::to_string(first_gap_.t) + " us): damaged timestamps?");
    }
  }

  /// No sensor is silent for ten minutes: its own noise fires every few seconds per pixel.
  static constexpr int64_t kImplausibleGapUs = 10 * 60'000'000LL;

  struct Where {
    uint64_t index = 0;  ///< 1-based event number.
    int64_t t = 0;
    int64_t before = 0;  ///< The latest time before it.
  };
  std::unique_ptr<EventReader> inner_;
  std::size_t copied_ = 0;
  uint64_t index_ = 0;
  int64_t latest_ = std::numeric_limits<int64_t>::min();
  uint64_t backward_ = 0;
  uint64_t gaps_ = 0;
  Where first_backward_;
  Where first_gap_;
  bool reported_ = false;
};

}  // namespace

std::unique_ptr<EventReader> OpenEvents(const std::filesystem::path& path,
                                        const ReaderOptions& options) {
  return std::make_unique<TimeCheckedReader>(OpenFormat(path, options));
}

std::vector<Event> ReadAllEvents(const std::filesystem::path& path, const ReaderOptions& options,
                                 Resolution* resolution) {
  auto reader = OpenEvents(path, options);
  std::vector<Event> events;
  while (reader->Read(events, 1 << 16) > 0) {
  }
  if (resolution != nullptr) *resolution = reader->resolution();
  return events;
}

void EventWriter::WriteLabels(std::span<const uint8_t> /*source*/,
                              std::span<const int32_t> /*object*/) {
  throw Error("this event format keeps no per-event labels (HDF5 does)");
}

std::unique_ptr<EventWriter> CreateEventWriter(const std::filesystem::path& path, Format format,
                                               Resolution resolution) {
  NOCTUA_THROW_UNLESS(resolution.valid(), path.string()
                                              << ": invalid sensor size " << resolution.ToString());
  switch (format) {
    case Format::kText:
      return detail::CreateTextWriter(path, resolution);
    case Format::kHdf5Dsec:
      return detail::CreateHdf5Writer(path, resolution);
    case Format::kAedat4:
      return detail::CreateAedat4Writer(path, resolution);
    default:
      throw Error(path.string() + ": noctua writes 'text', 'h5' (DSEC layout) and 'aedat4', not '" +
                  std::string(FormatName(format)) + "'");
  }
}

namespace detail {
std::string Thousands(uint64_t n) {
  const std::string digits = std::to_string(n);
  std::string s;
  for (std::size_t i = 0; i < digits.size(); ++i) {
    if (i > 0 && (digits.size() - i) % 3 == 0) s += ',';
    s += digits[i];
  }
  return s;
}

std::string Printable(std::string_view text, std::size_t max_chars) {
  std::string out;
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (i == max_chars) {
      out += "...";
      break;
    }
    const auto c = static_cast<unsigned char>(text[i]);
    if (c >= 0x20 && c < 0x7F) {
      out += static_cast<char>(c);
    } else {
      static constexpr char kHex[] = "0123456789ABCDEF";
      out += "\\x";
      out += kHex[c >> 4];
      out += kHex[c & 15];
    }
  }
  return out;
}

void MoveIntoPlace(const std::filesystem::path& tmp, const std::filesystem::path& path) {
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    throw Error(path.string() + ": cannot move " + tmp.string() + " into place: " + ec.message());
  }
}

std::filesystem::path TemporaryPathFor(const std::filesystem::path& path) {
  std::filesystem::path tmp = path;
  tmp += ".partial-" + std::to_string(::getpid());
  return tmp;
}
}  // namespace detail

}  // namespace noctua::io
