#include "core/slicer.hpp"

#include <algorithm>
#include <cmath>

#include "core/check.hpp"
#include "core/timing.hpp"

namespace noctua {
namespace {

/// t - t0 for t >= t0 without signed overflow.
uint64_t Elapsed(int64_t t, int64_t t0) {
  return static_cast<uint64_t>(t) - static_cast<uint64_t>(t0);
}

class CallTimer {
 public:
  explicit CallTimer(double& seconds) : seconds_(seconds), start_(SteadyClock::now()) {}
  ~CallTimer() { seconds_ += SecondsSince(start_); }
  CallTimer(const CallTimer&) = delete;
  CallTimer& operator=(const CallTimer&) = delete;

 private:
  double& seconds_;
  SteadyClock::time_point start_;
};

}  // namespace

void Slicer::Params::Validate() const {
  NOCTUA_THROW_UNLESS(events_per_slice >= 1, "Slicer::Params.events_per_slice = "
                                                 << events_per_slice << ": expected >= 1");
  NOCTUA_THROW_UNLESS(min_events >= 1,
                      "Slicer::Params.min_events = " << min_events << ": expected >= 1");
  NOCTUA_THROW_UNLESS(min_events <= events_per_slice,
                      "Slicer::Params.min_events = " << min_events
                                                     << ": expected <= events_per_slice ("
                                                     << events_per_slice << ")");
  NOCTUA_THROW_UNLESS(max_events >= events_per_slice,
                      "Slicer::Params.max_events = " << max_events
                                                     << ": expected >= events_per_slice ("
                                                     << events_per_slice << ")");
  NOCTUA_THROW_UNLESS(std::isfinite(reference_speed_px_s) && reference_speed_px_s > 0.0,
                      "Slicer::Params.reference_speed_px_s = " << reference_speed_px_s
                                                               << ": expected a finite value > 0");
  NOCTUA_THROW_UNLESS(
      speed_smoothing >= 0.0 && speed_smoothing < 1.0,
      "Slicer::Params.speed_smoothing = " << speed_smoothing << ": expected a value in [0, 1)");
  NOCTUA_THROW_UNLESS(min_duration_us >= 0,
                      "Slicer::Params.min_duration_us = " << min_duration_us << ": expected >= 0");
  NOCTUA_THROW_UNLESS(max_duration_us > 0 && max_duration_us >= min_duration_us,
                      "Slicer::Params.max_duration_us = "
                          << max_duration_us << ": expected > 0 and >= min_duration_us ("
                          << min_duration_us << ")");
}

Slicer::Slicer() : Slicer(Params{}) {}

Slicer::Slicer(Params params) : params_(params) {
  params_.Validate();
  buffer_.reserve(2 * static_cast<std::size_t>(params_.max_events) + 4096);
  completed_.reserve(64);
  UpdateTarget();
}

void Slicer::Reset() {
  buffer_.clear();
  completed_.clear();
  open_begin_ = 0;
  t_begin_ = 0;
  last_t_ = 0;
  open_last_t_ = 0;
  open_ = false;
  seen_time_ = false;
  has_speed_ = false;
  speed_px_s_ = 0.0;
  next_index_ = 0;
  counters_ = {};
  UpdateTarget();
}

void Slicer::SetMeasuredSpeed(double speed_px_s) {
  NOCTUA_THROW_UNLESS(
      std::isfinite(speed_px_s) && speed_px_s >= 0.0,
      "Slicer::SetMeasuredSpeed: speed_px_s = " << speed_px_s << ": expected finite and >= 0");
  if (has_speed_) {
    const double a = params_.speed_smoothing;
    speed_px_s_ = a * speed_px_s_ + (1.0 - a) * speed_px_s;
  } else {
    speed_px_s_ = speed_px_s;
    has_speed_ = true;
  }
  UpdateTarget();
}

void Slicer::ClearMeasuredSpeed() {
  has_speed_ = false;
  speed_px_s_ = 0.0;
  UpdateTarget();
}

void Slicer::UpdateTarget() {
  if (!has_speed_) {
    target_ = params_.events_per_slice;
    return;
  }
  const auto lo = static_cast<double>(params_.min_events);
  const auto hi = static_cast<double>(params_.max_events);
  double n = hi;
  if (speed_px_s_ > 0.0) {
    n = static_cast<double>(params_.events_per_slice) * params_.reference_speed_px_s / speed_px_s_;
  }
  target_ = static_cast<uint32_t>(std::llround(std::clamp(n, lo, hi)));
}

void Slicer::BeginCall() {
  completed_.clear();
  if (open_begin_ > 0) {
    const auto first = buffer_.begin() + static_cast<std::ptrdiff_t>(open_begin_);
    std::copy(first, buffer_.end(), buffer_.begin());
    buffer_.resize(buffer_.size() - open_begin_);
    open_begin_ = 0;
  }
}

void Slicer::Open(int64_t t_us) {
  open_ = true;
  t_begin_ = t_us;
  open_last_t_ = t_us;
  open_begin_ = buffer_.size();
}

void Slicer::Close(SliceClose reason, int64_t t_end_us) {
  Slice slice;
  slice.index = next_index_++;
  slice.t_begin_us = t_begin_;
  slice.t_end_us = t_end_us;
  slice.begin = open_begin_;
  slice.end = buffer_.size();
  slice.target_events = target_;
  slice.reason = reason;
  ++counters_.slices;
  switch (reason) {
    case SliceClose::kCount:
      ++counters_.by_count;
      break;
    case SliceClose::kMinDuration:
      ++counters_.by_min_duration;
      break;
    case SliceClose::kMaxDuration:
      ++counters_.by_max_duration;
      break;
    case SliceClose::kFlush:
      ++counters_.by_flush;
      break;
  }
  counters_.stage.events_out += slice.size();
  if (slice.empty()) ++counters_.empty_slices;
  if (!slice.empty() || params_.emit_empty) completed_.push_back(slice);
  open_begin_ = buffer_.size();
  t_begin_ = t_end_us;
  open_last_t_ = t_end_us;
}

void Slicer::CloseUpTo(int64_t t_us) {
  const auto min_dur = static_cast<uint64_t>(params_.min_duration_us);
  const auto max_dur = static_cast<uint64_t>(params_.max_duration_us);
  uint32_t empty_run = 0;
  while (open_) {
    const std::size_t count = open_events();
    if (count >= target_ && count > 0) {
      // The target fell to or below the count since the last event (a new speed), or the slice
      // was held to the minimum duration.
      if (Elapsed(open_last_t_, t_begin_) >= min_dur) {
        Close(SliceClose::kCount, open_last_t_);
        continue;
      }
      if (Elapsed(t_us, t_begin_) >= min_dur) {
        Close(SliceClose::kMinDuration, t_begin_ + params_.min_duration_us);
        continue;
      }
    }
    if (Elapsed(t_us, t_begin_) < max_dur) break;
    if (count == 0 && ++empty_run > kMaxEmptyRun) {
      ++counters_.skipped_gaps;
      t_begin_ = t_us;
      open_last_t_ = t_us;
      break;
    }
    Close(SliceClose::kMaxDuration, t_begin_ + params_.max_duration_us);
  }
}

void Slicer::Feed(EventSpan events) {
  const CallTimer timer(counters_.stage.seconds);
  BeginCall();
  counters_.stage.events_in += events.size();
  const auto min_dur = static_cast<uint64_t>(params_.min_duration_us);
  for (const Event& e : events) {
    int64_t t = e.t;
    if (seen_time_ && t < last_t_) {
      ++counters_.out_of_order;
      t = last_t_;
    }
    seen_time_ = true;
    last_t_ = t;
    if (!open_) Open(t);
    CloseUpTo(t);
    buffer_.push_back(e);
    open_last_t_ = t;
    if (open_events() >= target_ && Elapsed(t, t_begin_) >= min_dur) Close(SliceClose::kCount, t);
  }
}

void Slicer::AdvanceTo(int64_t t_us) {
  const CallTimer timer(counters_.stage.seconds);
  BeginCall();
  if (seen_time_ && t_us < last_t_) return;
  seen_time_ = true;
  last_t_ = t_us;
  if (!open_) Open(t_us);
  CloseUpTo(t_us);
}

void Slicer::Flush() {
  const CallTimer timer(counters_.stage.seconds);
  BeginCall();
  if (open_ && open_events() > 0) {
    Close(SliceClose::kFlush, open_last_t_);
    open_ = false;
  }
}

}  // namespace noctua
