#include "core/pipeline.hpp"

#include <algorithm>

#include "core/check.hpp"
#include "core/timing.hpp"

namespace noctua {
namespace {

HoughDetector::Params WithResolution(HoughDetector::Params p, Resolution r) {
  p.resolution = r;
  return p;
}

}  // namespace

void PipelineParams::Validate() const {
  filter.Validate();
  slicer.Validate();
  detector.Validate();
  corners.Validate();
}

Pipeline::Pipeline(Resolution resolution, PipelineParams params)
    : resolution_(resolution),
      params_(std::move(params)),
      filter_(resolution, params_.filter),
      slicer_(params_.slicer),
      detector_(WithResolution(params_.detector, resolution)),
      corners_(resolution, params_.corners) {
  params_.detector.resolution = resolution;
}

void Pipeline::Process(EventSpan raw, const SliceCallback& on_slice, std::vector<Event>* filtered,
                       std::vector<Event>* corners) {
  filtered_.clear();
  filter_.Process(raw, filtered_);
  if (filtered != nullptr) filtered->insert(filtered->end(), filtered_.begin(), filtered_.end());
  if (params_.detect_corners) {
    const std::size_t before = corner_events_.size();
    corners_.Process(filtered_, corner_events_);
    if (corners != nullptr) {
      corners->insert(corners->end(), corner_events_.begin() + static_cast<long>(before),
                      corner_events_.end());
    }
  }
  slicer_.Feed(filtered_);
  ReportSlices(on_slice);
  // The raw stream's time closes slices on time even when the filter keeps nothing (rule 3).
  if (!raw.empty()) {
    slicer_.AdvanceTo(raw.back().t);
    ReportSlices(on_slice);
  }
}

void Pipeline::Finish(const SliceCallback& on_slice) {
  slicer_.Flush();
  ReportSlices(on_slice);
}

void Pipeline::ReportSlices(const SliceCallback& on_slice) {
  for (const Slice& slice : slicer_.completed()) {
    const EventSpan events = slicer_.Events(slice);
    const auto start = SteadyClock::now();
    detector_.Detect(events, report_.objects);
    const double latency = SecondsSince(start);
    report_.slice = slice;
    report_.latency_seconds = latency;
    // The corner events are a subsequence of the filtered stream, which the slices partition in
    // order: walking both together assigns each corner to the slice holding its event.
    uint64_t n = 0;
    for (const Event& e : events) {
      if (corner_cursor_ < corner_events_.size() && corner_events_[corner_cursor_] == e) {
        ++corner_cursor_;
        ++n;
      }
    }
    report_.corners = n;
    ++counters_.slices;
    counters_.objects += report_.objects.size();
    counters_.max_latency_seconds = std::max(counters_.max_latency_seconds, latency);
    counters_.sum_latency_seconds += latency;
    if (params_.adapt_slices && !report_.objects.empty()) {
      // The median object speed, as the detection harness feeds it (results/quality/detection.md).
      speeds_.clear();
      for (const Object& o : report_.objects) speeds_.push_back(o.speed_px_s());
      const auto mid = speeds_.begin() + static_cast<long>(speeds_.size() / 2);
      std::nth_element(speeds_.begin(), mid, speeds_.end());
      slicer_.SetMeasuredSpeed(*mid);
    }
    if (on_slice) on_slice(report_, events);
  }
  // Counted corner events are no longer needed.
  if (corner_cursor_ > 0) {
    corner_events_.erase(corner_events_.begin(),
                         corner_events_.begin() + static_cast<long>(corner_cursor_));
    corner_cursor_ = 0;
  }
}

PipelineCounters Pipeline::counters() const {
  PipelineCounters c = counters_;
  c.filter = filter_.counters();
  c.slicer = slicer_.counters().stage;
  c.detector = detector_.counters().stage;
  c.corners = corners_.counters();
  return c;
}

}  // namespace noctua
