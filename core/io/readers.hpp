#pragma once
/// Per-format factories behind OpenEvents and CreateEventWriter (internal to noctua_io).

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "core/io/event_reader.hpp"

namespace noctua::io::detail {

std::unique_ptr<EventReader> OpenText(const std::filesystem::path& path, const ReaderOptions& o);
std::unique_ptr<EventReader> OpenAedat2(const std::filesystem::path& path, const ReaderOptions& o);
std::unique_ptr<EventReader> OpenAedat4(const std::filesystem::path& path, const ReaderOptions& o);
/// Opens either HDF5 layout; the reader's format() says which one the file has.
std::unique_ptr<EventReader> OpenHdf5(const std::filesystem::path& path, const ReaderOptions& o);
/// kHdf5Dsec or kHdf5Mvsec from the datasets present; throws FormatError for neither.
Format DetectHdf5Layout(const std::filesystem::path& path);
/// Opens EVT 2.0 or EVT 3.0 (format says which).
std::unique_ptr<EventReader> OpenEvt(const std::filesystem::path& path, Format format,
                                     const ReaderOptions& o);
std::unique_ptr<EventReader> OpenDat(const std::filesystem::path& path, const ReaderOptions& o);
std::unique_ptr<EventReader> OpenNpy(const std::filesystem::path& path, const ReaderOptions& o);

std::unique_ptr<EventWriter> CreateTextWriter(const std::filesystem::path& path,
                                              Resolution resolution);
std::unique_ptr<EventWriter> CreateHdf5Writer(const std::filesystem::path& path,
                                              Resolution resolution);
std::unique_ptr<EventWriter> CreateAedat4Writer(const std::filesystem::path& path,
                                                Resolution resolution);

/// The sensor size in noctua's first text-file line "# sensor WxH", or nothing for another line.
std::optional<Resolution> ParseTextSensorComment(std::string_view line);

/// n with a comma between each group of three digits ("51,688"), for counts in messages.
std::string Thousands(uint64_t n);

/// Text from a file, fit for an error message: printable ASCII kept, every other byte written
/// \xNN, and at most max_chars of it followed by "..." (a damaged line may be long binary junk).
std::string Printable(std::string_view text, std::size_t max_chars = 60);

/// The temporary sibling a writer fills before renaming it to path.
std::filesystem::path TemporaryPathFor(const std::filesystem::path& path);

/// Renames a writer's finished temporary file to path; throws noctua::Error naming both when
/// that fails (the temporary is left for the writer to discard).
void MoveIntoPlace(const std::filesystem::path& tmp, const std::filesystem::path& path);

}  // namespace noctua::io::detail
