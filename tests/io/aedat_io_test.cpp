// AEDAT 2.0 and 4.0 readers: the real recordings against their README.txt figures and the text
// conversions, hand-made files for the address layouts, time wrap-around, partial reads, and
// damaged files.

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <optional>
#include <stdexcept>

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

struct Summary {
  std::size_t count = 0;
  std::size_t on = 0;
  int min_x = 1 << 20, max_x = -1, min_y = 1 << 20, max_y = -1;
  bool sorted = true;
};

Summary Summarize(const std::vector<Event>& ev) {
  Summary s;
  s.count = ev.size();
  for (std::size_t i = 0; i < ev.size(); ++i) {
    const Event& e = ev[i];
    s.on += e.on ? 1u : 0u;
    s.min_x = std::min<int>(s.min_x, e.x);
    s.max_x = std::max<int>(s.max_x, e.x);
    s.min_y = std::min<int>(s.min_y, e.y);
    s.max_y = std::max<int>(s.max_y, e.y);
    if (i > 0 && e.t < ev[i - 1].t) s.sorted = false;
  }
  return s;
}

/// Reads the whole file with a reader, also returning its warnings.
std::vector<Event> ReadAll(const fs::path& path, std::vector<std::string>* warnings = nullptr,
                           const ReaderOptions& options = {}) {
  auto reader = OpenEvents(path, options);
  std::vector<Event> out;
  while (reader->Read(out, 1 << 16) > 0) {
  }
  if (warnings != nullptr) *warnings = reader->warnings();
  return out;
}

/// Reads with a cycle of odd chunk sizes, checking each call's bound.
std::vector<Event> ReadChunked(const fs::path& path) {
  auto reader = OpenEvents(path);
  std::vector<Event> out;
  const std::size_t sizes[] = {1, 7, 777, 4099, 3};
  for (std::size_t i = 0;; ++i) {
    const std::size_t want = sizes[i % 5];
    const std::size_t before = out.size();
    const std::size_t n = reader->Read(out, want);
    EXPECT_LE(n, want);
    EXPECT_EQ(out.size() - before, n);
    if (n == 0) break;
  }
  return out;
}

std::string Be32(uint32_t v) {
  return {static_cast<char>(v >> 24), static_cast<char>(v >> 16), static_cast<char>(v >> 8),
          static_cast<char>(v)};
}
std::string Le16(uint16_t v) { return {static_cast<char>(v), static_cast<char>(v >> 8)}; }
std::string Le32(uint32_t v) {
  return Le16(static_cast<uint16_t>(v)) + Le16(static_cast<uint16_t>(v >> 16));
}
std::string Le64(uint64_t v) {
  return Le32(static_cast<uint32_t>(v)) + Le32(static_cast<uint32_t>(v >> 32));
}

// ---------------------------------------------------------------------------------------------
// AEDAT 2.0

std::string Aedat2Header(const std::string& chip) {
  std::string h = "#!AER-DAT2.0\r\n# This is a raw AE data file - do not edit\r\n";
  if (!chip.empty()) h += "# AEChip: " + chip + "\r\n";
  return h + "#End of Preferences for this AEChip\r\n";
}
std::string Word(uint32_t address, uint32_t t) { return Be32(address) + Be32(t); }
uint32_t DavisDvs(uint32_t raw_x, uint32_t raw_y, bool on) {
  return raw_y << 22 | raw_x << 12 | (on ? 1u << 11 : 0u);
}
uint32_t DavisImu(uint32_t code, uint32_t value) {
  return 0x80000000u | code << 28 | (value & 0xFFFFu) << 12 | 0xC00u;
}

TEST(Aedat2Test, Davis240RecordingsMatchReadme) {
  struct Case {
    const char* file;
    std::size_t count, on;
    int64_t first_us, last_us;
  };
  for (const Case& c : {Case{"IMU_translBoxes", 162771, 82944, 294976755, 297049406},
                        Case{"IMU_rotDisk", 374296, 163098, 341678, 3508437}}) {
    const auto path =
        testing::RealData(std::string("davis240c_aedat2_imu_flow/") + c.file + ".aedat");
    EXPECT_EQ(DetectFormat(path), Format::kAedat2);
    Resolution res;
    const auto ev = ReadAllEvents(path, {}, &res);
    EXPECT_EQ(res, kDavis240) << c.file;
    const Summary s = Summarize(ev);
    ASSERT_EQ(s.count, c.count) << c.file;
    EXPECT_EQ(s.on, c.on) << c.file;
    EXPECT_EQ(s.count - s.on, c.count - c.on) << c.file;
    EXPECT_EQ(ev.front().t, c.first_us) << c.file;
    EXPECT_EQ(ev.back().t, c.last_us) << c.file;
    EXPECT_TRUE(s.sorted) << c.file;
    EXPECT_EQ(s.min_x, 0);
    EXPECT_EQ(s.max_x, 239);
    EXPECT_EQ(s.min_y, 0);
    EXPECT_EQ(s.max_y, 179);
  }
}

TEST(Aedat2Test, Davis240EqualsItsTextConversion) {
  for (const char* file : {"IMU_translBoxes", "IMU_rotDisk"}) {
    const std::string base = std::string("davis240c_aedat2_imu_flow/") + file;
    const auto aedat = ReadAllEvents(testing::RealData(base + ".aedat"));
    const auto text = ReadAllEvents(testing::RealData(base + ".events_rpg.txt"));
    ASSERT_EQ(aedat.size(), text.size()) << file;
    // The text holds t = (ts - first ts) / 1e6 s, upright coordinates, p 1 = ON.
    const int64_t t0 = aedat.front().t;
    std::size_t mismatches = 0;
    for (std::size_t i = 0; i < aedat.size(); ++i) {
      Event shifted = aedat[i];
      shifted.t -= t0;
      if (shifted != text[i] && ++mismatches <= 3) {
        ADD_FAILURE() << file << " event " << i << ": aedat (" << shifted.t << ", " << shifted.x
                      << ", " << shifted.y << ", " << shifted.on << ") text (" << text[i].t << ", "
                      << text[i].x << ", " << text[i].y << ", " << text[i].on << ")";
      }
    }
    EXPECT_EQ(mismatches, 0u) << file;
  }
}

TEST(Aedat2Test, ImuWordsAreCountedAndTheCutSampleIsReported) {
  // README: translBoxes holds 33,837 IMU words, its last sample cut (gz missing: 6 of 7 words);
  // rotDisk holds 51,688 words = 7,384 whole samples.
  std::vector<std::string> warnings;
  const auto ev =
      ReadAll(testing::RealData("davis240c_aedat2_imu_flow/IMU_translBoxes.aedat"), &warnings);
  EXPECT_EQ(ev.size(), 162771u);
  std::string all;
  for (const auto& w : warnings) all += w + "\n";
  EXPECT_HAS(all, "skipped 33,837 IMU words, 0 APS words and 0 special");
  EXPECT_HAS(all, "incomplete IMU sample");
  EXPECT_HAS(all, "after 6 words");

  ReadAll(testing::RealData("davis240c_aedat2_imu_flow/IMU_rotDisk.aedat"), &warnings);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_HAS(warnings[0], "skipped 51,688 IMU words");
}

TEST(Aedat2Test, ChunkedReadsEqualOneRead) {
  const auto path = testing::RealData("davis240c_aedat2_imu_flow/IMU_translBoxes.aedat");
  EXPECT_EQ(ReadChunked(path), ReadAllEvents(path));
  const auto dvs = testing::RealData("dvs128_walking_people_aedat2/alex_walking_again.aedat");
  EXPECT_EQ(ReadChunked(dvs), ReadAllEvents(dvs));
}

TEST(Aedat2Test, Dvs128RecordingsMatchReadme) {
  struct Case {
    const char* file;
    std::size_t count, on;
    int64_t first_us, last_us;
  };
  for (const Case& c : {Case{"neal_walking", 70304, 34031, 135707767, 144951371},
                        Case{"alex_walking_for_10secs", 125028, 55976, 262847757, 270891631},
                        Case{"alex_walking_again", 19182, 7102, 41306606, 48193156}}) {
    Resolution res;
    const auto ev = ReadAllEvents(
        testing::RealData(std::string("dvs128_walking_people_aedat2/") + c.file + ".aedat"), {},
        &res);
    EXPECT_EQ(res, (Resolution{128, 128}));
    const Summary s = Summarize(ev);
    ASSERT_EQ(s.count, c.count) << c.file;
    EXPECT_EQ(s.on, c.on) << c.file;
    EXPECT_EQ(ev.front().t, c.first_us) << c.file;
    EXPECT_EQ(ev.back().t, c.last_us) << c.file;
    EXPECT_TRUE(s.sorted) << c.file;
    EXPECT_EQ(s.min_x, 0);
    EXPECT_EQ(s.max_x, 127);
    EXPECT_EQ(s.min_y, 0);
    EXPECT_EQ(s.max_y, 127);
  }
}

TEST(Aedat2Test, Dvs128FirstWordsDecodedFromTheRawBytes) {
  const auto path = testing::RealData("dvs128_walking_people_aedat2/neal_walking.aedat");
  const std::string bytes = Slurp(path);
  const std::size_t data = bytes.find("#End of Preferences for this AEChip\r\n") + 37;
  const auto ev = ReadAllEvents(path);
  for (std::size_t i = 0; i < 5; ++i) {
    const auto* p = reinterpret_cast<const unsigned char*>(bytes.data() + data + 8 * i);
    const uint32_t a = uint32_t{p[0]} << 24 | uint32_t{p[1]} << 16 | uint32_t{p[2]} << 8 | p[3];
    const uint32_t t = uint32_t{p[4]} << 24 | uint32_t{p[5]} << 16 | uint32_t{p[6]} << 8 | p[7];
    EXPECT_EQ(ev[i].t, t);
    EXPECT_EQ(uint32_t{ev[i].x}, 127 - ((a >> 1) & 127));
    EXPECT_EQ(uint32_t{ev[i].y}, 127 - ((a >> 8) & 127));
    EXPECT_EQ(ev[i].on, (a & 1) == 0) << "raw polarity 0 is ON";
  }
}

TEST(Aedat2Test, HandMadeDavisWordsWrapAndPartialWord) {
  std::string body;
  body += Word(DavisDvs(0, 0, true), 100);
  for (uint32_t code = 0; code < 7; ++code) body += Word(DavisImu(code, 1000 + code), 150);
  body += Word(DavisDvs(239, 179, false), 200);
  body += Word(0x80000000u | DavisDvs(3, 4, false), 210);  // APS readout word
  body += Word(0x400u, 220);                               // external input event
  body += Word(DavisDvs(10, 20, true), 0xFFFFFF00u);
  body += Word(DavisDvs(11, 21, false), 0x10u);  // after the 32-bit wrap
  for (uint32_t code = 0; code < 3; ++code) body += Word(DavisImu(code, 5), 0x20u);
  body += std::string("\x01\x02\x03\x04\x05", 5);  // a partial last word
  const auto path =
      TempFile("hand.aedat", Aedat2Header("eu.seebetter.ini.chips.davis.DAVIS240C") + body);

  auto reader = OpenEvents(path);
  EXPECT_EQ(reader->format(), Format::kAedat2);
  std::vector<Event> ev;
  while (reader->Read(ev, 1) == 1) {
  }
  ASSERT_EQ(ev.size(), 4u);
  EXPECT_EQ(ev[0], (Event{100, 239, 179, true}));
  EXPECT_EQ(ev[1], (Event{200, 0, 0, false}));
  EXPECT_EQ(ev[2], (Event{0xFFFFFF00LL, 229, 159, true}));
  EXPECT_EQ(ev[3], (Event{(int64_t{1} << 32) + 0x10, 228, 158, false}));
  std::string all;
  for (const auto& w : reader->warnings()) all += w + "\n";
  EXPECT_EQ(reader->warnings().size(), 4u) << all;
  // The hand-made wrap jumps from t = 200 us to 2^32 - 256 us: a gap no sensor has.
  EXPECT_HAS(all,
             "hand.aedat: 1 gap(s) of more than 10 minutes between consecutive events (the first "
             "before event 3, from t = 200 to 4294967040 us): damaged timestamps?");
  EXPECT_HAS(all, "5 bytes of a partial 8-byte word");
  EXPECT_HAS(all, "1 incomplete IMU sample(s)");
  EXPECT_HAS(all, "after 3 words");
  EXPECT_HAS(all, "skipped 10 IMU words, 1 APS words and 1 special/external events");
}

TEST(Aedat2Test, HeaderLinesEndAtBinaryData) {
  // No "End of Preferences" line and a first data word whose first byte is '#' (raw y 140).
  const std::string header = "#!AER-DAT2.0\r\n# AEChip: eu.seebetter.ini.chips.davis.DAVIS240B\r\n";
  const uint32_t a = DavisDvs(5, 140, true);
  ASSERT_EQ(a >> 24, static_cast<uint32_t>('#'));
  const auto ev = ReadAllEvents(TempFile("hash.aedat", header + Word(a, 7) + Word(a, 9)));
  ASSERT_EQ(ev.size(), 2u);
  EXPECT_EQ(ev[0], (Event{7, 234, 39, true}));
}

TEST(Aedat2Test, AFileCutInsideOrRightAfterItsHeader) {
  // Cut inside the chip line: an error that says so, not a wrong chip name.
  const std::string header = Aedat2Header("eu.seebetter.ini.chips.davis.DAVIS240C");
  const std::size_t chip_line = header.find("# AEChip");
  ASSERT_NE(chip_line, std::string::npos);
  const auto cut = TempFile("cut.aedat", header.substr(0, chip_line + 20));
  EXPECT_HAS(FormatErrorOf([&] { OpenEvents(cut); }),
             "cut.aedat: the file ends inside its header, in the line at byte " +
                 std::to_string(chip_line) + " ('# AEChip: eu.seebett'): truncated?");
  // A whole header and nothing after it: no events, and a warning.
  std::vector<std::string> warnings;
  const auto ev = ReadAll(TempFile("bare.aedat", header), &warnings);
  EXPECT_TRUE(ev.empty());
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_HAS(warnings[0], "bare.aedat: the file ends after its header: no event data");
}

TEST(Aedat2Test, Dvs128SpecialEventsAreSkipped) {
  const std::string body = Word(0x8000u | 5u << 8 | 6u << 1, 1) + Word(5u << 8 | 6u << 1 | 1u, 2);
  std::vector<std::string> warnings;
  const auto ev = ReadAll(
      TempFile("special.aedat", Aedat2Header("ch.unizh.ini.jaer.chip.retina.DVS128") + body),
      &warnings);
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0], (Event{2, 121, 122, false}));
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_HAS(warnings[0], "1 special/external events");
}

TEST(Aedat2Test, UnknownChipNeedsASize) {
  const std::string body = Word(DavisDvs(0, 0, true), 1);
  const auto davis346 =
      TempFile("d346.aedat", Aedat2Header("eu.seebetter.ini.chips.davis.Davis346B") + body);
  EXPECT_HAS(FormatErrorOf([&] { OpenEvents(davis346); }),
             "unsupported AEChip 'eu.seebetter.ini.chips.davis.Davis346B'");
  ReaderOptions sized;
  sized.resolution = Resolution{346, 260};
  Resolution res;
  const auto ev = ReadAllEvents(davis346, sized, &res);
  EXPECT_EQ(res, (Resolution{346, 260}));
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0], (Event{1, 345, 259, true}));

  const auto other =
      TempFile("other.aedat", Aedat2Header("ch.unizh.ini.jaer.chip.cochlea.CochleaAMS1c") + body);
  EXPECT_HAS(FormatErrorOf([&] { OpenEvents(other, sized); }), "CochleaAMS1c");
  const auto none = TempFile("nochip.aedat", Aedat2Header("") + body);
  EXPECT_HAS(FormatErrorOf([&] { OpenEvents(none); }), "no '# AEChip:' line");
}

TEST(Aedat2Test, DamagedFiles) {
  const std::string chip = "eu.seebetter.ini.chips.davis.DAVIS240C";
  // Bad magic or version.
  const auto v3 = TempFile("v3.aedat", "#!AER-DAT3.1\r\n" + Word(0, 0));
  EXPECT_HAS(FormatErrorOf([&] { OpenEvents(v3); }), "AEDAT version");
  ReaderOptions forced;
  forced.format = Format::kAedat2;
  const auto junk = TempFile("junk.aedat", "hello world\n");
  EXPECT_HAS(FormatErrorOf([&] { OpenEvents(junk, forced); }), "bad magic");
  EXPECT_HAS(FormatErrorOf([&] { OpenEvents(v3, forced); }),
             "unsupported version line '#!AER-DAT3.1'");
  // A raw x beyond the 240-pixel array.
  const auto off = TempFile("off.aedat", Aedat2Header(chip) + Word(DavisDvs(1, 1, true), 1) +
                                             Word(DavisDvs(300, 2, true), 2));
  const std::string msg = FormatErrorOf([&] { ReadAllEvents(off); });
  EXPECT_HAS(msg, "off.aedat");
  EXPECT_HAS(msg, "outside the 240x180 sensor");
  EXPECT_HAS(msg, "(300, 2)");
  // The chip fixes the size: asking for another is an error.
  ReaderOptions wrong;
  wrong.resolution = Resolution{346, 260};
  EXPECT_HAS(FormatErrorOf([&] { OpenEvents(off, wrong); }), "the file says the sensor is 240x180");
  // A header alone is an empty stream, not an error.
  EXPECT_TRUE(ReadAllEvents(TempFile("empty.aedat", Aedat2Header(chip))).empty());
}

// ---------------------------------------------------------------------------------------------
// AEDAT 4.0

TEST(Aedat4Test, RecordingsMatchReadme) {
  struct Case {
    const char* file;
    Resolution res;
    std::size_t count, on;
    int64_t first_us, last_us;
  };
  for (const Case& c : {Case{"davis346_emlb_demo_aedat4/demo-01.aedat4",
                             {346, 260},
                             319512,
                             166736,
                             1643243628737093,
                             1643243629248083},
                        Case{"davis346_aestream_multistream_aedat4/davis.aedat4",
                             {346, 260},
                             117667,
                             72363,
                             1633953690975950,
                             1633953691105949},
                        Case{"dvxplorer_person_aedat4/sample.aedat4",
                             {320, 240},
                             111954,
                             55023,
                             1605537493718345,
                             1605537494308262}}) {
    const auto path = testing::RealData(c.file);
    EXPECT_EQ(DetectFormat(path), Format::kAedat4);
    std::vector<std::string> warnings;
    auto reader = OpenEvents(path);
    EXPECT_EQ(reader->resolution(), c.res) << c.file;
    const auto ev = ReadAll(path, &warnings);
    EXPECT_TRUE(warnings.empty()) << c.file << ": " << (warnings.empty() ? "" : warnings[0]);
    const Summary s = Summarize(ev);
    ASSERT_EQ(s.count, c.count) << c.file;
    EXPECT_EQ(s.on, c.on) << c.file;
    EXPECT_EQ(ev.front().t, c.first_us) << c.file;
    EXPECT_EQ(ev.back().t, c.last_us) << c.file;
    EXPECT_TRUE(s.sorted) << c.file;
    EXPECT_EQ(s.min_x, 0) << c.file;
    EXPECT_EQ(s.max_x, c.res.width - 1) << c.file;
    EXPECT_EQ(s.min_y, 0) << c.file;
    EXPECT_EQ(s.max_y, c.res.height - 1) << c.file;
  }
}

TEST(Aedat4Test, ChunkedReadsEqualOneRead) {
  const auto path = testing::RealData("davis346_aestream_multistream_aedat4/davis.aedat4");
  EXPECT_EQ(ReadChunked(path), ReadAllEvents(path));
}

/// A dv infoNode with an events stream 0 (size w x h) and an IMU stream 2.
std::string InfoXml(int w, int h, const char* events_type = "EVTS") {
  return "<dv version=\"2.0\">\n<node name=\"outInfo\" path=\"/outInfo/\">\n"
         "  <node name=\"0\" path=\"/outInfo/0/\">\n"
         "    <attr key=\"typeIdentifier\" type=\"string\">" +
         std::string(events_type) +
         "</attr>\n"
         "    <node name=\"info\" path=\"/outInfo/0/info/\">\n"
         "      <attr key=\"sizeX\" type=\"int\">" +
         std::to_string(w) + "</attr>\n      <attr key=\"sizeY\" type=\"int\">" +
         std::to_string(h) +
         "</attr>\n    </node>\n  </node>\n"
         "  <node name=\"2\" path=\"/outInfo/2/\">\n"
         "    <attr key=\"typeIdentifier\" type=\"string\">IMUS</attr>\n  </node>\n"
         "</node>\n</dv>\n";
}

/// The IOHeader flatbuffer: root table at 24, vtable at 8, fields compression, dataTablePosition
/// and the infoNode string.
std::string IoHeader(int32_t compression, int64_t table_pos, const std::string& xml) {
  std::string b = Le32(24) + "IOHE";
  b += Le16(10) + Le16(20) + Le16(4) + Le16(8) + Le16(16) + std::string(6, '\0');
  b += Le32(16) + Le32(static_cast<uint32_t>(compression)) +
       Le64(static_cast<uint64_t>(table_pos)) + Le32(4);
  b += Le32(static_cast<uint32_t>(xml.size())) + xml + '\0';
  while (b.size() % 4 != 0) b += '\0';
  return b;
}

struct Raw4 {
  int64_t t;
  int16_t x, y;
  bool on;
};

/// A size-prefixed EventPacket flatbuffer: root table at 16, vtable at 8, the vector at 28.
std::string EventPacket(const std::vector<Raw4>& events) {
  std::string b = Le32(16) + "EVTS" + Le16(6) + Le16(8) + Le16(4) + std::string(2, '\0');
  b += Le32(8) + Le32(8) + std::string(4, '\0') + Le32(static_cast<uint32_t>(events.size()));
  for (const Raw4& e : events) {
    b += Le64(static_cast<uint64_t>(e.t)) + Le16(static_cast<uint16_t>(e.x)) +
         Le16(static_cast<uint16_t>(e.y)) + (e.on ? '\1' : '\0') + std::string(3, '\0');
  }
  return Le32(static_cast<uint32_t>(b.size())) + b;
}

/// A Zstd frame of one stored (raw) block, written by hand from RFC 8878.
std::string ZstdStored(const std::string& data) {
  const auto n = static_cast<uint32_t>(data.size());
  const uint32_t block = n << 3 | 1u;  // raw block, last
  return Le32(0xFD2FB528u) + '\xA0' + Le32(n) +
         std::string{static_cast<char>(block), static_cast<char>(block >> 8),
                     static_cast<char>(block >> 16)} +
         data;
}

std::string Packet(int32_t stream, const std::string& payload) {
  return Le32(static_cast<uint32_t>(stream)) + Le32(static_cast<uint32_t>(payload.size())) +
         payload;
}

/// A whole file: magic, IOHeader, packets, then a data table placeholder the header points to.
std::string Aedat4File(int32_t compression, const std::string& xml, const std::string& packets,
                       bool with_table = true) {
  std::string head = IoHeader(compression, 0, xml);
  const uint64_t table = 14 + 4 + head.size() + packets.size();
  head = IoHeader(compression, with_table ? static_cast<int64_t>(table) : -1, xml);
  return "#!AER-DAT4.0\r\n" + Le32(static_cast<uint32_t>(head.size())) + head + packets +
         (with_table ? std::string("TABLE-NOT-PACKETS") : std::string());
}

const std::vector<Raw4> kFirst = {{10, 0, 0, true}, {11, 345, 259, false}};
const std::vector<Raw4> kSecond = {{20, 5, 6, true}};

void ExpectHandMadeEvents(const std::vector<Event>& ev) {
  ASSERT_EQ(ev.size(), 3u);
  EXPECT_EQ(ev[0], (Event{10, 0, 0, true}));
  EXPECT_EQ(ev[1], (Event{11, 345, 259, false}));
  EXPECT_EQ(ev[2], (Event{20, 5, 6, true}));
}

TEST(Aedat4Test, HandMadeStoredAndZstdFiles) {
  // Stored: the IMU packet's payload is not a flatbuffer, so reading it would fail.
  const std::string stored = Packet(0, EventPacket(kFirst)) + Packet(2, "not an IMU packet") +
                             Packet(0, EventPacket({})) + Packet(0, EventPacket(kSecond));
  Resolution res;
  ExpectHandMadeEvents(
      ReadAllEvents(TempFile("stored.aedat4", Aedat4File(0, InfoXml(346, 260), stored)), {}, &res));
  EXPECT_EQ(res, (Resolution{346, 260}));
  // Zstd (and ZSTD_HIGH): the other stream's payload is garbage that must not be decompressed.
  const std::string zstd = Packet(0, ZstdStored(EventPacket(kFirst))) + Packet(2, "garbage") +
                           Packet(0, ZstdStored(EventPacket(kSecond)));
  for (int32_t c : {3, 4}) {
    std::vector<std::string> warnings;
    ExpectHandMadeEvents(
        ReadAll(TempFile("zstd.aedat4", Aedat4File(c, InfoXml(346, 260), zstd)), &warnings));
    EXPECT_TRUE(warnings.empty());
  }
  // No data table (-1): read to the end of the file.
  ExpectHandMadeEvents(
      ReadAllEvents(TempFile("notable.aedat4", Aedat4File(0, InfoXml(346, 260), stored, false))));
}

TEST(Aedat4Test, TruncatedRecordingKeepsTheWholePackets) {
  const auto path = testing::RealData("davis346_aestream_multistream_aedat4/davis.aedat4");
  const std::string bytes = Slurp(path);
  const auto all = ReadAllEvents(path);
  const auto cut = TempFile("cut.aedat4", bytes.substr(0, 600000));
  std::vector<std::string> warnings;
  const auto part = ReadAll(cut, &warnings);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_HAS(warnings[0], "truncated file");
  EXPECT_HAS(warnings[0], "at byte 600000");
  ASSERT_GT(part.size(), 0u);
  ASSERT_LT(part.size(), all.size());
  EXPECT_TRUE(std::equal(part.begin(), part.end(), all.begin()));
  // Walk the packet headers to the end of the last packet that the cut leaves whole: a file cut
  // exactly there reads the same events with no warning, and one cut 3 bytes later (inside the
  // next packet header) reads them too, with a warning.
  const auto le32 = [&](std::size_t pos) {
    const auto* p = reinterpret_cast<const unsigned char*>(bytes.data() + pos);
    return std::size_t{p[0]} | std::size_t{p[1]} << 8 | std::size_t{p[2]} << 16 |
           std::size_t{p[3]} << 24;
  };
  std::size_t at = 18 + le32(14);
  while (at + 8 + le32(at + 4) <= 600000) at += 8 + le32(at + 4);
  ASSERT_LT(at, 600000u);
  ASSERT_GT(at + 8 + le32(at + 4), 600000u);
  const auto whole = ReadAll(TempFile("whole.aedat4", bytes.substr(0, at)), &warnings);
  EXPECT_TRUE(warnings.empty());
  EXPECT_EQ(whole, part);
  const auto head_cut = ReadAll(TempFile("headcut.aedat4", bytes.substr(0, at + 3)), &warnings);
  EXPECT_EQ(head_cut, part);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_HAS(warnings[0], "packet header at byte " + std::to_string(at));
}

TEST(Aedat4Test, DamagedFiles) {
  const std::string good = Aedat4File(0, InfoXml(346, 260), Packet(0, EventPacket(kFirst)));
  // Bad magic.
  std::string bad = good;
  bad[11] = '1';  // "#!AER-DAT4.1"
  ReaderOptions forced;
  forced.format = Format::kAedat4;
  EXPECT_HAS(FormatErrorOf([&] { OpenEvents(TempFile("magic.aedat4", bad), forced); }),
             "bad magic");
  // Truncated header: the file ends inside the IOHeader.
  EXPECT_HAS(FormatErrorOf([&] { OpenEvents(TempFile("head.aedat4", good.substr(0, 60))); }),
             "truncated header");
  EXPECT_HAS(FormatErrorOf([&] { OpenEvents(TempFile("head2.aedat4", good.substr(0, 16))); }),
             "truncated header");
  // A corrupt IOHeader root offset.
  bad = good;
  bad.replace(18, 4, Le32(0x7FFFFFF0u));
  std::string msg = FormatErrorOf([&] { OpenEvents(TempFile("root.aedat4", bad)); });
  EXPECT_HAS(msg, "IOHeader");
  EXPECT_HAS(msg, "corrupt flatbuffer");
  // A corrupt infoNode string length.
  bad = good;
  bad.replace(18 + 44, 4, Le32(1u << 30));
  EXPECT_HAS(FormatErrorOf([&] { OpenEvents(TempFile("xml.aedat4", bad)); }), "runs past the end");
  // A corrupt event-vector offset inside a packet.
  // The packet's "EVTS" identifier follows its stream id, size, size prefix and root offset.
  const std::size_t packet_at = good.rfind("EVTS") - 16;
  bad = good;
  bad.replace(packet_at + 8 + 4 + 20, 4, Le32(0x00FFFFF0u));
  msg = FormatErrorOf([&] { ReadAllEvents(TempFile("vec.aedat4", bad)); });
  EXPECT_HAS(msg, "packet at byte " + std::to_string(packet_at));
  EXPECT_HAS(msg, "corrupt flatbuffer");
  // A corrupt vtable offset.
  bad = good;
  bad.replace(packet_at + 8 + 4 + 16, 4, Le32(0x80000000u));
  EXPECT_HAS(FormatErrorOf([&] { ReadAllEvents(TempFile("vt.aedat4", bad)); }), "vtable");
  // A packet size beyond the file, in a file whose data table is present.
  bad = good;
  bad.replace(packet_at + 4, 4, Le32(0x7FFF0000u));
  msg = FormatErrorOf([&] { ReadAllEvents(TempFile("size.aedat4", bad)); });
  EXPECT_HAS(msg, "packet at byte " + std::to_string(packet_at));
  EXPECT_HAS(msg, "corrupt packet size");
  // An event off the sensor the XML declares.
  const std::string off = Aedat4File(0, InfoXml(240, 180), Packet(0, EventPacket(kFirst)));
  EXPECT_HAS(FormatErrorOf([&] { ReadAllEvents(TempFile("off.aedat4", off)); }),
             "outside the 240x180 sensor");
  // No events stream at all.
  const std::string none = Aedat4File(0, InfoXml(346, 260, "FRME"), "");
  msg = FormatErrorOf([&] { OpenEvents(TempFile("none.aedat4", none)); });
  EXPECT_HAS(msg, "no stream with typeIdentifier EVTS");
  EXPECT_HAS(msg, "0 FRME, 2 IMUS");
  // A compression code that does not exist.
  EXPECT_HAS(FormatErrorOf([&] {
               OpenEvents(TempFile("comp.aedat4", Aedat4File(9, InfoXml(346, 260), "")));
             }),
             "unknown compression 9");
  // The size the file carries wins over a different request.
  ReaderOptions wrong;
  wrong.resolution = Resolution{240, 180};
  EXPECT_HAS(FormatErrorOf([&] { OpenEvents(TempFile("res.aedat4", good), wrong); }),
             "the file says the sensor is 346x260");
}

TEST(Aedat4Test, DamagedCompressedPackets) {
  // A real LZ4 packet with its frame magic broken.
  const auto path = testing::RealData("davis346_aestream_multistream_aedat4/davis.aedat4");
  std::string bytes = Slurp(path);
  const std::size_t events_packet = 3226;  // the first packet of stream 0 (README layout)
  ASSERT_EQ(bytes.substr(events_packet, 4), Le32(0));
  bytes[events_packet + 8] = 'X';
  std::string msg = FormatErrorOf([&] { ReadAllEvents(TempFile("lz4.aedat4", bytes)); });
  EXPECT_HAS(msg, "packet at byte 3226");
  EXPECT_HAS(msg, "LZ4 decompression failed");
  // A Zstd frame cut short inside a packet.
  const std::string frame = ZstdStored(EventPacket(kFirst));
  const std::string cut =
      Aedat4File(3, InfoXml(346, 260), Packet(0, frame.substr(0, frame.size() - 10)));
  msg = FormatErrorOf([&] { ReadAllEvents(TempFile("zcut.aedat4", cut)); });
  EXPECT_HAS(msg, "Zstd decompression failed");
  // A decompressed packet whose size prefix claims more bytes than it holds.
  std::string packet = EventPacket(kFirst);
  packet.replace(0, 4, Le32(4096));
  msg = FormatErrorOf([&] {
    ReadAllEvents(
        TempFile("prefix.aedat4", Aedat4File(3, InfoXml(346, 260), Packet(0, ZstdStored(packet)))));
  });
  EXPECT_HAS(msg, "size prefix 4096");
}

/// Fuzz iterations; raise with NOCTUA_FUZZ_ITERATIONS for soak runs.
int FuzzIterations(int default_count) {
  const char* env = std::getenv("NOCTUA_FUZZ_ITERATIONS");
  return env != nullptr ? std::max(1, std::atoi(env)) : default_count;
}

TEST(Aedat4Test, SeededFuzzGivesEventsOrFormatErrors) {
  // Random byte changes and cuts of hand-made (stored, Zstd) and real (LZ4) files: every read
  // must end in events or a FormatError; under ASan, any read outside a buffer fails the test.
  const std::string stored = Aedat4File(
      0, InfoXml(346, 260),
      Packet(0, EventPacket(kFirst)) + Packet(2, "imu") + Packet(0, EventPacket(kSecond)));
  const std::string zstd = Aedat4File(
      3, InfoXml(346, 260),
      Packet(0, ZstdStored(EventPacket(kFirst))) + Packet(0, ZstdStored(EventPacket(kSecond))));
  const std::string real =
      Slurp(testing::RealData("davis346_aestream_multistream_aedat4/davis.aedat4"))
          .substr(0, 90000);
  Rng rng(20240611, "aedat4-fuzz");
  const int iterations = FuzzIterations(300);
  int errors = 0;
  for (int i = 0; i < iterations; ++i) {
    const std::string& base = i % 3 == 0 ? stored : (i % 3 == 1 ? zstd : real);
    std::string bytes = base;
    const uint64_t edits = 1 + rng.Below(4);
    for (uint64_t k = 0; k < edits; ++k) {
      // Half the edits hit the headers and flatbuffer offsets, where damage matters most.
      const uint64_t span =
          rng.Bernoulli(0.5) ? std::min<uint64_t>(bytes.size(), 400) : bytes.size();
      bytes[rng.Below(span)] = static_cast<char>(rng.Below(256));
    }
    if (rng.Bernoulli(0.2)) bytes.resize(rng.Below(bytes.size()));
    const auto path = TempFile("fuzz.aedat4", bytes);
    try {
      ReaderOptions options;
      options.format = Format::kAedat4;
      ReadAll(path, nullptr, options);
    } catch (const FormatError&) {
      ++errors;
    } catch (const std::exception& e) {
      ADD_FAILURE() << "iteration " << i << ": not a FormatError: " << e.what();
    }
  }
  EXPECT_GT(errors, 0);
  EXPECT_LT(errors, iterations) << "some damaged files still read (damage in event data)";
}

// ---------------------------------------------------------------------------------------------
// AEDAT 4.0 writer

/// n time-sorted events on res from a seeded Rng: steps of 0..2 us (so equal times occur), both
/// polarities, the first two events on the opposite corners of the sensor.
std::vector<Event> RandomSortedEvents(std::size_t n, Resolution res, uint64_t seed) {
  Rng rng(seed, "aedat4-writer");
  std::vector<Event> ev(n);
  int64_t t = 1'700'000'000'000'000;  // a Unix time in microseconds, as DV records
  for (Event& e : ev) {
    t += static_cast<int64_t>(rng.Below(3));
    e.t = t;
    e.x = static_cast<uint16_t>(rng.Below(static_cast<uint64_t>(res.width)));
    e.y = static_cast<uint16_t>(rng.Below(static_cast<uint64_t>(res.height)));
    e.on = rng.Bernoulli(0.5);
  }
  if (n > 0) {
    ev[0].x = static_cast<uint16_t>(res.width - 1);
    ev[0].y = static_cast<uint16_t>(res.height - 1);
  }
  if (n > 1) ev[1].x = ev[1].y = 0;
  return ev;
}

/// A path in the test folder with no file under it.
fs::path FreshPath(std::string_view name) {
  const fs::path path = TempFile(name, "");
  fs::remove(path);
  return path;
}

/// Writes ev with the AEDAT 4 writer in pieces of 1, 1000 and 3001 events.
void WriteAedat4(const fs::path& path, const std::vector<Event>& ev, Resolution res) {
  auto writer = CreateEventWriter(path, Format::kAedat4, res);
  const std::size_t pieces[] = {1, 1000, 3001};
  for (std::size_t at = 0, i = 0; at < ev.size(); ++i) {
    const std::size_t n = std::min(pieces[i % 3], ev.size() - at);
    writer->Write(EventSpan(ev).subspan(at, n));
    at += n;
  }
  writer->Close();
}

uint16_t Get16(const std::string& b, std::size_t at) {
  return static_cast<uint16_t>(static_cast<unsigned char>(b.at(at)) |
                               static_cast<unsigned char>(b.at(at + 1)) << 8);
}
uint32_t Get32(const std::string& b, std::size_t at) {
  return Get16(b, at) | static_cast<uint32_t>(Get16(b, at + 2)) << 16;
}
uint64_t Get64(const std::string& b, std::size_t at) {
  return Get32(b, at) | static_cast<uint64_t>(Get32(b, at + 4)) << 32;
}

/// Decodes one LZ4 frame by hand, from the LZ4 frame and block format descriptions: the magic
/// 0x184D2204, FLG (version 01, flags: block checksum 0x10, content size 0x08, content checksum
/// 0x04, dictionary id 0x01), BD, the optional fields, a header checksum byte, then blocks
/// (uint32 size, high bit = stored) up to a zero end mark. A compressed block is a run of
/// sequences: token (literal length << 4 | match length - 4, 15 = more bytes follow), the
/// literals, a 2-byte back offset and the match. *frame_bytes gets the frame's length.
std::string Lz4FrameDecode(const std::string& in, std::size_t* frame_bytes) {
  const auto byte = [&](std::size_t at) { return static_cast<unsigned char>(in.at(at)); };
  if (Get32(in, 0) != 0x184D2204u) throw std::runtime_error("no LZ4 frame magic");
  const unsigned flg = byte(4);
  if (flg >> 6 != 1) throw std::runtime_error("LZ4 frame version is not 01");
  std::size_t p = 6;  // after FLG and BD
  std::optional<uint64_t> content;
  if ((flg & 0x08) != 0) {
    content = Get64(in, p);
    p += 8;
  }
  if ((flg & 0x01) != 0) p += 4;
  p += 1;  // header checksum
  std::string out;
  while (true) {
    const uint32_t block = Get32(in, p);
    p += 4;
    if (block == 0) break;
    const std::size_t n = block & 0x7FFFFFFFu;
    if (p + n > in.size()) throw std::runtime_error("LZ4 block runs past the frame");
    if ((block & 0x80000000u) != 0) {
      out.append(in, p, n);
    } else {
      std::size_t q = p;
      const std::size_t end = p + n;
      while (q < end) {
        const unsigned token = byte(q++);
        std::size_t literals = token >> 4;
        if (literals == 15) {
          unsigned more = 255;
          while (more == 255) literals += (more = byte(q++));
        }
        if (q + literals > end) throw std::runtime_error("LZ4 literals run past the block");
        out.append(in, q, literals);
        q += literals;
        if (q == end) break;  // the last sequence has literals only
        const std::size_t offset = Get16(in, q);
        q += 2;
        if (offset == 0 || offset > out.size()) throw std::runtime_error("bad LZ4 offset");
        std::size_t match = token & 15u;
        if (match == 15) {
          unsigned more = 255;
          while (more == 255) match += (more = byte(q++));
        }
        match += 4;
        for (std::size_t k = 0; k < match; ++k) out.push_back(out[out.size() - offset]);
      }
    }
    p += n;
    if ((flg & 0x10) != 0) p += 4;
  }
  if ((flg & 0x04) != 0) p += 4;
  if (content && *content != out.size()) throw std::runtime_error("LZ4 content size differs");
  *frame_bytes = p;
  return out;
}

/// The position of field id in the flatbuffer table at table (0 when absent): the table starts
/// with an int32 back offset to its vtable {uint16 vtable bytes, uint16 table bytes, uint16
/// offset of each field id from the table start}.
std::size_t FieldAt(const std::string& b, std::size_t table, int id) {
  const std::size_t vtable =
      table - static_cast<std::size_t>(static_cast<int32_t>(Get32(b, table)));
  const std::size_t slot = 4 + 2 * static_cast<std::size_t>(id);
  if (slot >= Get16(b, vtable)) return 0;
  const uint16_t off = Get16(b, vtable + slot);
  return off == 0 ? 0 : table + off;
}

/// Where the uoffset stored at at points (uoffsets count from their own position).
std::size_t Follow(const std::string& b, std::size_t at) { return at + Get32(b, at); }

/// The IOHeader's dataTablePosition (field 1 of the root table whose uoffset is at byte 18).
std::size_t DataTablePosition(const std::string& b) {
  return Get64(b, FieldAt(b, Follow(b, 18), 1));
}

TEST(Aedat4WriterTest, RoundTripsThroughTheReader) {
  for (const Resolution res : {kDavis240, Resolution{346, 260}}) {
    for (const std::size_t n : {0u, 1u, 4095u, 4096u, 4097u, 100'003u}) {
      SCOPED_TRACE(res.ToString() + ", " + std::to_string(n) + " events");
      const auto ev = RandomSortedEvents(n, res, 1000 + n);
      const fs::path path = FreshPath("roundtrip.aedat4");
      WriteAedat4(path, ev, res);
      EXPECT_EQ(DetectFormat(path), Format::kAedat4);
      std::vector<std::string> warnings;
      Resolution read_res;
      EXPECT_EQ(ReadAllEvents(path, {}, &read_res), ev);
      EXPECT_EQ(read_res, res);
      EXPECT_EQ(ReadAll(path, &warnings).size(), n);
      EXPECT_TRUE(warnings.empty()) << warnings.front();
      if (n == 4097) {
        EXPECT_EQ(ReadChunked(path), ev);
      }
      // The packets: ceil(n / 4096) of them, every one of stream 0, up to the data table.
      const std::string b = Slurp(path);
      const std::size_t header = Get32(b, 14);
      const std::size_t table_at = DataTablePosition(b);
      std::size_t packets = 0;
      for (std::size_t at = 18 + header; at < table_at; at += 8 + Get32(b, at + 4)) {
        EXPECT_EQ(Get32(b, at), 0u);
        ++packets;
      }
      EXPECT_EQ(packets, (n + 4095) / 4096);
      if (n == 100'003) {
        const Summary s = Summarize(ev);
        EXPECT_EQ(s.min_x, 0);
        EXPECT_EQ(s.max_x, res.width - 1);
        EXPECT_EQ(s.min_y, 0);
        EXPECT_EQ(s.max_y, res.height - 1);
        EXPECT_GT(s.on, n / 3);
        EXPECT_LT(s.on, 2 * n / 3);
      }
    }
  }
}

TEST(Aedat4WriterTest, ByteLayoutDecodedByHand) {
  // Decodes the header, every packet and the data table without the project's reader or liblz4.
  const Resolution res{346, 260};
  const auto ev = RandomSortedEvents(5000, res, 7);
  const fs::path path = FreshPath("layout.aedat4");
  WriteAedat4(path, ev, res);
  const std::string b = Slurp(path);
  ASSERT_EQ(b.substr(0, 14), "#!AER-DAT4.0\r\n");
  // IOHeader: a size-prefixed flatbuffer at byte 14; alignments count from its size prefix.
  const std::string h = b.substr(14, 4 + Get32(b, 14));
  EXPECT_EQ(h.size() % 8, 0u) << "a flatbuffer is padded to its largest alignment (int64)";
  EXPECT_EQ(h.substr(8, 4), "IOHE");
  const std::size_t root = Follow(h, 4);
  const std::size_t compression = FieldAt(h, root, 0);
  const std::size_t table_field = FieldAt(h, root, 1);
  const std::size_t info_field = FieldAt(h, root, 2);
  ASSERT_NE(compression, 0u);
  ASSERT_NE(table_field, 0u);
  ASSERT_NE(info_field, 0u);
  EXPECT_EQ(Get32(h, compression), 1u) << "LZ4";
  EXPECT_EQ(table_field % 8, 0u);
  const uint64_t table_at = Get64(h, table_field);
  const std::size_t info = Follow(h, info_field);
  const std::string xml = h.substr(info + 4, Get32(h, info));
  EXPECT_EQ(h.at(info + 4 + xml.size()), '\0') << "flatbuffer strings end with a zero";
  EXPECT_HAS(xml, "<node name=\"outInfo\"");
  EXPECT_HAS(xml, "<node name=\"0\"");
  EXPECT_HAS(xml, "<attr key=\"typeIdentifier\" type=\"string\">EVTS</attr>");
  EXPECT_HAS(xml, "<attr key=\"originalOutputName\" type=\"string\">events</attr>");
  EXPECT_HAS(xml, "<attr key=\"compression\" type=\"string\">LZ4</attr>");
  EXPECT_HAS(xml, "<attr key=\"sizeX\" type=\"int\">346</attr>");
  EXPECT_HAS(xml, "<attr key=\"sizeY\" type=\"int\">260</attr>");
  EXPECT_HAS(xml, "<attr key=\"source\" type=\"string\">");

  // Packets: [int32 stream id, int32 size, LZ4 frame of a size-prefixed EventPacket].
  struct Seen {
    uint64_t payload_at, size, count;
    int64_t t_first, t_last;
  };
  std::vector<Seen> seen;
  std::size_t next_event = 0;
  std::size_t at = 18 + Get32(b, 14);
  while (at < table_at) {
    SCOPED_TRACE("packet at byte " + std::to_string(at));
    EXPECT_EQ(Get32(b, at), 0u) << "stream id";
    const std::size_t size = Get32(b, at + 4);
    const std::string payload = b.substr(at + 8, size);
    ASSERT_EQ(Get32(payload, 0), 0x184D2204u) << "LZ4 frame magic";
    std::size_t frame_bytes = 0;
    const std::string d = Lz4FrameDecode(payload, &frame_bytes);
    EXPECT_EQ(frame_bytes, size) << "one frame fills the packet";
    EXPECT_EQ(Get32(d, 0), d.size() - 4) << "size prefix";
    EXPECT_EQ(d.size() % 8, 0u);
    EXPECT_EQ(d.substr(8, 4), "EVTS");
    const std::size_t elements_field = FieldAt(d, Follow(d, 4), 0);
    ASSERT_NE(elements_field, 0u);
    const std::size_t vec = Follow(d, elements_field);
    const std::size_t count = Get32(d, vec);
    EXPECT_EQ((vec + 4) % 8, 0u) << "Event structs hold an int64: 8-byte aligned";
    ASSERT_LE(vec + 4 + 16 * count, d.size());
    ASSERT_LE(next_event + count, ev.size());
    EXPECT_EQ(count, std::min<std::size_t>(4096, ev.size() - next_event));
    for (std::size_t i = 0; i < count; ++i) {
      const std::size_t e = vec + 4 + 16 * i;
      const Event& want = ev[next_event + i];
      ASSERT_EQ(static_cast<int64_t>(Get64(d, e)), want.t) << i;
      ASSERT_EQ(static_cast<int16_t>(Get16(d, e + 8)), want.x) << i;
      ASSERT_EQ(static_cast<int16_t>(Get16(d, e + 10)), want.y) << i;
      ASSERT_EQ(d.substr(e + 12, 4), std::string(want.on ? "\1" : "\0", 1) + std::string(3, '\0'))
          << i;
    }
    seen.push_back({at + 8, size, count, ev[next_event].t, ev[next_event + count - 1].t});
    next_event += count;
    at += 8 + size;
  }
  EXPECT_EQ(at, table_at) << "the packets end exactly at the data table";
  EXPECT_EQ(next_event, ev.size());
  ASSERT_EQ(seen.size(), 2u);  // 4096 + 904

  // FileDataTable: an LZ4 frame of a size-prefixed "FTAB" flatbuffer, the last thing in the file.
  const std::string payload = b.substr(table_at);
  std::size_t frame_bytes = 0;
  const std::string d = Lz4FrameDecode(payload, &frame_bytes);
  EXPECT_EQ(frame_bytes, payload.size());
  EXPECT_EQ(Get32(d, 0), d.size() - 4);
  EXPECT_EQ(d.substr(8, 4), "FTAB");
  const std::size_t rows_field = FieldAt(d, Follow(d, 4), 0);
  ASSERT_NE(rows_field, 0u);
  const std::size_t rows = Follow(d, rows_field);
  ASSERT_EQ(Get32(d, rows), seen.size());
  for (std::size_t i = 0; i < seen.size(); ++i) {
    SCOPED_TRACE("row " + std::to_string(i));
    const std::size_t row = Follow(d, rows + 4 + 4 * i);
    for (int id : {0, 2, 3, 4}) EXPECT_EQ(FieldAt(d, row, id) % 8, 0u) << "int64 field " << id;
    EXPECT_EQ(Get64(d, FieldAt(d, row, 0)), seen[i].payload_at) << "ByteOffset";
    const std::size_t info_at = FieldAt(d, row, 1);
    EXPECT_EQ(Get32(d, info_at), 0u) << "PacketInfo.StreamID";
    EXPECT_EQ(Get32(d, info_at + 4), seen[i].size) << "PacketInfo.Size";
    EXPECT_EQ(Get64(d, FieldAt(d, row, 2)), seen[i].count) << "NumElements";
    EXPECT_EQ(static_cast<int64_t>(Get64(d, FieldAt(d, row, 3))), seen[i].t_first);
    EXPECT_EQ(static_cast<int64_t>(Get64(d, FieldAt(d, row, 4))), seen[i].t_last);
  }
}

TEST(Aedat4WriterTest, TheDataTableBoundsTheEventsAndACutFileKeepsWholePackets) {
  const auto ev = RandomSortedEvents(10'000, kDavis240, 11);  // packets of 4096, 4096, 1808
  const fs::path path = FreshPath("table.aedat4");
  WriteAedat4(path, ev, kDavis240);
  const std::string b = Slurp(path);
  const std::size_t table_at = DataTablePosition(b);
  ASSERT_LT(table_at, b.size());
  std::vector<std::string> warnings;
  // The reader stops at dataTablePosition: garbage in place of the table is never read.
  std::string garbage = b;
  for (std::size_t i = table_at; i < garbage.size(); ++i) garbage[i] = '\x5A';
  EXPECT_EQ(ReadAll(TempFile("garbage.aedat4", garbage), &warnings), ev);
  EXPECT_TRUE(warnings.empty());
  // A file cut at the table (the table lost, its position = the file size) is still whole.
  EXPECT_EQ(ReadAll(TempFile("notable.aedat4", b.substr(0, table_at)), &warnings), ev);
  EXPECT_TRUE(warnings.empty());
  // Cut inside the last packet: the two whole packets are read, with a warning.
  const std::string cut = b.substr(0, table_at - 100);
  const auto part = ReadAll(TempFile("cut.aedat4", cut), &warnings);
  EXPECT_EQ(part, std::vector<Event>(ev.begin(), ev.begin() + 8192));
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_HAS(warnings[0], "truncated file");
  EXPECT_HAS(warnings[0], "at byte " + std::to_string(cut.size()));
  // Cut inside the first packet: nothing whole is left.
  const std::size_t first = 18 + Get32(b, 14);
  EXPECT_TRUE(ReadAll(TempFile("cut1.aedat4", b.substr(0, first + 100)), &warnings).empty());
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_HAS(warnings[0], "packet at byte " + std::to_string(first));
}

TEST(Aedat4WriterTest, UnsortedOrOffSensorEventsThrowAndLeaveNoFile) {
  const fs::path path = FreshPath("unsorted.aedat4");
  {
    auto writer = CreateEventWriter(path, Format::kAedat4, kDavis240);
    writer->Write(std::vector<Event>{{100, 1, 1, true}, {100, 2, 2, false}, {300, 3, 3, true}});
    try {
      writer->Write(std::vector<Event>{{300, 4, 4, true}, {299, 5, 5, true}});
      FAIL() << "expected an Error for unsorted events";
    } catch (const Error& e) {
      EXPECT_HAS(e.what(), path.string());
      EXPECT_HAS(e.what(), "events must be time-sorted: event 4 at t = 299 us follows t = 300 us");
    }
    try {
      writer->Write(std::vector<Event>{{400, 240, 0, true}});
      FAIL() << "expected an Error for an event off the sensor";
    } catch (const Error& e) {
      EXPECT_HAS(e.what(), path.string());
      EXPECT_HAS(e.what(), "event 4 at (240, 0) lies outside the 240x180 sensor");
    }
  }  // destroyed without Close()
  EXPECT_FALSE(fs::exists(path));
  // int16 coordinates cap the sensor size.
  try {
    CreateEventWriter(path, Format::kAedat4, Resolution{40000, 10});
    FAIL() << "expected an Error for a sensor wider than int16";
  } catch (const Error& e) {
    EXPECT_HAS(e.what(), "40000x10");
  }
}

TEST(Aedat4WriterTest, TheFileAppearsOnlyOnCloseAndAnAbandonedWriterKeepsTheOldOne) {
  const auto ev = RandomSortedEvents(5000, kDavis240, 3);
  const fs::path path = FreshPath("atomic.aedat4");
  {
    auto writer = CreateEventWriter(path, Format::kAedat4, kDavis240);
    writer->Write(ev);
    EXPECT_FALSE(fs::exists(path)) << "the file must appear only on Close()";
    writer->Close();
    EXPECT_TRUE(fs::exists(path));
    EXPECT_THROW(writer->Write(ev), Error);
  }
  const std::string before = Slurp(path);
  {
    auto writer = CreateEventWriter(path, Format::kAedat4, Resolution{346, 260});
    writer->Write(RandomSortedEvents(9000, Resolution{346, 260}, 4));
  }  // destroyed without Close()
  EXPECT_EQ(Slurp(path), before);
  EXPECT_EQ(ReadAllEvents(path), ev);
  for (const auto& entry : fs::directory_iterator(path.parent_path())) {
    EXPECT_EQ(entry.path().string().find("atomic.aedat4.partial"), std::string::npos)
        << entry.path();
  }
}

}  // namespace
}  // namespace noctua::io
