#pragma once
/// Detection quality harness: adaptive slicing and Hough detection over seeded synthetic scenes,
/// scored against the scenes' exact ground truth.
///
/// Per non-empty slice, the ground truth is taken at the slice's mid time t_mid (halfway between
/// its first and last event). A scene object counts in the slice when at least min_truth_events
/// of the slice's events are its own and at least min_visible_fraction of its box lies on the
/// sensor; its reference box is the box clipped to the sensor (pixel edges at -0.5 and W - 0.5)
/// and its reference centre the clipped box's centre. Detections are matched greedily, closest
/// centroid first, to objects whose reference box contains the detection's centroid, each object
/// and each detection once. A counted object with a match is found; a detection matched to no
/// object is false (one matched to an object that does not count is neither). Errors are over
/// found objects: centroid distance to the reference centre, angle between detected and true
/// velocity, and |detected speed - true speed|.

#include <cstdint>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "core/hough_detector.hpp"
#include "core/slicer.hpp"
#include "core/synth/objects.hpp"

namespace noctua::eval {

struct DetectionEvalParams {
  int scenes = 12;
  /// Scene i is drawn with seed DeriveSeed(seed, "scene/<i>") and rendered with the same seed.
  uint64_t seed = 1;
  synth::SceneParams scene;
  synth::EventParams events;
  Slicer::Params slicer;
  /// Its resolution is replaced by the scene's.
  HoughDetector::Params detector;
  /// After each slice, feed the slicer the median speed of the slice's detections.
  bool feed_speed = true;
  /// Events are fed to the slicer in batches of this size, as a stream would deliver them.
  std::size_t feed_batch = 4096;
  uint32_t min_truth_events = 20;
  double min_visible_fraction = 0.5;

  /// Throws noctua::Error naming the first invalid field (and those of the nested params).
  void Validate() const;
};

struct DetectionReport {
  uint64_t scenes = 0;
  uint64_t slices = 0;  ///< Non-empty slices scored.
  uint64_t events = 0;
  uint64_t truth_objects = 0;  ///< Counted (object, slice) pairs.
  uint64_t found = 0;
  uint64_t detections = 0;
  uint64_t false_detections = 0;
  double found_fraction = 0.0;
  double false_per_slice = 0.0;
  double centroid_error_mean_px = 0.0;
  double centroid_error_median_px = 0.0;
  double direction_error_mean_deg = 0.0;
  double direction_error_median_deg = 0.0;
  double direction_error_p90_deg = 0.0;
  double speed_error_mean_px_s = 0.0;
  double speed_error_median_rel = 0.0;  ///< Median |speed error| / true speed.
  double events_per_slice = 0.0;
  double slice_duration_mean_ms = 0.0;
  double detect_mean_us = 0.0;  ///< Wall time of Detect per slice: its last event to its objects.
  double detect_p99_us = 0.0;
  double detect_max_us = 0.0;
};

/// Runs the harness; deterministic except for the timing fields.
DetectionReport EvaluateDetection(const DetectionEvalParams& params);

/// A Markdown table with one row per (name, report).
std::string MarkdownTable(std::span<const std::pair<std::string, DetectionReport>> rows);

}  // namespace noctua::eval
