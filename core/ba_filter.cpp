#include "core/ba_filter.hpp"

#include <algorithm>
#include <array>
#include <cstring>

#include "core/check.hpp"
#include "core/timing.hpp"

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
    // v >= threshold as v > threshold - 1: one vector compare (threshold > kNever + 1 always).
    const int32_t below = threshold - 1;
    const V4 thr = {below, below, below, below};
    V4 acc = {0, 0, 0, 0};
    int tail = 0;
    for (int r = 0; r < 9; ++r, row += stride) {
      acc += Load4(row) > thr;
      acc += Load4(row + 4) > thr;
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

template <int kRadius, bool kFirstPasses, typename Sink>
void CorrelationFilter::Scan(EventSpan in, Sink&& sink) noexcept {
  if (in.empty()) return;
  if (!has_base_) {
    base_us_ = in.front().t;
    has_base_ = true;
  }
  const int radius = kRadius > 0 ? kRadius : radius_;
  const int side = 2 * radius + 1;
  const int stride = stride_;
  const int32_t dt = dt_;
  const int k = params_.k;
  int32_t* const off_surface = surface_[0].data();
  int32_t* const on_surface = params_.polarity_aware ? surface_[1].data() : off_surface;
  const int width = resolution_.width;
  const int height = resolution_.height;
  int64_t base = base_us_;
  for (std::size_t i = 0; i < in.size(); ++i) {
    const Event& e = in[i];
    if (e.x >= width || e.y >= height) [[unlikely]] {
      sink(i, false);  // off the sensor: rejected, the surfaces untouched
      continue;
    }
    int64_t rel = e.t - base;
    if (rel >= (int64_t{1} << 30)) [[unlikely]] {
      Rebase(e.t);
      base = base_us_;
      rel = 0;
    }
    // An event older than the base (out of order input) is clamped to it.
    const int32_t t = rel < 0 ? 0 : static_cast<int32_t>(rel);
    int32_t* centre = (e.on ? on_surface : off_surface) + (e.y + radius) * stride + (e.x + radius);
    const int32_t threshold = t - dt;
    const bool first = kFirstPasses && *centre == kNever;
    const int32_t* corner = centre - radius * stride - radius;
    int count = 0;
    if constexpr (kRadius > 0) {
      count = CountRecent<2 * kRadius + 1>(corner, stride, threshold);
    } else {
      for (int r = 0; r < side; ++r, corner += stride) {
        for (int c = 0; c < side; ++c) count += corner[c] >= threshold ? 1 : 0;
      }
    }
    count -= *centre >= threshold ? 1 : 0;
    *centre = t;
    sink(i, count >= k || first);
  }
}

template <typename Sink>
void CorrelationFilter::Dispatch(EventSpan in, Sink&& sink) noexcept {
  const bool first = params_.first_event_passes;
  switch (radius_) {
    case 1:
      first ? Scan<1, true>(in, sink) : Scan<1, false>(in, sink);
      break;
    case 4:
      first ? Scan<4, true>(in, sink) : Scan<4, false>(in, sink);
      break;
    default:
      first ? Scan<0, true>(in, sink) : Scan<0, false>(in, sink);
      break;
  }
}

bool CorrelationFilter::Accept(const Event& e) noexcept {
  bool passes = false;
  Dispatch(EventSpan(&e, 1), [&passes](std::size_t, bool pass) { passes = pass; });
  return passes;
}

void CorrelationFilter::Process(EventSpan in, std::vector<Event>& out) {
  const auto start = SteadyClock::now();
  // Each block's events are all written to a local buffer, its end advanced by each decision
  // (no branch on a decision, whose pattern on a noisy night no predictor learns), and the
  // kept ones appended.
  constexpr std::size_t kBlock = 512;
  std::array<Event, kBlock> block;
  uint64_t kept_total = 0;
  for (std::size_t begin = 0; begin < in.size(); begin += kBlock) {
    const EventSpan part = in.subspan(begin, std::min(kBlock, in.size() - begin));
    std::size_t kept = 0;
    Dispatch(part, [&](std::size_t i, bool pass) {
      block[kept] = part[i];
      kept += pass ? 1 : 0;
    });
    out.insert(out.end(), block.begin(), block.begin() + static_cast<std::ptrdiff_t>(kept));
    kept_total += kept;
  }
  counters_.events_in += in.size();
  counters_.events_out += kept_total;
  counters_.seconds += SecondsSince(start);
}

void CorrelationFilter::Classify(EventSpan in, std::vector<uint8_t>& keep) {
  const auto start = SteadyClock::now();
  keep.resize(in.size());
  uint8_t* const dst = keep.data();
  uint64_t kept = 0;
  Dispatch(in, [&](std::size_t i, bool pass) {
    dst[i] = pass ? 1 : 0;
    kept += pass ? 1 : 0;
  });
  counters_.events_in += in.size();
  counters_.events_out += kept;
  counters_.seconds += SecondsSince(start);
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
