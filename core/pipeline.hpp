#pragma once
/// The paper's perception pipeline composed: background-activity filter, adaptive slicer,
/// randomized-Hough object detection per slice, and LC-Harris corners on the filtered stream.
/// Used alike by `noctua process` on recordings and by the closed loop.

#include <functional>
#include <vector>

#include "core/ba_filter.hpp"
#include "core/hough_detector.hpp"
#include "core/lc_harris.hpp"
#include "core/slicer.hpp"
#include "core/types.hpp"

namespace noctua {

struct PipelineParams {
  CorrelationFilter::Params filter;
  Slicer::Params slicer;
  HoughDetector::Params detector;
  /// LC-Harris with the corrected score, which measures better (results/quality/corners.md).
  LcHarris::Params corners = LcHarris::CorrectedParams();

  bool detect_corners = true;
  /// Feed the median speed of each slice's objects back to the slicer.
  bool adapt_slices = true;

  /// Throws noctua::Error naming the first invalid field (with its section).
  void Validate() const;
};

/// One completed slice with what the detector found in it.
struct SliceReport {
  Slice slice;
  std::vector<Object> objects;
  uint64_t corners = 0;          ///< Corner events among the slice's events.
  double latency_seconds = 0.0;  ///< From the slice's closure to its objects.
};

/// Wall time and counts per stage, for summary.json.
struct PipelineCounters {
  StageCounters filter;
  StageCounters slicer;
  StageCounters detector;
  StageCounters corners;
  uint64_t slices = 0;
  uint64_t objects = 0;
  double max_latency_seconds = 0.0;
  double sum_latency_seconds = 0.0;
};

class Pipeline {
 public:
  /// Called for each completed slice with the slice's (filtered) events.
  using SliceCallback = std::function<void(const SliceReport&, EventSpan slice_events)>;

  Pipeline(Resolution resolution, PipelineParams params);

  /// Feeds raw events in time order; reports every slice this completes. Filtered and corner
  /// events are appended to the optional outputs.
  void Process(EventSpan raw, const SliceCallback& on_slice, std::vector<Event>* filtered = nullptr,
               std::vector<Event>* corners = nullptr);
  /// Closes the open slice at the end of the stream and reports it.
  void Finish(const SliceCallback& on_slice);

  [[nodiscard]] const PipelineParams& params() const { return params_; }
  [[nodiscard]] PipelineCounters counters() const;
  [[nodiscard]] Resolution resolution() const { return resolution_; }

 private:
  void ReportSlices(const SliceCallback& on_slice);

  Resolution resolution_;
  PipelineParams params_;
  CorrelationFilter filter_;
  Slicer slicer_;
  HoughDetector detector_;
  LcHarris corners_;
  std::vector<Event> filtered_;
  std::vector<Event> corner_events_;  ///< Corner events not yet counted into a slice.
  std::size_t corner_cursor_ = 0;
  SliceReport report_;
  std::vector<double> speeds_;
  PipelineCounters counters_;
};

}  // namespace noctua
