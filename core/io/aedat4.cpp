// PLACEHOLDER (being written this session)
#include "core/io/readers.hpp"
namespace noctua::io::detail {
std::unique_ptr<EventReader> OpenAedat4(const std::filesystem::path& p, const ReaderOptions&) { throw FormatError(p.string() + ": AEDAT 4.0 reader not built yet"); }
}
