// Prophesee EVT 2.0 / EVT 3.0 .raw and .dat readers: the real recordings against their README
// figures and reference decodes, and hand-made streams against the format specifications.

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <fstream>

#include "core/io/event_reader.hpp"
#include "tests/testing/io_helpers.hpp"
#include "tests/testing/real_data.hpp"

namespace noctua::io {
namespace {

namespace fs = std::filesystem;
using testing::FormatErrorOf;
using testing::ReadInChunks;
using testing::TempFile;

std::string Le16(uint16_t w) { return {static_cast<char>(w & 0xFF), static_cast<char>(w >> 8)}; }
std::string Le32(uint32_t w) {
  return Le16(static_cast<uint16_t>(w & 0xFFFF)) + Le16(static_cast<uint16_t>(w >> 16));
}

struct Summary {
  std::size_t count = 0;
  std::size_t on = 0;
  int64_t t_min = 0;
  int64_t t_max = 0;
  int x_min = 0;
  int x_max = 0;
  int y_min = 0;
  int y_max = 0;
  bool sorted = true;
};

Summary Summarize(const std::vector<Event>& ev) {
  Summary s;
  if (ev.empty()) return s;
  s.count = ev.size();
  s.t_min = s.t_max = ev[0].t;
  s.x_min = s.x_max = ev[0].x;
  s.y_min = s.y_max = ev[0].y;
  for (std::size_t i = 0; i < ev.size(); ++i) {
    const Event& e = ev[i];
    s.on += e.on ? 1 : 0;
    s.t_min = std::min(s.t_min, e.t);
    s.t_max = std::max(s.t_max, e.t);
    s.x_min = std::min<int>(s.x_min, e.x);
    s.x_max = std::max<int>(s.x_max, e.x);
    s.y_min = std::min<int>(s.y_min, e.y);
    s.y_max = std::max<int>(s.y_max, e.y);
    if (i > 0 && e.t < ev[i - 1].t) s.sorted = false;
  }
  return s;
}

/// One record of a NumPy structured array with fields t, x, y, p (test-only reader).
struct NpyRecord {
  int64_t t;
  int64_t x;
  int64_t y;
  int64_t p;
};

/// Reads a little-endian structured .npy ("descr" a list of ('name', '<i8' | '<i2' | '|u1' |
/// '|V3' ...) pairs, C order, one-dimensional shape), returning the fields t, x, y, p.
std::vector<NpyRecord> ReadStructuredNpy(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::string bytes(static_cast<std::size_t>(fs::file_size(path)), '\0');
  in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  EXPECT_EQ(bytes.substr(0, 6), "\x93NUMPY");
  if (bytes.size() < 10) return {};
  const int major = static_cast<unsigned char>(bytes[6]);
  std::size_t header_len = 0;
  std::size_t header_at = 0;
  if (major == 1) {
    header_len = static_cast<unsigned char>(bytes[8]) |
                 static_cast<std::size_t>(static_cast<unsigned char>(bytes[9])) << 8;
    header_at = 10;
  } else {
    for (int i = 3; i >= 0; --i) {
      header_len =
          header_len << 8 | static_cast<unsigned char>(bytes[8 + static_cast<std::size_t>(i)]);
    }
    header_at = 12;
  }
  const std::string header = bytes.substr(header_at, header_len);
  EXPECT_NE(header.find("'fortran_order': False"), std::string::npos) << header;

  struct Field {
    std::string name;
    char kind;  // 'i' signed, 'u' unsigned, 'V' padding
    std::size_t size;
    std::size_t offset;
  };
  std::vector<Field> fields;
  std::size_t record_size = 0;
  std::size_t pos = header.find('[');
  const std::size_t end = header.find(']');
  while ((pos = header.find('(', pos)) != std::string::npos && pos < end) {
    const std::size_t n0 = header.find('\'', pos) + 1;
    const std::size_t n1 = header.find('\'', n0);
    const std::size_t d0 = header.find('\'', n1 + 1) + 1;
    const std::size_t d1 = header.find('\'', d0);
    const std::string descr = header.substr(d0, d1 - d0);  // e.g. "<i8", "|u1", "|V3"
    EXPECT_TRUE(descr[0] == '<' || descr[0] == '|') << descr;
    Field f{header.substr(n0, n1 - n0), descr[1], std::stoul(descr.substr(2)), record_size};
    record_size += f.size;
    fields.push_back(f);
    pos = d1;
  }
  const std::size_t s0 = header.find("'shape': (") + 10;
  const std::size_t count = std::stoul(header.substr(s0));
  const std::size_t data_at = header_at + header_len;
  EXPECT_EQ(bytes.size(), data_at + count * record_size);

  auto field_value = [&](const Field& f, std::size_t record) {
    const auto* p = reinterpret_cast<const unsigned char*>(bytes.data()) + data_at +
                    record * record_size + f.offset;
    uint64_t v = 0;
    for (std::size_t b = 0; b < f.size; ++b) v |= static_cast<uint64_t>(p[b]) << (8 * b);
    if (f.kind == 'i' && f.size < 8 && (v >> (8 * f.size - 1)) != 0) {
      v |= ~uint64_t{0} << (8 * f.size);  // sign-extend
    }
    return static_cast<int64_t>(v);
  };
  auto find = [&](const std::string& name) -> const Field* {
    for (const Field& f : fields) {
      if (f.name == name) return &f;
    }
    ADD_FAILURE() << "no field " << name << " in " << header;
    return nullptr;
  };
  const Field* ft = find("t");
  const Field* fx = find("x");
  const Field* fy = find("y");
  const Field* fp = find("p");
  std::vector<NpyRecord> out;
  if (ft == nullptr || fx == nullptr || fy == nullptr || fp == nullptr) return out;
  out.reserve(count);
  for (std::size_t i = 0; i < count; ++i) {
    out.push_back(
        {field_value(*ft, i), field_value(*fx, i), field_value(*fy, i), field_value(*fp, i)});
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// EVT 2.0

TEST(PropheseeEvt2Test, Gen3SampleMatchesItsReadme) {
  const fs::path path = testing::RealData("prophesee_gen3_evt2/evt2_sample.raw");
  EXPECT_EQ(DetectFormat(path), Format::kEvt2);
  auto reader = OpenEvents(path);
  EXPECT_EQ(reader->format(), Format::kEvt2);
  // No geometry line: the size comes from "% plugin_name hal_plugin_gen3_fx3" (Gen3 VGA).
  EXPECT_EQ(reader->resolution(), (Resolution{640, 480}));
  std::vector<Event> ev;
  while (reader->Read(ev, 1 << 16) > 0) {
  }
  EXPECT_TRUE(reader->warnings().empty()) << reader->warnings().front();
  const Summary s = Summarize(ev);
  EXPECT_EQ(s.count, 539481u);
  EXPECT_EQ(s.on, 367855u);
  EXPECT_EQ(s.count - s.on, 171626u);
  EXPECT_EQ(s.t_min, 1317888);
  EXPECT_EQ(s.t_max, 1367888);
  EXPECT_EQ(s.x_min, 60);
  EXPECT_EQ(s.x_max, 599);
  EXPECT_EQ(s.y_min, 18);
  EXPECT_EQ(s.y_max, 475);
  EXPECT_TRUE(s.sorted);
}

TEST(PropheseeEvt2Test, ChunkedReadsEqualOneRead) {
  const fs::path path = testing::RealData("prophesee_gen3_evt2/evt2_sample.raw");
  const auto all = ReadAllEvents(path);
  EXPECT_EQ(ReadInChunks(path, 777), all);
  EXPECT_EQ(ReadInChunks(path, 1 << 20), all);
}

TEST(PropheseeEvt2Test, HandMadeStreamFollowsTheSpec) {
  // Header ended by "% end"; a CD event before the first TIME_HIGH; then the time counter's
  // 34-bit wrap; then half a word.
  auto cd = [](bool on, uint32_t t_low, uint32_t x, uint32_t y) {
    return Le32((on ? 1u : 0u) << 28 | t_low << 22 | x << 11 | y);
  };
  auto time_high = [](uint32_t high) { return Le32(0x8u << 28 | high); };
  const std::string body = cd(true, 1, 1, 1) +           // dropped: no time yet
                           time_high(100) +              //
                           cd(true, 5, 15, 7) +          // t = 100 * 64 + 5
                           cd(false, 63, 0, 0) +         // t = 100 * 64 + 63
                           Le32(0xAu << 28 | 0x12345) +  // EXT_TRIGGER: skipped
                           Le32(0xEu << 28) +            // OTHERS: skipped
                           time_high(0x0FFFFFFF) +       //
                           cd(false, 2, 3, 4) +          //
                           time_high(1) +                // the counter wrapped
                           cd(true, 0, 9, 6) +           //
                           std::string("\x01\x02", 2);   // a cut word
  const auto path = TempFile("hand.raw", "% evt 2.0\n% geometry 16x8\n% end\n" + body);
  auto reader = OpenEvents(path);
  EXPECT_EQ(reader->format(), Format::kEvt2);
  EXPECT_EQ(reader->resolution(), (Resolution{16, 8}));
  std::vector<Event> ev;
  while (reader->Read(ev, 2) > 0) {
  }
  const int64_t loop = int64_t{1} << 34;
  const std::vector<Event> expected{{6405, 15, 7, true},
                                    {6463, 0, 0, false},
                                    {(int64_t{0x0FFFFFFF} << 6) + 2, 3, 4, false},
                                    {loop + 64, 9, 6, true}};
  EXPECT_EQ(ev, expected);
  // The hand-made TIME_HIGH jumps to the top of the counter, a gap no sensor has (after the
  // decoder's own warnings).
  ASSERT_EQ(reader->warnings().size(), 3u);
  EXPECT_NE(reader->warnings()[2].find("hand.raw: 1 gap(s) of more than 10 minutes between "
                                       "consecutive events (the first before event 3, from t = "
                                       "6463 to 17179869122 us)"),
            std::string::npos)
      << reader->warnings()[2];
  EXPECT_NE(reader->warnings()[0].find("1 event(s) before the first TIME_HIGH"), std::string::npos)
      << reader->warnings()[0];
  const std::size_t cut_at = std::string("% evt 2.0\n% geometry 16x8\n% end\n").size() + 10 * 4;
  EXPECT_NE(
      reader->warnings()[1].find("ends inside a 32-bit word at byte " + std::to_string(cut_at)),
      std::string::npos)
      << reader->warnings()[1];
}

TEST(PropheseeEvt2Test, SensorSizeRulesAndErrors) {
  const std::string events = Le32(0x8u << 28 | 1) + Le32(1u << 28 | 3u << 11 | 2u);
  // No geometry, no known plugin: the size must be given.
  const auto bare = TempFile("bare.raw", "% evt 2.0\n% plugin_name hal_plugin_unknown\n" + events);
  EXPECT_NE(FormatErrorOf([&] { OpenEvents(bare); }).find("--sensor"), std::string::npos);
  ReaderOptions vga;
  vga.resolution = Resolution{640, 480};
  EXPECT_EQ(ReadAllEvents(bare, vga), (std::vector<Event>{{64, 3, 2, true}}));

  // An HD plugin name gives 1280x720; a different requested size is an error.
  const auto hd = TempFile("hd.raw", "% evt 2.0\n% plugin_name hal_plugin_gen41_evk3\n" + events);
  Resolution res;
  EXPECT_EQ(ReadAllEvents(hd, {}, &res).size(), 1u);
  EXPECT_EQ(res, (Resolution{1280, 720}));
  EXPECT_NE(
      FormatErrorOf([&] { OpenEvents(hd, vga); }).find("the file says the sensor is 1280x720"),
      std::string::npos);

  // A damaged geometry line claiming a huge sensor.
  const auto huge = TempFile("huge.raw", "% evt 2.0\n% geometry 60000x60000\n" + events);
  EXPECT_NE(FormatErrorOf([&] { OpenEvents(huge); })
                .find("huge.raw: the file says a sensor of 60000x60000 pixels; expected at most "
                      "4096x4096"),
            std::string::npos);

  // Malformed geometry.
  const auto bad = TempFile("badgeom.raw", "% evt 2.0\n% geometry 640by480\n" + events);
  const std::string msg = FormatErrorOf([&] { OpenEvents(bad); });
  EXPECT_NE(msg.find("badgeom.raw: bad header line '% geometry 640by480'"), std::string::npos)
      << msg;

  // An event beyond the sensor is corrupt data.
  const std::string small_header = "% evt 2.0\n% geometry 3x3\n";
  const auto small = TempFile("small.raw", small_header + events);
  const std::string off = FormatErrorOf([&] { ReadAllEvents(small); });
  EXPECT_NE(off.find("word at byte " + std::to_string(small_header.size() + 4) +
                     ": event at (3, 2) lies outside the 3x3 sensor"),
            std::string::npos)
      << off;

  // The header's version wins over a wrong --format.
  ReaderOptions as_evt3 = vga;
  as_evt3.format = Format::kEvt3;
  EXPECT_NE(FormatErrorOf([&] { OpenEvents(bare, as_evt3); }).find("the header says EVT 2.0"),
            std::string::npos);
  // EVT 2.1 is another encoding.
  const auto v21 = TempFile("v21.raw", "% evt 2.1\n% geometry 8x8\n" + events);
  ReaderOptions as_evt2;
  as_evt2.format = Format::kEvt2;
  EXPECT_NE(FormatErrorOf([&] { OpenEvents(v21, as_evt2); }).find("'evt 2.1'"), std::string::npos);
}

// ---------------------------------------------------------------------------------------------
// EVT 3.0

TEST(PropheseeEvt3Test, DrivingClipMatchesReadmeAndReference) {
  const fs::path path = testing::RealData("prophesee_gen41_evt3_driving/evt3_sample.raw");
  EXPECT_EQ(DetectFormat(path), Format::kEvt3);
  auto reader = OpenEvents(path);
  EXPECT_EQ(reader->resolution(), (Resolution{1280, 720}));
  std::vector<Event> ev;
  while (reader->Read(ev, 1 << 16) > 0) {
  }
  EXPECT_TRUE(reader->warnings().empty()) << reader->warnings().front();
  const Summary s = Summarize(ev);
  EXPECT_EQ(s.count, 219596u);
  EXPECT_EQ(s.on, 115532u);
  EXPECT_EQ(s.count - s.on, 104064u);
  EXPECT_EQ(s.t_min, 11718656);
  EXPECT_EQ(s.t_max, 11727457);
  EXPECT_EQ(s.x_min, 0);
  EXPECT_EQ(s.x_max, 1279);
  EXPECT_EQ(s.y_min, 0);
  EXPECT_EQ(s.y_max, 719);
  EXPECT_TRUE(s.sorted);

  const auto ref = ReadStructuredNpy(
      testing::RealData("prophesee_gen41_evt3_driving/evt3_sample_reference_expelliarmus.npy"));
  ASSERT_EQ(ref.size(), ev.size());
  std::size_t mismatches = 0;
  int64_t last_drift = 0;
  for (std::size_t i = 0; i < ev.size(); ++i) {
    if (ref[i].x != ev[i].x || ref[i].y != ev[i].y || ref[i].p != (ev[i].on ? 1 : 0)) {
      if (++mismatches < 5) ADD_FAILURE() << "event " << i << " differs from the reference";
    }
    // The reference's t runs ahead by whole multiples of 4096 us that only grow (README caveat).
    const int64_t drift = ref[i].t - ev[i].t;
    if (drift % 4096 != 0 || drift < last_drift) {
      if (++mismatches < 5) ADD_FAILURE() << "event " << i << ": reference drift " << drift;
    }
    last_drift = drift;
  }
  EXPECT_EQ(mismatches, 0u);
}

TEST(PropheseeEvt3Test, PedestriansCutReadsItsEvents) {
  const fs::path path =
      testing::RealData("prophesee_gen41_evt3_pedestrians/evt3_test_pedestrians.raw");
  Resolution res;
  const auto ev = ReadAllEvents(path, {}, &res);
  EXPECT_EQ(res, (Resolution{1280, 720}));
  const Summary s = Summarize(ev);
  EXPECT_EQ(s.count, 5000u);
  EXPECT_EQ(s.on, 2894u);
  EXPECT_EQ(s.count - s.on, 2106u);
  EXPECT_EQ(s.t_min, 5840504);
  EXPECT_EQ(s.t_max, 5885714);
  EXPECT_EQ(s.x_min, 11);
  EXPECT_EQ(s.x_max, 1279);
  EXPECT_EQ(s.y_min, 22);
  EXPECT_EQ(s.y_max, 698);
  EXPECT_TRUE(s.sorted);
}

TEST(PropheseeEvt3Test, ChunkedReadsEqualOneRead) {
  // Chunks smaller than a VECT_12 word's 12 events exercise the events held back between calls.
  const fs::path path = testing::RealData("prophesee_gen41_evt3_driving/evt3_sample.raw");
  const auto all = ReadAllEvents(path);
  for (std::size_t chunk : {1u, 5u, 777u}) EXPECT_EQ(ReadInChunks(path, chunk), all) << chunk;
}

TEST(PropheseeEvt3Test, HandMadeStreamFollowsTheSpec) {
  auto w = [](uint16_t type, uint16_t payload) {
    return Le16(static_cast<uint16_t>(type << 12 | payload));
  };
  const std::string body = w(0x2, 5) +                      // ADDR_X before any time: dropped
                           w(0x8, 0x123) + w(0x6, 0x456) +  // t = 0x123456
                           w(0x0, 3) +                      // y = 3
                           w(0x2, 0x800 | 7) +              // ON at x 7
                           w(0x3, 2) +                      // base x 2, OFF
                           w(0x4, 0x801) +                  // x 2 and 13
                           w(0x5, 0xF81) +                  // VECT_8 uses the low 8 bits: x 14, 21
                           w(0x0, 0x805) +       // y = 5 (bit 11, the system type, ignored)
                           w(0x3, 0x800 | 30) +  // base x 30, ON
                           w(0x5, 0x02) +        // x 31
                           w(0xA, 0x001) + w(0xE, 0x000) + w(0x7, 0) + w(0xF, 0) +  // skipped
                           w(0x8, 0xFFF) + w(0x6, 0xFFF) +                          // t = 0xFFFFFF
                           w(0x2, 1) +                                              //
                           w(0x8, 0x000) +              // the 24-bit counter wraps
                           w(0x2, 2) +                  // low restarts at 0 with a new high
                           w(0x6, 0x005) + w(0x2, 3) +  //
                           std::string("\x42", 1);      // a cut word
  const std::string header = "% evt 3.0\n% format EVT3;height=8;width=32\n";
  const auto path = TempFile("hand3.raw", header + body);
  auto reader = OpenEvents(path);
  EXPECT_EQ(reader->format(), Format::kEvt3);
  EXPECT_EQ(reader->resolution(), (Resolution{32, 8}));
  std::vector<Event> ev;
  while (reader->Read(ev, 3) > 0) {
  }
  const int64_t t0 = 0x123456;
  const int64_t wrap = int64_t{1} << 24;
  const std::vector<Event> expected{
      {t0, 7, 3, true},        {t0, 2, 3, false},   {t0, 13, 3, false},
      {t0, 14, 3, false},      {t0, 21, 3, false},  {t0, 31, 5, true},
      {0xFFFFFF, 1, 5, false}, {wrap, 2, 5, false}, {wrap + 5, 3, 5, false}};
  EXPECT_EQ(ev, expected);
  ASSERT_EQ(reader->warnings().size(), 2u);
  EXPECT_NE(reader->warnings()[0].find("1 event(s) before the first TIME_HIGH"), std::string::npos);
  const std::size_t cut_at = header.size() + body.size() - 1;
  EXPECT_NE(
      reader->warnings()[1].find("ends inside a 16-bit word at byte " + std::to_string(cut_at)),
      std::string::npos)
      << reader->warnings()[1];
}

TEST(PropheseeEvt3Test, VectorRunningOffTheSensorIsAnError) {
  auto w = [](uint16_t type, uint16_t payload) {
    return Le16(static_cast<uint16_t>(type << 12 | payload));
  };
  const std::string header = "% evt 3.0\n% geometry 20x4\n";
  const auto path = TempFile("vect_off.raw", header + w(0x8, 1) + w(0x0, 1) + w(0x3, 10) +
                                                 w(0x4, 0x400));  // x = 10 + 10 = 20
  const std::string msg = FormatErrorOf([&] { ReadAllEvents(path); });
  EXPECT_NE(msg.find("vect_off.raw: word at byte " + std::to_string(header.size() + 6) +
                     ": event at (20, 1) lies outside the 20x4 sensor"),
            std::string::npos)
      << msg;
  const auto bad_y = TempFile("y_off.raw", header + w(0x8, 1) + w(0x0, 4) + w(0x2, 0));
  EXPECT_NE(FormatErrorOf([&] { ReadAllEvents(bad_y); }).find("event at (0, 4) lies outside"),
            std::string::npos);
  const auto contradiction =
      TempFile("contra.raw", "% evt 3.0\n% geometry 20x4\n% format EVT3;height=8;width=20\n");
  EXPECT_NE(FormatErrorOf([&] { OpenEvents(contradiction); }).find("an earlier line said 20x4"),
            std::string::npos);
}

// ---------------------------------------------------------------------------------------------
// DAT

TEST(PropheseeDatTest, NcarsSampleEqualsItsReferenceDecode) {
  const fs::path path = testing::RealData("atis_ncars_dat/NCARS_obj_004397_td.dat");
  EXPECT_EQ(DetectFormat(path), Format::kDat);
  Resolution res;
  const auto ev = ReadAllEvents(path, {}, &res);
  EXPECT_EQ(res, (Resolution{304, 240}));  // Event2D version 2 without a size: ATIS
  const auto ref = ReadStructuredNpy(
      testing::RealData("atis_ncars_dat/NCARS_obj_004397_td.reference_expelliarmus.npy"));
  ASSERT_EQ(ref.size(), ev.size());
  for (std::size_t i = 0; i < ev.size(); ++i) {
    ASSERT_EQ(ref[i].t, ev[i].t) << i;
    ASSERT_EQ(ref[i].x, ev[i].x) << i;
    ASSERT_EQ(ref[i].y, ev[i].y) << i;
    ASSERT_EQ(ref[i].p, ev[i].on ? 1 : 0) << i;
  }
  const Summary s = Summarize(ev);
  EXPECT_EQ(s.count, 4407u);
  EXPECT_EQ(s.on, 1671u);
  EXPECT_EQ(s.t_min, 0);
  EXPECT_EQ(s.t_max, 99937);
  EXPECT_EQ(s.x_min, 0);
  EXPECT_EQ(s.x_max, 53);
  EXPECT_EQ(s.y_min, 1);
  EXPECT_EQ(s.y_max, 60);
  EXPECT_TRUE(s.sorted);
}

TEST(PropheseeDatTest, TonicSampleMatchesItsReadme) {
  const fs::path path = testing::RealData("atis_ncars_dat/tonic_sample_ncars.dat");
  const auto ev = ReadAllEvents(path);
  const Summary s = Summarize(ev);
  EXPECT_EQ(s.count, 2009u);
  EXPECT_EQ(s.on, 1350u);
  EXPECT_EQ(s.t_min, 0);
  EXPECT_EQ(s.t_max, 99952);
  EXPECT_EQ(s.x_min, 0);
  EXPECT_EQ(s.x_max, 77);
  EXPECT_EQ(s.y_min, 0);
  EXPECT_EQ(s.y_max, 41);
  EXPECT_EQ(ReadInChunks(path, 100), ev);
  // The ATIS size is an inference; an explicit size wins.
  ReaderOptions o;
  o.resolution = Resolution{100, 100};
  Resolution res;
  EXPECT_EQ(ReadAllEvents(path, o, &res).size(), 2009u);
  EXPECT_EQ(res, (Resolution{100, 100}));
}

std::string DatRecord(uint32_t t, uint32_t x, uint32_t y, uint32_t p) {
  return Le32(t) + Le32(p << 28 | y << 14 | x);
}

TEST(PropheseeDatTest, HandMadeFiles) {
  const std::string header =
      "% Data file containing Event2D events.\n% Version 2\n% Width 640\n% Height 480\n";
  const std::string type_size("\x00\x08", 2);
  const auto good =
      TempFile("good.dat", header + type_size + DatRecord(10, 639, 479, 1) +
                               DatRecord(20, 0, 1, 0) + DatRecord(0xFFFFFFF0u, 5, 6, 1) +
                               DatRecord(3, 7, 8, 0) +  // the 32-bit time wrapped
                               std::string("\x01\x02\x03", 3));
  auto reader = OpenEvents(good);
  EXPECT_EQ(reader->format(), Format::kDat);
  EXPECT_EQ(reader->resolution(), (Resolution{640, 480}));
  std::vector<Event> ev;
  while (reader->Read(ev, 3) > 0) {
  }
  const std::vector<Event> expected{{10, 639, 479, true},
                                    {20, 0, 1, false},
                                    {0xFFFFFFF0LL, 5, 6, true},
                                    {(int64_t{1} << 32) + 3, 7, 8, false}};
  EXPECT_EQ(ev, expected);
  ASSERT_EQ(reader->warnings().size(), 2u);
  EXPECT_NE(reader->warnings()[1].find("good.dat: 1 gap(s) of more than 10 minutes"),
            std::string::npos)
      << reader->warnings()[1];
  EXPECT_NE(reader->warnings()[0].find("ends inside an event record at byte " +
                                       std::to_string(header.size() + 2 + 4 * 8)),
            std::string::npos)
      << reader->warnings()[0];

  const auto big =
      TempFile("size12.dat", header + std::string("\x00\x0C", 2) + DatRecord(1, 1, 1, 1));
  std::string msg = FormatErrorOf([&] { OpenEvents(big); });
  EXPECT_NE(msg.find("size12.dat: byte " + std::to_string(header.size() + 1) + ": event size 12"),
            std::string::npos)
      << msg;
  const auto trig = TempFile("trigger.dat", header + std::string("\x0E\x08", 2));
  EXPECT_NE(FormatErrorOf([&] { OpenEvents(trig); }).find("event type 14"), std::string::npos);
  const auto bad_width = TempFile("badw.dat", "% Width six\n% Height 4\n" + type_size);
  EXPECT_NE(FormatErrorOf([&] { OpenEvents(bad_width); }).find("bad header line '% Width six'"),
            std::string::npos);
  const auto half = TempFile("half.dat", "% Width 6\n" + type_size);
  EXPECT_NE(
      FormatErrorOf([&] { OpenEvents(half); }).find("gives the sensor width but not the height"),
      std::string::npos);
  const auto no_type = TempFile("notype.dat", header);
  EXPECT_NE(
      FormatErrorOf([&] { OpenEvents(no_type); }).find("before the event type and size bytes"),
      std::string::npos);
  const auto pol = TempFile("pol.dat", header + type_size + DatRecord(1, 1, 1, 3));
  msg = FormatErrorOf([&] { ReadAllEvents(pol); });
  EXPECT_NE(msg.find("record at byte " + std::to_string(header.size() + 2) + ": polarity 3"),
            std::string::npos)
      << msg;
  const auto off = TempFile("off.dat", header + type_size + DatRecord(1, 640, 0, 1));
  EXPECT_NE(
      FormatErrorOf([&] { ReadAllEvents(off); }).find("event at (640, 0) lies outside the 640x480"),
      std::string::npos);
  // A .dat without size lines and not Event2D version 2 needs the size.
  const auto unknown =
      TempFile("unknown.dat",
               "% Data file containing EventCD events\n% Version 3\n" + std::string("\x0C\x08", 2));
  EXPECT_NE(FormatErrorOf([&] { OpenEvents(unknown); }).find("--sensor"), std::string::npos);
}

}  // namespace
}  // namespace noctua::io
