// NumPy .npy (format versions 1.0, 2.0 and 3.0) holding little-endian int32 ('<i4') of shape
// (4, N): rows x, y, t [us], p (1 = ON, 0 or -1 = OFF), as the EDAT24 hand-task files have them.
//
// In C order the four rows are contiguous blocks, so the reader streams them through four
// buffered sources, one per row; in Fortran order the four values of an event are adjacent and a
// single source suffices. The file carries no sensor size: ReaderOptions::resolution, else the
// DAVIS240's 240x180. With ReaderOptions::npy_jaer_raw (the default) x and y are raw jAER address
// fields and become upright as (W-1-x, H-1-y).

#include <algorithm>
#include <array>
#include <cctype>
#include <cstring>
#include <optional>
#include <string>

#include "core/io/byte_source.hpp"
#include "core/io/readers.hpp"

namespace noctua::io::detail {
namespace {

constexpr std::size_t kBlockEvents = 4096;
constexpr std::size_t kRowBufferBytes = 1 << 16;
constexpr std::size_t kMaxHeaderBytes = 1 << 20;

/// The fields of an .npy header dict that matter here.
struct NpyHeader {
  std::string descr;
  std::optional<bool> fortran_order;
  std::optional<std::vector<uint64_t>> shape;
};

/// A minimal parser of the Python dict literal in an .npy header.
class DictParser {
 public:
  DictParser(std::string_view text, const std::filesystem::path& path) : s_(text), path_(path) {}

  NpyHeader Parse() {
    NpyHeader h;
    Expect('{');
    while (true) {
      SkipSpace();
      if (Peek() == '}') break;
      const std::string key = ParseString();
      Expect(':');
      SkipSpace();
      if (key == "descr") {
        if (Peek() != '\'' && Peek() != '"') {
          Fail("'descr' is a structured dtype; expected '<i4'");
        }
        h.descr = ParseString();
      } else if (key == "fortran_order") {
        h.fortran_order = ParseBool();
      } else if (key == "shape") {
        h.shape = ParseTuple();
      } else {
        Fail("unexpected key '" + key + "'");
      }
      SkipSpace();
      if (Peek() == ',') {
        ++i_;
        continue;
      }
      break;
    }
    Expect('}');
    return h;
  }

 private:
  [[noreturn]] void Fail(const std::string& what) const {
    throw FormatError(path_.string() + ": bad .npy header at character " + std::to_string(i_) +
                      ": " + what + " (header: " + Printable(TrimmedHeader(), 200) + ")");
  }
  /// The header dictionary without the padding and newline that end it.
  std::string_view TrimmedHeader() const {
    std::string_view h = s_;
    while (!h.empty() && std::isspace(static_cast<unsigned char>(h.back()))) h.remove_suffix(1);
    return h;
  }
  char Peek() const { return i_ < s_.size() ? s_[i_] : '\0'; }
  void SkipSpace() {
    while (i_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[i_]))) ++i_;
  }
  void Expect(char c) {
    SkipSpace();
    if (Peek() != c) Fail(std::string("expected '") + c + "'");
    ++i_;
  }
  std::string ParseString() {
    SkipSpace();
    const char quote = Peek();
    if (quote != '\'' && quote != '"') Fail("expected a quoted string");
    const std::size_t end = s_.find(quote, i_ + 1);
    if (end == std::string_view::npos) Fail("unterminated string");
    std::string out(s_.substr(i_ + 1, end - i_ - 1));
    i_ = end + 1;
    return out;
  }
  bool ParseBool() {
    if (s_.substr(i_, 4) == "True") {
      i_ += 4;
      return true;
    }
    if (s_.substr(i_, 5) == "False") {
      i_ += 5;
      return false;
    }
    Fail("expected True or False");
  }
  std::vector<uint64_t> ParseTuple() {
    std::vector<uint64_t> dims;
    Expect('(');
    while (true) {
      SkipSpace();
      if (Peek() == ')') break;
      uint64_t v = 0;
      const std::size_t start = i_;
      while (i_ < s_.size() && std::isdigit(static_cast<unsigned char>(s_[i_]))) {
        if (v > (uint64_t{1} << 48)) Fail("dimension too large");
        v = v * 10 + static_cast<uint64_t>(s_[i_] - '0');
        ++i_;
      }
      if (i_ == start) Fail("expected a dimension");
      dims.push_back(v);
      SkipSpace();
      if (Peek() == ',') {
        ++i_;
        continue;
      }
      break;
    }
    Expect(')');
    return dims;
  }

  std::string_view s_;
  const std::filesystem::path& path_;
  std::size_t i_ = 0;
};

std::string ShapeString(const std::vector<uint64_t>& shape) {
  std::string s = "(";
  for (std::size_t i = 0; i < shape.size(); ++i) {
    s += (i ? ", " : "") + std::to_string(shape[i]);
  }
  return s + (shape.size() == 1 ? ",)" : ")");
}

class NpyReader final : public EventReader {
 public:
  NpyReader(const std::filesystem::path& path, const ReaderOptions& options)
      : EventReader(path, Format::kNpy, ResolveResolution(path, std::nullopt, options, kDavis240)),
        flip_(options.npy_jaer_raw),
        block_(4 * kBlockEvents * sizeof(int32_t)) {
    ByteSource head(path, kRowBufferBytes);
    const uint64_t data_start = ParseHeader(head);
    const uint64_t need = 16 * count_;
    const uint64_t have = head.Size() - data_start;
    if (have < need) {
      throw FormatError(path_.string() + ": truncated .npy data: shape (4, " +
                        std::to_string(count_) + ") needs " + std::to_string(need) +
                        " bytes after the header at byte " + std::to_string(data_start) +
                        ", the file has " + std::to_string(have));
    }
    if (have > need) {
      Warn(path_.string() + ": " + std::to_string(have - need) +
           " bytes after the array data ignored");
    }
    const int sources = fortran_ ? 1 : 4;
    for (int r = 0; r < sources; ++r) {
      rows_[static_cast<std::size_t>(r)] = std::make_unique<ByteSource>(path, kRowBufferBytes);
      rows_[static_cast<std::size_t>(r)]->Seek(data_start + static_cast<uint64_t>(r) * 4 * count_);
    }
  }

  std::size_t Read(std::vector<Event>& out, std::size_t max_events) override {
    std::size_t n = 0;
    while (n < max_events && next_ < count_) {
      const std::size_t k = static_cast<std::size_t>(
          std::min<uint64_t>({max_events - n, kBlockEvents, count_ - next_}));
      const std::size_t row_bytes = k * sizeof(int32_t);
      if (fortran_) {
        ReadBlock(*rows_[0], std::span(block_).first(4 * row_bytes));
      } else {
        for (std::size_t r = 0; r < 4; ++r) {
          ReadBlock(*rows_[r], std::span(block_).subspan(r * kBlockEvents * 4, row_bytes));
        }
      }
      for (std::size_t i = 0; i < k; ++i) {
        const std::byte* base = block_.data();
        const auto value = [&](std::size_t row) {
          const std::byte* p =
              fortran_ ? base + (4 * i + row) * 4 : base + (row * kBlockEvents + i) * 4;
          return static_cast<int32_t>(LoadLe32(p));
        };
        out.push_back(MakeEvent(value(0), value(1), value(2), value(3), next_ + i));
      }
      next_ += k;
      n += k;
    }
    return n;
  }

 private:
  uint64_t ParseHeader(ByteSource& src) {
    std::array<std::byte, 12> pre{};
    const std::size_t got = src.ReadSome(pre);
    if (got < 10 || std::memcmp(pre.data(), "\x93NUMPY", 6) != 0) {
      throw FormatError(path_.string() +
                        ": bad magic: expected an .npy file starting with \\x93NUMPY");
    }
    const auto major = static_cast<int>(pre[6]);
    uint64_t header_len = 0;
    uint64_t header_start = 0;
    if (major == 1) {
      header_len = LoadLe16(pre.data() + 8);
      header_start = 10;
    } else if (major == 2 || major == 3) {
      if (got < 12) throw FormatError(path_.string() + ": truncated .npy header");
      header_len = LoadLe32(pre.data() + 8);
      header_start = 12;
    } else {
      throw FormatError(path_.string() + ": unsupported .npy format version " +
                        std::to_string(major) + "." + std::to_string(static_cast<int>(pre[7])) +
                        " (expected 1.0, 2.0 or 3.0)");
    }
    if (header_len > kMaxHeaderBytes || header_start + header_len > src.Size()) {
      throw FormatError(path_.string() + ": truncated .npy header: it says " +
                        std::to_string(header_len) + " header bytes, the file has " +
                        std::to_string(src.Size()) + " bytes in all");
    }
    std::string text(header_len, '\0');
    src.Seek(header_start);
    if (!src.ReadExact(std::as_writable_bytes(std::span(text)))) {
      throw FormatError(path_.string() + ": truncated .npy header");
    }
    const NpyHeader h = DictParser(text, path_).Parse();
    if (h.descr != "<i4") {
      throw FormatError(path_.string() + ": .npy dtype is '" + h.descr +
                        "', expected '<i4' (little-endian int32)");
    }
    if (!h.fortran_order || !h.shape) {
      throw FormatError(path_.string() + ": .npy header lacks 'fortran_order' or 'shape'");
    }
    const std::vector<uint64_t>& shape = *h.shape;
    if (shape.size() != 2 || shape[0] != 4) {
      throw FormatError(path_.string() + ": .npy shape is " + ShapeString(shape) +
                        ", expected (4, N) with rows x, y, t, p");
    }
    fortran_ = *h.fortran_order;
    count_ = shape[1];
    return header_start + header_len;
  }

  void ReadBlock(ByteSource& src, std::span<std::byte> dst) {
    if (!src.ReadExact(dst)) {
      throw FormatError(path_.string() + ": unexpected end of file at byte " +
                        std::to_string(src.Tell()));
    }
  }

  Event MakeEvent(int32_t x, int32_t y, int32_t t, int32_t p, uint64_t index) const {
    const int w = resolution_.width;
    const int h = resolution_.height;
    if (x < 0 || y < 0 || x >= w || y >= h) {
      if (x >= 0 && y >= 0 && x <= 65535 && y <= 65535) {
        CheckOnSensor(Event{t, static_cast<uint16_t>(x), static_cast<uint16_t>(y), p == 1},
                      "event " + std::to_string(index));
      }
      throw FormatError(path_.string() + ": event " + std::to_string(index) + ": (" +
                        std::to_string(x) + ", " + std::to_string(y) + ") lies outside the " +
                        resolution_.ToString() + " sensor");
    }
    if (p != 0 && p != 1 && p != -1) {
      throw FormatError(path_.string() + ": event " + std::to_string(index) + ": polarity " +
                        std::to_string(p) + ", expected 1 (ON) or 0 / -1 (OFF)");
    }
    Event e;
    e.t = t;
    e.x = static_cast<uint16_t>(flip_ ? w - 1 - x : x);
    e.y = static_cast<uint16_t>(flip_ ? h - 1 - y : y);
    e.on = p == 1;
    return e;
  }

  bool flip_;
  bool fortran_ = false;
  uint64_t count_ = 0;
  uint64_t next_ = 0;
  std::array<std::unique_ptr<ByteSource>, 4> rows_;
  std::vector<std::byte> block_;
};

}  // namespace

std::unique_ptr<EventReader> OpenNpy(const std::filesystem::path& path, const ReaderOptions& o) {
  return std::make_unique<NpyReader>(path, o);
}

}  // namespace noctua::io::detail
