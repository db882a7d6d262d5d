#pragma once
/// Corner quality harness: LC-Harris (the paper's literal score and the corrected one) and the
/// eHarris reference on seeded synthetic polygon scenes with exact vertex positions, swept over
/// their thresholds; and the same detectors on a real recording, where only counts are reported.
///
/// Definitions (synthetic scenes, all detectors run on the same events):
///   - A detection is an event the detector marks as a corner (score > threshold).
///   - A detection is a true positive when its pixel centre (x, y) lies within radius_px of some
///     polygon vertex at the detection's own time t (the vertex positions are exact at any t).
///     precision = true positives / detections.
///   - The scene's time is cut into windows [k w, (k + 1) w), w = window_us. A (vertex, window)
///     pair is eligible when, at the window's midpoint, the vertex lies where the detectors can
///     score an event (at least window/2 = 4 px inside every sensor border for 9x9 patches, the
///     widest patch of the three) and it moves at least min_vertex_motion_px within the window
///     (speed times w), so that it can fire events at all. An eligible pair is recalled when at
///     least one detection with t in the window lies within radius_px of that vertex's position at
///     the detection's time. recall = recalled pairs / eligible pairs.
///   - F1 = 2 P R / (P + R) of that precision and recall.
/// Counts are summed over all scenes before the ratios are taken. A scene may have at most 64
/// vertices (the per-event ground truth is a 64-bit set).
///
/// On a real recording there is no ground truth: the harness reports, per detector, the number of
/// corner events, their fraction of all events and their rate per second of recording.

#include <cstdint>
#include <string>
#include <vector>

#include "core/lc_harris.hpp"
#include "core/synth/polygons.hpp"
#include "tools/eval/metrics.hpp"

namespace noctua::eval {

struct CornerEvalOptions {
  int scenes = 4;  ///< Seeded scenes, seeds seed, seed + 1, ...
  uint64_t seed = 1;
  synth::PolygonSceneParams scene;
  synth::PolygonEventParams events;
  double radius_px = 3.5;
  int64_t window_us = 20'000;
  double min_vertex_motion_px = 0.5;
  LcHarris::Params literal;  ///< Its threshold is the "default" row; the sweep uses the lists.
  LcHarris::Params corrected = LcHarris::CorrectedParams();
  EHarris::Params eharris;
  std::vector<double> literal_thresholds = {20, 40, 60, 80, 100, 120, 140, 160, 180, 200, 250};
  std::vector<double> corrected_thresholds = {-400, -300, -250, -200, -180, -160,
                                              -140, -120, -100, -50,  0};
  std::vector<double> eharris_thresholds = {-1, 0, 1, 2, 3, 4, 6, 8, 10, 12, 16};
  /// Throws noctua::Error naming the first invalid field.
  void Validate() const;
};

/// One operating point of a detector.
struct CornerPoint {
  double threshold = 0.0;
  uint64_t detections = 0;
  double kept_fraction = 0.0;        ///< detections / events
  PrecisionRecall precision_counts;  ///< true_positives and false_positives of detections.
  PrecisionRecall recall_counts;     ///< true_positives = recalled, false_negatives = missed pairs.
  [[nodiscard]] double precision() const { return precision_counts.precision(); }
  [[nodiscard]] double recall() const { return recall_counts.recall(); }
  [[nodiscard]] double f1() const;
};

/// A detector's threshold sweep.
struct CornerCurve {
  std::string detector;  ///< "lc-harris paper", "lc-harris corrected", "eharris".
  double default_threshold = 0.0;
  CornerPoint at_default;           ///< At the detector's default threshold.
  std::vector<CornerPoint> points;  ///< One per swept threshold, in the order given.
  [[nodiscard]] const CornerPoint& BestF1() const;
};

struct CornerEvalResult {
  uint64_t events = 0;              ///< Over all scenes.
  uint64_t vertex_windows = 0;      ///< Eligible (vertex, window) pairs over all scenes.
  std::vector<CornerCurve> curves;  ///< lc-harris paper, lc-harris corrected, eharris.
  std::string markdown;             ///< The sweep and a summary as Markdown tables.
};

/// Runs the three detectors over options.scenes seeded scenes; deterministic for a given seed.
CornerEvalResult EvaluateSyntheticCorners(const CornerEvalOptions& options);

/// One detector on a real recording.
struct RecordingCornerRow {
  std::string detector;
  double threshold = 0.0;
  uint64_t events = 0;
  uint64_t corners = 0;
  double corner_fraction = 0.0;  ///< corners / events
  double corners_per_s = 0.0;    ///< corners per second of recording time
};

struct RecordingCornerResult {
  std::string recording;
  double duration_s = 0.0;  ///< Last minus first timestamp.
  std::vector<RecordingCornerRow> rows;
  std::string markdown;
};

/// The three detectors, each at its options' threshold, on events (no ground truth: counts).
RecordingCornerResult EvaluateRecordingCorners(EventSpan events, Resolution resolution,
                                               const std::string& name,
                                               const CornerEvalOptions& options = {});

}  // namespace noctua::eval
