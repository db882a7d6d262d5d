#include "core/synth/polygons.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <tuple>

#include "core/check.hpp"
#include "core/random.hpp"

namespace noctua::synth {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr int kMaxVertices = 24;

Vec2 Rotate(Vec2 v, double angle) {
  const double c = std::cos(angle);
  const double s = std::sin(angle);
  return {c * v.x - s * v.y, s * v.x + c * v.y};
}

double Cross(Vec2 a, Vec2 b) { return a.x * b.y - a.y * b.x; }
Vec2 Sub(Vec2 a, Vec2 b) { return {a.x - b.x, a.y - b.y}; }
double Norm(Vec2 a) { return std::hypot(a.x, a.y); }

double SignedArea(const std::vector<Vec2>& p) {
  double a = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) a += Cross(p[i], p[(i + 1) % p.size()]);
  return 0.5 * a;
}

/// Area of the polygon (any simple polygon, convex or not) inside the axis-aligned box
/// [x0, x1] x [y0, y1], by Sutherland-Hodgman clipping against the box's four sides (exact for
/// concave polygons too: the clipped outline may contain zero-area spurs, its area is right).
double ClippedArea(const Vec2* poly, int n, double x0, double y0, double x1, double y1) {
  std::array<Vec2, 4 * kMaxVertices> a{};
  std::array<Vec2, 4 * kMaxVertices> b{};
  int na = n;
  std::copy(poly, poly + n, a.begin());
  // Each side keeps the points with inside(p) >= 0; inside is linear in p.
  const auto clip = [](const std::array<Vec2, 4 * kMaxVertices>& in, int count,
                       std::array<Vec2, 4 * kMaxVertices>& out, auto inside) {
    int m = 0;
    for (int i = 0; i < count; ++i) {
      const Vec2 p = in[static_cast<std::size_t>(i)];
      const Vec2 q = in[static_cast<std::size_t>((i + 1) % count)];
      const double dp = inside(p);
      const double dq = inside(q);
      if (dp >= 0.0) out[static_cast<std::size_t>(m++)] = p;
      if ((dp >= 0.0) != (dq >= 0.0)) {
        const double s = dp / (dp - dq);
        out[static_cast<std::size_t>(m++)] = {p.x + s * (q.x - p.x), p.y + s * (q.y - p.y)};
      }
    }
    return m;
  };
  int nb = clip(a, na, b, [x0](Vec2 p) { return p.x - x0; });
  na = clip(b, nb, a, [x1](Vec2 p) { return x1 - p.x; });
  nb = clip(a, na, b, [y0](Vec2 p) { return p.y - y0; });
  na = clip(b, nb, a, [y1](Vec2 p) { return y1 - p.y; });
  double area = 0.0;
  for (int i = 0; i < na; ++i) {
    area += Cross(a[static_cast<std::size_t>(i)], a[static_cast<std::size_t>((i + 1) % na)]);
  }
  return std::abs(0.5 * area);
}

/// One polygon's outline at one time, with its bounding box.
struct Outline {
  std::array<Vec2, kMaxVertices> v{};
  int n = 0;
  double min_x = 0.0;
  double max_x = 0.0;
  double min_y = 0.0;
  double max_y = 0.0;
  double contrast = 0.0;  ///< intensity - background
};

void OutlinesAt(const PolygonScene& scene, double t, std::vector<Outline>& out) {
  out.resize(scene.polygons.size());
  for (std::size_t j = 0; j < scene.polygons.size(); ++j) {
    const MovingPolygon& poly = scene.polygons[j];
    Outline& o = out[j];
    o.n = static_cast<int>(poly.body.size());
    o.min_x = o.min_y = std::numeric_limits<double>::infinity();
    o.max_x = o.max_y = -std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < poly.body.size(); ++i) {
      const Vec2 p = poly.VertexAt(i, t);
      o.v[i] = p;
      o.min_x = std::min(o.min_x, p.x);
      o.max_x = std::max(o.max_x, p.x);
      o.min_y = std::min(o.min_y, p.y);
      o.max_y = std::max(o.max_y, p.y);
    }
    o.contrast = poly.intensity - scene.background;
  }
}

/// Exact mean intensity of pixel (x, y)'s square. Polygons are meant not to overlap; where they
/// do, their contrasts add, and the intensity is kept positive.
double PixelIntensity(const std::vector<Outline>& outlines, double background, int x, int y) {
  const double x0 = x - 0.5;
  const double x1 = x + 0.5;
  const double y0 = y - 0.5;
  const double y1 = y + 0.5;
  double intensity = background;
  for (const Outline& o : outlines) {
    if (o.max_x <= x0 || o.min_x >= x1 || o.max_y <= y0 || o.min_y >= y1) continue;
    intensity += o.contrast * ClippedArea(o.v.data(), o.n, x0, y0, x1, y1);
  }
  return std::max(intensity, 1e-6 * background);
}

/// Appends to out every pixel whose square lies within 0.25 px of an outline's edge (and more),
/// once: edges are sampled every 0.25 px and the 3x3 pixels around each sample are taken.
void NearEdgePixels(const std::vector<Outline>& outlines, Resolution res,
                    std::vector<int32_t>& mark, int32_t stamp, std::vector<int32_t>& out) {
  for (const Outline& o : outlines) {
    for (int i = 0; i < o.n; ++i) {
      const Vec2 p = o.v[static_cast<std::size_t>(i)];
      const Vec2 q = o.v[static_cast<std::size_t>((i + 1) % o.n)];
      const int samples = static_cast<int>(std::ceil(Norm(Sub(q, p)) / 0.25)) + 1;
      for (int s = 0; s <= samples; ++s) {
        const double f = static_cast<double>(s) / samples;
        const int cx = static_cast<int>(std::lround(p.x + f * (q.x - p.x)));
        const int cy = static_cast<int>(std::lround(p.y + f * (q.y - p.y)));
        for (int y = std::max(cy - 1, 0); y <= std::min(cy + 1, res.height - 1); ++y) {
          for (int x = std::max(cx - 1, 0); x <= std::min(cx + 1, res.width - 1); ++x) {
            const int32_t idx = y * res.width + x;
            if (mark[static_cast<std::size_t>(idx)] != stamp) {
              mark[static_cast<std::size_t>(idx)] = stamp;
              out.push_back(idx);
            }
          }
        }
      }
    }
  }
}

}  // namespace

std::string_view ShapeName(ShapeKind kind) {
  switch (kind) {
    case ShapeKind::kTriangle:
      return "triangle";
    case ShapeKind::kSquare:
      return "square";
    case ShapeKind::kPentagon:
      return "pentagon";
    case ShapeKind::kStar:
      return "star";
  }
  return "unknown";
}

std::vector<Vec2> ShapeVertices(ShapeKind kind, double radius_px) {
  std::vector<Vec2> v;
  const auto regular = [&](int n) {
    for (int i = 0; i < n; ++i) {
      const double a = -kPi / 2 + 2 * kPi * i / n;
      v.push_back({radius_px * std::cos(a), radius_px * std::sin(a)});
    }
  };
  switch (kind) {
    case ShapeKind::kTriangle:
      regular(3);
      break;
    case ShapeKind::kSquare:
      regular(4);
      break;
    case ShapeKind::kPentagon:
      regular(5);
      break;
    case ShapeKind::kStar:
      // Inner radius 0.45 of the outer: tips of about 45 degrees.
      for (int i = 0; i < 10; ++i) {
        const double a = -kPi / 2 + kPi * i / 5;
        const double r = i % 2 == 0 ? radius_px : 0.45 * radius_px;
        v.push_back({r * std::cos(a), r * std::sin(a)});
      }
      break;
  }
  return v;
}

Vec2 MovingPolygon::VertexAt(std::size_t i, double t_s) const {
  const Vec2 r = Rotate(body[i], angle_rad + angular_velocity_radps * t_s);
  return {center.x + velocity_pps.x * t_s + r.x, center.y + velocity_pps.y * t_s + r.y};
}

Vec2 MovingPolygon::VertexVelocityAt(std::size_t i, double t_s) const {
  const Vec2 r = Rotate(body[i], angle_rad + angular_velocity_radps * t_s);
  return {velocity_pps.x - angular_velocity_radps * r.y,
          velocity_pps.y + angular_velocity_radps * r.x};
}

double MovingPolygon::Radius() const {
  double r = 0.0;
  for (const Vec2& b : body) r = std::max(r, Norm(b));
  return r;
}

void PolygonScene::Validate() const {
  NOCTUA_THROW_UNLESS(resolution.valid(), "polygon_scene.resolution: expected a positive size, got "
                                              << resolution.ToString());
  NOCTUA_THROW_UNLESS(
      std::isfinite(duration_s) && duration_s > 0.0 && duration_s <= 3600.0,
      "polygon_scene.duration_s: expected 0 < duration <= 3600 s, got " << duration_s);
  NOCTUA_THROW_UNLESS(
      std::isfinite(background) && background > 0.0,
      "polygon_scene.background: expected a positive intensity, got " << background);
  for (std::size_t j = 0; j < polygons.size(); ++j) {
    const MovingPolygon& p = polygons[j];
    NOCTUA_THROW_UNLESS(p.body.size() >= 3 && p.body.size() <= kMaxVertices,
                        "polygon_scene.polygons[" << j << "].body: expected 3.." << kMaxVertices
                                                  << " vertices, got " << p.body.size());
    NOCTUA_THROW_UNLESS(std::isfinite(p.intensity) && p.intensity > 0.0,
                        "polygon_scene.polygons["
                            << j << "].intensity: expected a positive intensity, got "
                            << p.intensity);
    NOCTUA_THROW_UNLESS(
        std::abs(SignedArea(p.body)) > 0.0,
        "polygon_scene.polygons[" << j << "].body: expected a polygon with an area");
    for (double v : {p.center.x, p.center.y, p.velocity_pps.x, p.velocity_pps.y, p.angle_rad,
                     p.angular_velocity_radps}) {
      NOCTUA_THROW_UNLESS(std::isfinite(v),
                          "polygon_scene.polygons[" << j << "]: expected finite motion");
    }
  }
}

void VerticesAt(const PolygonScene& scene, double t_s, std::vector<TrueVertex>& out) {
  out.clear();
  for (std::size_t j = 0; j < scene.polygons.size(); ++j) {
    const MovingPolygon& poly = scene.polygons[j];
    const std::size_t n = poly.body.size();
    const double orientation = SignedArea(poly.body) > 0.0 ? 1.0 : -1.0;
    for (std::size_t i = 0; i < n; ++i) {
      const Vec2 prev = poly.body[(i + n - 1) % n];
      const Vec2 cur = poly.body[i];
      const Vec2 next = poly.body[(i + 1) % n];
      const Vec2 a = Sub(prev, cur);
      const Vec2 b = Sub(next, cur);
      const double angle = std::atan2(std::abs(Cross(a, b)), a.x * b.x + a.y * b.y);
      const bool convex = Cross(Sub(cur, prev), Sub(next, cur)) * orientation > 0.0;
      TrueVertex v;
      v.position = poly.VertexAt(i, t_s);
      v.velocity_pps = poly.VertexVelocityAt(i, t_s);
      v.polygon = static_cast<int>(j);
      v.index = static_cast<int>(i);
      v.interior_angle_rad = convex ? angle : 2 * kPi - angle;
      out.push_back(v);
    }
  }
}

std::vector<TrueVertex> VerticesAt(const PolygonScene& scene, double t_s) {
  std::vector<TrueVertex> out;
  VerticesAt(scene, t_s, out);
  return out;
}

void PolygonSceneParams::Validate() const {
  NOCTUA_THROW_UNLESS(
      resolution.valid(),
      "polygon_scene_params.resolution: expected a positive size, got " << resolution.ToString());
  NOCTUA_THROW_UNLESS(polygons >= 0 && polygons <= 64,
                      "polygon_scene_params.polygons: expected 0..64, got " << polygons);
  NOCTUA_THROW_UNLESS(
      std::isfinite(duration_s) && duration_s > 0.0 && duration_s <= 3600.0,
      "polygon_scene_params.duration_s: expected 0 < duration <= 3600 s, got " << duration_s);
  NOCTUA_THROW_UNLESS(
      min_radius_px >= 2.0 && max_radius_px >= min_radius_px,
      "polygon_scene_params.min_radius_px/max_radius_px: expected 2 <= min <= max, got "
          << min_radius_px << ", " << max_radius_px);
  NOCTUA_THROW_UNLESS(max_speed_pps >= 0.0 && std::isfinite(max_speed_pps),
                      "polygon_scene_params.max_speed_pps: expected >= 0, got " << max_speed_pps);
  NOCTUA_THROW_UNLESS(
      max_angular_velocity_radps >= 0.0 && std::isfinite(max_angular_velocity_radps),
      "polygon_scene_params.max_angular_velocity_radps: expected >= 0, got "
          << max_angular_velocity_radps);
  NOCTUA_THROW_UNLESS(
      min_vertex_speed_pps >= 0.0,
      "polygon_scene_params.min_vertex_speed_pps: expected >= 0, got " << min_vertex_speed_pps);
  NOCTUA_THROW_UNLESS(translate || rotate || min_vertex_speed_pps == 0.0,
                      "polygon_scene_params.translate/rotate: a scene without motion cannot have "
                      "min_vertex_speed_pps > 0");
  NOCTUA_THROW_UNLESS(
      margin_px >= 0.0 && gap_px >= 0.0,
      "polygon_scene_params.margin_px/gap_px: expected >= 0, got " << margin_px << ", " << gap_px);
  NOCTUA_THROW_UNLESS(
      std::isfinite(background) && background > 0.0,
      "polygon_scene_params.background: expected a positive intensity, got " << background);
  NOCTUA_THROW_UNLESS(
      min_contrast > 0.0 && max_contrast >= min_contrast && max_contrast <= 10.0,
      "polygon_scene_params.min_contrast/max_contrast: expected 0 < min <= max <= 10, got "
          << min_contrast << ", " << max_contrast);
  NOCTUA_THROW_UNLESS(
      bright_fraction >= 0.0 && bright_fraction <= 1.0,
      "polygon_scene_params.bright_fraction: expected 0..1, got " << bright_fraction);
  NOCTUA_THROW_UNLESS(!kinds.empty() || polygons == 0,
                      "polygon_scene_params.kinds: expected at least one shape kind");
}

PolygonScene RandomPolygonScene(const PolygonSceneParams& params, uint64_t seed) {
  params.Validate();
  Rng rng(seed, "synth.polygons");
  PolygonScene scene;
  scene.resolution = params.resolution;
  scene.duration_s = params.duration_s;
  scene.background = params.background;
  const double w = params.resolution.width - 1.0;
  const double h = params.resolution.height - 1.0;
  const double duration = params.duration_s;
  constexpr int kAttempts = 2000;
  for (int j = 0; j < params.polygons; ++j) {
    bool placed = false;
    for (int attempt = 0; attempt < kAttempts && !placed; ++attempt) {
      MovingPolygon p;
      p.kind = params.kinds[rng.Below(params.kinds.size())];
      const double radius = rng.Uniform(params.min_radius_px, params.max_radius_px);
      p.body = ShapeVertices(p.kind, radius);
      p.angle_rad = rng.Uniform(0.0, 2 * kPi);
      p.angular_velocity_radps =
          params.rotate ? rng.Uniform(-1.0, 1.0) * params.max_angular_velocity_radps : 0.0;
      const double speed = params.translate ? rng.Uniform(0.0, params.max_speed_pps) : 0.0;
      const double heading = rng.Uniform(0.0, 2 * kPi);
      p.velocity_pps = {speed * std::cos(heading), speed * std::sin(heading)};
      const double lo = params.margin_px + radius;
      if (w - lo <= lo || h - lo <= lo) continue;
      p.center = {rng.Uniform(lo, w - lo), rng.Uniform(lo, h - lo)};
      const double contrast = rng.Uniform(params.min_contrast, params.max_contrast);
      p.intensity = params.background *
                    std::exp(rng.Bernoulli(params.bright_fraction) ? contrast : -contrast);
      // The circumcircle's centre moves on a line: inside the sensor at both ends is inside
      // throughout.
      const Vec2 end = {p.center.x + p.velocity_pps.x * duration,
                        p.center.y + p.velocity_pps.y * duration};
      if (end.x < lo || end.x > w - lo || end.y < lo || end.y > h - lo) continue;
      bool ok = true;
      for (int s = 0; s <= 32 && ok; ++s) {
        const double t = duration * s / 32.0;
        for (std::size_t i = 0; i < p.body.size() && ok; ++i) {
          ok = Norm(p.VertexVelocityAt(i, t)) >= params.min_vertex_speed_pps;
        }
      }
      for (const MovingPolygon& q : scene.polygons) {
        if (!ok) break;
        // Closest approach of the two centres over [0, duration].
        const Vec2 dc = Sub(p.center, q.center);
        const Vec2 dv = Sub(p.velocity_pps, q.velocity_pps);
        const double vv = dv.x * dv.x + dv.y * dv.y;
        const double t =
            vv > 0.0 ? std::clamp(-(dc.x * dv.x + dc.y * dv.y) / vv, 0.0, duration) : 0.0;
        const double d = Norm({dc.x + dv.x * t, dc.y + dv.y * t});
        ok = d >= radius + q.Radius() + params.gap_px;
      }
      if (!ok) continue;
      scene.polygons.push_back(std::move(p));
      placed = true;
    }
    NOCTUA_THROW_UNLESS(placed, "RandomPolygonScene: no room for polygon "
                                    << j << " of " << params.polygons << " after " << kAttempts
                                    << " attempts (seed " << seed
                                    << "); use fewer or smaller polygons, or slower motion");
  }
  return scene;
}

void PolygonEventParams::Validate() const {
  NOCTUA_THROW_UNLESS(std::isfinite(contrast_threshold) && contrast_threshold > 0.0,
                      "polygon_event_params.contrast_threshold: expected a positive log step, got "
                          << contrast_threshold);
  NOCTUA_THROW_UNLESS(
      std::isfinite(max_step_px) && max_step_px > 0.0 && max_step_px <= 0.25,
      "polygon_event_params.max_step_px: expected 0 < step <= 0.25 px, got " << max_step_px);
  NOCTUA_THROW_UNLESS(std::isfinite(noise_rate_hz) && noise_rate_hz >= 0.0,
                      "polygon_event_params.noise_rate_hz: expected >= 0, got " << noise_rate_hz);
}

std::vector<Event> GeneratePolygonEvents(const PolygonScene& scene,
                                         const PolygonEventParams& params) {
  scene.Validate();
  params.Validate();
  const Resolution res = scene.resolution;
  const double duration = scene.duration_s;
  const double c = params.contrast_threshold;

  // Simulation step: no vertex (nor any point of an outline) moves more than max_step_px.
  double fastest = 0.0;
  for (const MovingPolygon& p : scene.polygons) {
    fastest =
        std::max(fastest, Norm(p.velocity_pps) + std::abs(p.angular_velocity_radps) * p.Radius());
  }
  const int64_t steps = std::max<int64_t>(
      1, static_cast<int64_t>(std::ceil(duration * fastest / params.max_step_px)));
  NOCTUA_THROW_UNLESS(steps <= 100'000'000,
                      "GeneratePolygonEvents: " << steps
                                                << " simulation steps needed; "
                                                   "raise max_step_px");

  std::vector<Outline> outlines;
  OutlinesAt(scene, 0.0, outlines);
  std::vector<double> level(res.pixels());
  std::vector<double> reference(res.pixels());
  Rng ref_rng(params.seed, "synth.polygons.reference");
  for (int y = 0; y < res.height; ++y) {
    for (int x = 0; x < res.width; ++x) {
      const auto i = static_cast<std::size_t>(y * res.width + x);
      level[i] = std::log(PixelIntensity(outlines, scene.background, x, y));
      reference[i] = level[i] + (params.random_reference ? (ref_rng.Uniform() - 0.5) * c : 0.0);
    }
  }

  std::vector<Event> events;
  std::vector<int32_t> near_mark(res.pixels(), -1);
  std::vector<int32_t> dirty_mark(res.pixels(), -1);
  std::vector<int32_t> near_prev;
  std::vector<int32_t> near_cur;
  std::vector<int32_t> dirty;
  NearEdgePixels(outlines, res, near_mark, 0, near_prev);
  for (int64_t k = 0; k < steps; ++k) {
    const double t0 = duration * static_cast<double>(k) / static_cast<double>(steps);
    const double t1 = duration * static_cast<double>(k + 1) / static_cast<double>(steps);
    OutlinesAt(scene, t1, outlines);
    near_cur.clear();
    NearEdgePixels(outlines, res, near_mark, static_cast<int32_t>((k + 1) % 2'000'000'000),
                   near_cur);
    // A pixel whose coverage changed during the step was near an edge at its start or end.
    dirty.clear();
    const auto dirty_stamp = static_cast<int32_t>(k % 2'000'000'000);
    for (const auto* list : {&near_prev, &near_cur}) {
      for (int32_t idx : *list) {
        if (dirty_mark[static_cast<std::size_t>(idx)] != dirty_stamp) {
          dirty_mark[static_cast<std::size_t>(idx)] = dirty_stamp;
          dirty.push_back(idx);
        }
      }
    }
    for (int32_t idx : dirty) {
      const int x = idx % res.width;
      const int y = idx / res.width;
      const auto i = static_cast<std::size_t>(idx);
      const double before = level[i];
      const double after = std::log(PixelIntensity(outlines, scene.background, x, y));
      if (after == before) continue;
      double& ref = reference[i];
      const auto emit = [&](double at_level, bool on) {
        const double f = (at_level - before) / (after - before);
        const double t = t0 + f * (t1 - t0);
        events.push_back({static_cast<int64_t>(std::llround(t * 1e6)), static_cast<uint16_t>(x),
                          static_cast<uint16_t>(y), on});
      };
      while (after >= ref + c) {
        ref += c;
        emit(ref, true);
      }
      while (after <= ref - c) {
        ref -= c;
        emit(ref, false);
      }
      level[i] = after;
    }
    near_prev.swap(near_cur);
  }

  if (params.noise_rate_hz > 0.0) {
    Rng noise_rng(params.seed, "synth.noise");
    const uint64_t n =
        noise_rng.Poisson(params.noise_rate_hz * static_cast<double>(res.pixels()) * duration);
    for (uint64_t i = 0; i < n; ++i) {
      Event e;
      e.t = static_cast<int64_t>(std::llround(noise_rng.Uniform(0.0, duration) * 1e6));
      e.x = static_cast<uint16_t>(noise_rng.Below(static_cast<uint64_t>(res.width)));
      e.y = static_cast<uint16_t>(noise_rng.Below(static_cast<uint64_t>(res.height)));
      e.on = noise_rng.Bernoulli(0.5);
      events.push_back(e);
    }
  }
  std::sort(events.begin(), events.end(), [](const Event& a, const Event& b) {
    return std::tie(a.t, a.y, a.x, a.on) < std::tie(b.t, b.y, b.x, b.on);
  });
  return events;
}

}  // namespace noctua::synth
