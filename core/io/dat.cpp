// PLACEHOLDER (being written this session)
#include "core/io/readers.hpp"
namespace noctua::io::detail {
std::unique_ptr<EventReader> OpenDat(const std::filesystem::path& p, const ReaderOptions&) { throw FormatError(p.string() + ": dat reader not built yet"); }
}
