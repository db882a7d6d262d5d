#pragma once
/// Streaming event-file readers and writers (noctua_io).
///
/// A reader yields events in chunks, so memory stays bounded whatever the file's size. Every reader
/// converts to the project's convention: time in microseconds, x right, y down, origin top-left.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/check.hpp"
#include "core/types.hpp"

namespace noctua::io {

/// The event-file formats noctua reads.
enum class Format {
  kText,       ///< "t x y p" per line, t in seconds (Event Camera Dataset).
  kAedat2,     ///< jAER AEDAT 2.0 (DAVIS240, DVS128 address layouts).
  kAedat4,     ///< iniVation AEDAT 4.0 (events stream; LZ4 / Zstd packets).
  kHdf5Dsec,   ///< HDF5, DSEC layout: /events/{t,x,y,p}, /t_offset, /ms_to_idx.
  kHdf5Mvsec,  ///< HDF5, MVSEC layout: /davis/left/events, N x 4 float64 (x, y, t [s], p).
  kEvt2,       ///< Prophesee EVT 2.0 .raw.
  kEvt3,       ///< Prophesee EVT 3.0 .raw.
  kDat,        ///< Prophesee .dat (Event2D, version 2).
  kNpy,        ///< NumPy .npy int32 of shape (4, N): x, y, t [us], p.
};

/// The name used on the command line and in files ("text", "aedat2", ...).
std::string_view FormatName(Format format);
/// Parses a format name; throws noctua::Error naming the accepted names.
Format ParseFormat(std::string_view name);

/// Thrown for a malformed or unreadable file; the message names the file and the position.
class FormatError : public Error {
 public:
  using Error::Error;
};

struct ReaderOptions {
  /// Forces a format instead of detecting it from the content.
  std::optional<Format> format;
  /// Sensor size for formats that do not carry it (text, npy, EVT without geometry); where the file
  /// carries a size, a different value here is an error.
  std::optional<Resolution> resolution;
  /// .npy and AEDAT 2.0 files hold raw jAER addresses (y up, x mirrored for the DAVIS); true turns
  /// .npy coordinates upright as (W-1-x, H-1-y), the EDAT24 hand-task convention.
  bool npy_jaer_raw = true;
};

/// A streaming reader of one event file.
class EventReader {
 public:
  virtual ~EventReader() = default;
  EventReader(const EventReader&) = delete;
  EventReader& operator=(const EventReader&) = delete;

  /// Appends at most max_events events to out; returns how many it appended, 0 at end of stream.
  virtual std::size_t Read(std::vector<Event>& out, std::size_t max_events) = 0;

  [[nodiscard]] Format format() const { return format_; }
  /// Sensor size, from the file where the format carries it, else from the options.
  [[nodiscard]] Resolution resolution() const { return resolution_; }
  [[nodiscard]] const std::filesystem::path& path() const { return path_; }
  /// Non-fatal anomalies met so far (a truncated last word, skipped records), for the report.
  [[nodiscard]] const std::vector<std::string>& warnings() const { return warnings_; }

 protected:
  EventReader(std::filesystem::path path, Format format, Resolution resolution)
      : path_(std::move(path)), format_(format), resolution_(resolution) {}
  void Warn(std::string message) { warnings_.push_back(std::move(message)); }
  /// Picks the sensor size: the file's if it has one (checked against the options), else the
  /// options', else the fallback; throws FormatError when none is known.
  static Resolution ResolveResolution(const std::filesystem::path& path,
                                      std::optional<Resolution> from_file,
                                      const ReaderOptions& options,
                                      std::optional<Resolution> fallback);
  /// Throws FormatError unless e lies on the sensor; where names the record.
  void CheckOnSensor(const Event& e, std::string_view where) const;

  std::filesystem::path path_;
  Format format_;
  Resolution resolution_;
  std::vector<std::string> warnings_;
};

/// Detects the format from the file's first bytes (magic numbers, headers, then text).
Format DetectFormat(const std::filesystem::path& path);

/// Opens a reader for path; throws FormatError for a missing, unreadable or unknown file. At the
/// end of the stream its warnings also say where time ran backwards or jumped by more than ten
/// minutes between two events (damaged timestamps); the events themselves pass unchanged.
std::unique_ptr<EventReader> OpenEvents(const std::filesystem::path& path,
                                        const ReaderOptions& options = {});

/// Reads the whole file into memory (tests and small files only).
std::vector<Event> ReadAllEvents(const std::filesystem::path& path,
                                 const ReaderOptions& options = {},
                                 Resolution* resolution = nullptr);

/// A writer of one event file. Writes to a temporary file beside the target; Close() renames it
/// into place, so an interrupted run never leaves a partial file under the final name.
class EventWriter {
 public:
  virtual ~EventWriter() = default;
  EventWriter(const EventWriter&) = delete;
  EventWriter& operator=(const EventWriter&) = delete;

  virtual void Write(EventSpan events) = 0;
  /// Whether the format keeps a label per event beside the stream (WriteLabels).
  [[nodiscard]] virtual bool SupportsLabels() const { return false; }
  /// Appends one label per event, in the order of the events written: `source` (a small code,
  /// e.g. signal / shot / leak / hot) and `object` (an object id, 0 for none); both spans have
  /// the same length. Labels may be written in any pieces, but once any are written, Close()
  /// demands as many labels as events. Throws noctua::Error where the format keeps no labels.
  virtual void WriteLabels(std::span<const uint8_t> source, std::span<const int32_t> object);
  /// Flushes and renames the file into place. A writer destroyed without Close() removes its
  /// temporary file and leaves any existing file at the target untouched.
  virtual void Close() = 0;

 protected:
  EventWriter() = default;
};

/// The per-event labels an HDF5 event file may carry beside its events (/events/source and
/// /events/object, as EventWriter::WriteLabels wrote them).
struct EventLabelColumns {
  std::vector<uint8_t> source;
  std::vector<int32_t> object;
};

/// Reads every label of an HDF5 event file; throws FormatError when it has none.
EventLabelColumns ReadEventLabels(const std::filesystem::path& path);

/// Whether path is an HDF5 event file (DSEC layout) with per-event labels; false for any other
/// format. Throws FormatError for a missing or unreadable file.
bool HasEventLabels(const std::filesystem::path& path);

/// The formats noctua writes: kText, kHdf5Dsec and kAedat4.
std::unique_ptr<EventWriter> CreateEventWriter(const std::filesystem::path& path, Format format,
                                               Resolution resolution);

}  // namespace noctua::io
