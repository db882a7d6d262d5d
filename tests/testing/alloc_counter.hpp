#pragma once
/// Counts heap allocations on the calling thread, for the no-per-event-allocation tests.

#include <cstdint>

namespace noctua::testing {

/// Counts calls to operator new made on this thread while it is alive.
class AllocationCounter {
 public:
  AllocationCounter();
  ~AllocationCounter();
  AllocationCounter(const AllocationCounter&) = delete;
  AllocationCounter& operator=(const AllocationCounter&) = delete;
  [[nodiscard]] uint64_t count() const;

 private:
  uint64_t start_;
};

}  // namespace noctua::testing
