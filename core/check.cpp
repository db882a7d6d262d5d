#include "core/check.hpp"

#include <cstdio>
#include <cstdlib>

namespace noctua::detail {

void Abort(const char* condition, const char* file, int line, const std::string& msg) {
  std::fprintf(stderr, "noctua: internal error: %s failed at %s:%d %s\n", condition, file, line,
               msg.c_str());
  std::abort();
}

}  // namespace noctua::detail
