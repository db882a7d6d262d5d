// HDF5 readers (DSEC and MVSEC layouts) and the DSEC-layout writer: the real DAVIS240C events
// repackaged in both layouts against the text original, round trips, and damaged files.

#include <gtest/gtest.h>
#include <hdf5.h>

#include <fstream>

#include "core/io/event_reader.hpp"
#include "core/random.hpp"
#include "tests/testing/io_helpers.hpp"
#include "tests/testing/real_data.hpp"

namespace noctua::io {
namespace {

namespace fs = std::filesystem;
using testing::FormatErrorOf;
using testing::ReadInChunks;

constexpr const char* kText = "davis240c_ecd_slider_depth_chunk/events.txt";
constexpr const char* kDsec = "derived_hdf5_from_real_davis240c/slider_depth_chunk_dsec_layout.h5";
constexpr const char* kMvsec =
    "derived_hdf5_from_real_davis240c/slider_depth_chunk_mvsec_layout.h5";

fs::path Temp(const std::string& name) { return fs::path(::testing::TempDir()) / ("hdf5_" + name); }

/// A file made with the HDF5 C API, for hand-made inputs and for reading datasets back.
class H5File {
 public:
  explicit H5File(const fs::path& path, bool create)
      : id_(create ? H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT)
                   : H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT)) {
    EXPECT_GE(id_, 0) << path;
  }
  ~H5File() {
    if (id_ >= 0) H5Fclose(id_);
  }
  H5File(const H5File&) = delete;
  H5File& operator=(const H5File&) = delete;

  /// Writes a dataset of the given dims (intermediate groups are created).
  template <typename T>
  void Write(const char* name, hid_t file_type, hid_t mem_type, const std::vector<T>& data,
             std::vector<hsize_t> dims = {}) {
    if (dims.empty()) dims = {data.size()};
    const hid_t lcpl = H5Pcreate(H5P_LINK_CREATE);
    H5Pset_create_intermediate_group(lcpl, 1);
    const hid_t space = H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr);
    const hid_t ds = H5Dcreate2(id_, name, file_type, space, lcpl, H5P_DEFAULT, H5P_DEFAULT);
    ASSERT_GE(ds, 0) << name;
    EXPECT_GE(H5Dwrite(ds, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data()), 0);
    H5Dclose(ds);
    H5Sclose(space);
    H5Pclose(lcpl);
  }

  void WriteAttribute(const char* name, int64_t value) {
    const hid_t space = H5Screate(H5S_SCALAR);
    const hid_t attr = H5Acreate2(id_, name, H5T_STD_I64LE, space, H5P_DEFAULT, H5P_DEFAULT);
    EXPECT_GE(H5Awrite(attr, H5T_NATIVE_INT64, &value), 0);
    H5Aclose(attr);
    H5Sclose(space);
  }

  /// Reads a whole dataset as uint64 (any integer type converts).
  std::vector<uint64_t> ReadU64(const char* name) const {
    const hid_t ds = H5Dopen2(id_, name, H5P_DEFAULT);
    EXPECT_GE(ds, 0) << name;
    if (ds < 0) return {};
    const hid_t space = H5Dget_space(ds);
    std::vector<uint64_t> out(static_cast<std::size_t>(H5Sget_simple_extent_npoints(space)));
    if (!out.empty()) {
      EXPECT_GE(H5Dread(ds, H5T_NATIVE_UINT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()), 0);
    }
    H5Sclose(space);
    H5Dclose(ds);
    return out;
  }

  /// The HDF5 type class and size of a dataset's elements.
  std::pair<H5T_class_t, std::size_t> TypeOf(const char* name) const {
    const hid_t ds = H5Dopen2(id_, name, H5P_DEFAULT);
    const hid_t type = H5Dget_type(ds);
    const std::pair<H5T_class_t, std::size_t> out{H5Tget_class(type), H5Tget_size(type)};
    H5Tclose(type);
    H5Dclose(ds);
    return out;
  }

 private:
  hid_t id_;
};

/// ms_to_idx as DSEC defines it: for k = 0 .. floor(t_last / 1000), the first index with
/// t - t_first >= 1000 k.
std::vector<uint64_t> MsToIdx(const std::vector<Event>& ev) {
  std::vector<uint64_t> out;
  if (ev.empty()) return out;
  const int64_t t0 = ev.front().t;
  const int64_t last_ms = (ev.back().t - t0) / 1000;
  std::size_t i = 0;
  for (int64_t k = 0; k <= last_ms; ++k) {
    while (i < ev.size() && ev[i].t - t0 < 1000 * k) ++i;
    out.push_back(i);
  }
  return out;
}

const std::vector<Event>& TextEvents() {
  static const std::vector<Event> events = ReadAllEvents(testing::RealData(kText));
  return events;
}

TEST(Hdf5IoTest, BothLayoutsGiveTheTextEvents) {
  const auto& text = TextEvents();
  ASSERT_EQ(text.size(), 50000u);

  const fs::path dsec = testing::RealData(kDsec);
  EXPECT_EQ(DetectFormat(dsec), Format::kHdf5Dsec);
  Resolution res;
  EXPECT_EQ(ReadAllEvents(dsec, {}, &res), text);
  EXPECT_EQ(res, kDavis240);  // from the root attributes width and height

  const fs::path mvsec = testing::RealData(kMvsec);
  EXPECT_EQ(DetectFormat(mvsec), Format::kHdf5Mvsec);
  auto reader = OpenEvents(mvsec);
  EXPECT_EQ(reader->format(), Format::kHdf5Mvsec);
  EXPECT_EQ(reader->resolution(), (Resolution{346, 260}));  // the file carries no size
  EXPECT_EQ(ReadAllEvents(mvsec), text);
  ReaderOptions davis240;
  davis240.resolution = kDavis240;
  EXPECT_EQ(ReadAllEvents(mvsec, davis240, &res), text);
  EXPECT_EQ(res, kDavis240);

  // A forced "hdf5" format still reads the layout the file has.
  ReaderOptions forced;
  forced.format = Format::kHdf5Dsec;
  EXPECT_EQ(OpenEvents(mvsec, forced)->format(), Format::kHdf5Mvsec);
  // The DSEC file says 240x180: another size is an error.
  ReaderOptions other;
  other.resolution = Resolution{346, 260};
  EXPECT_NE(
      FormatErrorOf([&] { OpenEvents(dsec, other); }).find("the file says the sensor is 240x180"),
      std::string::npos);
}

TEST(Hdf5IoTest, DsecFileMsToIdxFollowsTheDefinition) {
  const H5File file(testing::RealData(kDsec), false);
  const auto ms_to_idx = file.ReadU64("/ms_to_idx");
  EXPECT_EQ(ms_to_idx.size(), 171u);  // t spans 3811 .. 174156 us: milliseconds 0 .. 170
  EXPECT_EQ(ms_to_idx, MsToIdx(TextEvents()));
  EXPECT_EQ(file.ReadU64("/t_offset"), std::vector<uint64_t>{3811});
}

TEST(Hdf5IoTest, ChunkedReadsEqualOneRead) {
  for (const char* rel : {kDsec, kMvsec}) {
    const fs::path path = testing::RealData(rel);
    for (std::size_t chunk : {777u, 65537u}) {
      EXPECT_EQ(ReadInChunks(path, chunk), TextEvents()) << rel << " " << chunk;
    }
  }
}

TEST(Hdf5IoTest, WriteThenReadIsIdentical) {
  const auto& all = TextEvents();
  const fs::path out = Temp("roundtrip.h5");
  fs::remove(out);
  auto writer = CreateEventWriter(out, Format::kHdf5Dsec, kDavis240);
  writer->Write(all);
  EXPECT_FALSE(fs::exists(out)) << "the file must appear only on Close()";
  writer->Close();
  Resolution res;
  EXPECT_EQ(ReadAllEvents(out, {}, &res), all);
  EXPECT_EQ(res, kDavis240);
  EXPECT_EQ(ReadInChunks(out, 1000), all);

  // The same DSEC datasets as the reference file, with the types the layout prescribes.
  const H5File written(out, false);
  const H5File reference(testing::RealData(kDsec), false);
  for (const char* name :
       {"/events/t", "/events/x", "/events/y", "/events/p", "/ms_to_idx", "/t_offset"}) {
    EXPECT_EQ(written.ReadU64(name), reference.ReadU64(name)) << name;
  }
  EXPECT_EQ(written.TypeOf("/events/t"), std::make_pair(H5T_INTEGER, std::size_t{8}));
  EXPECT_EQ(written.TypeOf("/events/x"), std::make_pair(H5T_INTEGER, std::size_t{2}));
  EXPECT_EQ(written.TypeOf("/events/y"), std::make_pair(H5T_INTEGER, std::size_t{2}));
  EXPECT_EQ(written.TypeOf("/events/p"), std::make_pair(H5T_INTEGER, std::size_t{1}));
  EXPECT_EQ(written.TypeOf("/ms_to_idx"), std::make_pair(H5T_INTEGER, std::size_t{8}));
}

TEST(Hdf5IoTest, ManySmallWritesGiveTheSameFile) {
  const auto& all = TextEvents();
  const fs::path out = Temp("small_writes.h5");
  auto writer = CreateEventWriter(out, Format::kHdf5Dsec, kDavis240);
  Rng rng(20240611, "hdf5-small-writes");
  std::size_t calls = 0;
  for (std::size_t i = 0; i < all.size();) {
    const std::size_t n = std::min<std::size_t>(all.size() - i, rng.Below(97));  // 0 .. 96
    writer->Write(EventSpan(all).subspan(i, n));
    i += n;
    ++calls;
  }
  writer->Close();
  EXPECT_GT(calls, 900u);
  EXPECT_EQ(ReadAllEvents(out), all);
  const H5File file(out, false);
  EXPECT_EQ(file.ReadU64("/ms_to_idx"), MsToIdx(all));
  EXPECT_EQ(file.ReadU64("/t_offset"), std::vector<uint64_t>{3811});
}

TEST(Hdf5IoTest, HandMadeMsToIdxAndLargeTimes) {
  // Relative times 0, 0, 999, 1000, 5001 us: ms 0 starts at event 0, ms 1 at event 3 (t = 1000),
  // ms 2 .. 5 at event 4 (the first at or after 2000, 3000, 4000 and 5000 us).
  const int64_t t0 = 5'000'000'000'123;
  const std::vector<Event> ev{{t0, 1279, 719, true},
                              {t0, 0, 0, false},
                              {t0 + 999, 5, 6, true},
                              {t0 + 1000, 7, 8, false},
                              {t0 + 5001, 9, 10, true}};
  const fs::path out = Temp("hand.h5");
  auto writer = CreateEventWriter(out, Format::kHdf5Dsec, Resolution{1280, 720});
  writer->Write(EventSpan(ev).first(1));
  writer->Write(EventSpan(ev).subspan(1));
  writer->Close();
  Resolution res;
  EXPECT_EQ(ReadAllEvents(out, {}, &res), ev);
  EXPECT_EQ(res, (Resolution{1280, 720}));
  const H5File file(out, false);
  EXPECT_EQ(file.ReadU64("/ms_to_idx"), (std::vector<uint64_t>{0, 3, 4, 4, 4, 4}));
  EXPECT_EQ(file.ReadU64("/t_offset"), std::vector<uint64_t>{static_cast<uint64_t>(t0)});
  EXPECT_EQ(file.ReadU64("/events/t"), (std::vector<uint64_t>{0, 0, 999, 1000, 5001}));
  EXPECT_EQ(file.ReadU64("/events/p"), (std::vector<uint64_t>{1, 0, 1, 0, 1}));
}

TEST(Hdf5IoTest, EmptyWriterWritesAnEmptyStream) {
  const fs::path out = Temp("empty.h5");
  auto writer = CreateEventWriter(out, Format::kHdf5Dsec, kDavis240);
  writer->Close();
  EXPECT_TRUE(ReadAllEvents(out).empty());
  const H5File file(out, false);
  EXPECT_TRUE(file.ReadU64("/ms_to_idx").empty());
  EXPECT_EQ(file.ReadU64("/t_offset"), std::vector<uint64_t>{0});
}

TEST(Hdf5IoTest, UnsortedEventsAndAbandonedWriterKeepTheOldFile) {
  const fs::path out = Temp("keep.h5");
  {
    auto writer = CreateEventWriter(out, Format::kHdf5Dsec, kDavis240);
    writer->Write(std::vector<Event>{{100, 1, 1, true}});
    writer->Close();
  }
  {
    auto writer = CreateEventWriter(out, Format::kHdf5Dsec, kDavis240);
    writer->Write(std::vector<Event>{{200, 2, 2, false}, {300, 3, 3, true}});
    try {
      writer->Write(std::vector<Event>{{299, 4, 4, true}});
      FAIL() << "expected an Error for unsorted events";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("events must be time-sorted: event 2 at t = 299 us "
                                           "follows t = 300 us"),
                std::string::npos)
          << e.what();
    }
  }  // destroyed without Close()
  EXPECT_EQ(ReadAllEvents(out), (std::vector<Event>{{100, 1, 1, true}}));
  for (const auto& entry : fs::directory_iterator(out.parent_path())) {
    EXPECT_EQ(entry.path().string().find("keep.h5.partial"), std::string::npos) << entry.path();
  }
}

TEST(Hdf5IoTest, DamagedInputsGiveFormatErrors) {
  // An HDF5 file without events.
  const fs::path other = Temp("not_events.h5");
  {
    H5File f(other, true);
    f.Write("/images/frame", H5T_STD_U8LE, H5T_NATIVE_UINT8, std::vector<uint8_t>(16, 0));
  }
  std::string msg = FormatErrorOf([&] { OpenEvents(other); });
  EXPECT_NE(msg.find("not_events.h5: an HDF5 file without event datasets (expected /events/t, "
                     "/events/x, /events/y and /events/p (DSEC layout) or /davis/left/events "
                     "(MVSEC layout); found /images)"),
            std::string::npos)
      << msg;

  // DSEC datasets of unequal length.
  const fs::path unequal = Temp("unequal.h5");
  {
    H5File f(unequal, true);
    f.Write("/events/t", H5T_STD_I64LE, H5T_NATIVE_INT64, std::vector<int64_t>{1, 2, 3});
    f.Write("/events/x", H5T_STD_U16LE, H5T_NATIVE_UINT16, std::vector<uint16_t>{1, 2, 3});
    f.Write("/events/y", H5T_STD_U16LE, H5T_NATIVE_UINT16, std::vector<uint16_t>{1, 2, 3});
    f.Write("/events/p", H5T_STD_U8LE, H5T_NATIVE_UINT8, std::vector<uint8_t>{1, 0});
  }
  msg = FormatErrorOf([&] { OpenEvents(unequal); });
  EXPECT_NE(msg.find("unequal.h5: datasets of unequal length: /events/t has 3 elements but "
                     "/events/p has 2"),
            std::string::npos)
      << msg;

  // DSEC with a bad polarity, an off-sensor pixel, float times, a width without a height.
  const auto dsec = [](const fs::path& path, std::vector<int64_t> t, std::vector<uint16_t> x,
                       std::vector<uint8_t> p) {
    H5File f(path, true);
    f.Write("/events/t", H5T_STD_I64LE, H5T_NATIVE_INT64, t);
    f.Write("/events/x", H5T_STD_U16LE, H5T_NATIVE_UINT16, x);
    f.Write("/events/y", H5T_STD_U16LE, H5T_NATIVE_UINT16, std::vector<uint16_t>(x.size(), 0));
    f.Write("/events/p", H5T_STD_U8LE, H5T_NATIVE_UINT8, p);
    f.WriteAttribute("width", 10);
    f.WriteAttribute("height", 10);
  };
  const fs::path bad_p = Temp("bad_p.h5");
  dsec(bad_p, {1, 2}, {1, 2}, {1, 7});
  msg = FormatErrorOf([&] { ReadAllEvents(bad_p); });
  EXPECT_NE(msg.find("bad_p.h5: event 1: polarity 7 in /events/p"), std::string::npos) << msg;
  const fs::path off = Temp("off.h5");
  dsec(off, {1, 2}, {9, 10}, {1, 0});
  msg = FormatErrorOf([&] { ReadAllEvents(off); });
  EXPECT_NE(msg.find("off.h5: event 1: event at (10, 0) lies outside the 10x10 sensor"),
            std::string::npos)
      << msg;
  const fs::path float_times = Temp("float_times.h5");
  {
    H5File f(float_times, true);
    f.Write("/events/t", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, std::vector<double>{1.0});
    f.Write("/events/x", H5T_STD_U16LE, H5T_NATIVE_UINT16, std::vector<uint16_t>{1});
    f.Write("/events/y", H5T_STD_U16LE, H5T_NATIVE_UINT16, std::vector<uint16_t>{1});
    f.Write("/events/p", H5T_STD_U8LE, H5T_NATIVE_UINT8, std::vector<uint8_t>{1});
  }
  msg = FormatErrorOf([&] { OpenEvents(float_times); });
  EXPECT_NE(msg.find("float_times.h5: dataset /events/t is not of an integer type"),
            std::string::npos)
      << msg;
  const fs::path width_only = Temp("width_only.h5");
  {
    H5File f(width_only, true);
    f.Write("/events/t", H5T_STD_I64LE, H5T_NATIVE_INT64, std::vector<int64_t>{1});
    f.Write("/events/x", H5T_STD_U16LE, H5T_NATIVE_UINT16, std::vector<uint16_t>{1});
    f.Write("/events/y", H5T_STD_U16LE, H5T_NATIVE_UINT16, std::vector<uint16_t>{1});
    f.Write("/events/p", H5T_STD_U8LE, H5T_NATIVE_UINT8, std::vector<uint8_t>{1});
    f.WriteAttribute("width", 10);
  }
  msg = FormatErrorOf([&] { OpenEvents(width_only); });
  EXPECT_NE(msg.find("width_only.h5: the file has a root attribute 'width' but no 'height'"),
            std::string::npos)
      << msg;

  // MVSEC of the wrong shape, and with a bad polarity.
  const fs::path three = Temp("three_columns.h5");
  {
    H5File f(three, true);
    f.Write("/davis/left/events", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE,
            std::vector<double>{1, 2, 0.5, 4, 5, 0.6}, {2, 3});
  }
  msg = FormatErrorOf([&] { OpenEvents(three); });
  EXPECT_NE(msg.find("three_columns.h5: dataset /davis/left/events has shape (2 x 3) (expected "
                     "N x 4"),
            std::string::npos)
      << msg;
  const fs::path mvsec_p = Temp("mvsec_p.h5");
  {
    H5File f(mvsec_p, true);
    f.Write("/davis/left/events", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE,
            std::vector<double>{1, 2, 0.0000014, 1, 3, 4, 0.0000025, 0.5}, {2, 4});
  }
  auto reader = OpenEvents(mvsec_p);
  std::vector<Event> ev;
  msg = FormatErrorOf([&] { reader->Read(ev, 10); });
  EXPECT_NE(msg.find("mvsec_p.h5: /davis/left/events row 1: polarity 0.5"), std::string::npos)
      << msg;

  // Not HDF5 at all, forced to be read as HDF5.
  const fs::path text = testing::RealData(kText);
  ReaderOptions as_h5;
  as_h5.format = Format::kHdf5Dsec;
  EXPECT_NE(FormatErrorOf([&] { OpenEvents(text, as_h5); }).find("events.txt: not an HDF5 file"),
            std::string::npos);

  // A truncated copy of the real DSEC file.
  const fs::path cut = Temp("cut.h5");
  {
    std::ifstream in(testing::RealData(kDsec), std::ios::binary);
    std::string bytes(300000, '\0');
    in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    std::ofstream(cut, std::ios::binary) << bytes;
  }
  msg = FormatErrorOf([&] { ReadAllEvents(cut); });
  EXPECT_NE(msg.find("cut.h5: "), std::string::npos) << msg;
}

TEST(Hdf5IoTest, MvsecTimesRoundToTheNearestMicrosecond) {
  const fs::path path = Temp("mvsec_round.h5");
  {
    H5File f(path, true);
    f.Write("/davis/left/events", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE,
            std::vector<double>{1, 2, 0.0000014, 1, 3, 4, 0.0000026, -1, 5, 6, 12.3456789, 0},
            {3, 4});
    f.WriteAttribute("width", 8);
    f.WriteAttribute("height", 8);
  }
  Resolution res;
  EXPECT_EQ(ReadAllEvents(path, {}, &res),
            (std::vector<Event>{{1, 1, 2, true}, {3, 3, 4, false}, {12345679, 5, 6, false}}));
  EXPECT_EQ(res, (Resolution{8, 8}));
}

}  // namespace
}  // namespace noctua::io
