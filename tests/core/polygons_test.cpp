#include "core/synth/polygons.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "core/check.hpp"

namespace noctua::synth {
namespace {

constexpr double kPi = std::numbers::pi;

double SegmentDistance(Vec2 p, Vec2 a, Vec2 b) {
  const double vx = b.x - a.x;
  const double vy = b.y - a.y;
  const double len2 = vx * vx + vy * vy;
  const double s =
      len2 > 0.0 ? std::clamp(((p.x - a.x) * vx + (p.y - a.y) * vy) / len2, 0.0, 1.0) : 0.0;
  return std::hypot(p.x - (a.x + s * vx), p.y - (a.y + s * vy));
}

/// Distance from p to the nearest edge of any polygon at time t.
double NearestEdge(const PolygonScene& scene, Vec2 p, double t) {
  double best = 1e30;
  for (const MovingPolygon& poly : scene.polygons) {
    const std::size_t n = poly.body.size();
    for (std::size_t i = 0; i < n; ++i) {
      best = std::min(best, SegmentDistance(p, poly.VertexAt(i, t), poly.VertexAt((i + 1) % n, t)));
    }
  }
  return best;
}

/// A square of side 20 px, axis-aligned, moving right at 100 px/s for 0.2 s (20 px). Its top
/// and bottom edges lie on pixel boundaries (y 80.5 and 100.5): rows 81..100 are covered.
PolygonScene TranslatingSquare(double intensity) {
  PolygonScene scene;
  scene.duration_s = 0.2;
  MovingPolygon square;
  square.kind = ShapeKind::kSquare;
  square.body = {{-10, -10}, {10, -10}, {10, 10}, {-10, 10}};
  square.center = {80.3, 90.5};
  square.velocity_pps = {100.0, 0.0};
  square.intensity = intensity;
  scene.polygons.push_back(square);
  return scene;
}

TEST(PolygonsTest, VerticesFollowTheRigidMotion) {
  MovingPolygon p;
  p.body = {{10, 0}, {0, 10}, {-10, 0}};
  p.center = {50, 60};
  p.velocity_pps = {20, -4};
  p.angle_rad = 0.0;
  p.angular_velocity_radps = kPi;  // half a turn per second
  // At t = 0.5 s: centre (60, 58), rotation by pi/2 maps (10, 0) to (0, 10) (x toward y).
  const Vec2 v0 = p.VertexAt(0, 0.5);
  EXPECT_NEAR(v0.x, 60.0, 1e-9);
  EXPECT_NEAR(v0.y, 68.0, 1e-9);
  const Vec2 v1 = p.VertexAt(1, 0.5);  // (0, 10) -> (-10, 0)
  EXPECT_NEAR(v1.x, 50.0, 1e-9);
  EXPECT_NEAR(v1.y, 58.0, 1e-9);
  // Vertex velocity: translation plus omega x r; at t = 0, vertex 0 at (10, 0) moves by
  // (20, -4) + pi * (0, 10).
  const Vec2 u = p.VertexVelocityAt(0, 0.0);
  EXPECT_NEAR(u.x, 20.0, 1e-9);
  EXPECT_NEAR(u.y, -4.0 + 10.0 * kPi, 1e-9);
  // Finite differences agree with the velocity at any time.
  const double t = 0.37;
  const double h = 1e-6;
  for (std::size_t i = 0; i < 3; ++i) {
    const Vec2 a = p.VertexAt(i, t - h);
    const Vec2 b = p.VertexAt(i, t + h);
    const Vec2 v = p.VertexVelocityAt(i, t);
    EXPECT_NEAR((b.x - a.x) / (2 * h), v.x, 1e-5);
    EXPECT_NEAR((b.y - a.y) / (2 * h), v.y, 1e-5);
  }
}

TEST(PolygonsTest, ShapesHaveTheirCornerAngles) {
  PolygonScene scene;
  for (ShapeKind kind :
       {ShapeKind::kTriangle, ShapeKind::kSquare, ShapeKind::kPentagon, ShapeKind::kStar}) {
    MovingPolygon p;
    p.kind = kind;
    p.body = ShapeVertices(kind, 20.0);
    scene.polygons.push_back(p);
  }
  const auto v = VerticesAt(scene, 0.0);
  ASSERT_EQ(v.size(), 3u + 4u + 5u + 10u);
  for (int i = 0; i < 3; ++i)
    EXPECT_NEAR(v[static_cast<std::size_t>(i)].interior_angle_rad, kPi / 3, 1e-9);
  for (int i = 3; i < 7; ++i)
    EXPECT_NEAR(v[static_cast<std::size_t>(i)].interior_angle_rad, kPi / 2, 1e-9);
  for (int i = 7; i < 12; ++i)
    EXPECT_NEAR(v[static_cast<std::size_t>(i)].interior_angle_rad, 0.6 * kPi, 1e-9);
  // Star: tips convex and sharp, inner corners reflex; the angles of a simple polygon with n
  // vertices sum to (n - 2) pi.
  double sum = 0.0;
  for (int i = 12; i < 22; ++i) {
    const double a = v[static_cast<std::size_t>(i)].interior_angle_rad;
    sum += a;
    // Tips: 45.2 degrees, inner corners 360 - 117.2 (for the inner radius 0.45 of the outer).
    if ((i - 12) % 2 == 0) {
      EXPECT_NEAR(a * 180 / kPi, 45.17, 0.01);
    } else {
      EXPECT_NEAR(a * 180 / kPi, 242.83, 0.01);
    }
  }
  EXPECT_NEAR(sum, 8 * kPi, 1e-9);
  EXPECT_NEAR(v[12].position.y, -20.0, 1e-9);  // points up at angle 0
}

TEST(PolygonsTest, TranslatingSquareEventCountMatchesTheSweptArea) {
  // 1.125 = 4.5 thresholds of log contrast: with exact reference levels, every pixel swept from
  // background to square (or back) fires exactly 4 events. The leading (right) edge sweeps 20
  // columns of 20 rows darker (OFF), the trailing edge as many brighter (ON); only the column
  // where each edge starts and the one where it stops are partly swept (0 to 4 events a row).
  const double intensity = std::exp(-1.125);
  PolygonEventParams params;
  params.random_reference = false;
  params.contrast_threshold = 0.25;
  const auto events = GeneratePolygonEvents(TranslatingSquare(intensity), params);
  std::size_t on = 0;
  std::size_t off = 0;
  for (const Event& e : events) (e.on ? on : off) += 1;
  const double expected = 4.0 * 20.0 * 20.0;
  EXPECT_NEAR(static_cast<double>(off), expected, 4.0 * 20.0);
  EXPECT_NEAR(static_cast<double>(on), expected, 4.0 * 20.0);
  // Polarity by contrast sign: OFF events lie ahead of the centre (leading edge), ON behind;
  // nothing fires on the horizontal top and bottom edges, which slide along themselves.
  const auto centre_x = [](const Event& e) {
    return 80.3 + 100.0 * static_cast<double>(e.t) * 1e-6;
  };
  for (const Event& e : events) {
    EXPECT_EQ(e.on, e.x < centre_x(e)) << e.t;
    EXPECT_GE(e.y, 81);
    EXPECT_LE(e.y, 100);
  }
  // A bright square swaps them: ON ahead, OFF behind.
  const auto bright = GeneratePolygonEvents(TranslatingSquare(std::exp(1.125)), params);
  EXPECT_NEAR(static_cast<double>(bright.size()), 2.0 * expected, 8.0 * 20.0);
  for (const Event& e : bright) EXPECT_EQ(e.on, e.x > centre_x(e)) << e.t;
}

TEST(PolygonsTest, EventsLieOnEdgesAtTheirTime) {
  PolygonSceneParams sp;
  sp.duration_s = 0.2;
  const PolygonScene scene = RandomPolygonScene(sp, 7);
  ASSERT_EQ(scene.polygons.size(), 3u);
  const auto events = GeneratePolygonEvents(scene, PolygonEventParams{});
  ASSERT_GT(events.size(), 2000u);
  std::size_t far = 0;
  for (const Event& e : events) {
    // A crossing needs an edge through the pixel's square (half-diagonal 0.71 px) at that time,
    // to within the step (0.05 px) and the microsecond rounding.
    if (NearestEdge(scene, {static_cast<double>(e.x), static_cast<double>(e.y)},
                    static_cast<double>(e.t) * 1e-6) > 0.8) {
      ++far;
    }
  }
  EXPECT_EQ(far, 0u);
  EXPECT_TRUE(std::is_sorted(events.begin(), events.end(),
                             [](const Event& a, const Event& b) { return a.t < b.t; }));
  EXPECT_GT(events.front().t, 0);
  EXPECT_LE(events.back().t, 200'000);
}

TEST(PolygonsTest, RandomScenesAreSeededAndRespectTheirConstraints) {
  PolygonSceneParams sp;
  sp.polygons = 4;
  const PolygonScene a = RandomPolygonScene(sp, 11);
  const PolygonScene b = RandomPolygonScene(sp, 11);
  const PolygonScene c = RandomPolygonScene(sp, 12);
  ASSERT_EQ(a.polygons.size(), 4u);
  EXPECT_EQ(a.polygons[2].center.x, b.polygons[2].center.x);
  EXPECT_NE(a.polygons[0].center.x, c.polygons[0].center.x);
  for (double t = 0.0; t <= sp.duration_s; t += sp.duration_s / 50) {
    for (const TrueVertex& v : VerticesAt(a, t)) {
      EXPECT_GE(v.position.x, sp.margin_px - 1e-9);
      EXPECT_LE(v.position.x, 239 - sp.margin_px + 1e-9);
      EXPECT_GE(v.position.y, sp.margin_px - 1e-9);
      EXPECT_LE(v.position.y, 179 - sp.margin_px + 1e-9);
      EXPECT_GE(std::hypot(v.velocity_pps.x, v.velocity_pps.y), sp.min_vertex_speed_pps * 0.99);
    }
    for (std::size_t i = 0; i < a.polygons.size(); ++i) {
      for (std::size_t j = i + 1; j < a.polygons.size(); ++j) {
        const auto& p = a.polygons[i];
        const auto& q = a.polygons[j];
        const double d =
            std::hypot(p.center.x + p.velocity_pps.x * t - q.center.x - q.velocity_pps.x * t,
                       p.center.y + p.velocity_pps.y * t - q.center.y - q.velocity_pps.y * t);
        EXPECT_GE(d, p.Radius() + q.Radius() + sp.gap_px - 1e-9);
      }
    }
  }
  // Same scene, same seed: bit-identical events; another noise seed changes only the noise.
  PolygonEventParams ep;
  ep.noise_rate_hz = 1.0;
  sp.duration_s = 0.1;
  const PolygonScene small = RandomPolygonScene(sp, 3);
  const auto e1 = GeneratePolygonEvents(small, ep);
  const auto e2 = GeneratePolygonEvents(small, ep);
  EXPECT_EQ(e1, e2);
}

TEST(PolygonsTest, NoiseIsUniformAtItsRate) {
  PolygonScene scene;  // no polygons: only noise
  scene.duration_s = 0.5;
  PolygonEventParams ep;
  ep.noise_rate_hz = 2.0;
  const auto events = GeneratePolygonEvents(scene, ep);
  // Poisson with mean 2 Hz * 43200 px * 0.5 s = 43200: within 5 sigma (about 1040).
  EXPECT_NEAR(static_cast<double>(events.size()), 43200.0, 1040.0);
  std::size_t on = 0;
  std::size_t left = 0;
  for (const Event& e : events) {
    on += e.on ? 1 : 0;
    left += e.x < 120 ? 1 : 0;
  }
  EXPECT_NEAR(static_cast<double>(on) / static_cast<double>(events.size()), 0.5, 0.02);
  EXPECT_NEAR(static_cast<double>(left) / static_cast<double>(events.size()), 0.5, 0.02);
  EXPECT_TRUE(std::is_sorted(events.begin(), events.end(),
                             [](const Event& a, const Event& b) { return a.t < b.t; }));
}

TEST(PolygonsTest, BadParametersNameTheField) {
  PolygonSceneParams sp;
  sp.max_radius_px = 1.0;
  EXPECT_THROW(RandomPolygonScene(sp, 1), Error);
  try {
    PolygonEventParams ep;
    ep.max_step_px = 0.0;
    GeneratePolygonEvents(PolygonScene{}, ep);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("max_step_px"), std::string::npos);
  }
  PolygonSceneParams crowded;
  crowded.polygons = 40;
  crowded.min_radius_px = 30.0;
  try {
    RandomPolygonScene(crowded, 1);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no room"), std::string::npos);
  }
  PolygonScene bad;
  bad.polygons.push_back(MovingPolygon{});  // no vertices
  EXPECT_THROW(GeneratePolygonEvents(bad, PolygonEventParams{}), Error);
}

}  // namespace
}  // namespace noctua::synth
