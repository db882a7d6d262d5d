// .npy reader: the EDAT24 hand-task recordings against their README.txt figures and against
// values decoded here from the raw bytes; hand-made C- and Fortran-order files; damaged files.

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdlib>
#include <fstream>

#include "core/io/event_reader.hpp"
#include "core/random.hpp"
#include "tests/testing/io_helpers.hpp"
#include "tests/testing/real_data.hpp"

namespace noctua::io {
namespace {

namespace fs = std::filesystem;
using testing::FormatErrorOf;
using testing::Slurp;
using testing::TempFile;

std::string Le32(uint32_t v) {
  return {static_cast<char>(v), static_cast<char>(v >> 8), static_cast<char>(v >> 16),
          static_cast<char>(v >> 24)};
}

int32_t LoadI32(const std::string& bytes, std::size_t at) {
  const auto* p = reinterpret_cast<const unsigned char*>(bytes.data() + at);
  return static_cast<int32_t>(uint32_t{p[0]} | uint32_t{p[1]} << 8 | uint32_t{p[2]} << 16 |
                              uint32_t{p[3]} << 24);
}

/// A version 1.0 .npy file with the given header dict and data bytes (header padded to 64).
std::string Npy(const std::string& dict, const std::string& data) {
  std::string header = dict;
  while ((10 + header.size() + 1) % 64 != 0) header += ' ';
  header += '\n';
  const auto len = static_cast<uint16_t>(header.size());
  return std::string("\x93NUMPY\x01\x00", 8) + static_cast<char>(len & 0xFF) +
         static_cast<char>(len >> 8) + header + data;
}

/// The int32 data of rows (x, y, t, p) of events, in C order (rows contiguous) or Fortran order.
std::string Data(const std::vector<std::array<int32_t, 4>>& events, bool fortran) {
  std::string out;
  if (fortran) {
    for (const auto& e : events) {
      for (int32_t v : e) out += Le32(static_cast<uint32_t>(v));
    }
  } else {
    for (std::size_t r = 0; r < 4; ++r) {
      for (const auto& e : events) out += Le32(static_cast<uint32_t>(e[r]));
    }
  }
  return out;
}

std::string Dict(const std::string& descr, bool fortran, const std::string& shape) {
  return "{'descr': '" + descr + "', 'fortran_order': " + (fortran ? "True" : "False") +
         ", 'shape': " + shape + ", }";
}

TEST(NpyIoTest, HandTaskRecordingsMatchReadme) {
  struct Case {
    const char* task;
    std::size_t count, on;
    double span_s;
  };
  for (const Case& c :
       {Case{"idle", 42177, 28941, 2.686}, Case{"pick", 118558, 75525, 1.390},
        Case{"place", 221217, 141572, 2.076}, Case{"screw", 139212, 92193, 3.384}}) {
    const auto path = testing::RealData(std::string("davis240c_edat24_hand_tasks_npy/") + c.task +
                                        "_example_events.npy");
    EXPECT_EQ(DetectFormat(path), Format::kNpy);
    Resolution res;
    const auto ev = ReadAllEvents(path, {}, &res);
    EXPECT_EQ(res, kDavis240);
    ASSERT_EQ(ev.size(), c.count) << c.task;
    std::size_t on = 0;
    int max_x = 0, max_y = 0, min_x = 999, min_y = 999;
    bool sorted = true;
    for (std::size_t i = 0; i < ev.size(); ++i) {
      on += ev[i].on ? 1u : 0u;
      min_x = std::min<int>(min_x, ev[i].x);
      max_x = std::max<int>(max_x, ev[i].x);
      min_y = std::min<int>(min_y, ev[i].y);
      max_y = std::max<int>(max_y, ev[i].y);
      if (i > 0 && ev[i].t < ev[i - 1].t) sorted = false;
    }
    EXPECT_EQ(on, c.on) << c.task;
    EXPECT_TRUE(sorted) << c.task;
    EXPECT_GE(min_x, 0);
    EXPECT_LE(max_x, 239);
    EXPECT_GE(min_y, 0);
    EXPECT_LE(max_y, 179);
    // Times are re-zeroed to the first event; the README gives the span to the millisecond.
    EXPECT_EQ(ev.front().t, 0) << c.task;
    EXPECT_NEAR(static_cast<double>(ev.back().t - ev.front().t) * 1e-6, c.span_s, 0.0011) << c.task;
  }
}

TEST(NpyIoTest, UprightFlipAgainstTheRawBytes) {
  const auto path = testing::RealData("davis240c_edat24_hand_tasks_npy/pick_example_events.npy");
  const std::string bytes = Slurp(path);
  // Version 1.0: the header length is the little-endian uint16 at byte 8.
  const std::size_t data =
      10 + (static_cast<unsigned char>(bytes[8]) |
            static_cast<std::size_t>(static_cast<unsigned char>(bytes[9])) << 8);
  const std::size_t n = 118558;
  ASSERT_EQ(bytes.size(), data + 16 * n);
  const auto upright = ReadAllEvents(path);
  ReaderOptions raw_opt;
  raw_opt.npy_jaer_raw = false;
  const auto raw = ReadAllEvents(path, raw_opt);
  ASSERT_EQ(upright.size(), n);
  ASSERT_EQ(raw.size(), n);
  for (std::size_t i : {std::size_t{0}, std::size_t{1}, std::size_t{4097}, n / 2, n - 1}) {
    const int32_t x = LoadI32(bytes, data + 4 * i);
    const int32_t y = LoadI32(bytes, data + 4 * (n + i));
    const int32_t t = LoadI32(bytes, data + 4 * (2 * n + i));
    const int32_t p = LoadI32(bytes, data + 4 * (3 * n + i));
    EXPECT_EQ(upright[i].x, 239 - x) << i;
    EXPECT_EQ(upright[i].y, 179 - y) << i;
    EXPECT_EQ(raw[i].x, x) << i;
    EXPECT_EQ(raw[i].y, y) << i;
    EXPECT_EQ(upright[i].t, t) << i;
    EXPECT_EQ(upright[i].on, p == 1) << i;
    EXPECT_EQ(raw[i].t, t);
  }
  // A given sensor size flips within that size.
  ReaderOptions wide;
  wide.resolution = Resolution{346, 260};
  const auto flipped = ReadAllEvents(path, wide);
  EXPECT_EQ(flipped[0].x, 345 - LoadI32(bytes, data));
  EXPECT_EQ(flipped[0].y, 259 - LoadI32(bytes, data + 4 * n));
}

TEST(NpyIoTest, ChunkedReadsEqualOneRead) {
  const auto path = testing::RealData("davis240c_edat24_hand_tasks_npy/idle_example_events.npy");
  const auto all = ReadAllEvents(path);
  auto reader = OpenEvents(path);
  std::vector<Event> chunked;
  const std::size_t sizes[] = {1, 4095, 4097, 13, 9000};
  for (std::size_t i = 0;; ++i) {
    const std::size_t before = chunked.size();
    const std::size_t n = reader->Read(chunked, sizes[i % 5]);
    ASSERT_LE(n, sizes[i % 5]);
    ASSERT_EQ(chunked.size() - before, n);
    if (n == 0) break;
  }
  EXPECT_EQ(chunked, all);
  EXPECT_TRUE(reader->warnings().empty());
}

TEST(NpyIoTest, CAndFortranOrderGiveTheSameEvents) {
  std::vector<std::array<int32_t, 4>> rows;
  for (int32_t i = 0; i < 10000; ++i)
    rows.push_back({i % 240, (i * 7) % 180, 3 * i, i % 3 == 0 ? 1 : 0});
  const std::string shape = "(4, 10000)";
  const auto c =
      ReadAllEvents(TempFile("c.npy", Npy(Dict("<i4", false, shape), Data(rows, false))));
  const auto f = ReadAllEvents(TempFile("f.npy", Npy(Dict("<i4", true, shape), Data(rows, true))));
  ASSERT_EQ(c.size(), rows.size());
  EXPECT_EQ(c, f);
  for (std::size_t i : {0u, 1u, 4096u, 9999u}) {
    EXPECT_EQ(c[i].x, 239 - rows[i][0]);
    EXPECT_EQ(c[i].y, 179 - rows[i][1]);
    EXPECT_EQ(c[i].t, rows[i][2]);
    EXPECT_EQ(c[i].on, rows[i][3] == 1);
  }
  // An empty array is an empty stream.
  EXPECT_TRUE(ReadAllEvents(TempFile("e.npy", Npy(Dict("<i4", false, "(4, 0)"), ""))).empty());
  // Version 2.0 headers carry a 4-byte length.
  std::string v2 = Npy(Dict("<i4", false, "(4, 1)"), Data({{1, 2, 3, 1}}, false));
  const std::string header = v2.substr(10);
  v2 = std::string("\x93NUMPY\x02\x00", 8) + Le32(static_cast<uint32_t>(header.size() - 16)) +
       header;
  const auto one = ReadAllEvents(TempFile("v2.npy", v2));
  ASSERT_EQ(one.size(), 1u);
  EXPECT_EQ(one[0], (Event{3, 238, 177, true}));
}

TEST(NpyIoTest, DamagedFiles) {
  const std::string data = Data({{1, 2, 3, 1}, {4, 5, 6, 0}}, false);
  const auto error = [](const std::string& name, const std::string& content) {
    return FormatErrorOf([&] { ReadAllEvents(TempFile(name, content)); });
  };
  // Wrong dtype: say what was found and what is expected.
  std::string msg = error("f8.npy", Npy(Dict("<f8", false, "(4, 2)"), data + data));
  EXPECT_HAS(msg, "f8.npy");
  EXPECT_HAS(msg, "dtype is '<f8', expected '<i4'");
  EXPECT_HAS(error("be.npy", Npy(Dict(">i4", false, "(4, 2)"), data)), "'>i4'");
  // Wrong shape.
  msg = error("shape.npy", Npy(Dict("<i4", false, "(3, 2)"), data));
  EXPECT_HAS(msg, "shape is (3, 2), expected (4, N)");
  EXPECT_HAS(error("shape1.npy", Npy(Dict("<i4", false, "(8,)"), data)), "shape is (8,)");
  // Bad magic.
  ReaderOptions forced;
  forced.format = Format::kNpy;
  EXPECT_HAS(FormatErrorOf(
                 [&] { OpenEvents(TempFile("magic.npy", "\x93NUMPZ\x01\x00\x10\x00{}"), forced); }),
             "bad magic");
  // Truncated header: the file ends inside the header dict.
  const std::string good = Npy(Dict("<i4", false, "(4, 2)"), data);
  EXPECT_HAS(error("head.npy", good.substr(0, 40)), "truncated .npy header");
  // Truncated data.
  msg = error("data.npy", good.substr(0, good.size() - 3));
  EXPECT_HAS(msg, "truncated .npy data");
  EXPECT_HAS(msg, "needs 32 bytes");
  // A garbled dict.
  EXPECT_HAS(
      error("dict.npy", Npy("{'descr': '<i4', 'fortran_order': Maybe, 'shape': (4, 2)}", data)),
      "expected True or False");
  // Values off the sensor, and a bad polarity.
  EXPECT_HAS(error("x.npy", Npy(Dict("<i4", false, "(4, 1)"), Data({{240, 0, 0, 1}}, false))),
             "outside the 240x180 sensor");
  EXPECT_HAS(error("neg.npy", Npy(Dict("<i4", false, "(4, 1)"), Data({{-1, 0, 0, 1}}, false))),
             "event 0: (-1, 0) lies outside");
  EXPECT_HAS(
      error("p.npy", Npy(Dict("<i4", false, "(4, 2)"), Data({{1, 1, 0, 1}, {1, 1, 0, 2}}, false))),
      "event 1: polarity 2");
}

TEST(NpyIoTest, SeededFuzzGivesEventsOrFormatErrors) {
  // Random byte changes and cuts, mostly in the header: every read ends in events or a
  // FormatError. NOCTUA_FUZZ_ITERATIONS raises the count for soak runs.
  std::vector<std::array<int32_t, 4>> rows;
  for (int32_t i = 0; i < 64; ++i) rows.push_back({i, i + 1, 10 * i, i % 2});
  const std::string c = Npy(Dict("<i4", false, "(4, 64)"), Data(rows, false));
  const std::string f = Npy(Dict("<i4", true, "(4, 64)"), Data(rows, true));
  const char* env = std::getenv("NOCTUA_FUZZ_ITERATIONS");
  const int iterations = env != nullptr ? std::max(1, std::atoi(env)) : 300;
  Rng rng(20240611, "npy-fuzz");
  int errors = 0;
  for (int i = 0; i < iterations; ++i) {
    std::string bytes = i % 2 == 0 ? c : f;
    const uint64_t edits = 1 + rng.Below(3);
    for (uint64_t k = 0; k < edits; ++k) {
      const uint64_t span = rng.Bernoulli(0.7) ? 64 : bytes.size();
      bytes[rng.Below(span)] = static_cast<char>(rng.Below(256));
    }
    if (rng.Bernoulli(0.2)) bytes.resize(rng.Below(bytes.size()));
    try {
      ReaderOptions options;
      options.format = Format::kNpy;
      ReadAllEvents(TempFile("fuzz.npy", bytes), options);
    } catch (const FormatError&) {
      ++errors;
    } catch (const std::exception& e) {
      ADD_FAILURE() << "iteration " << i << ": not a FormatError: " << e.what();
    }
  }
  EXPECT_GT(errors, 0);
  EXPECT_LT(errors, iterations);
}

}  // namespace
}  // namespace noctua::io
