#pragma once
/// Value types shared by every stage: events, sensor sizes, spans of events.

#include <cstdint>
#include <span>
#include <string>

namespace noctua {

/// One change-detection event. Time in microseconds; x to the right, y down, origin top-left.
struct Event {
  int64_t t = 0;
  uint16_t x = 0;
  uint16_t y = 0;
  bool on = false;  ///< true for an ON (brighter) event, false for OFF.

  friend bool operator==(const Event&, const Event&) = default;
};
static_assert(sizeof(Event) == 16, "Event is expected to pack into 16 bytes");

using EventSpan = std::span<const Event>;

/// Sensor size in pixels.
struct Resolution {
  int width = 0;
  int height = 0;

  [[nodiscard]] bool valid() const { return width > 0 && height > 0; }
  [[nodiscard]] bool Contains(const Event& e) const { return e.x < width && e.y < height; }
  [[nodiscard]] std::size_t pixels() const {
    return static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  }
  [[nodiscard]] std::string ToString() const {
    return std::to_string(width) + "x" + std::to_string(height);
  }
  friend bool operator==(const Resolution&, const Resolution&) = default;
};

/// The largest sensor side noctua accepts, in pixels: above every event camera made (the largest
/// are 1280 x 960), and small enough that the per-pixel state of the stages fits in memory. A
/// larger size, read from a damaged header or given by mistake, is an error rather than gigabytes
/// of buffers.
inline constexpr int kMaxSensorSide = 4096;

/// The DAVIS-240's pixel array, the project's default sensor.
inline constexpr Resolution kDavis240{240, 180};

/// Counters every stage keeps: events in, events out, and processing time.
struct StageCounters {
  uint64_t events_in = 0;
  uint64_t events_out = 0;
  double seconds = 0.0;
};

}  // namespace noctua
