#include "tools/eval/corner_eval.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>
#include <functional>
#include <sstream>

#include "core/check.hpp"

namespace noctua::eval {
namespace {

constexpr const char* kLiteralName = "lc-harris paper";
constexpr const char* kCorrectedName = "lc-harris corrected";
constexpr const char* kEHarrisName = "eharris";

/// Per-scene ground truth, shared by every detector and threshold.
struct SceneTruth {
  std::vector<Event> events;
  std::vector<uint64_t> near;      ///< Per event: the vertices within radius at its time.
  std::vector<uint64_t> eligible;  ///< Per window: the eligible vertices.
};

SceneTruth BuildTruth(const CornerEvalOptions& o, uint64_t seed, int border) {
  SceneTruth truth;
  const synth::PolygonScene scene = synth::RandomPolygonScene(o.scene, seed);
  truth.events = synth::GeneratePolygonEvents(scene, o.events);
  std::vector<synth::TrueVertex> vertices;
  synth::VerticesAt(scene, 0.0, vertices);
  NOCTUA_THROW_UNLESS(vertices.size() <= 64, "corner_eval: a scene has " << vertices.size()
                                                                         << " vertices, at most "
                                                                            "64 are supported");
  const double r2 = o.radius_px * o.radius_px;
  truth.near.resize(truth.events.size());
  for (std::size_t i = 0; i < truth.events.size(); ++i) {
    const Event& e = truth.events[i];
    synth::VerticesAt(scene, static_cast<double>(e.t) * 1e-6, vertices);
    uint64_t bits = 0;
    for (std::size_t v = 0; v < vertices.size(); ++v) {
      const double dx = vertices[v].position.x - e.x;
      const double dy = vertices[v].position.y - e.y;
      if (dx * dx + dy * dy <= r2) bits |= uint64_t{1} << v;
    }
    truth.near[i] = bits;
  }
  const double window_s = static_cast<double>(o.window_us) * 1e-6;
  const auto windows = static_cast<std::size_t>(std::ceil(scene.duration_s / window_s));
  truth.eligible.assign(windows, 0);
  const Resolution res = scene.resolution;
  for (std::size_t w = 0; w < windows; ++w) {
    const double mid = (static_cast<double>(w) + 0.5) * window_s;
    if (mid >= scene.duration_s) continue;
    synth::VerticesAt(scene, mid, vertices);
    uint64_t bits = 0;
    for (std::size_t v = 0; v < vertices.size(); ++v) {
      const synth::Vec2 p = vertices[v].position;
      const double speed = std::hypot(vertices[v].velocity_pps.x, vertices[v].velocity_pps.y);
      const bool inside = p.x >= border && p.y >= border && p.x <= res.width - 1 - border &&
                          p.y <= res.height - 1 - border;
      if (inside && speed * window_s >= o.min_vertex_motion_px) bits |= uint64_t{1} << v;
    }
    truth.eligible[w] = bits;
  }
  return truth;
}

/// Adds the counts of one scene at one threshold to point.
void Accumulate(const SceneTruth& truth, const std::vector<double>& scores, int64_t window_us,
                double threshold, CornerPoint& point, std::vector<uint64_t>& hit) {
  hit.assign(truth.eligible.size(), 0);
  for (std::size_t i = 0; i < scores.size(); ++i) {
    if (!(scores[i] > threshold)) continue;
    ++point.detections;
    const uint64_t near = truth.near[i];
    if (near != 0) {
      ++point.precision_counts.true_positives;
    } else {
      ++point.precision_counts.false_positives;
    }
    const auto w = static_cast<std::size_t>(truth.events[i].t / window_us);
    if (w < hit.size()) hit[w] |= near;
  }
  for (std::size_t w = 0; w < hit.size(); ++w) {
    const auto recalled = static_cast<uint64_t>(std::popcount(hit[w] & truth.eligible[w]));
    const auto eligible = static_cast<uint64_t>(std::popcount(truth.eligible[w]));
    point.recall_counts.true_positives += recalled;
    point.recall_counts.false_negatives += eligible - recalled;
  }
}

std::string Fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

std::string Threshold(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

void Row(std::ostringstream& md, const std::string& name, const CornerPoint& p, const char* note) {
  md << "| " << name << " | " << Threshold(p.threshold) << " | " << p.detections << " | "
     << Fixed(100.0 * p.kept_fraction, 1) << " % | " << Fixed(p.precision(), 3) << " | "
     << Fixed(p.recall(), 3) << " | " << Fixed(p.f1(), 3) << " | " << note << " |\n";
}

}  // namespace

void CornerEvalOptions::Validate() const {
  NOCTUA_THROW_UNLESS(scenes >= 1 && scenes <= 10'000,
                      "corner_eval.scenes: expected 1..10000, got " << scenes);
  NOCTUA_THROW_UNLESS(std::isfinite(radius_px) && radius_px > 0.0,
                      "corner_eval.radius_px: expected a positive distance, got " << radius_px);
  NOCTUA_THROW_UNLESS(window_us >= 1, "corner_eval.window_us: expected >= 1 us, got " << window_us);
  NOCTUA_THROW_UNLESS(
      min_vertex_motion_px >= 0.0,
      "corner_eval.min_vertex_motion_px: expected >= 0, got " << min_vertex_motion_px);
  NOCTUA_THROW_UNLESS(literal.score == LcScore::kPaperLiteral,
                      "corner_eval.literal.score: expected kPaperLiteral");
  NOCTUA_THROW_UNLESS(corrected.score == LcScore::kCorrected,
                      "corner_eval.corrected.score: expected kCorrected");
  literal.Validate();
  corrected.Validate();
  eharris.Validate();
  scene.Validate();
  events.Validate();
}

double CornerPoint::f1() const {
  const double p = precision();
  const double r = recall();
  return p + r > 0.0 ? 2.0 * p * r / (p + r) : 0.0;
}

const CornerPoint& CornerCurve::BestF1() const {
  NOCTUA_DEMAND(!points.empty());
  return *std::max_element(
      points.begin(), points.end(),
      [](const CornerPoint& a, const CornerPoint& b) { return a.f1() < b.f1(); });
}

CornerEvalResult EvaluateSyntheticCorners(const CornerEvalOptions& options) {
  options.Validate();
  const int border =
      std::max({options.literal.window, options.corrected.window, options.eharris.window}) / 2;
  struct Detector {
    const char* name;
    double default_threshold;
    const std::vector<double>* thresholds;
    std::function<void(const std::vector<Event>&, Resolution, std::vector<double>&)> score;
  };
  const std::vector<Detector> detectors = {
      {kLiteralName, options.literal.EffectiveThreshold(), &options.literal_thresholds,
       [&](const std::vector<Event>& ev, Resolution res, std::vector<double>& s) {
         LcHarris(res, options.literal).ScoreAll(ev, s);
       }},
      {kCorrectedName, options.corrected.EffectiveThreshold(), &options.corrected_thresholds,
       [&](const std::vector<Event>& ev, Resolution res, std::vector<double>& s) {
         LcHarris(res, options.corrected).ScoreAll(ev, s);
       }},
      {kEHarrisName, options.eharris.threshold, &options.eharris_thresholds,
       [&](const std::vector<Event>& ev, Resolution res, std::vector<double>& s) {
         EHarris(res, options.eharris).ScoreAll(ev, s);
       }},
  };

  CornerEvalResult result;
  for (const Detector& d : detectors) {
    CornerCurve curve;
    curve.detector = d.name;
    curve.default_threshold = d.default_threshold;
    curve.at_default.threshold = d.default_threshold;
    for (double t : *d.thresholds) curve.points.push_back(CornerPoint{t, 0, 0.0, {}, {}});
    result.curves.push_back(std::move(curve));
  }

  std::vector<double> scores;
  std::vector<uint64_t> hit;
  for (int s = 0; s < options.scenes; ++s) {
    const SceneTruth truth = BuildTruth(options, options.seed + static_cast<uint64_t>(s), border);
    result.events += truth.events.size();
    for (uint64_t bits : truth.eligible) {
      result.vertex_windows += static_cast<uint64_t>(std::popcount(bits));
    }
    for (std::size_t k = 0; k < detectors.size(); ++k) {
      detectors[k].score(truth.events, options.scene.resolution, scores);
      CornerCurve& curve = result.curves[k];
      Accumulate(truth, scores, options.window_us, curve.at_default.threshold, curve.at_default,
                 hit);
      for (CornerPoint& p : curve.points) {
        Accumulate(truth, scores, options.window_us, p.threshold, p, hit);
      }
    }
  }
  for (CornerCurve& curve : result.curves) {
    const double n = static_cast<double>(std::max<uint64_t>(result.events, 1));
    curve.at_default.kept_fraction = static_cast<double>(curve.at_default.detections) / n;
    for (CornerPoint& p : curve.points) p.kept_fraction = static_cast<double>(p.detections) / n;
  }

  std::ostringstream md;
  md << "Synthetic polygons: " << options.scenes << " scenes (seeds " << options.seed << ".."
     << options.seed + static_cast<uint64_t>(options.scenes) - 1 << "), " << result.events
     << " events, " << result.vertex_windows << " eligible (vertex, " << options.window_us / 1000
     << " ms window) pairs; a detection is correct within " << Threshold(options.radius_px)
     << " px of a true vertex at its time.\n\n";
  md << "| detector | threshold | corners | kept | precision | recall | F1 | |\n";
  md << "|---|---|---|---|---|---|---|---|\n";
  for (const CornerCurve& curve : result.curves) {
    const CornerPoint& best = curve.BestF1();
    for (const CornerPoint& p : curve.points) {
      Row(md, curve.detector, p, &p == &best ? "best F1" : "");
    }
  }
  md << "\nAt the default thresholds:\n\n";
  md << "| detector | threshold | corners | kept | precision | recall | F1 | |\n";
  md << "|---|---|---|---|---|---|---|---|\n";
  for (const CornerCurve& curve : result.curves)
    Row(md, curve.detector, curve.at_default, "default");
  result.markdown = md.str();
  return result;
}

RecordingCornerResult EvaluateRecordingCorners(EventSpan events, Resolution resolution,
                                               const std::string& name,
                                               const CornerEvalOptions& options) {
  options.literal.Validate();
  options.corrected.Validate();
  options.eharris.Validate();
  RecordingCornerResult result;
  result.recording = name;
  if (!events.empty()) {
    result.duration_s = static_cast<double>(events.back().t - events.front().t) * 1e-6;
  }
  std::vector<Event> corners;
  corners.reserve(events.size());
  const auto add = [&](const char* detector, double threshold) {
    RecordingCornerRow row;
    row.detector = detector;
    row.threshold = threshold;
    row.events = events.size();
    row.corners = corners.size();
    row.corner_fraction =
        events.empty() ? 0.0
                       : static_cast<double>(corners.size()) / static_cast<double>(events.size());
    row.corners_per_s =
        result.duration_s > 0.0 ? static_cast<double>(corners.size()) / result.duration_s : 0.0;
    result.rows.push_back(row);
    corners.clear();
  };
  LcHarris(resolution, options.literal).Process(events, corners);
  add(kLiteralName, options.literal.EffectiveThreshold());
  LcHarris(resolution, options.corrected).Process(events, corners);
  add(kCorrectedName, options.corrected.EffectiveThreshold());
  EHarris(resolution, options.eharris).Process(events, corners);
  add(kEHarrisName, options.eharris.threshold);

  std::ostringstream md;
  md << name << ": " << events.size() << " events over " << Fixed(result.duration_s * 1e3, 1)
     << " ms. No ground truth: corner-event counts and rates only.\n\n";
  md << "| detector | threshold | corner events | of all events | corner events/s |\n";
  md << "|---|---|---|---|---|\n";
  for (const RecordingCornerRow& r : result.rows) {
    md << "| " << r.detector << " | " << Threshold(r.threshold) << " | " << r.corners << " | "
       << Fixed(100.0 * r.corner_fraction, 1) << " % | " << Fixed(r.corners_per_s, 0) << " |\n";
  }
  result.markdown = md.str();
  return result;
}

}  // namespace noctua::eval
