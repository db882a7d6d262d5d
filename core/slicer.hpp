#pragma once
/// Adaptive slicing: groups a filtered event stream into slices of N events, where N follows the
/// measured image speed of the tracked objects, bounded by minimum and maximum slice durations.
///
/// Timing rules (t_begin is the opening time of the open slice, N the target in force):
///  1. Count: the event that brings the slice to N events closes it when it comes at least
///     min_duration_us after t_begin; the slice is [t_begin, t_end = that event's time], and the
///     next slice opens at the same time (later events with the same timestamp go to the next).
///  2. Minimum duration: a slice that reaches N events earlier than min_duration_us keeps every
///     event before t_begin + min_duration_us and closes at exactly that time, which then opens the
///     next slice. The closure is seen when an event at or after that time arrives, or on
///     AdvanceTo() to a time at or after it.
///  3. Maximum duration: a slice still open at t_begin + max_duration_us closes there with the
///     events it has, even none, when an event at or after that time arrives or on AdvanceTo(); a
///     quiet stream thus yields a slice every max_duration_us. After kMaxEmptyRun consecutive
///     empty slices in one gap, the slicer jumps to the new time (counted as a skipped gap).
///  4. Flush() closes the open slice at its last event's time when it holds any event; the next
///     event (or AdvanceTo) opens a new slice at its own time. The first slice opens at the first
///     event or AdvanceTo time.
/// Events must come sorted by time; an earlier event is kept in the open slice, timed as the
/// latest time seen, and counted.
///
/// The target N = events_per_slice * reference_speed_px_s / speed, rounded and clamped to
/// [min_events, max_events]: faster motion, shorter slices. With no measured speed N is
/// events_per_slice. A new speed applies to the open slice from the next call on.

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "core/types.hpp"

namespace noctua {

/// Why a slice was closed.
enum class SliceClose : uint8_t {
  kCount,        ///< Reached the target count (rule 1).
  kMinDuration,  ///< Reached the target count early and was held to the minimum duration (rule 2).
  kMaxDuration,  ///< Ran out of time before reaching the count (rule 3).
  kFlush,        ///< Closed by Flush() (rule 4).
};

/// A completed slice: the events [begin, end) of Slicer::buffer() and its time range.
struct Slice {
  uint64_t index = 0;          ///< 0 for the first slice after construction or Reset().
  int64_t t_begin_us = 0;      ///< Opening time.
  int64_t t_end_us = 0;        ///< Closing time, per the timing rules.
  std::size_t begin = 0;       ///< First event's index in Slicer::buffer().
  std::size_t end = 0;         ///< One past the last event's index.
  uint32_t target_events = 0;  ///< The target N in force when the slice closed.
  SliceClose reason = SliceClose::kCount;

  [[nodiscard]] std::size_t size() const { return end - begin; }
  [[nodiscard]] bool empty() const { return end == begin; }
  [[nodiscard]] int64_t duration_us() const { return t_end_us - t_begin_us; }
};

/// The slicer's counters: events in and out (in closed slices), time, and slices by reason.
struct SlicerCounters {
  StageCounters stage;
  uint64_t slices = 0;
  uint64_t by_count = 0;
  uint64_t by_min_duration = 0;
  uint64_t by_max_duration = 0;
  uint64_t by_flush = 0;
  uint64_t empty_slices = 0;  ///< Closed slices that held no event.
  uint64_t out_of_order = 0;  ///< Events earlier than an event or AdvanceTo time before them.
  uint64_t skipped_gaps = 0;  ///< Gaps longer than kMaxEmptyRun empty slices, jumped over.
};

/// Adaptive event slicer; the completed slices are index ranges into an internal buffer.
class Slicer {
 public:
  struct Params {
    /// N when no speed is measured, and at the reference speed.
    uint32_t events_per_slice = 2000;
    /// Lower clamp of the adaptive N.
    uint32_t min_events = 500;
    /// Upper clamp of the adaptive N. It bounds the detector's work per slice, which grows with
    /// the slice's events: slow motion asks for long slices, and at 8,000 events slider_depth's
    /// slices took 1.45 ms to detect, at 4,000 about 0.7 ms (results/README.md). A slice still
    /// exceeds N when min_duration_us has not passed (event rates above N per millisecond).
    uint32_t max_events = 4000;
    /// The image speed (px/s) at which N equals events_per_slice. The detection harness chose it
    /// (with max_events 8,000, which its slices never reached): on its scenes (150-900 px/s
    /// objects) 500 px/s gave ~7 ms slices and a mean direction error of 5.1 deg, 750 px/s
    /// ~10 ms slices and 3.1 deg (sub-pixel motion per slice is unobservable).
    double reference_speed_px_s = 750.0;
    /// Weight of the previous estimate when a speed is fed (0: use the latest measurement only).
    double speed_smoothing = 0.0;
    /// A slice is not closed by count before it lasts this long (1 ms).
    int64_t min_duration_us = 1000;
    /// A slice is closed when it lasts this long, whatever its count (50 ms: 20 slices/s at least).
    int64_t max_duration_us = 50000;
    /// When false, slices closed with no event are counted but not reported in completed().
    bool emit_empty = true;

    /// Throws noctua::Error naming the first invalid field.
    void Validate() const;
  };

  /// Empty slices reported in one gap before the slicer jumps ahead (rule 3).
  static constexpr uint32_t kMaxEmptyRun = 1024;

  /// A slicer with the default parameters.
  Slicer();
  /// Validates params (throws noctua::Error naming the field).
  explicit Slicer(Params params);

  /// Appends events (sorted by time); completed() then holds the slices they closed.
  void Feed(EventSpan events);
  /// Declares that no event earlier than t_us will come; closes the slices whose time ran out.
  void AdvanceTo(int64_t t_us);
  /// Closes the open slice if it holds any event (end of stream).
  void Flush();
  /// Back to the state after construction: no open slice, no speed, counters zero.
  void Reset();

  /// Feeds the measured image speed of the tracked objects (px/s, finite, >= 0; 0 gives
  /// max_events); throws noctua::Error otherwise.
  void SetMeasuredSpeed(double speed_px_s);
  /// Forgets the measured speed: N goes back to events_per_slice.
  void ClearMeasuredSpeed();

  /// The slices closed by the last Feed/AdvanceTo/Flush call, valid until the next such call.
  [[nodiscard]] std::span<const Slice> completed() const { return completed_; }
  /// The events of a slice from completed().
  [[nodiscard]] EventSpan Events(const Slice& slice) const {
    return EventSpan(buffer_).subspan(slice.begin, slice.size());
  }
  /// The internal event buffer the slices index.
  [[nodiscard]] EventSpan buffer() const { return buffer_; }

  /// The target N in force.
  [[nodiscard]] uint32_t target_events() const { return target_; }
  /// The smoothed speed estimate (px/s), or a negative value when none is set.
  [[nodiscard]] double speed_estimate_px_s() const { return has_speed_ ? speed_px_s_ : -1.0; }
  /// Events in the open slice.
  [[nodiscard]] std::size_t open_events() const { return buffer_.size() - open_begin_; }
  /// Whether a slice is open (an event or AdvanceTo time has been seen since the last Flush).
  [[nodiscard]] bool is_open() const { return open_; }
  /// The open slice's opening time (meaningful when is_open()).
  [[nodiscard]] int64_t open_begin_us() const { return t_begin_; }

  [[nodiscard]] const Params& params() const { return params_; }
  [[nodiscard]] const SlicerCounters& counters() const { return counters_; }

 private:
  void BeginCall();
  void Open(int64_t t_us);
  void CloseUpTo(int64_t t_us);
  void Close(SliceClose reason, int64_t t_end_us);
  void UpdateTarget();

  Params params_;
  std::vector<Event> buffer_;
  std::vector<Slice> completed_;
  std::size_t open_begin_ = 0;
  int64_t t_begin_ = 0;
  int64_t last_t_ = 0;       // Latest event or AdvanceTo time seen.
  int64_t open_last_t_ = 0;  // Latest (clamped) event time in the open slice, else its opening.
  bool open_ = false;
  bool seen_time_ = false;
  bool has_speed_ = false;
  double speed_px_s_ = 0.0;
  uint32_t target_ = 0;
  uint64_t next_index_ = 0;
  SlicerCounters counters_;
};

}  // namespace noctua
