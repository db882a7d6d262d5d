#include <gtest/gtest.h>

#include <fstream>

#include "core/io/event_reader.hpp"
#include "tests/testing/io_helpers.hpp"
#include "tests/testing/real_data.hpp"

namespace noctua::io {
namespace {

namespace fs = std::filesystem;
using testing::TempFile;

TEST(TextIoTest, SliderDepthCountsAndRanges) {
  Resolution res;
  const auto events =
      ReadAllEvents(testing::RealData("davis240c_ecd_slider_depth_chunk/events.txt"), {}, &res);
  EXPECT_EQ(res, kDavis240);
  ASSERT_EQ(events.size(), 50000u);
  std::size_t on = 0;
  int max_x = 0;
  int max_y = 0;
  for (const auto& e : events) {
    on += e.on ? 1 : 0;
    max_x = std::max<int>(max_x, e.x);
    max_y = std::max<int>(max_y, e.y);
  }
  EXPECT_EQ(on, 21147u);
  EXPECT_EQ(max_x, 239);
  EXPECT_EQ(max_y, 179);
  EXPECT_EQ(events.front().t, 3811);
  EXPECT_EQ(events.back().t, 174156);
  // "0.003820001 127 171 0" is 3820.001 us: the nearest microsecond is 3820.
  EXPECT_EQ(events[1].t, 3820);
  EXPECT_EQ(events[1].x, 127);
  EXPECT_EQ(events[1].y, 171);
  EXPECT_FALSE(events[1].on);
}

TEST(TextIoTest, LongDecimalsRoundToTheMicrosecond) {
  // From the rotation chunks: values Python re-printed with float noise.
  const auto path = TempFile("long.txt",
                             "13.595874999000001 1 2 1\n"
                             "0.6367649989999999 3 4 0\n"
                             "2.0971630009999997 5 6 1\n"
                             "2.0000005 7 8 1\n"
                             "2.0000004999 7 8 1\n"
                             "2 9 9 -1\n");
  const auto ev = ReadAllEvents(path);
  ASSERT_EQ(ev.size(), 6u);
  EXPECT_EQ(ev[0].t, 13595875);
  EXPECT_EQ(ev[1].t, 636765);
  EXPECT_EQ(ev[2].t, 2097163);
  EXPECT_EQ(ev[3].t, 2000001);
  EXPECT_EQ(ev[4].t, 2000000);
  EXPECT_EQ(ev[5].t, 2000000);
  EXPECT_FALSE(ev[5].on);
}

TEST(TextIoTest, RotationChunksEndsMatchTheirReadme) {
  struct Case {
    const char* seq;
    std::size_t count;
    int64_t first_us;
    int64_t last_us;
    std::size_t on;
  };
  for (const Case& c : {Case{"shapes_rotation", 20000, 2097134, 2195729, 8560},
                        Case{"dynamic_rotation", 30000, 19098314, 19119366, 12912},
                        Case{"boxes_rotation", 30000, 13582596, 13595875, 13540},
                        Case{"poster_rotation", 30000, 636764, 660949, 13243}}) {
    const auto ev = ReadAllEvents(
        testing::RealData(std::string("davis240c_ecd_rotation_chunks/") + c.seq + "/events.txt"));
    ASSERT_EQ(ev.size(), c.count) << c.seq;
    EXPECT_EQ(ev.front().t, c.first_us) << c.seq;
    EXPECT_EQ(ev.back().t, c.last_us) << c.seq;
    std::size_t on = 0;
    for (const auto& e : ev) on += e.on ? 1 : 0;
    EXPECT_EQ(on, c.on) << c.seq;
  }
}

TEST(TextIoTest, ChunkedReadsEqualOneRead) {
  const auto path = testing::RealData("davis240c_ecd_slider_depth_chunk/events.txt");
  const auto all = ReadAllEvents(path);
  auto reader = OpenEvents(path);
  std::vector<Event> chunked;
  std::size_t n = 0;
  while ((n = reader->Read(chunked, 777)) > 0) ASSERT_LE(n, 777u);
  EXPECT_EQ(chunked, all);
}

TEST(TextIoTest, WriteThenReadIsIdentical) {
  const auto all = ReadAllEvents(testing::RealData("davis240c_ecd_slider_depth_chunk/events.txt"));
  const fs::path out = fs::path(::testing::TempDir()) / "roundtrip.txt";
  fs::remove(out);
  auto writer = CreateEventWriter(out, Format::kText, kDavis240);
  writer->Write(all);
  EXPECT_FALSE(fs::exists(out)) << "the file must appear only on Close()";
  writer->Close();
  EXPECT_EQ(ReadAllEvents(out), all);
}

TEST(TextIoTest, WrittenFilesCarryTheirSensorSize) {
  // A 640x480 file written by noctua reads back without --sensor, and even with no event.
  const fs::path out = fs::path(::testing::TempDir()) / "vga.txt";
  const Resolution vga{640, 480};
  const std::vector<Event> events{{10, 639, 479, true}, {20, 0, 0, false}};
  auto writer = CreateEventWriter(out, Format::kText, vga);
  writer->Write(events);
  writer->Close();
  std::ifstream in(out);
  std::string first;
  std::getline(in, first);
  EXPECT_EQ(first, "# sensor 640x480");
  Resolution res;
  EXPECT_EQ(ReadAllEvents(out, {}, &res), events);
  EXPECT_EQ(res, vga);
  // A different size asked for is the usual conflict error.
  ReaderOptions other;
  other.resolution = kDavis240;
  EXPECT_THROW(OpenEvents(out, other), FormatError);
  const fs::path none = fs::path(::testing::TempDir()) / "none.txt";
  auto empty = CreateEventWriter(none, Format::kText, vga);
  empty->Close();
  EXPECT_TRUE(ReadAllEvents(none, {}, &res).empty());
  EXPECT_EQ(res, vga);
}

TEST(TextIoTest, AbandonedWriterKeepsTheOldFile) {
  const auto out = TempFile("keep.txt", "1.000000 1 1 1\n");
  {
    auto writer = CreateEventWriter(out, Format::kText, kDavis240);
    writer->Write(std::vector<Event>{{5, 2, 2, false}});
  }
  const auto ev = ReadAllEvents(out);
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].t, 1000000);
  for (const auto& entry : fs::directory_iterator(out.parent_path())) {
    EXPECT_EQ(entry.path().string().find("keep.txt.partial"), std::string::npos);
  }
}

TEST(TextIoTest, ErrorsNameFileAndLine) {
  const auto path = TempFile("bad.txt", "0.1 1 2 1\n0.2 1 x 1\n");
  auto reader = OpenEvents(path);
  std::vector<Event> out;
  try {
    reader->Read(out, 10);
    FAIL() << "expected a FormatError";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.txt:2: bad y"), std::string::npos) << e.what();
  }
}

TEST(TextIoTest, TimesBeyondInt64MicrosecondsAreAnError) {
  // 9.3e12 s is 9.3e18 us, beyond int64; the largest accepted second count is 9223372036853.
  const auto path = TempFile("huge.txt", "9300000000000 1 1 1\n");
  EXPECT_THROW(ReadAllEvents(path), FormatError);
  const auto ok = TempFile("big.txt", "9223372036853.999999 1 1 1\n");
  EXPECT_EQ(ReadAllEvents(ok).at(0).t, 9223372036853999999);
}

TEST(TextIoTest, OffSensorEventIsAnError) {
  const auto path = TempFile("off.txt", "0.1 240 2 1\n");
  EXPECT_THROW(ReadAllEvents(path), FormatError);
  ReaderOptions wide;
  wide.resolution = Resolution{346, 260};
  EXPECT_EQ(ReadAllEvents(path, wide).size(), 1u);
}

TEST(TextIoTest, CutLastLineTrailingCommentsAndDamagedBytes) {
  // A last line the file ends inside is a partial read with a warning, a whole one is kept.
  auto reader = OpenEvents(TempFile("cut.txt", "0.1 1 2 1 # a comment\n0.2 3 4 0#x\n0.3 5"));
  std::vector<Event> ev;
  while (reader->Read(ev, 10) > 0) {
  }
  EXPECT_EQ(ev, (std::vector<Event>{{100000, 1, 2, true}, {200000, 3, 4, false}}));
  ASSERT_EQ(reader->warnings().size(), 1u);
  EXPECT_NE(reader->warnings()[0].find(
                "cut.txt:3: the file ends inside this line ('0.3 5'), which is skipped"),
            std::string::npos)
      << reader->warnings()[0];
  EXPECT_EQ(ReadAllEvents(TempFile("whole.txt", "0.1 1 2 1\n0.3 5 6 0")).size(), 2u);
  // A cut line off the sensor is still an error, and so is a bad line that is not the last.
  EXPECT_THROW(ReadAllEvents(TempFile("off_end.txt", "0.1 1 2 1\n0.3 500 6 0")), FormatError);
  EXPECT_THROW(ReadAllEvents(TempFile("bad_mid.txt", "0.1 1 2 1\n0.3 5\n0.4 1 1 1\n")),
               FormatError);
  // Damaged bytes are quoted printably and the quote is bounded.
  try {
    ReadAllEvents(
        TempFile("junk.txt", "0.1 1 2 1\n0.2 \xff\xff 3 1" + std::string(200, 'z') + "\n"));
    FAIL();
  } catch (const FormatError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("junk.txt:2: bad x in '0.2 \\xFF\\xFF 3 1zzz"), std::string::npos) << what;
    EXPECT_NE(what.find("...' (expected 't x y p'"), std::string::npos) << what;
    EXPECT_LT(what.size(), 250u);
  }
}

TEST(TextIoTest, TimeRunningBackwardsOrJumpingIsReportedAndPassedOn) {
  const auto path = TempFile("order.txt",
                             "0.1 1 1 1\n0.3 1 1 1\n0.2 1 1 1\n0.4 1 1 1\n0.25 1 1 1\n"
                             "900.4 1 1 1\n2000 1 1 1\n");
  auto reader = OpenEvents(path);
  std::vector<Event> ev;
  while (reader->Read(ev, 2) > 0) {
  }
  ASSERT_EQ(ev.size(), 7u);  // nothing is dropped or reordered
  EXPECT_EQ(ev[2].t, 200000);
  ASSERT_EQ(reader->warnings().size(), 2u);
  EXPECT_NE(reader->warnings()[0].find(
                "order.txt: 2 event(s) earlier than an event before them (the first, event 3, "
                "at t = 200000 us after t = 300000 us): the stream is not in time order"),
            std::string::npos)
      << reader->warnings()[0];
  EXPECT_NE(reader->warnings()[1].find(
                "order.txt: 2 gap(s) of more than 10 minutes between consecutive events (the "
                "first before event 6, from t = 400000 to 900400000 us)"),
            std::string::npos)
      << reader->warnings()[1];
  // A stream in order, with gaps up to ten minutes, has no such warning.
  const auto fine = TempFile("fine.txt", "0.1 1 1 1\n0.1 2 1 1\n600.1 1 1 1\n");
  auto ok = OpenEvents(fine);
  while (ok->Read(ev, 10) > 0) {
  }
  EXPECT_TRUE(ok->warnings().empty());
}

TEST(TextIoTest, MissingAndUnknownFiles) {
  EXPECT_THROW(OpenEvents("/nonexistent/file.txt"), FormatError);
  // A path that cannot be looked up says why, rather than "no such file" (here a file stands
  // where a folder should; a folder without search permission gives "Permission denied").
  const auto plain = TempFile("plain.txt", "0.1 1 2 1\n");
  try {
    OpenEvents(plain / "events.txt");
    FAIL();
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("plain.txt/events.txt: cannot open: Not a directory"),
              std::string::npos)
        << e.what();
  }
  // A sensor size no camera has is refused before anything is allocated for it.
  ReaderOptions huge;
  huge.resolution = Resolution{60000, 60000};
  try {
    OpenEvents(plain, huge);
    FAIL();
  } catch (const FormatError& e) {
    EXPECT_NE(
        std::string(e.what()).find(
            "plain.txt: asked for a sensor of 60000x60000 pixels; expected at most 4096x4096"),
        std::string::npos)
        << e.what();
  }
  const auto junk = TempFile("junk.bin", std::string("\x01\x02\x03 hello", 9));
  try {
    OpenEvents(junk);
    FAIL();
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("unknown event-file format"), std::string::npos);
  }
}

}  // namespace
}  // namespace noctua::io
