// PLACEHOLDER (being written this session)
#include "core/io/readers.hpp"
namespace noctua::io::detail {
std::unique_ptr<EventReader> OpenEvt(const std::filesystem::path& p, Format, const ReaderOptions&) { throw FormatError(p.string() + ": evt reader not built yet"); }
}
