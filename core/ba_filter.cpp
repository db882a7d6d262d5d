#include "core/ba_filter.hpp"

#include <algorithm>
#include <chrono>
#include <cstring>

#include "core/check.hpp"

namespace noctua {

void CorrelationFilter::Params::Validate() const {
  NOCTUA_THROW_UNLESS(window >= 3 && window <= 15 && window % 2 == 1,
                      "filter.window: expected an odd number of pixels in 3..15, got " << window);
  NOCTUA_THROW_UNLESS(k >= 1 && k <= window * window - 1,
                      "filter.k: expected 1.." << window * window - 1 << " neighbours for a "
                                               << window << "x" << window << " window, got " << k);
  NOCTUA_THROW_UNLESS(dt_us >= 1 && dt_us <= (int64_t{1} << 29),
                      "filter.dt_us: expected 1 us .. 536 s, got " << dt_us);
}

CorrelationFilter::CorrelationFilter(Resolution resolution, const Params& params)
    : resolution_(resolution),
      params_(params),
      radius_(params.window / 2),
      stride_(0),
      dt_(static_cast<int32_t>(params.dt_us)) {
  params_.Validate();
  NOCTUA_THROW_UNLESS(resolution.valid(), "filter: invalid sensor size " << resolution.ToString());
  stride_ = resolution.width + 2 * radius_;
  const auto cells =
      static_cast<std::size_t>(stride_) * static_cast<std::size_t>(resolution.height + 2 * radius_);
  surface_[0].assign(cells, kNever);
  if (params_.polarity_aware) surface_[1].assign(cells, kNever);
}

void CorrelationFilter::Reset() {
  for (auto& s : surface_) std::fill(s.begin(), s.end(), kNever);
  has_base_ = false;
  counters_ = {};
}

void CorrelationFilter::Rebase(int64_t new_base) noexcept {
  const int64_t shift = new_base - base_us_;
  for (auto& s : surface_) {
    for (int32_t& v : s) {
      const int64_t moved = static_cast<int64_t>(v) - shift;
      v = moved < kNever ? kNever : static_cast<int32_t>(moved);
    }
  }
  base_us_ = new_base;
}

int32_t CorrelationFilter::Relative(int64_t t) noexcept {
  if (!has_base_) {
    base_us_ = t;
    has_base_ = true;
  }
  int64_t rel = t - base_us_;
  if (rel >= (int64_t{1} << 30)) {
    Rebase(t);
    rel = 0;
  }
  // An event older than the base (out of order input) is clamped to it.
  return rel < 0 ? 0 : static_cast<int32_t>(rel);
}

namespace {

using V4 = int32_t __attribute__((vector_size(16)));

inline V4 Load4(const int32_t* p) noexcept {
  V4 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

/// Number of the side x side cells from row (row stride `stride`) whose time is >= threshold.
/// Rows of 9 are compared four lanes at a time (vector compares give -1 per hit).
template <int kSide>
inline int CountRecent(const int32_t* row, int stride, int32_t threshold) noexcept {
  if constexpr (kSide == 9) {
    const V4 thr = {threshold, threshold, threshold, threshold};
    V4 acc = {0, 0, 0, 0};
    int tail = 0;
    for (int r = 0; r < 9; ++r, row += stride) {
      acc += Load4(row) >= thr;
      acc += Load4(row + 4) >= thr;
      tail += row[8] >= threshold ? 1 : 0;
    }
    return tail - (acc[0] + acc[1] + acc[2] + acc[3]);
  } else {
    int count = 0;
    for (int r = 0; r < kSide; ++r, row += stride) {
      for (int c = 0; c < kSide; ++c) count += row[c] >= threshold ? 1 : 0;
    }
    return count;
  }
}

}  // namespace

template <int kRadius>
bool CorrelationFilter::AcceptFixed(const Event& e) noexcept {
  constexpr int kSide = 2 * kRadius + 1;
  const int32_t t = Relative(e.t);
  std::vector<int32_t>& surface = surface_[params_.polarity_aware && e.on ? 1 : 0];
  int32_t* centre = surface.data() + (e.y + kRadius) * stride_ + (e.x + kRadius);
  const int32_t threshold = t - dt_;
  const bool first = *centre == kNever;
  int count = CountRecent<kSide>(centre - kRadius * stride_ - kRadius, stride_, threshold);
  count -= *centre >= threshold ? 1 : 0;
  *centre = t;
  return count >= params_.k || (first && params_.first_event_passes);
}

bool CorrelationFilter::AcceptGeneric(const Event& e) noexcept {
  const int32_t t = Relative(e.t);
  std::vector<int32_t>& surface = surface_[params_.polarity_aware && e.on ? 1 : 0];
  int32_t* centre = surface.data() + (e.y + radius_) * stride_ + (e.x + radius_);
  const int32_t threshold = t - dt_;
  const bool first = *centre == kNever;
  const int side = 2 * radius_ + 1;
  int count = 0;
  const int32_t* row = centre - radius_ * stride_ - radius_;
  for (int r = 0; r < side; ++r, row += stride_) {
    for (int c = 0; c < side; ++c) count += row[c] >= threshold ? 1 : 0;
  }
  count -= *centre >= threshold ? 1 : 0;
  *centre = t;
  return count >= params_.k || (first && params_.first_event_passes);
}

bool CorrelationFilter::Accept(const Event& e) noexcept {
  switch (radius_) {
    case 1:
      return AcceptFixed<1>(e);
    case 4:
      return AcceptFixed<4>(e);
    default:
      return AcceptGeneric(e);
  }
}

namespace {
template <typename Sink>
void Run(CorrelationFilter& filter, EventSpan in, StageCounters& counters, Sink&& sink) {
  const auto start = std::chrono::steady_clock::now();
  uint64_t kept = 0;
  for (const Event& e : in) {
    const bool pass = filter.Accept(e);
    kept += pass ? 1 : 0;
    sink(e, pass);
  }
  counters.events_in += in.size();
  counters.events_out += kept;
  counters.seconds +=
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}
}  // namespace

void CorrelationFilter::Process(EventSpan in, std::vector<Event>& out) {
  Run(*this, in, counters_, [&out](const Event& e, bool pass) {
    if (pass) out.push_back(e);
  });
}

void CorrelationFilter::Classify(EventSpan in, std::vector<uint8_t>& keep) {
  keep.resize(in.size());
  std::size_t i = 0;
  Run(*this, in, counters_, [&keep, &i](const Event&, bool pass) { keep[i++] = pass ? 1 : 0; });
}

std::string CorrelationFilter::Name() const {
  std::string name;
  if (params_.window == 3 && params_.k == 1) {
    name = "baf";
  } else if (params_.window == 3) {
    name = "stcf k=" + std::to_string(params_.k);
  } else {
    name = "knn" + std::to_string(params_.window) + " k=" + std::to_string(params_.k);
  }
  if (params_.polarity_aware) name += " pol";
  return name;
}

}  // namespace noctua
