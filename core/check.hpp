#pragma once
/// Error reporting: NOCTUA_THROW_UNLESS for bad input, NOCTUA_DEMAND for broken invariants.

#include <sstream>
#include <stdexcept>
#include <string>

namespace noctua {

/// Thrown for bad input: a bad parameter, a malformed file, an impossible request.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

namespace detail {
[[noreturn]] void Abort(const char* condition, const char* file, int line, const std::string& msg);
}  // namespace detail

}  // namespace noctua

/// Throws noctua::Error with the streamed message when cond is false.
#define NOCTUA_THROW_UNLESS(cond, msg)          \
  do {                                          \
    if (!(cond)) {                              \
      std::ostringstream noctua_msg_;           \
      noctua_msg_ << msg; /* NOLINT */          \
      throw ::noctua::Error(noctua_msg_.str()); \
    }                                           \
  } while (false)

/// Aborts with a message when an internal invariant does not hold (a bug, never bad input).
#define NOCTUA_DEMAND(cond)                                              \
  do {                                                                   \
    if (!(cond)) ::noctua::detail::Abort(#cond, __FILE__, __LINE__, ""); \
  } while (false)
