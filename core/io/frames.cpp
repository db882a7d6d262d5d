// HDF5 frame files (layout in frames.hpp). HDF5's own error printing is turned off; every HDF5
// failure becomes an Error (writing) or a FormatError (reading) naming the file and the dataset.

#include "core/io/frames.hpp"

#include <hdf5.h>

#include <array>
#include <optional>
#include <string>
#include <system_error>

#include "core/check.hpp"
#include "core/io/byte_source.hpp"
#include "core/io/event_reader.hpp"
#include "core/io/hdf5_handle.hpp"
#include "core/io/readers.hpp"

namespace noctua::io {
namespace {

constexpr hsize_t kTimeChunk = 1024;  // elements per chunk of the time datasets
constexpr unsigned kDeflateLevel = 4;

using Handle = detail::H5Handle;

/// Creates an extendable chunked dataset of the given rank whose first dimension starts at 0.
Handle CreateExtendable(hid_t loc, const char* name, hid_t type, std::span<const hsize_t> dims,
                        std::span<const hsize_t> chunk, bool compress) {
  std::array<hsize_t, 3> max_dims{};
  for (std::size_t i = 0; i < dims.size(); ++i) max_dims[i] = i == 0 ? H5S_UNLIMITED : dims[i];
  const int rank = static_cast<int>(dims.size());
  Handle space(H5Screate_simple(rank, dims.data(), max_dims.data()), H5Sclose);
  Handle dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
  // No object modification times: the same frames give a byte-identical file.
  if (!space.valid() || !dcpl.valid() || H5Pset_chunk(dcpl.get(), rank, chunk.data()) < 0 ||
      H5Pset_obj_track_times(dcpl.get(), 0) < 0) {
    return {};
  }
  if (compress && H5Zfilter_avail(H5Z_FILTER_DEFLATE) > 0 &&
      H5Pset_deflate(dcpl.get(), kDeflateLevel) < 0) {
    return {};
  }
  return Handle(H5Dcreate2(loc, name, type, space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT),
                H5Dclose);
}

/// Grows dataset's first dimension to new_rows and writes rows [row, new_rows) from data.
bool AppendRows(hid_t dataset, hid_t mem_type, std::span<const hsize_t> row_dims, hsize_t row,
                hsize_t new_rows, const void* data) {
  std::array<hsize_t, 3> size{};
  std::array<hsize_t, 3> offset{};
  std::array<hsize_t, 3> count{};
  for (std::size_t i = 0; i < row_dims.size(); ++i) {
    size[i] = i == 0 ? new_rows : row_dims[i];
    count[i] = i == 0 ? new_rows - row : row_dims[i];
  }
  offset[0] = row;
  const int rank = static_cast<int>(row_dims.size());
  if (H5Dset_extent(dataset, size.data()) < 0) return false;
  Handle file_space(H5Dget_space(dataset), H5Sclose);
  Handle mem(H5Screate_simple(rank, count.data(), nullptr), H5Sclose);
  return file_space.valid() && mem.valid() &&
         H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, offset.data(), nullptr, count.data(),
                             nullptr) >= 0 &&
         H5Dwrite(dataset, mem_type, mem.get(), file_space.get(), H5P_DEFAULT, data) >= 0;
}

}  // namespace

struct FrameWriter::Impl {
  std::filesystem::path path;
  std::filesystem::path tmp;
  Resolution resolution;
  Handle file;
  Handle group;
  Handle images;
  Handle t_start;
  Handle t_end;
  uint64_t count = 0;
  int64_t last_start_us = 0;
  bool closed = false;

  [[noreturn]] void Fail(const std::string& what) const {
    throw Error(path.string() + ": " + what);
  }

  void WriteAttribute(const char* name, int value) {
    const int64_t v = value;
    Handle space(H5Screate(H5S_SCALAR), H5Sclose);
    Handle attr(space.valid() ? H5Acreate2(file.get(), name, H5T_STD_I64LE, space.get(),
                                           H5P_DEFAULT, H5P_DEFAULT)
                              : -1,
                H5Aclose);
    if (!attr.valid() || H5Awrite(attr.get(), H5T_NATIVE_INT64, &v) < 0) {
      Fail(std::string("cannot write the root attribute ") + name);
    }
  }

  /// Closes everything and removes the temporary file.
  void Discard() noexcept {
    images.Reset();
    t_start.Reset();
    t_end.Reset();
    group.Reset();
    file.Reset();
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    closed = true;
  }
};

FrameWriter::FrameWriter(const std::filesystem::path& path, Resolution resolution)
    : impl_(std::make_unique<Impl>()) {
  Impl& w = *impl_;
  w.path = path;
  w.tmp = detail::TemporaryPathFor(path);
  w.resolution = resolution;
  NOCTUA_THROW_UNLESS(resolution.valid() && resolution.width <= 65535 && resolution.height <= 65535,
                      path.string() << ": frame size must be 1..65535 pixels each way (got "
                                    << resolution.ToString() << ")");
  detail::SilenceHdf5Errors();
  w.file = Handle(H5Fcreate(w.tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
  if (!w.file.valid()) w.Fail("cannot create the HDF5 file " + w.tmp.string());
  try {
    w.WriteAttribute("width", resolution.width);
    w.WriteAttribute("height", resolution.height);
    Handle gcpl(H5Pcreate(H5P_GROUP_CREATE), H5Pclose);
    if (!gcpl.valid() || H5Pset_obj_track_times(gcpl.get(), 0) < 0) {
      w.Fail("cannot set up group /frames");
    }
    w.group =
        Handle(H5Gcreate2(w.file.get(), "/frames", H5P_DEFAULT, gcpl.get(), H5P_DEFAULT), H5Gclose);
    if (!w.group.valid()) w.Fail("cannot create group /frames");
    const auto h = static_cast<hsize_t>(resolution.height);
    const auto wd = static_cast<hsize_t>(resolution.width);
    const std::array<hsize_t, 3> image_dims{0, h, wd};
    const std::array<hsize_t, 3> image_chunk{1, h, wd};
    w.images = CreateExtendable(w.group.get(), "images", H5T_STD_U8LE, image_dims, image_chunk,
                                /*compress=*/true);
    if (!w.images.valid()) w.Fail("cannot create dataset /frames/images");
    const std::array<hsize_t, 1> time_dims{0};
    const std::array<hsize_t, 1> time_chunk{kTimeChunk};
    w.t_start = CreateExtendable(w.group.get(), "t_start_us", H5T_STD_I64LE, time_dims, time_chunk,
                                 /*compress=*/false);
    if (!w.t_start.valid()) w.Fail("cannot create dataset /frames/t_start_us");
    w.t_end = CreateExtendable(w.group.get(), "t_end_us", H5T_STD_I64LE, time_dims, time_chunk,
                               /*compress=*/false);
    if (!w.t_end.valid()) w.Fail("cannot create dataset /frames/t_end_us");
  } catch (...) {
    w.Discard();
    throw;
  }
}

FrameWriter::~FrameWriter() {
  if (!impl_->closed) impl_->Discard();
}

void FrameWriter::Write(int64_t t_start_us, int64_t t_end_us, std::span<const uint8_t> pixels) {
  Impl& w = *impl_;
  NOCTUA_THROW_UNLESS(!w.closed, w.path.string() << ": Write() after Close()");
  NOCTUA_THROW_UNLESS(pixels.size() == w.resolution.pixels(),
                      w.path.string()
                          << ": frame " << w.count << " has " << pixels.size()
                          << " pixels (expected width * height = " << w.resolution.pixels()
                          << " for " << w.resolution.ToString() << ")");
  NOCTUA_THROW_UNLESS(t_end_us >= t_start_us,
                      w.path.string() << ": frame " << w.count << " ends at t = " << t_end_us
                                      << " us before its start t = " << t_start_us << " us");
  NOCTUA_THROW_UNLESS(w.count == 0 || t_start_us >= w.last_start_us,
                      w.path.string()
                          << ": frames must come in time order: frame " << w.count
                          << " starts at t = " << t_start_us
                          << " us, before the previous one at t = " << w.last_start_us << " us");
  const auto h = static_cast<hsize_t>(w.resolution.height);
  const auto wd = static_cast<hsize_t>(w.resolution.width);
  const std::array<hsize_t, 3> image_dims{1, h, wd};
  const std::array<hsize_t, 1> time_dims{1};
  const hsize_t row = w.count;
  try {
    if (!AppendRows(w.images.get(), H5T_NATIVE_UINT8, image_dims, row, row + 1, pixels.data())) {
      w.Fail("cannot write frame " + std::to_string(row) + " to dataset /frames/images");
    }
    if (!AppendRows(w.t_start.get(), H5T_NATIVE_INT64, time_dims, row, row + 1, &t_start_us)) {
      w.Fail("cannot write frame " + std::to_string(row) + " to dataset /frames/t_start_us");
    }
    if (!AppendRows(w.t_end.get(), H5T_NATIVE_INT64, time_dims, row, row + 1, &t_end_us)) {
      w.Fail("cannot write frame " + std::to_string(row) + " to dataset /frames/t_end_us");
    }
  } catch (...) {
    w.Discard();
    throw;
  }
  ++w.count;
  w.last_start_us = t_start_us;
}

void FrameWriter::Close() {
  Impl& w = *impl_;
  if (w.closed) return;
  try {
    const bool ok = w.images.Reset() && w.t_start.Reset() && w.t_end.Reset() && w.group.Reset() &&
                    w.file.Reset();
    if (!ok) w.Fail("cannot finish the HDF5 file " + w.tmp.string());
    detail::MoveIntoPlace(w.tmp, w.path);
  } catch (...) {
    w.Discard();
    throw;
  }
  w.closed = true;
}

uint64_t FrameWriter::frames() const { return impl_->count; }
Resolution FrameWriter::resolution() const { return impl_->resolution; }

namespace {

/// An open dataset with its shape and element type, for reading.
struct Dataset {
  Handle id;
  std::vector<hsize_t> dims;
  H5T_class_t type_class = H5T_NO_CLASS;
  std::size_t type_size = 0;
  H5T_sign_t sign = H5T_SGN_ERROR;
};

class FrameReader {
 public:
  explicit FrameReader(const std::filesystem::path& path) : path_(path) {}

  FrameFile Read() {
    detail::SilenceHdf5Errors();
    RequireExisting(path_);
    if (H5Fis_hdf5(path_.c_str()) <= 0) Fail("not an HDF5 file (no HDF5 signature)");
    file_ = Handle(H5Fopen(path_.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
    if (!file_.valid()) Fail("cannot open the HDF5 file (damaged or truncated?)");
    if (H5Lexists(file_.get(), "/frames", H5P_DEFAULT) <= 0) {
      Fail(
          "no group /frames (not a frame file: expected /frames/images, /frames/t_start_us and "
          "/frames/t_end_us)");
    }
    FrameFile out;
    out.resolution = Resolution{ReadSize("width"), ReadSize("height")};
    const Dataset images = Open("/frames/images");
    const Dataset t_start = Open("/frames/t_start_us");
    const Dataset t_end = Open("/frames/t_end_us");
    const auto h = static_cast<hsize_t>(out.resolution.height);
    const auto w = static_cast<hsize_t>(out.resolution.width);
    if (images.dims.size() != 3 || images.dims[1] != h || images.dims[2] != w) {
      Fail("dataset /frames/images has shape (" + Shape(images.dims) + "), expected (N x " +
           std::to_string(h) + " x " + std::to_string(w) + ") for the root attributes height " +
           "and width");
    }
    if (images.type_class != H5T_INTEGER || images.type_size != 1 || images.sign != H5T_SGN_NONE) {
      Fail("dataset /frames/images is not of type uint8");
    }
    const hsize_t n = images.dims[0];
    for (const auto* d : {&t_start, &t_end}) {
      const char* name = d == &t_start ? "/frames/t_start_us" : "/frames/t_end_us";
      if (d->dims.size() != 1 || d->dims[0] != n) {
        Fail(std::string("dataset ") + name + " has shape (" + Shape(d->dims) + "), expected (" +
             std::to_string(n) + ") like the frames of /frames/images");
      }
      if (d->type_class != H5T_INTEGER) Fail(std::string("dataset ") + name + " is not integer");
    }
    // A corrupt count must not become a huge allocation: the frames have to fit in the file,
    // compressed at most 1032:1 (deflate's limit).
    std::error_code size_ec;
    const auto file_bytes = static_cast<hsize_t>(std::filesystem::file_size(path_, size_ec));
    if (size_ec || (h * w > 0 && n > file_bytes / (h * w) * 1032 + 1032)) {
      Fail("dataset /frames/images claims " + std::to_string(n) + " frames of " +
           std::to_string(h * w) + " pixels, more than the file holds");
    }
    std::vector<uint8_t> pixels(static_cast<std::size_t>(n * h * w));
    std::vector<int64_t> starts(static_cast<std::size_t>(n));
    std::vector<int64_t> ends(static_cast<std::size_t>(n));
    if (n > 0) {
      ReadAll(images, "/frames/images", H5T_NATIVE_UINT8, pixels.data());
      ReadAll(t_start, "/frames/t_start_us", H5T_NATIVE_INT64, starts.data());
      ReadAll(t_end, "/frames/t_end_us", H5T_NATIVE_INT64, ends.data());
    }
    const std::size_t frame_size = out.resolution.pixels();
    out.frames.resize(static_cast<std::size_t>(n));
    for (std::size_t i = 0; i < out.frames.size(); ++i) {
      StoredFrame& f = out.frames[i];
      f.t_start_us = starts[i];
      f.t_end_us = ends[i];
      if (f.t_end_us < f.t_start_us || (i > 0 && f.t_start_us < starts[i - 1])) {
        Fail("frame " + std::to_string(i) + " (t_start_us " + std::to_string(f.t_start_us) +
             ", t_end_us " + std::to_string(f.t_end_us) +
             ") ends before it starts or starts before the previous frame");
      }
      const auto first = pixels.begin() + static_cast<std::ptrdiff_t>(i * frame_size);
      f.pixels.assign(first, first + static_cast<std::ptrdiff_t>(frame_size));
    }
    return out;
  }

 private:
  [[noreturn]] void Fail(const std::string& what) const {
    throw FormatError(path_.string() + ": " + what);
  }

  static std::string Shape(const std::vector<hsize_t>& dims) {
    std::string s;
    for (hsize_t d : dims) s += (s.empty() ? "" : " x ") + std::to_string(d);
    return s.empty() ? "scalar" : s;
  }

  int ReadSize(const char* name) {
    if (H5Aexists(file_.get(), name) <= 0) {
      Fail(std::string("no root attribute '") + name + "' (the frame size in pixels)");
    }
    Handle attr(H5Aopen(file_.get(), name, H5P_DEFAULT), H5Aclose);
    Handle type(attr.valid() ? H5Aget_type(attr.get()) : -1, H5Tclose);
    Handle space(attr.valid() ? H5Aget_space(attr.get()) : -1, H5Sclose);
    int64_t value = 0;
    if (!type.valid() || !space.valid() || H5Tget_class(type.get()) != H5T_INTEGER ||
        H5Sget_simple_extent_npoints(space.get()) != 1 ||
        H5Aread(attr.get(), H5T_NATIVE_INT64, &value) < 0 || value <= 0 || value > 65535) {
      Fail(std::string("root attribute '") + name +
           "' must be one integer in 1..65535 (the frame size in pixels)");
    }
    return static_cast<int>(value);
  }

  Dataset Open(const char* name) {
    Dataset d;
    if (H5Lexists(file_.get(), name, H5P_DEFAULT) <= 0) Fail(std::string("no dataset ") + name);
    d.id = Handle(H5Dopen2(file_.get(), name, H5P_DEFAULT), H5Dclose);
    if (!d.id.valid()) Fail(std::string("cannot open dataset ") + name);
    Handle space(H5Dget_space(d.id.get()), H5Sclose);
    const int rank = space.valid() ? H5Sget_simple_extent_ndims(space.get()) : -1;
    if (rank < 0) Fail(std::string("cannot read the shape of dataset ") + name);
    d.dims.resize(static_cast<std::size_t>(rank));
    if (rank > 0 && H5Sget_simple_extent_dims(space.get(), d.dims.data(), nullptr) < 0) {
      Fail(std::string("cannot read the shape of dataset ") + name);
    }
    Handle type(H5Dget_type(d.id.get()), H5Tclose);
    if (!type.valid()) Fail(std::string("cannot read the type of dataset ") + name);
    d.type_class = H5Tget_class(type.get());
    d.type_size = H5Tget_size(type.get());
    if (d.type_class == H5T_INTEGER) d.sign = H5Tget_sign(type.get());
    return d;
  }

  void ReadAll(const Dataset& d, const char* name, hid_t mem_type, void* dst) const {
    if (H5Dread(d.id.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, dst) < 0) {
      Fail(std::string("cannot read dataset ") + name +
           " (corrupt file, or a compression filter that is not installed)");
    }
  }

  std::filesystem::path path_;
  Handle file_;
};

}  // namespace

FrameFile ReadFrames(const std::filesystem::path& path) { return FrameReader(path).Read(); }

}  // namespace noctua::io
