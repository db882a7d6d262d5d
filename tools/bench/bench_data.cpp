#include "tools/bench/bench_data.hpp"

#include <cstdlib>
#include <filesystem>
#include <map>
#include <mutex>
#include <string>

#include "core/io/event_reader.hpp"

namespace noctua::bench {

const Recording& LoadRecording(std::string_view rel) {
  static std::mutex mutex;
  static std::map<std::string, Recording, std::less<>> cache;
  const std::lock_guard lock(mutex);
  if (auto it = cache.find(rel); it != cache.end()) return it->second;
  const char* env = std::getenv("NOCTUA_REAL_DATA_DIR");
  const std::filesystem::path root = env != nullptr ? env : NOCTUA_REAL_DATA_DIR;
  Recording rec;
  rec.events = io::ReadAllEvents(root / rel, {}, &rec.resolution);
  return cache.emplace(std::string(rel), std::move(rec)).first->second;
}

}  // namespace noctua::bench
