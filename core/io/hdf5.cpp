// HDF5 event files in the two layouts public datasets use, read in hyperslab chunks so that
// memory stays bounded whatever the file's size.
//
// DSEC layout (read and written): /events/t (integer, microseconds relative to /t_offset),
// /events/x, /events/y (integer pixels), /events/p (1 = ON, 0 or -1 = OFF), all one-dimensional
// and of equal length; /t_offset (integer scalar, optional when reading: 0 if absent) is added to
// every t; /ms_to_idx (uint64) indexes the stream by millisecond. Sensor size: integer root
// attributes "width" and "height" where present; else ReaderOptions::resolution; else 640x480,
// the DSEC sensor (Prophesee Gen3.1 VGA).
//
// MVSEC layout (read): /davis/left/events, an N x 4 floating-point array of rows (x, y, t [s],
// p in {-1, +1}); t is rounded to the nearest microsecond. Sensor size: integer root attributes
// "width" and "height" where present; else ReaderOptions::resolution; else 346x260, the MVSEC
// DAVIS 346.
//
// The writer writes the DSEC layout: /events/t int64 (relative to /t_offset), /events/x uint16,
// /events/y uint16, /events/p uint8 (1 = ON), chunked and extendable, no compression filter (any
// libhdf5 reads it without plugins); /t_offset int64 scalar = the first event's time (0 for an
// empty file); root attributes width and height (int64). /ms_to_idx (uint64) has one entry per
// millisecond k = 0, 1, ..., floor(t_last / 1000), t relative to /t_offset:
//   ms_to_idx[k] = the smallest index i with t[i] >= 1000 k,
// so events [ms_to_idx[k], ms_to_idx[k + 1]) are those with 1000 k <= t < 1000 (k + 1); an empty
// file has an empty /ms_to_idx. Real DSEC files are Blosc-compressed: reading them needs the
// Blosc filter plugin on HDF5_PLUGIN_PATH.
//
// HDF5's own error printing is turned off; every HDF5 failure becomes a FormatError (reading) or
// an Error (writing) naming the file and the dataset. The HDF5 library is not used from several
// threads at once by noctua (the Debian build is not thread-safe).

#include <hdf5.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "core/io/byte_source.hpp"
#include "core/io/hdf5_handle.hpp"
#include "core/io/readers.hpp"

namespace noctua::io::detail {
namespace {

constexpr std::size_t kReadChunk = std::size_t{1} << 16;  // events per hyperslab read
constexpr hsize_t kWriteChunk = hsize_t{1} << 15;         // elements per HDF5 chunk and buffer
constexpr Resolution kDsecSensor{640, 480};
constexpr Resolution kMvsecSensor{346, 260};

H5Handle OpenFile(const std::filesystem::path& path) {
  SilenceHdf5Errors();
  RequireExisting(path);
  if (H5Fis_hdf5(path.c_str()) <= 0) {
    throw FormatError(path.string() + ": not an HDF5 file (no HDF5 signature)");
  }
  H5Handle file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!file.valid())
    throw FormatError(path.string() + ": cannot open the HDF5 file (damaged or truncated?)");
  return file;
}

/// True if every component of the absolute path name exists and the last one is a dataset.
bool HasDataset(hid_t file, std::string_view name) {
  for (std::size_t slash = name.find('/', 1);; slash = name.find('/', slash + 1)) {
    const std::string prefix(name.substr(0, slash));
    if (H5Lexists(file, prefix.c_str(), H5P_DEFAULT) <= 0) return false;
    if (slash == std::string_view::npos) break;
  }
  const std::string full(name);
  H5Handle ds(H5Dopen2(file, full.c_str(), H5P_DEFAULT), H5Dclose);
  return ds.valid();
}

#if H5_VERSION_GE(1, 12, 0)
using LinkInfo = H5L_info2_t;
#else
using LinkInfo = H5L_info_t;
#endif

/// The root group's members (the first ten), for messages.
std::string RootMembers(hid_t file) {
  struct Listing {
    std::string names;
    int count = 0;
  } listing;
  H5Literate(
      file, H5_INDEX_NAME, H5_ITER_NATIVE, nullptr,
      [](hid_t, const char* name, const LinkInfo*, void* data) -> herr_t {
        auto* l = static_cast<Listing*>(data);
        if (++l->count > 10) return 1;
        l->names += (l->names.empty() ? "/" : ", /") + std::string(name);
        return 0;
      },
      &listing);
  if (listing.count > 10) listing.names += ", ...";
  return listing.names.empty() ? "nothing" : listing.names;
}

Format DetectLayout(hid_t file, const std::filesystem::path& path) {
  if (HasDataset(file, "/events/t") && HasDataset(file, "/events/x") &&
      HasDataset(file, "/events/y") && HasDataset(file, "/events/p")) {
    return Format::kHdf5Dsec;
  }
  if (HasDataset(file, "/davis/left/events")) return Format::kHdf5Mvsec;
  throw FormatError(path.string() +
                    ": an HDF5 file without event datasets (expected /events/t, /events/x, "
                    "/events/y and /events/p (DSEC layout) or /davis/left/events (MVSEC layout); "
                    "found " +
                    RootMembers(file) + ")");
}

/// An open dataset with its file dataspace and shape.
struct Dataset {
  std::string name;
  H5Handle id;
  H5Handle space;
  std::vector<hsize_t> dims;
  H5T_class_t type_class = H5T_NO_CLASS;
};

Dataset OpenDataset(hid_t file, const std::filesystem::path& path, const std::string& name) {
  Dataset d;
  d.name = name;
  d.id = H5Handle(H5Dopen2(file, name.c_str(), H5P_DEFAULT), H5Dclose);
  if (!d.id.valid()) throw FormatError(path.string() + ": cannot open dataset " + name);
  d.space = H5Handle(H5Dget_space(d.id.get()), H5Sclose);
  const int rank = d.space.valid() ? H5Sget_simple_extent_ndims(d.space.get()) : -1;
  if (rank < 0) throw FormatError(path.string() + ": cannot read the shape of dataset " + name);
  d.dims.resize(static_cast<std::size_t>(rank));
  if (rank > 0 && H5Sget_simple_extent_dims(d.space.get(), d.dims.data(), nullptr) < 0) {
    throw FormatError(path.string() + ": cannot read the shape of dataset " + name);
  }
  H5Handle type(H5Dget_type(d.id.get()), H5Tclose);
  if (!type.valid()) throw FormatError(path.string() + ": cannot read the type of dataset " + name);
  d.type_class = H5Tget_class(type.get());
  return d;
}

/// Reads count elements (rows when the dataset is 2-D) from start into dst, converted to mem_type.
void ReadSlab(const Dataset& d, const std::filesystem::path& path, hid_t mem_type, hsize_t start,
              hsize_t count, void* dst) {
  std::array<hsize_t, 2> offset{start, 0};
  std::array<hsize_t, 2> extent{count, d.dims.size() > 1 ? d.dims[1] : 1};
  const int rank = static_cast<int>(d.dims.size());
  H5Handle mem(H5Screate_simple(rank, extent.data(), nullptr), H5Sclose);
  if (!mem.valid() ||
      H5Sselect_hyperslab(d.space.get(), H5S_SELECT_SET, offset.data(), nullptr, extent.data(),
                          nullptr) < 0 ||
      H5Dread(d.id.get(), mem_type, mem.get(), d.space.get(), H5P_DEFAULT, dst) < 0) {
    throw FormatError(path.string() + ": cannot read elements " + std::to_string(start) + ".." +
                      std::to_string(start + count - 1) + " of dataset " + d.name +
                      " (corrupt file, or a compression filter that is not installed)");
  }
}

/// Reads an integer scalar (or one-element) dataset.
int64_t ReadIntScalar(hid_t file, const std::filesystem::path& path, const std::string& name) {
  const Dataset d = OpenDataset(file, path, name);
  hsize_t n = 1;
  for (hsize_t v : d.dims) n *= v;
  if (n != 1 || d.type_class != H5T_INTEGER) {
    throw FormatError(path.string() + ": dataset " + name +
                      " must be one integer (found another type or shape)");
  }
  int64_t value = 0;
  if (H5Dread(d.id.get(), H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, &value) < 0) {
    throw FormatError(path.string() + ": cannot read dataset " + name);
  }
  return value;
}

/// The root attributes width and height, if both are present.
std::optional<Resolution> ReadSizeAttributes(hid_t file, const std::filesystem::path& path) {
  const auto read = [&](const char* name) -> std::optional<int> {
    if (H5Aexists(file, name) <= 0) return std::nullopt;
    H5Handle attr(H5Aopen(file, name, H5P_DEFAULT), H5Aclose);
    H5Handle type(attr.valid() ? H5Aget_type(attr.get()) : -1, H5Tclose);
    H5Handle space(attr.valid() ? H5Aget_space(attr.get()) : -1, H5Sclose);
    int64_t value = 0;
    if (!type.valid() || !space.valid() || H5Tget_class(type.get()) != H5T_INTEGER ||
        H5Sget_simple_extent_npoints(space.get()) != 1 ||
        H5Aread(attr.get(), H5T_NATIVE_INT64, &value) < 0 || value <= 0 || value > 65535) {
      throw FormatError(path.string() + ": root attribute '" + name +
                        "' must be one positive integer (the sensor size in pixels)");
    }
    return static_cast<int>(value);
  };
  const auto width = read("width");
  const auto height = read("height");
  if (width.has_value() != height.has_value()) {
    throw FormatError(path.string() + ": the file has a root attribute '" +
                      (width ? "width" : "height") + "' but no '" + (width ? "height" : "width") +
                      "'");
  }
  if (!width) return std::nullopt;
  return Resolution{*width, *height};
}

class DsecReader final : public EventReader {
 public:
  DsecReader(const std::filesystem::path& path, H5Handle file, const ReaderOptions& options)
      : EventReader(
            path, Format::kHdf5Dsec,
            ResolveResolution(path, ReadSizeAttributes(file.get(), path), options, kDsecSensor)),
        file_(std::move(file)) {
    const std::array<const char*, 4> names{"/events/t", "/events/x", "/events/y", "/events/p"};
    for (std::size_t i = 0; i < names.size(); ++i) {
      columns_[i] = OpenDataset(file_.get(), path, names[i]);
      const Dataset& d = columns_[i];
      if (d.dims.size() != 1) {
        throw FormatError(path.string() + ": dataset " + d.name + " has " +
                          std::to_string(d.dims.size()) + " dimensions (expected 1)");
      }
      if (d.type_class != H5T_INTEGER) {
        throw FormatError(path.string() + ": dataset " + d.name +
                          " is not of an integer type (the DSEC layout stores integers)");
      }
      if (d.dims[0] != columns_[0].dims[0]) {
        throw FormatError(path.string() + ": datasets of unequal length: " + columns_[0].name +
                          " has " + std::to_string(columns_[0].dims[0]) + " elements but " +
                          d.name + " has " + std::to_string(d.dims[0]));
      }
    }
    size_ = columns_[0].dims[0];
    if (HasDataset(file_.get(), "/t_offset")) {
      t_offset_ = ReadIntScalar(file_.get(), path, "/t_offset");
    }
    for (auto& buffer : buffers_) buffer.resize(kReadChunk);
  }

  std::size_t Read(std::vector<Event>& out, std::size_t max_events) override {
    std::size_t n = 0;
    while (n < max_events && next_ < size_) {
      const auto count =
          static_cast<std::size_t>(std::min<hsize_t>({size_ - next_, max_events - n, kReadChunk}));
      for (std::size_t c = 0; c < columns_.size(); ++c) {
        ReadSlab(columns_[c], path_, H5T_NATIVE_INT64, next_, count, buffers_[c].data());
      }
      for (std::size_t i = 0; i < count; ++i) out.push_back(Convert(i));
      next_ += count;
      n += count;
    }
    return n;
  }

 private:
  [[noreturn]] void Fail(std::size_t i, const std::string& what) const {
    throw FormatError(path_.string() + ": event " + std::to_string(next_ + i) + ": " + what);
  }

  Event Convert(std::size_t i) const {
    const int64_t t = buffers_[0][i];
    const int64_t x = buffers_[1][i];
    const int64_t y = buffers_[2][i];
    const int64_t p = buffers_[3][i];
    Event e;
    if (__builtin_add_overflow(t, t_offset_, &e.t)) {
      Fail(i, "t + t_offset overflows int64 microseconds");
    }
    if (x < 0 || x > 0xFFFF || y < 0 || y > 0xFFFF) {
      Fail(i, "pixel (" + std::to_string(x) + ", " + std::to_string(y) +
                  ") outside 0..65535 in /events/x, /events/y");
    }
    if (p != 0 && p != 1 && p != -1) {
      Fail(i, "polarity " + std::to_string(p) + " in /events/p (expected 1 = ON, 0 or -1 = OFF)");
    }
    e.x = static_cast<uint16_t>(x);
    e.y = static_cast<uint16_t>(y);
    e.on = p == 1;
    if (!resolution_.Contains(e)) CheckOnSensor(e, "event " + std::to_string(next_ + i));
    return e;
  }

  H5Handle file_;
  std::array<Dataset, 4> columns_;
  std::array<std::vector<int64_t>, 4> buffers_;
  hsize_t size_ = 0;
  hsize_t next_ = 0;
  int64_t t_offset_ = 0;
};

class MvsecReader final : public EventReader {
 public:
  MvsecReader(const std::filesystem::path& path, H5Handle file, const ReaderOptions& options)
      : EventReader(
            path, Format::kHdf5Mvsec,
            ResolveResolution(path, ReadSizeAttributes(file.get(), path), options, kMvsecSensor)),
        file_(std::move(file)),
        events_(OpenDataset(file_.get(), path, "/davis/left/events")) {
    if (events_.dims.size() != 2 || events_.dims[1] != 4) {
      std::string shape;
      for (hsize_t d : events_.dims) shape += (shape.empty() ? "" : " x ") + std::to_string(d);
      throw FormatError(path.string() + ": dataset " + events_.name + " has shape (" + shape +
                        ") (expected N x 4: x, y, t [s], p)");
    }
    if (events_.type_class != H5T_FLOAT && events_.type_class != H5T_INTEGER) {
      throw FormatError(path.string() + ": dataset " + events_.name + " is not numeric");
    }
    rows_ = events_.dims[0];
    buffer_.resize(kReadChunk / 2 * 4);
  }

  std::size_t Read(std::vector<Event>& out, std::size_t max_events) override {
    std::size_t n = 0;
    while (n < max_events && next_ < rows_) {
      const auto count = static_cast<std::size_t>(
          std::min<hsize_t>({rows_ - next_, max_events - n, buffer_.size() / 4}));
      ReadSlab(events_, path_, H5T_NATIVE_DOUBLE, next_, count, buffer_.data());
      for (std::size_t i = 0; i < count; ++i) out.push_back(Convert(i));
      next_ += count;
      n += count;
    }
    return n;
  }

 private:
  [[noreturn]] void Fail(std::size_t i, const std::string& what) const {
    throw FormatError(path_.string() + ": " + events_.name + " row " + std::to_string(next_ + i) +
                      ": " + what);
  }

  static bool IsPixel(double v) {
    return std::isfinite(v) && v >= 0.0 && v <= 65535.0 && v == std::floor(v);
  }

  Event Convert(std::size_t i) const {
    const double* row = buffer_.data() + 4 * i;
    const double x = row[0];
    const double y = row[1];
    const double t_s = row[2];
    const double p = row[3];
    if (!IsPixel(x) || !IsPixel(y)) {
      Fail(i, "pixel (" + std::to_string(x) + ", " + std::to_string(y) +
                  ") is not a pair of integers in 0..65535");
    }
    const double t_us = std::round(t_s * 1e6);
    if (!std::isfinite(t_us) || std::fabs(t_us) > 9.0e18) {
      Fail(i, "time " + std::to_string(t_s) + " s is not a finite time");
    }
    if (p != 1.0 && p != -1.0 && p != 0.0) {
      Fail(i, "polarity " + std::to_string(p) + " (expected +1 = ON, -1 or 0 = OFF)");
    }
    Event e;
    e.t = static_cast<int64_t>(t_us);
    e.x = static_cast<uint16_t>(x);
    e.y = static_cast<uint16_t>(y);
    e.on = p == 1.0;
    if (!resolution_.Contains(e)) CheckOnSensor(e, "row " + std::to_string(next_ + i));
    return e;
  }

  H5Handle file_;
  Dataset events_;
  std::vector<double> buffer_;
  hsize_t rows_ = 0;
  hsize_t next_ = 0;
};

/// A one-dimensional extendable dataset filled through a buffer of kWriteChunk elements.
template <typename T>
class Column {
 public:
  Column(hid_t loc, const std::filesystem::path& path, std::string name, hid_t file_type,
         hid_t mem_type)
      : path_(path), name_(std::move(name)), mem_type_(mem_type) {
    const hsize_t zero = 0;
    const hsize_t unlimited = H5S_UNLIMITED;
    H5Handle space(H5Screate_simple(1, &zero, &unlimited), H5Sclose);
    H5Handle dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
    // No object modification times: the same events give a byte-identical file.
    if (space.valid() && dcpl.valid() && H5Pset_chunk(dcpl.get(), 1, &kWriteChunk) >= 0 &&
        H5Pset_obj_track_times(dcpl.get(), 0) >= 0) {
      id_ = H5Handle(H5Dcreate2(loc, name_.c_str(), file_type, space.get(), H5P_DEFAULT, dcpl.get(),
                                H5P_DEFAULT),
                     H5Dclose);
    }
    if (!id_.valid()) Fail("cannot create");
    buffer_.reserve(static_cast<std::size_t>(kWriteChunk));
  }

  void Push(T value) {
    buffer_.push_back(value);
    if (buffer_.size() == kWriteChunk) Flush();
  }

  void Flush() {
    if (buffer_.empty()) return;
    const hsize_t count = buffer_.size();
    const hsize_t new_size = written_ + count;
    if (H5Dset_extent(id_.get(), &new_size) < 0) Fail("cannot extend");
    H5Handle file_space(H5Dget_space(id_.get()), H5Sclose);
    H5Handle mem(H5Screate_simple(1, &count, nullptr), H5Sclose);
    if (!file_space.valid() || !mem.valid() ||
        H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, &written_, nullptr, &count, nullptr) <
            0 ||
        H5Dwrite(id_.get(), mem_type_, mem.get(), file_space.get(), H5P_DEFAULT, buffer_.data()) <
            0) {
      Fail("cannot write to");
    }
    written_ = new_size;
    buffer_.clear();
  }

  bool Close() { return id_.Reset(); }

 private:
  [[noreturn]] void Fail(const std::string& what) const {
    throw Error(path_.string() + ": " + what + " dataset " + name_ + " in the HDF5 file");
  }

  std::filesystem::path path_;
  std::string name_;
  hid_t mem_type_;
  H5Handle id_;
  std::vector<T> buffer_;
  hsize_t written_ = 0;
};

class Hdf5Writer final : public EventWriter {
 public:
  Hdf5Writer(const std::filesystem::path& path, Resolution resolution)
      : path_(path), tmp_(TemporaryPathFor(path)) {
    SilenceHdf5Errors();
    file_ = H5Handle(H5Fcreate(tmp_.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
    if (!file_.valid()) {
      throw Error(path.string() + ": cannot create the HDF5 file " + tmp_.string());
    }
    try {
      WriteAttribute("width", resolution.width);
      WriteAttribute("height", resolution.height);
      H5Handle gcpl(H5Pcreate(H5P_GROUP_CREATE), H5Pclose);
      if (!gcpl.valid() || H5Pset_obj_track_times(gcpl.get(), 0) < 0) {
        throw Error(path.string() + ": cannot set up group /events");
      }
      events_ = H5Handle(H5Gcreate2(file_.get(), "/events", H5P_DEFAULT, gcpl.get(), H5P_DEFAULT),
                         H5Gclose);
      if (!events_.valid()) throw Error(path.string() + ": cannot create group /events");
      t_.emplace(events_.get(), path, "/events/t", H5T_STD_I64LE, H5T_NATIVE_INT64);
      x_.emplace(events_.get(), path, "/events/x", H5T_STD_U16LE, H5T_NATIVE_UINT16);
      y_.emplace(events_.get(), path, "/events/y", H5T_STD_U16LE, H5T_NATIVE_UINT16);
      p_.emplace(events_.get(), path, "/events/p", H5T_STD_U8LE, H5T_NATIVE_UINT8);
      ms_to_idx_.emplace(file_.get(), path, "/ms_to_idx", H5T_STD_U64LE, H5T_NATIVE_UINT64);
    } catch (...) {
      Discard();
      throw;
    }
  }

  ~Hdf5Writer() override {
    if (!closed_) Discard();
  }

  void Write(EventSpan events) override {
    NOCTUA_THROW_UNLESS(!closed_, path_.string() << ": Write() after Close()");
    for (const Event& e : events) {
      if (count_ == 0) {
        t_offset_ = e.t;
      } else {
        NOCTUA_THROW_UNLESS(e.t >= last_t_, path_.string()
                                                << ": events must be time-sorted: event " << count_
                                                << " at t = " << e.t
                                                << " us follows t = " << last_t_ << " us");
      }
      int64_t rel = 0;
      NOCTUA_THROW_UNLESS(!__builtin_sub_overflow(e.t, t_offset_, &rel),
                          path_.string() << ": event time " << e.t << " us overflows");
      while (next_ms_ <= rel / 1000) {
        ms_to_idx_->Push(count_);
        ++next_ms_;
      }
      t_->Push(rel);
      x_->Push(e.x);
      y_->Push(e.y);
      p_->Push(e.on ? uint8_t{1} : uint8_t{0});
      last_t_ = e.t;
      ++count_;
    }
  }

  [[nodiscard]] bool SupportsLabels() const override { return true; }

  /// /events/source (uint8) and /events/object (int32), one row per event, created at the first
  /// call.
  void WriteLabels(std::span<const uint8_t> source, std::span<const int32_t> object) override {
    NOCTUA_THROW_UNLESS(!closed_, path_.string() << ": WriteLabels() after Close()");
    NOCTUA_THROW_UNLESS(source.size() == object.size(),
                        path_.string() << ": " << source.size() << " label sources for "
                                       << object.size() << " object ids");
    if (!source_) {
      source_.emplace(events_.get(), path_, "/events/source", H5T_STD_U8LE, H5T_NATIVE_UINT8);
      object_.emplace(events_.get(), path_, "/events/object", H5T_STD_I32LE, H5T_NATIVE_INT32);
    }
    for (std::size_t i = 0; i < source.size(); ++i) {
      source_->Push(source[i]);
      object_->Push(object[i]);
    }
    labels_ += source.size();
  }

  void Close() override {
    if (closed_) return;
    try {
      NOCTUA_THROW_UNLESS(!source_ || labels_ == count_, path_.string() << ": " << labels_
                                                                        << " labels written for "
                                                                        << count_ << " events");
      if (source_) {
        source_->Flush();
        object_->Flush();
        if (!source_->Close() || !object_->Close()) {
          throw Error(path_.string() + ": cannot finish the label datasets");
        }
      }
      t_->Flush();
      x_->Flush();
      y_->Flush();
      p_->Flush();
      ms_to_idx_->Flush();
      WriteTimeOffset();
      const bool ok = t_->Close() && x_->Close() && y_->Close() && p_->Close() &&
                      ms_to_idx_->Close() && events_.Reset() && file_.Reset();
      if (!ok) throw Error(path_.string() + ": cannot finish the HDF5 file " + tmp_.string());
      MoveIntoPlace(tmp_, path_);
    } catch (...) {
      Discard();
      throw;
    }
    closed_ = true;
  }

 private:
  void WriteAttribute(const char* name, int value) {
    const int64_t v = value;
    H5Handle space(H5Screate(H5S_SCALAR), H5Sclose);
    H5Handle attr(space.valid() ? H5Acreate2(file_.get(), name, H5T_STD_I64LE, space.get(),
                                             H5P_DEFAULT, H5P_DEFAULT)
                                : -1,
                  H5Aclose);
    if (!attr.valid() || H5Awrite(attr.get(), H5T_NATIVE_INT64, &v) < 0) {
      throw Error(path_.string() + ": cannot write the root attribute " + name);
    }
  }

  void WriteTimeOffset() {
    H5Handle space(H5Screate(H5S_SCALAR), H5Sclose);
    H5Handle dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
    const bool untimed = dcpl.valid() && H5Pset_obj_track_times(dcpl.get(), 0) >= 0;
    H5Handle ds(space.valid() && untimed
                    ? H5Dcreate2(file_.get(), "/t_offset", H5T_STD_I64LE, space.get(), H5P_DEFAULT,
                                 dcpl.get(), H5P_DEFAULT)
                    : -1,
                H5Dclose);
    const int64_t v = t_offset_;
    if (!ds.valid() ||
        H5Dwrite(ds.get(), H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, &v) < 0) {
      throw Error(path_.string() + ": cannot write dataset /t_offset");
    }
  }

  /// Closes everything and removes the temporary file.
  void Discard() noexcept {
    t_.reset();
    x_.reset();
    y_.reset();
    p_.reset();
    ms_to_idx_.reset();
    source_.reset();
    object_.reset();
    events_.Reset();
    file_.Reset();
    std::error_code ec;
    std::filesystem::remove(tmp_, ec);
    closed_ = true;
  }

  std::filesystem::path path_;
  std::filesystem::path tmp_;
  H5Handle file_;
  H5Handle events_;
  std::optional<Column<int64_t>> t_;
  std::optional<Column<uint16_t>> x_;
  std::optional<Column<uint16_t>> y_;
  std::optional<Column<uint8_t>> p_;
  std::optional<Column<uint64_t>> ms_to_idx_;
  std::optional<Column<uint8_t>> source_;
  std::optional<Column<int32_t>> object_;
  uint64_t labels_ = 0;
  uint64_t count_ = 0;
  int64_t t_offset_ = 0;
  int64_t last_t_ = 0;
  int64_t next_ms_ = 0;  ///< The next millisecond whose ms_to_idx entry is still to be written.
  bool closed_ = false;
};

}  // namespace

bool HasEventLabelsImpl(const std::filesystem::path& path) {
  const H5Handle file = OpenFile(path);
  return HasDataset(file.get(), "/events/source") && HasDataset(file.get(), "/events/object");
}

EventLabelColumns ReadEventLabelsImpl(const std::filesystem::path& path) {
  const H5Handle file = OpenFile(path);
  if (!HasDataset(file.get(), "/events/source") || !HasDataset(file.get(), "/events/object")) {
    throw FormatError(path.string() +
                      ": no per-event labels (expected /events/source and /events/object)");
  }
  const Dataset source = OpenDataset(file.get(), path, "/events/source");
  const Dataset object = OpenDataset(file.get(), path, "/events/object");
  for (const Dataset* d : {&source, &object}) {
    if (d->dims.size() != 1 || d->type_class != H5T_INTEGER) {
      throw FormatError(path.string() + ": dataset " + d->name +
                        " must be one-dimensional and of integers");
    }
  }
  const Dataset t = OpenDataset(file.get(), path, "/events/t");
  if (source.dims[0] != object.dims[0] || t.dims.empty() || source.dims[0] != t.dims[0]) {
    throw FormatError(path.string() + ": /events/source has " + std::to_string(source.dims[0]) +
                      " rows, /events/object " + std::to_string(object.dims[0]) + ", /events/t " +
                      (t.dims.empty() ? "none" : std::to_string(t.dims[0])) +
                      " (expected one label per event)");
  }
  EventLabelColumns labels;
  labels.source.resize(static_cast<std::size_t>(source.dims[0]));
  labels.object.resize(static_cast<std::size_t>(object.dims[0]));
  if (!labels.source.empty()) {
    ReadSlab(source, path, H5T_NATIVE_UINT8, 0, source.dims[0], labels.source.data());
    ReadSlab(object, path, H5T_NATIVE_INT32, 0, object.dims[0], labels.object.data());
  }
  return labels;
}

Format DetectHdf5Layout(const std::filesystem::path& path) {
  const H5Handle file = OpenFile(path);
  return DetectLayout(file.get(), path);
}

std::unique_ptr<EventReader> OpenHdf5(const std::filesystem::path& path, const ReaderOptions& o) {
  H5Handle file = OpenFile(path);
  if (DetectLayout(file.get(), path) == Format::kHdf5Dsec) {
    return std::make_unique<DsecReader>(path, std::move(file), o);
  }
  return std::make_unique<MvsecReader>(path, std::move(file), o);
}

std::unique_ptr<EventWriter> CreateHdf5Writer(const std::filesystem::path& path,
                                              Resolution resolution) {
  return std::make_unique<Hdf5Writer>(path, resolution);
}

}  // namespace noctua::io::detail

namespace noctua::io {
EventLabelColumns ReadEventLabels(const std::filesystem::path& path) {
  return detail::ReadEventLabelsImpl(path);
}

bool HasEventLabels(const std::filesystem::path& path) {
  const Format format = DetectFormat(path);
  return format == Format::kHdf5Dsec && detail::HasEventLabelsImpl(path);
}
}  // namespace noctua::io
