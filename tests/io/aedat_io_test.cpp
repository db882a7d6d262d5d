// AEDAT 2.0 and 4.0 readers: the real recordings against their README.txt figures and the text
// conversions, hand-made files for the address layouts, time wrap-around, partial reads, and
// damaged files.

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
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
  EXPECT_EQ(reader->warnings().size(), 3u) << all;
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

}  // namespace
}  // namespace noctua::io
