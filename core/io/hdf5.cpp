// PLACEHOLDER (being written this session)
#include "core/io/readers.hpp"
namespace noctua::io::detail {
std::unique_ptr<EventReader> OpenHdf5(const std::filesystem::path& p, const ReaderOptions&) { throw FormatError(p.string() + ": hdf5 reader not built yet"); }
Format DetectHdf5Layout(const std::filesystem::path& p) { throw FormatError(p.string() + ": hdf5 not built yet"); }
std::unique_ptr<EventWriter> CreateHdf5Writer(const std::filesystem::path& p, Resolution) { throw FormatError(p.string() + ": hdf5 writer not built yet"); }
}
