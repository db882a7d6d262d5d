#include "core/synth/objects.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <numeric>

#include "core/check.hpp"
#include "core/random.hpp"

namespace noctua::synth {
namespace {

constexpr double kUsPerS = 1e6;
constexpr int64_t kMaxDurationUs = 3600LL * 1000 * 1000;  // an hour
constexpr double kMaxCoordinatePx = 1e6;
constexpr double kMaxSpeedPxS = 1e6;

double CentreX(const MovingObject& o, double t_us) { return o.x0_px + o.vx_px_s * t_us / kUsPerS; }
double CentreY(const MovingObject& o, double t_us) { return o.y0_px + o.vy_px_s * t_us / kUsPerS; }

/// Signed distance (negative inside) from the offset (dx, dy) to the shape centred at the origin;
/// exact for rectangles, first order in the distance for ellipses (exact on the boundary).
double SignedDistance(const MovingObject& o, double dx, double dy) {
  if (o.shape == Shape::kRectangle) {
    const double qx = std::abs(dx) - o.half_width_px;
    const double qy = std::abs(dy) - o.half_height_px;
    const double ox = std::max(qx, 0.0);
    const double oy = std::max(qy, 0.0);
    const double outside = std::sqrt(ox * ox + oy * oy);
    return outside + std::min(std::max(qx, qy), 0.0);
  }
  const double a2 = o.half_width_px * o.half_width_px;
  const double b2 = o.half_height_px * o.half_height_px;
  const double f = dx * dx / a2 + dy * dy / b2 - 1.0;
  const double gx = dx / a2;
  const double gy = dy / b2;
  const double grad = 2.0 * std::sqrt(gx * gx + gy * gy);
  if (grad < 1e-12) return -std::numeric_limits<double>::max();
  return f / grad;
}

double Coverage(const MovingObject& o, double x, double y, double t_us, double blur) {
  const double d = SignedDistance(o, x - CentreX(o, t_us), y - CentreY(o, t_us));
  return std::clamp(0.5 - d / blur, 0.0, 1.0);
}

/// Log intensity of the pixel at time t (background 0), and the object whose coverage changed
/// most between t0 and t1 (the label of the events this change makes).
struct PixelChange {
  double l0 = 0.0;
  double l1 = 0.0;
  int32_t label = kNoiseLabel;
};

PixelChange Change(const Scene& scene, double x, double y, double t0, double t1, double blur) {
  PixelChange c;
  double best = 0.0;
  for (std::size_t k = 0; k < scene.objects.size(); ++k) {
    const MovingObject& o = scene.objects[k];
    const double c0 = Coverage(o, x, y, t0, blur);
    const double c1 = Coverage(o, x, y, t1, blur);
    c.l0 += c0 * (o.contrast - c.l0);
    c.l1 += c1 * (o.contrast - c.l1);
    const double change = std::abs(c1 - c0) * std::abs(o.contrast);
    if (change > 0.0 && change >= best) {
      best = change;
      c.label = static_cast<int32_t>(k);
    }
  }
  return c;
}

double LogAt(const Scene& scene, double x, double y, double t_us, double blur) {
  double l = 0.0;
  for (const MovingObject& o : scene.objects) l += Coverage(o, x, y, t_us, blur) * (o.contrast - l);
  return l;
}

/// Half-extent along x, at row offset dy, of the region within which the shape's coverage may
/// change during a step (outer) and of the region it certainly covers fully (inner, < 0: none).
/// For an ellipse E, r*E contains E grown by (r-1)*min(a, b), and (1-d)*E shrunk likewise, so the
/// scaled ellipses bound the band conservatively.
void RowBand(const MovingObject& o, double dy, double band, double& outer, double& inner) {
  outer = -1.0;
  inner = -1.0;
  const double a = o.half_width_px;
  const double b = o.half_height_px;
  if (o.shape == Shape::kRectangle) {
    if (std::abs(dy) <= b + band) outer = a + band;
    if (std::abs(dy) < b - band && a - band > 0.0) inner = a - band;
    return;
  }
  const double k = band / std::min(a, b);
  const double ro = 1.0 + k;
  const double u = dy / (ro * b);
  if (u * u < 1.0) outer = ro * a * std::sqrt(1.0 - u * u);
  const double ri = 1.0 - k;
  if (ri > 0.0) {
    const double w = dy / (ri * b);
    if (w * w < 1.0) inner = ri * a * std::sqrt(1.0 - w * w);
  }
}

struct RawEvent {
  int64_t t;
  uint16_t x;
  uint16_t y;
  bool on;
  int32_t label;
};

/// v rounded towards zero and clamped to [lo, hi] (no out-of-range conversion).
int ClampToInt(double v, int lo, int hi) {
  return static_cast<int>(std::clamp(v, static_cast<double>(lo), static_cast<double>(hi)));
}

bool BoxesOverlap(const ObjectState& a, const ObjectState& b, double gap) {
  return a.x_min - gap <= b.x_max && b.x_min - gap <= a.x_max && a.y_min - gap <= b.y_max &&
         b.y_min - gap <= a.y_max;
}

}  // namespace

ObjectState StateAt(const MovingObject& object, int64_t t_us) {
  ObjectState s;
  const auto t = static_cast<double>(t_us);
  s.cx = CentreX(object, t);
  s.cy = CentreY(object, t);
  s.x_min = s.cx - object.half_width_px;
  s.x_max = s.cx + object.half_width_px;
  s.y_min = s.cy - object.half_height_px;
  s.y_max = s.cy + object.half_height_px;
  s.vx_px_s = object.vx_px_s;
  s.vy_px_s = object.vy_px_s;
  return s;
}

void Scene::Validate() const {
  NOCTUA_THROW_UNLESS(
      resolution.valid() && resolution.width <= 4096 && resolution.height <= 4096,
      "synth::Scene.resolution = " << resolution.ToString() << ": expected 1..4096 on each side");
  NOCTUA_THROW_UNLESS(duration_us > 0 && duration_us <= kMaxDurationUs,
                      "synth::Scene.duration_us = " << duration_us << ": expected in (0, "
                                                    << kMaxDurationUs << "]");
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const MovingObject& o = objects[i];
    const bool finite = std::isfinite(o.x0_px) && std::isfinite(o.y0_px) &&
                        std::isfinite(o.vx_px_s) && std::isfinite(o.vy_px_s) &&
                        std::isfinite(o.contrast);
    NOCTUA_THROW_UNLESS(finite, "synth::Scene.objects[" << i << "]: expected finite fields");
    NOCTUA_THROW_UNLESS(
        std::abs(o.x0_px) <= kMaxCoordinatePx && std::abs(o.y0_px) <= kMaxCoordinatePx &&
            std::abs(o.vx_px_s) <= kMaxSpeedPxS && std::abs(o.vy_px_s) <= kMaxSpeedPxS &&
            std::abs(o.contrast) <= 20.0,
        "synth::Scene.objects[" << i << "]: expected |x0|, |y0| <= " << kMaxCoordinatePx
                                << " px, |v| <= " << kMaxSpeedPxS << " px/s, |contrast| <= 20");
    NOCTUA_THROW_UNLESS(
        o.half_width_px > 0.0 && o.half_height_px > 0.0 && o.half_width_px <= kMaxCoordinatePx &&
            o.half_height_px <= kMaxCoordinatePx,
        "synth::Scene.objects[" << i << "].half_width_px/half_height_px = " << o.half_width_px
                                << "/" << o.half_height_px << ": expected values in (0, 1e6]");
  }
}

void SceneParams::Validate() const {
  NOCTUA_THROW_UNLESS(resolution.valid() && resolution.width <= 4096 && resolution.height <= 4096,
                      "synth::SceneParams.resolution = " << resolution.ToString()
                                                         << ": expected 1..4096 on each side");
  NOCTUA_THROW_UNLESS(duration_us > 0 && duration_us <= kMaxDurationUs,
                      "synth::SceneParams.duration_us = " << duration_us << ": expected in (0, "
                                                          << kMaxDurationUs << "]");
  NOCTUA_THROW_UNLESS(min_objects >= 0,
                      "synth::SceneParams.min_objects = " << min_objects << ": expected >= 0");
  NOCTUA_THROW_UNLESS(
      max_objects >= min_objects && max_objects <= 64,
      "synth::SceneParams.max_objects = " << max_objects << ": expected in [min_objects, 64]");
  NOCTUA_THROW_UNLESS(min_half_size_px >= 1.0, "synth::SceneParams.min_half_size_px = "
                                                   << min_half_size_px << ": expected >= 1");
  NOCTUA_THROW_UNLESS(max_half_size_px >= min_half_size_px && max_half_size_px <= 1e5,
                      "synth::SceneParams.max_half_size_px = " << max_half_size_px
                                                               << ": expected >= min_half_size_px");
  NOCTUA_THROW_UNLESS(min_speed_px_s >= 0.0, "synth::SceneParams.min_speed_px_s = "
                                                 << min_speed_px_s << ": expected >= 0");
  NOCTUA_THROW_UNLESS(max_speed_px_s >= min_speed_px_s && max_speed_px_s <= kMaxSpeedPxS,
                      "synth::SceneParams.max_speed_px_s = "
                          << max_speed_px_s << ": expected in [min_speed_px_s, 1e6]");
  NOCTUA_THROW_UNLESS(min_abs_contrast > 0.0, "synth::SceneParams.min_abs_contrast = "
                                                  << min_abs_contrast << ": expected > 0");
  NOCTUA_THROW_UNLESS(max_abs_contrast >= min_abs_contrast && max_abs_contrast <= 10.0,
                      "synth::SceneParams.max_abs_contrast = "
                          << max_abs_contrast << ": expected in [min_abs_contrast, 10]");
  NOCTUA_THROW_UNLESS(
      ellipse_fraction >= 0.0 && ellipse_fraction <= 1.0,
      "synth::SceneParams.ellipse_fraction = " << ellipse_fraction << ": expected in [0, 1]");
  NOCTUA_THROW_UNLESS(min_velocity_separation_px_s >= 0.0,
                      "synth::SceneParams.min_velocity_separation_px_s = "
                          << min_velocity_separation_px_s << ": expected >= 0");
  NOCTUA_THROW_UNLESS(std::isfinite(min_gap_px) && std::abs(min_gap_px) <= 1e5,
                      "synth::SceneParams.min_gap_px = " << min_gap_px << ": expected finite");
  NOCTUA_THROW_UNLESS(margin_px >= 0.0 && margin_px <= 1e5,
                      "synth::SceneParams.margin_px = " << margin_px << ": expected >= 0");
  NOCTUA_THROW_UNLESS(max_attempts >= 1,
                      "synth::SceneParams.max_attempts = " << max_attempts << ": expected >= 1");
}

Scene RandomScene(const SceneParams& params, uint64_t seed) {
  params.Validate();
  Rng rng(seed, "synth/scene");
  Scene scene;
  scene.resolution = params.resolution;
  scene.duration_us = params.duration_us;
  const auto span = static_cast<uint64_t>(params.max_objects - params.min_objects + 1);
  const int wanted = params.min_objects + static_cast<int>(rng.Below(span));
  const double w = params.resolution.width - 1.0;
  const double h = params.resolution.height - 1.0;
  const double duration_s = static_cast<double>(params.duration_us) / kUsPerS;
  constexpr int64_t kCheckStepUs = 1000;
  for (int i = 0; i < wanted; ++i) {
    for (int attempt = 0; attempt < params.max_attempts; ++attempt) {
      MovingObject o;
      o.shape = rng.Bernoulli(params.ellipse_fraction) ? Shape::kEllipse : Shape::kRectangle;
      o.half_width_px = rng.Uniform(params.min_half_size_px, params.max_half_size_px);
      o.half_height_px = rng.Uniform(params.min_half_size_px, params.max_half_size_px);
      const double speed = rng.Uniform(params.min_speed_px_s, params.max_speed_px_s);
      const double dir = rng.Uniform(0.0, 2.0 * std::numbers::pi);
      o.vx_px_s = speed * std::cos(dir);
      o.vy_px_s = speed * std::sin(dir);
      const double c = rng.Uniform(params.min_abs_contrast, params.max_abs_contrast);
      o.contrast = rng.Bernoulli(0.5) ? c : -c;
      // The mid-scene centre: box inside with the margin, centre on the sensor at both ends.
      const double hx = std::abs(o.vx_px_s) * duration_s / 2.0;
      const double hy = std::abs(o.vy_px_s) * duration_s / 2.0;
      const double x_lo = std::max(params.margin_px + o.half_width_px, hx);
      const double x_hi = std::min(w - params.margin_px - o.half_width_px, w - hx);
      const double y_lo = std::max(params.margin_px + o.half_height_px, hy);
      const double y_hi = std::min(h - params.margin_px - o.half_height_px, h - hy);
      const double xm = rng.Uniform(0.0, 1.0);
      const double ym = rng.Uniform(0.0, 1.0);
      if (x_lo > x_hi || y_lo > y_hi) continue;
      o.x0_px = x_lo + xm * (x_hi - x_lo) - o.vx_px_s * duration_s / 2.0;
      o.y0_px = y_lo + ym * (y_hi - y_lo) - o.vy_px_s * duration_s / 2.0;
      bool ok = true;
      for (const MovingObject& other : scene.objects) {
        if (std::hypot(o.vx_px_s - other.vx_px_s, o.vy_px_s - other.vy_px_s) <
            params.min_velocity_separation_px_s) {
          ok = false;
          break;
        }
        if (params.min_gap_px < 0.0) continue;
        for (int64_t t = 0; ok && t <= params.duration_us; t += kCheckStepUs) {
          if (BoxesOverlap(StateAt(o, t), StateAt(other, t), params.min_gap_px)) ok = false;
        }
        if (!ok) break;
      }
      if (!ok) continue;
      scene.objects.push_back(o);
      break;
    }
  }
  return scene;
}

void EventParams::Validate() const {
  NOCTUA_THROW_UNLESS(threshold_on > 0.0 && std::isfinite(threshold_on),
                      "synth::EventParams.threshold_on = " << threshold_on << ": expected > 0");
  NOCTUA_THROW_UNLESS(threshold_off > 0.0 && std::isfinite(threshold_off),
                      "synth::EventParams.threshold_off = " << threshold_off << ": expected > 0");
  NOCTUA_THROW_UNLESS(
      threshold_sigma >= 0.0 && threshold_sigma < 1.0,
      "synth::EventParams.threshold_sigma = " << threshold_sigma << ": expected in [0, 1)");
  NOCTUA_THROW_UNLESS(
      edge_blur_px > 0.0 && edge_blur_px <= 20.0,
      "synth::EventParams.edge_blur_px = " << edge_blur_px << ": expected in (0, 20]");
  NOCTUA_THROW_UNLESS(step_us >= 1 && step_us <= 10000,
                      "synth::EventParams.step_us = " << step_us << ": expected in [1, 10000]");
  NOCTUA_THROW_UNLESS(refractory_us >= 0,
                      "synth::EventParams.refractory_us = " << refractory_us << ": expected >= 0");
  NOCTUA_THROW_UNLESS(
      timestamp_jitter_us >= 0.0 && std::isfinite(timestamp_jitter_us),
      "synth::EventParams.timestamp_jitter_us = " << timestamp_jitter_us << ": expected >= 0");
  NOCTUA_THROW_UNLESS(
      noise_rate_hz >= 0.0 && noise_rate_hz <= 1e4,
      "synth::EventParams.noise_rate_hz = " << noise_rate_hz << ": expected in [0, 1e4]");
  NOCTUA_THROW_UNLESS(
      noise_on_fraction >= 0.0 && noise_on_fraction <= 1.0,
      "synth::EventParams.noise_on_fraction = " << noise_on_fraction << ": expected in [0, 1]");
}

LabelledEvents GenerateEvents(const Scene& scene, const EventParams& params, uint64_t seed) {
  scene.Validate();
  params.Validate();
  const int width = scene.resolution.width;
  const int height = scene.resolution.height;
  const std::size_t pixels = scene.resolution.pixels();
  const double blur = params.edge_blur_px;
  const auto duration = static_cast<double>(scene.duration_us);

  Rng threshold_rng(seed, "synth/thresholds");
  Rng jitter_rng(seed, "synth/jitter");
  Rng noise_rng(seed, "synth/noise");

  std::vector<float> reference(pixels);
  std::vector<float> thr_on(pixels);
  std::vector<float> thr_off(pixels);
  std::vector<int64_t> last_event(pixels, std::numeric_limits<int64_t>::min() / 2);
  std::vector<uint32_t> stamp(pixels, 0);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const auto p = static_cast<std::size_t>(y) * static_cast<std::size_t>(width) +
                     static_cast<std::size_t>(x);
      reference[p] = static_cast<float>(LogAt(scene, x, y, 0.0, blur));
      thr_on[p] = static_cast<float>(
          std::max(0.05, params.threshold_on + params.threshold_sigma * threshold_rng.Normal()));
      thr_off[p] = static_cast<float>(
          std::max(0.05, params.threshold_off + params.threshold_sigma * threshold_rng.Normal()));
    }
  }

  std::vector<RawEvent> raw;
  auto emit = [&](std::size_t p, int x, int y, double t, bool on, int32_t label) {
    const auto t_us = static_cast<int64_t>(std::llround(t));
    if (t_us - last_event[p] < params.refractory_us) return;
    last_event[p] = t_us;
    double jittered = t + params.timestamp_jitter_us * jitter_rng.Normal();
    jittered = std::clamp(std::round(jittered), 0.0, duration - 1.0);
    raw.push_back({static_cast<int64_t>(jittered), static_cast<uint16_t>(x),
                   static_cast<uint16_t>(y), on, label});
  };

  uint32_t step_index = 0;
  for (int64_t t0_us = 0; t0_us < scene.duration_us; t0_us += params.step_us) {
    ++step_index;
    const auto t0 = static_cast<double>(t0_us);
    const double t1 = std::min(t0 + static_cast<double>(params.step_us), duration);
    for (const MovingObject& o : scene.objects) {
      const double cx = CentreX(o, 0.5 * (t0 + t1));
      const double cy = CentreY(o, 0.5 * (t0 + t1));
      const double move = 0.5 * std::hypot(o.vx_px_s, o.vy_px_s) * (t1 - t0) / kUsPerS;
      const double band = 0.5 * blur + move + 0.5;
      const int y_lo = ClampToInt(std::floor(cy - o.half_height_px - band), 0, height);
      const int y_hi = ClampToInt(std::ceil(cy + o.half_height_px + band), -1, height - 1);
      for (int y = y_lo; y <= y_hi; ++y) {
        double outer = 0.0;
        double inner = 0.0;
        RowBand(o, y - cy, band, outer, inner);
        if (outer < 0.0) continue;
        const int x_lo = ClampToInt(std::floor(cx - outer), 0, width);
        const int x_hi = ClampToInt(std::ceil(cx + outer), -1, width - 1);
        // Pixels strictly inside the inner chord stay fully covered during the step.
        const double in_lo = inner >= 0.0 ? cx - inner : std::numeric_limits<double>::max();
        const double in_hi = inner >= 0.0 ? cx + inner : std::numeric_limits<double>::lowest();
        for (int x = x_lo; x <= x_hi; ++x) {
          if (x > in_lo && x < in_hi) {
            x = std::max(x, ClampToInt(std::ceil(in_hi), 0, width) - 1);
            continue;
          }
          const std::size_t p = static_cast<std::size_t>(y) * static_cast<std::size_t>(width) +
                                static_cast<std::size_t>(x);
          if (stamp[p] == step_index) continue;
          stamp[p] = step_index;
          const PixelChange c = Change(scene, x, y, t0, t1, blur);
          if (c.l1 == c.l0) continue;
          const double slope = c.l1 - c.l0;
          double ref = reference[p];
          if (slope > 0.0) {
            while (c.l1 - ref >= thr_on[p]) {
              ref += thr_on[p];
              const double frac = std::clamp((ref - c.l0) / slope, 0.0, 1.0);
              emit(p, x, y, t0 + frac * (t1 - t0), true, c.label);
            }
          } else {
            while (ref - c.l1 >= thr_off[p]) {
              ref -= thr_off[p];
              const double frac = std::clamp((ref - c.l0) / slope, 0.0, 1.0);
              emit(p, x, y, t0 + frac * (t1 - t0), false, c.label);
            }
          }
          reference[p] = static_cast<float>(ref);
        }
      }
    }
  }

  const double noise_mean = params.noise_rate_hz * static_cast<double>(pixels) * duration / kUsPerS;
  const uint64_t noise_count = noise_rng.Poisson(noise_mean);
  for (uint64_t i = 0; i < noise_count; ++i) {
    const auto x = static_cast<uint16_t>(noise_rng.Below(static_cast<uint64_t>(width)));
    const auto y = static_cast<uint16_t>(noise_rng.Below(static_cast<uint64_t>(height)));
    const auto t = static_cast<int64_t>(noise_rng.Below(static_cast<uint64_t>(scene.duration_us)));
    const bool on = noise_rng.Bernoulli(params.noise_on_fraction);
    raw.push_back({t, x, y, on, kNoiseLabel});
  }

  std::sort(raw.begin(), raw.end(), [](const RawEvent& a, const RawEvent& b) {
    if (a.t != b.t) return a.t < b.t;
    if (a.y != b.y) return a.y < b.y;
    if (a.x != b.x) return a.x < b.x;
    if (a.on != b.on) return a.on < b.on;
    return a.label < b.label;
  });
  LabelledEvents out;
  out.events.reserve(raw.size());
  out.labels.reserve(raw.size());
  for (const RawEvent& r : raw) {
    out.events.push_back({r.t, r.x, r.y, r.on});
    out.labels.push_back(r.label);
  }
  return out;
}

}  // namespace noctua::synth
