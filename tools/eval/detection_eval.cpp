#include "tools/eval/detection_eval.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>

#include "core/check.hpp"
#include "core/random.hpp"

namespace noctua::eval {
namespace {

using Clock = std::chrono::steady_clock;

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

double Mean(const std::vector<double>& v) {
  if (v.empty()) return 0.0;
  double s = 0.0;
  for (const double x : v) s += x;
  return s / static_cast<double>(v.size());
}

/// Angle in degrees between two velocities (90 when either is zero).
double AngleDeg(double ax, double ay, double bx, double by) {
  const double na = std::hypot(ax, ay);
  const double nb = std::hypot(bx, by);
  if (na <= 0.0 || nb <= 0.0) return 90.0;
  const double c = std::clamp((ax * bx + ay * by) / (na * nb), -1.0, 1.0);
  return std::acos(c) * 180.0 / std::numbers::pi;
}

struct Truth {
  double x0, y0, x1, y1;  // reference box (clipped)
  double cx, cy;
  double vx, vy;
  bool counts;
};

struct Pair {
  double distance;
  std::size_t truth;
  std::size_t detection;
};

struct Accumulator {
  DetectionReport report;
  std::vector<double> centroid;
  std::vector<double> direction;
  std::vector<double> speed_abs;
  std::vector<double> speed_rel;
  std::vector<double> detect_us;
  double duration_ms_sum = 0.0;
};

void ScoreSlice(const synth::Scene& scene, EventSpan events, std::span<const int32_t> labels,
                const std::vector<Object>& detections, const DetectionEvalParams& params,
                Accumulator& acc) {
  const int64_t t_mid = events.front().t + (events.back().t - events.front().t) / 2;
  const double w = scene.resolution.width;
  const double h = scene.resolution.height;
  std::vector<uint32_t> own(scene.objects.size(), 0);
  for (const int32_t l : labels) {
    if (l >= 0 && static_cast<std::size_t>(l) < own.size()) ++own[static_cast<std::size_t>(l)];
  }
  std::vector<Truth> truth;
  truth.reserve(scene.objects.size());
  for (std::size_t k = 0; k < scene.objects.size(); ++k) {
    const synth::ObjectState s = synth::StateAt(scene.objects[k], t_mid);
    Truth t{};
    t.x0 = std::max(s.x_min, -0.5);
    t.y0 = std::max(s.y_min, -0.5);
    t.x1 = std::min(s.x_max, w - 0.5);
    t.y1 = std::min(s.y_max, h - 0.5);
    t.cx = 0.5 * (t.x0 + t.x1);
    t.cy = 0.5 * (t.y0 + t.y1);
    t.vx = s.vx_px_s;
    t.vy = s.vy_px_s;
    const double full = (s.x_max - s.x_min) * (s.y_max - s.y_min);
    const double visible = std::max(0.0, t.x1 - t.x0) * std::max(0.0, t.y1 - t.y0);
    t.counts = own[k] >= params.min_truth_events && full > 0.0 &&
               visible >= params.min_visible_fraction * full;
    truth.push_back(t);
    if (t.counts) ++acc.report.truth_objects;
  }
  std::vector<Pair> pairs;
  for (std::size_t d = 0; d < detections.size(); ++d) {
    const Object& o = detections[d];
    for (std::size_t k = 0; k < truth.size(); ++k) {
      const Truth& t = truth[k];
      if (t.x1 < t.x0 || t.y1 < t.y0) continue;
      if (o.cx < t.x0 || o.cx > t.x1 || o.cy < t.y0 || o.cy > t.y1) continue;
      pairs.push_back({std::hypot(o.cx - t.cx, o.cy - t.cy), k, d});
    }
  }
  std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) {
    if (a.distance != b.distance) return a.distance < b.distance;
    if (a.truth != b.truth) return a.truth < b.truth;
    return a.detection < b.detection;
  });
  std::vector<uint8_t> truth_used(truth.size(), 0);
  std::vector<uint8_t> det_used(detections.size(), 0);
  for (const Pair& p : pairs) {
    if (truth_used[p.truth] != 0 || det_used[p.detection] != 0) continue;
    truth_used[p.truth] = 1;
    det_used[p.detection] = 1;
    const Truth& t = truth[p.truth];
    if (!t.counts) continue;
    const Object& o = detections[p.detection];
    ++acc.report.found;
    acc.centroid.push_back(p.distance);
    acc.direction.push_back(AngleDeg(o.vx_px_s, o.vy_px_s, t.vx, t.vy));
    const double true_speed = std::hypot(t.vx, t.vy);
    const double err = std::abs(o.speed_px_s() - true_speed);
    acc.speed_abs.push_back(err);
    if (true_speed > 0.0) acc.speed_rel.push_back(err / true_speed);
  }
  acc.report.detections += detections.size();
  for (const uint8_t used : det_used) {
    if (used == 0) ++acc.report.false_detections;
  }
}

}  // namespace

void DetectionEvalParams::Validate() const {
  NOCTUA_THROW_UNLESS(scenes >= 1, "DetectionEvalParams.scenes = " << scenes << ": expected >= 1");
  NOCTUA_THROW_UNLESS(feed_batch >= 1,
                      "DetectionEvalParams.feed_batch = " << feed_batch << ": expected >= 1");
  NOCTUA_THROW_UNLESS(min_visible_fraction >= 0.0 && min_visible_fraction <= 1.0,
                      "DetectionEvalParams.min_visible_fraction = " << min_visible_fraction
                                                                    << ": expected in [0, 1]");
  scene.Validate();
  events.Validate();
  slicer.Validate();
  detector.Validate();
}

DetectionReport EvaluateDetection(const DetectionEvalParams& params) {
  params.Validate();
  Accumulator acc;
  std::vector<Object> objects;
  objects.reserve(64);
  std::vector<double> speeds;
  for (int s = 0; s < params.scenes; ++s) {
    const uint64_t seed = DeriveSeed(params.seed, "scene/" + std::to_string(s));
    const synth::Scene scene = synth::RandomScene(params.scene, seed);
    const synth::LabelledEvents data = synth::GenerateEvents(scene, params.events, seed);
    HoughDetector::Params dp = params.detector;
    dp.resolution = scene.resolution;
    HoughDetector detector(dp);
    Slicer slicer(params.slicer);
    ++acc.report.scenes;
    acc.report.events += data.events.size();
    std::size_t consumed = 0;  // events of the slices seen so far (the slicer keeps them all)
    auto process = [&]() {
      for (const Slice& slice : slicer.completed()) {
        const EventSpan events = slicer.Events(slice);
        const std::size_t first = consumed;
        consumed += events.size();
        if (events.empty()) continue;
        const auto start = Clock::now();
        detector.Detect(events, objects);
        acc.detect_us.push_back(
            std::chrono::duration<double, std::micro>(Clock::now() - start).count());
        ++acc.report.slices;
        acc.duration_ms_sum += static_cast<double>(slice.duration_us()) / 1000.0;
        ScoreSlice(scene, events,
                   std::span<const int32_t>(data.labels).subspan(first, events.size()), objects,
                   params, acc);
        if (params.feed_speed && !objects.empty()) {
          speeds.clear();
          for (const Object& o : objects) speeds.push_back(o.speed_px_s());
          slicer.SetMeasuredSpeed(Quantile(speeds, 0.5));
        }
      }
    };
    const EventSpan all(data.events);
    for (std::size_t at = 0; at < all.size(); at += params.feed_batch) {
      slicer.Feed(all.subspan(at, std::min(params.feed_batch, all.size() - at)));
      process();
    }
    slicer.Flush();
    process();
    NOCTUA_DEMAND(consumed == data.events.size());
  }
  DetectionReport& r = acc.report;
  const auto slices = static_cast<double>(r.slices);
  r.found_fraction = r.truth_objects > 0
                         ? static_cast<double>(r.found) / static_cast<double>(r.truth_objects)
                         : 0.0;
  r.false_per_slice = r.slices > 0 ? static_cast<double>(r.false_detections) / slices : 0.0;
  r.centroid_error_mean_px = Mean(acc.centroid);
  r.centroid_error_median_px = Quantile(acc.centroid, 0.5);
  r.direction_error_mean_deg = Mean(acc.direction);
  r.direction_error_median_deg = Quantile(acc.direction, 0.5);
  r.direction_error_p90_deg = Quantile(acc.direction, 0.9);
  r.speed_error_mean_px_s = Mean(acc.speed_abs);
  r.speed_error_median_rel = Quantile(acc.speed_rel, 0.5);
  r.events_per_slice = r.slices > 0 ? static_cast<double>(r.events) / slices : 0.0;
  r.slice_duration_mean_ms = r.slices > 0 ? acc.duration_ms_sum / slices : 0.0;
  r.detect_mean_us = Mean(acc.detect_us);
  r.detect_p99_us = Quantile(acc.detect_us, 0.99);
  r.detect_max_us =
      acc.detect_us.empty() ? 0.0 : *std::max_element(acc.detect_us.begin(), acc.detect_us.end());
  return r;
}

std::string MarkdownTable(std::span<const std::pair<std::string, DetectionReport>> rows) {
  std::string out =
      "| config | scenes | slices | events/slice | slice ms | objects | found % | centroid err px "
      "(mean/median) | direction err deg (mean/median/p90) | speed err px/s (mean) | speed err "
      "(median rel) | false/slice | detect us (mean/p99/max) |\n"
      "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  char line[512];
  for (const auto& [name, r] : rows) {
    std::snprintf(line, sizeof(line),
                  "| %s | %llu | %llu | %.0f | %.2f | %llu | %.1f | %.2f / %.2f | %.2f / %.2f / "
                  "%.2f | %.1f | %.1f %% | %.3f | %.0f / %.0f / %.0f |\n",
                  name.c_str(), static_cast<unsigned long long>(r.scenes),
                  static_cast<unsigned long long>(r.slices), r.events_per_slice,
                  r.slice_duration_mean_ms, static_cast<unsigned long long>(r.truth_objects),
                  100.0 * r.found_fraction, r.centroid_error_mean_px, r.centroid_error_median_px,
                  r.direction_error_mean_deg, r.direction_error_median_deg,
                  r.direction_error_p90_deg, r.speed_error_mean_px_s,
                  100.0 * r.speed_error_median_rel, r.false_per_slice, r.detect_mean_us,
                  r.detect_p99_us, r.detect_max_us);
    out += line;
  }
  return out;
}

}  // namespace noctua::eval
