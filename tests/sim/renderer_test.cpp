// The night renderer against photometry and geometry worked out by hand: the pinhole camera's
// projection, a white plane under one street lamp (I / h^2 below it, I h / (h^2 + r^2)^1.5 at r),
// ambient light alone, lane markings, the low beam below and above its cut-off and on the raised
// kerb side, object ids and depth of a pedestrian and a lamp post, and determinism across renders
// and backends. Scenarios are built directly.

#include "sim/renderer.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include "core/check.hpp"
#include "sim/camera.hpp"
#include "sim/gl_context.hpp"
#include "sim/world.hpp"

namespace noctua::sim {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;
// DAVIS-240: f = 4.5 mm / 18.5 um.
constexpr double kFocalPx = 4.5e-3 / 18.5e-6;

Eigen::Isometry3d Pose(double x, double y, double yaw) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(x, y, 0.0);
  pose.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return pose;
}

// No light at all and a white ground everywhere (albedo 1, no kerb step, no markings).
Scenario Dark() {
  Scenario s;
  s.id = "renderer_test";
  s.file = "renderer_test.yaml";
  s.environment.ambient_lux = 0.0;
  s.environment.road.albedo = 1.0;
  s.environment.road.markings = false;
  s.environment.road.kerb_height_m = 0.0;
  s.ego.headlights = Headlights::kOff;
  return s;
}

// A street at night: moonlight, street lamps, kerbs and lane markings, the ego's lamps on beam.
Scenario LitStreet(Headlights beam) {
  Scenario s = Dark();
  s.environment.ambient_lux = 0.1;
  s.environment.street_lamps.present = true;
  s.environment.road.kerb_height_m = 0.12;
  s.environment.road.markings = true;
  s.ego.headlights = beam;
  return s;
}

// A standing pedestrian named "ped" at (x, y).
Actor Pedestrian(double x, double y) {
  Actor ped;
  ped.id = "ped";
  ped.kind = ActorKind::kPedestrian;
  ped.x_m = x;
  ped.y_m = y;
  return ped;
}

Renderer::Options WhiteGround() {
  Renderer::Options o;
  o.road_texture_amplitude = 0.0;
  o.pavement_albedo = 1.0;
  o.pavement_texture_amplitude = 0.0;
  o.verge_albedo = 1.0;
  o.draw_lamp_posts = false;
  return o;
}

std::unique_ptr<GlContext> TryCreate(GlBackend backend, std::string* why) {
  try {
    return GlContext::Create(backend, 240, 180, 1);
  } catch (const Error& e) {
    *why = e.what();
    return nullptr;
  }
}

#define NOCTUA_CONTEXT_OR_SKIP(var, backend)                                      \
  std::string var##_why;                                                          \
  std::unique_ptr<GlContext> var = TryCreate(backend, &var##_why);                \
  if (var == nullptr) {                                                           \
    GTEST_SKIP() << ToString(backend) << " backend not available: " << var##_why; \
  }

// Where the ray through the centre of pixel (i, j) meets the plane z = height (nothing when it
// does not, going forward); *distance gets the distance from the camera centre.
std::optional<Eigen::Vector3d> HitHorizontal(const Camera& camera, const Eigen::Isometry3d& ego,
                                             int i, int j, double height, double* distance) {
  const Eigen::Vector3d eye = camera.WorldPose(ego).translation();
  const Eigen::Vector3d ray = camera.Ray(ego, i + 0.5, j + 0.5);
  if (!(ray.z() * (height - eye.z()) > 0.0)) return std::nullopt;
  *distance = (height - eye.z()) / ray.z();
  return eye + *distance * ray;
}

// The same for the plane x = x_plane.
std::optional<Eigen::Vector3d> HitWall(const Camera& camera, const Eigen::Isometry3d& ego, int i,
                                       int j, double x_plane, double* distance) {
  const Eigen::Vector3d eye = camera.WorldPose(ego).translation();
  const Eigen::Vector3d ray = camera.Ray(ego, i + 0.5, j + 0.5);
  if (!(ray.x() * (x_plane - eye.x()) > 0.0)) return std::nullopt;
  *distance = (x_plane - eye.x()) / ray.x();
  return eye + *distance * ray;
}

TEST(CameraTest, ProjectsPointsWorkedOutByHand) {
  CameraMount mount;  // x 1.8, z 1.3 m, level, 240 x 180, f = 243.24 px.
  const Camera camera(mount);
  EXPECT_NEAR(camera.focal_px(), kFocalPx, 1e-9);
  const Eigen::Isometry3d ego = Pose(0.0, 0.0, 0.0);
  // 10 m straight ahead of the lens: the principal point, the image centre.
  auto p = camera.Project(ego, {11.8, 0.0, 1.3});
  ASSERT_TRUE(p.has_value());
  EXPECT_NEAR(p->x(), 120.0, 1e-9);
  EXPECT_NEAR(p->y(), 90.0, 1e-9);
  // 1 m to the left appears f / 10 px to the left; 1 m lower, f / 10 px lower (y down).
  p = camera.Project(ego, {11.8, 1.0, 1.3});
  EXPECT_NEAR(p->x(), 120.0 - kFocalPx / 10.0, 1e-9);
  EXPECT_NEAR(p->y(), 90.0, 1e-9);
  p = camera.Project(ego, {11.8, 0.0, 0.3});
  EXPECT_NEAR(p->x(), 120.0, 1e-9);
  EXPECT_NEAR(p->y(), 90.0 + kFocalPx / 10.0, 1e-9);
  EXPECT_FALSE(camera.Project(ego, {1.0, 0.0, 1.3}).has_value());  // Behind the lens.

  // The ego at (5, 2) facing +y: the lens is at (5, 3.8, 1.3); world +x is to its right.
  const Eigen::Isometry3d turned = Pose(5.0, 2.0, kPi / 2.0);
  p = camera.Project(turned, {5.0, 13.8, 1.3});
  EXPECT_NEAR(p->x(), 120.0, 1e-9);
  EXPECT_NEAR(p->y(), 90.0, 1e-9);
  p = camera.Project(turned, {6.0, 13.8, 1.3});
  EXPECT_NEAR(p->x(), 120.0 + kFocalPx / 10.0, 1e-9);
  EXPECT_NEAR(p->y(), 90.0, 1e-9);

  // Pitched 10 deg down: the horizon (a far point at lens height) is f tan(10 deg) px above the
  // centre, and a point 10 deg below the horizon is at the centre. Yawed 10 deg left: a point at
  // azimuth 10 deg is at the centre, one straight ahead f tan(10 deg) px to the right.
  mount.pitch_rad = -10.0 * kDeg;
  const Camera down(mount);
  p = down.Project(ego, {1.8 + 1e6, 0.0, 1.3});
  EXPECT_NEAR(p->y(), 90.0 - kFocalPx * std::tan(10.0 * kDeg), 1e-3);
  p = down.Project(ego,
                   {1.8 + 10.0 * std::cos(10.0 * kDeg), 0.0, 1.3 - 10.0 * std::sin(10.0 * kDeg)});
  EXPECT_NEAR(p->x(), 120.0, 1e-9);
  EXPECT_NEAR(p->y(), 90.0, 1e-9);
  mount.pitch_rad = 0.0;
  mount.yaw_rad = 10.0 * kDeg;
  const Camera left(mount);
  p = left.Project(ego, {1.8 + 10.0 * std::cos(10.0 * kDeg), 10.0 * std::sin(10.0 * kDeg), 1.3});
  EXPECT_NEAR(p->x(), 120.0, 1e-9);
  p = left.Project(ego, {1.8 + 1e6, 0.0, 1.3});
  EXPECT_NEAR(p->x(), 120.0 + kFocalPx * std::tan(10.0 * kDeg), 1e-3);
  // Ray() is the inverse of Project().
  const Eigen::Vector3d ray = left.Ray(ego, 30.25, 150.5);
  const Eigen::Vector3d point = left.WorldPose(ego).translation() + 7.0 * ray;
  p = left.Project(ego, point);
  EXPECT_NEAR(p->x(), 30.25, 1e-9);
  EXPECT_NEAR(p->y(), 150.5, 1e-9);
}

TEST(CameraTest, GlMatricesPutAPointWhereProjectDoes) {
  CameraMount mount;
  mount.pitch_rad = -3.0 * kDeg;
  mount.yaw_rad = 4.0 * kDeg;
  mount.roll_rad = 2.0 * kDeg;
  const Camera camera(mount);
  const Eigen::Isometry3d ego = Pose(12.0, -1.0, 0.3);
  const auto view = camera.ViewMatrix(ego);
  const auto projection = camera.ProjectionMatrix(0.1, 1000.0);
  const Eigen::Matrix4f v = Eigen::Map<const Eigen::Matrix4f>(view.data());
  const Eigen::Matrix4f pr = Eigen::Map<const Eigen::Matrix4f>(projection.data());
  const Eigen::Vector3d world = ego * Eigen::Vector3d(20.0, 2.0, 0.5);
  const Eigen::Vector4f clip =
      pr * v *
      Eigen::Vector4f(static_cast<float>(world.x()), static_cast<float>(world.y()),
                      static_cast<float>(world.z()), 1.0f);
  const double window_x = (clip.x() / clip.w() + 1.0) * 120.0;
  const double window_y = (clip.y() / clip.w() + 1.0) * 90.0;  // GL: from the bottom.
  const auto p = camera.Project(ego, world);
  ASSERT_TRUE(p.has_value());
  EXPECT_NEAR(window_x, p->x(), 1e-3);
  EXPECT_NEAR(window_y, 180.0 - p->y(), 1e-3);
  // w is the optical depth: the distance along the axis.
  EXPECT_NEAR(clip.w(), (camera.WorldPose(ego).inverse() * world).z(), 1e-4);
}

TEST(CameraTest, RejectsABadMount) {
  CameraMount mount;
  mount.pixel_pitch_m = 0.0;
  try {
    const Camera camera(mount, "cpna.yaml:12:3: ego.camera");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("cpna.yaml:12:3: ego.camera.pixel_pitch_m: expected a "
                                         "positive length, got 0"),
              std::string::npos)
        << e.what();
  }
}

TEST(RendererTest, WhitePlaneUnderOneStreetLamp) {
  NOCTUA_CONTEXT_OR_SKIP(context, GlBackend::kAuto);
  Scenario s = Dark();
  StreetLamps& lamps = s.environment.street_lamps;
  lamps.present = true;
  lamps.side = Side::kNearside;
  lamps.first_x_m = 20.0;
  lamps.spacing_m = 1000.0;  // One post on a 400 m road.
  lamps.height_m = 5.0;
  lamps.intensity_cd = 3000.0;
  lamps.setback_m = 0.5;
  s.ego.camera.pitch_rad = -20.0 * kDeg;
  const std::vector<LampPost> posts = StreetLampPosts(s);
  ASSERT_EQ(posts.size(), 1u);
  const Eigen::Vector3d lamp(20.0, -0.5 * 3.5 - 0.5, 5.0);
  EXPECT_DOUBLE_EQ(posts[0].y_m, lamp.y());
  Renderer renderer(s, *context, WhiteGround());
  const Eigen::Isometry3d ego = Pose(10.0, lamp.y(), 0.0);  // Lens at (11.8, y, 1.3).
  const Frame& frame = renderer.Render(ego, {});
  const Camera& camera = renderer.camera();
  const double h = 5.0;
  const double intensity = 3000.0;
  // Right below the lamp, and at r = 1, 2, 4 m towards the camera and 3 m across.
  const std::vector<Eigen::Vector3d> targets = {{20.0, lamp.y(), 0.0},
                                                {19.0, lamp.y(), 0.0},
                                                {18.0, lamp.y(), 0.0},
                                                {16.0, lamp.y(), 0.0},
                                                {20.0, lamp.y() + 3.0, 0.0}};
  for (const Eigen::Vector3d& target : targets) {
    const auto p = camera.Project(ego, target);
    ASSERT_TRUE(p.has_value());
    const int i = static_cast<int>(std::floor(p->x()));
    const int j = static_cast<int>(std::floor(p->y()));
    ASSERT_TRUE(i >= 0 && i < 240 && j >= 0 && j < 180) << target.transpose();
    double distance = 0.0;
    const auto seen = HitHorizontal(camera, ego, i, j, 0.0, &distance);
    ASSERT_TRUE(seen.has_value());
    const double r = std::hypot(seen->x() - lamp.x(), seen->y() - lamp.y());
    ASSERT_LT(std::hypot(seen->x() - target.x(), seen->y() - target.y()), 0.1);
    const double expected = intensity * h / std::pow(h * h + r * r, 1.5);
    EXPECT_NEAR(frame.lux[frame.Index(i, j)], expected, 0.01 * expected) << "r = " << r;
    EXPECT_NEAR(frame.depth_m[frame.Index(i, j)], distance, 1e-3 * distance);
    EXPECT_EQ(frame.object[frame.Index(i, j)], 0u);
  }
  // The point right below: I / h^2 = 120 lux.
  const auto below = camera.Project(ego, {20.0, lamp.y(), 0.0});
  EXPECT_NEAR(frame.lux[frame.Index(static_cast<int>(below->x()), static_cast<int>(below->y()))],
              intensity / (h * h), 0.01 * intensity / (h * h));
  // Above the horizon: sky, nothing.
  EXPECT_EQ(frame.lux[frame.Index(120, 0)], 0.0f);
  EXPECT_TRUE(std::isinf(frame.depth_m[frame.Index(120, 0)]));

  // Switched off: nothing anywhere.
  s.environment.street_lamps.on = false;
  Renderer off(s, *context, WhiteGround());
  const Frame& dark = off.Render(ego, {});
  for (float value : dark.lux) ASSERT_EQ(value, 0.0f);
}

TEST(RendererTest, AmbientAloneGivesAlbedoTimesAmbientOnTheRoad) {
  NOCTUA_CONTEXT_OR_SKIP(context, GlBackend::kAuto);
  Scenario s = Dark();
  s.environment.ambient_lux = 0.1;
  s.environment.road.albedo = 0.1;
  s.environment.road.kerb_height_m = 0.12;
  const double y_near = -1.75;
  const double y_far = 2 * 3.5 - 1.75;
  const Eigen::Isometry3d ego = Pose(0.0, 0.0, 0.0);
  Renderer::Options options;
  options.road_texture_amplitude = 0.0;
  Renderer flat(s, *context, options);
  const Frame& frame = flat.Render(ego, {});
  int road_pixels = 0;
  for (int j = 0; j < 180; ++j) {
    for (int i = 0; i < 240; ++i) {
      double distance = 0.0;
      const auto seen = HitHorizontal(flat.camera(), ego, i, j, 0.0, &distance);
      // Clear of the kerbs by 5 cm and within 200 m.
      if (!seen || seen->y() < y_near + 0.05 || seen->y() > y_far - 0.05 || distance > 200.0) {
        continue;
      }
      ++road_pixels;
      ASSERT_NEAR(frame.lux[frame.Index(i, j)], 0.01, 1e-6) << i << ", " << j;
    }
  }
  EXPECT_GT(road_pixels, 5000);

  // With the asphalt texture: within +-20 % of that, varying, averaging to it.
  options.road_texture_amplitude = 0.2;
  Renderer textured(s, *context, options);
  const Frame& tex = textured.Render(ego, {});
  double sum = 0.0;
  double sum2 = 0.0;
  int n = 0;
  for (int j = 0; j < 180; ++j) {
    for (int i = 0; i < 240; ++i) {
      double distance = 0.0;
      const auto seen = HitHorizontal(textured.camera(), ego, i, j, 0.0, &distance);
      if (!seen || seen->y() < y_near + 0.05 || seen->y() > y_far - 0.05 || distance > 200.0) {
        continue;
      }
      const double value = tex.lux[tex.Index(i, j)];
      ASSERT_GE(value, 0.8 * 0.01 * (1.0 - 1e-5));
      ASSERT_LE(value, 1.2 * 0.01 * (1.0 + 1e-5));
      sum += value;
      sum2 += value * value;
      ++n;
    }
  }
  const double mean = sum / n;
  const double sd = std::sqrt(sum2 / n - mean * mean);
  EXPECT_NEAR(mean, 0.01, 0.05 * 0.01);
  EXPECT_GT(sd, 0.02 * 0.01);

  // Markings at marking_albedo 0.6: the nearside edge line, 0.15 m wide inside the lane edge at
  // y = -1.75, and the dashed lane line at y = 1.75, 0.12 m wide in 3 m dashes every 9 m from
  // x = 0. Each is seen from right above its middle (the ego driving on it), so that the pixels
  // at the image centre column lie within the line by more than their footprint.
  s.environment.road.markings = true;
  options.road_texture_amplitude = 0.0;
  Renderer marked(s, *context, options);
  auto lux_at = [&](double y_ego, double x) {
    const Eigen::Isometry3d on_line = Pose(0.0, y_ego, 0.0);
    const Frame& m = marked.Render(on_line, {});
    const auto p = marked.camera().Project(on_line, {x, y_ego, 0.0});
    return m.lux[m.Index(static_cast<int>(p->x()), static_cast<int>(p->y()))];
  };
  EXPECT_NEAR(lux_at(-1.75 + 0.075, 8.0), 0.6 * 0.1, 1e-6);
  EXPECT_NEAR(lux_at(1.75, 7.0), 0.1 * 0.1, 1e-6);   // 7 mod 9 = 7: a gap.
  EXPECT_NEAR(lux_at(1.75, 10.5), 0.6 * 0.1, 1e-6);  // 10.5 mod 9 = 1.5: in a dash.
  EXPECT_NEAR(lux_at(1.75, 14.0), 0.1 * 0.1, 1e-6);  // 14 mod 9 = 5: a gap.
  EXPECT_NEAR(lux_at(0.0, 8.0), 0.1 * 0.1, 1e-6);    // The middle of the ego's lane.
}

// Low beam per lamp: 15,000 cd below the cut-off 0.57 deg under the horizon, 500 cd above; to the
// right of the axis the cut-off rises at 15 deg. Lamps at (2.179, +-0.6, 0.65) in the body frame.
struct Direction {
  double az = 0.0;
  double el = 0.0;
};
Direction From(const Eigen::Vector3d& lamp, const Eigen::Vector3d& point) {
  const Eigen::Vector3d d = point - lamp;
  return {std::atan2(d.y(), d.x()), std::atan2(d.z(), std::hypot(d.x(), d.y()))};
}

TEST(RendererTest, LowBeamBelowAndAboveTheCutOff) {
  NOCTUA_CONTEXT_OR_SKIP(context, GlBackend::kAuto);
  Scenario s = Dark();
  s.ego.headlights = Headlights::kLowBeam;
  Actor wall;
  wall.id = "wall";
  wall.kind = ActorKind::kBox;
  wall.albedo = 1.0;
  s.actors.push_back(wall);
  const Eigen::Isometry3d ego = Pose(0.0, 0.0, 0.0);
  const double front = 0.5 * s.ego.length_m;
  const Eigen::Vector3d lamps[2] = {{front, 0.6, 0.65}, {front, -0.6, 0.65}};
  const double cutoff = -0.57 * kDeg;

  // The road alone: points 45 to 65 m ahead are below the cut-off of both lamps (el < -0.67 deg)
  // within 10 deg of the axis; beyond 80 m above it (el > -0.47 deg, to the left of both lamps).
  Renderer renderer(s, *context, WhiteGround());
  const Frame& road = renderer.Render(ego, {});
  int below = 0;
  int above = 0;
  for (int j = 0; j < 180; ++j) {
    for (int i = 0; i < 240; ++i) {
      double distance = 0.0;
      const auto seen = HitHorizontal(renderer.camera(), ego, i, j, 0.0, &distance);
      if (!seen || seen->x() > 300.0) continue;
      double expected = 0.0;
      bool all_below = true;
      bool all_above_left = true;
      for (const Eigen::Vector3d& lamp : lamps) {
        const Direction d = From(lamp, *seen);
        all_below = all_below && d.el < cutoff - 0.1 * kDeg && std::abs(d.az) < 10.0 * kDeg;
        all_above_left =
            all_above_left && d.el > cutoff + 0.1 * kDeg && d.az > 0.0 && d.az < 10.0 * kDeg;
      }
      if (!all_below && !all_above_left) continue;
      for (const Eigen::Vector3d& lamp : lamps) {
        const Eigen::Vector3d l = lamp - *seen;
        const double cd = all_below ? 15000.0 : 500.0;
        expected += cd * (l.z() / l.norm()) / l.squaredNorm();
      }
      (all_below ? below : above) += 1;
      ASSERT_NEAR(road.lux[road.Index(i, j)], expected, 0.01 * expected)
          << i << ", " << j << " at " << seen->transpose();
    }
  }
  EXPECT_GT(below, 1000);
  EXPECT_GT(above, 20);

  // High beam: the same points get 60,000 cd exp(-(az / 5 deg)^2 / 2 - (el / 3 deg)^2 / 2) more
  // from each lamp, on either side of its axis.
  s.ego.headlights = Headlights::kHighBeam;
  Renderer high(s, *context, WhiteGround());
  const Frame& far = high.Render(ego, {});
  int right_of_a_lamp = 0;
  for (int j = 0; j < 180; ++j) {
    for (int i = 0; i < 240; ++i) {
      double distance = 0.0;
      const auto seen = HitHorizontal(high.camera(), ego, i, j, 0.0, &distance);
      if (!seen || seen->x() > 300.0) continue;
      bool all_below = true;
      for (const Eigen::Vector3d& lamp : lamps) {
        const Direction d = From(lamp, *seen);
        all_below = all_below && d.el < cutoff - 0.1 * kDeg && std::abs(d.az) < 10.0 * kDeg;
      }
      if (!all_below) continue;
      double expected = 0.0;
      for (const Eigen::Vector3d& lamp : lamps) {
        const Direction d = From(lamp, *seen);
        const Eigen::Vector3d l = lamp - *seen;
        const double cd = 15000.0 + 60000.0 * std::exp(-0.5 * (std::pow(d.az / (5.0 * kDeg), 2) +
                                                               std::pow(d.el / (3.0 * kDeg), 2)));
        expected += cd * (l.z() / l.norm()) / l.squaredNorm();
        if (d.az < -1.0 * kDeg) ++right_of_a_lamp;
      }
      ASSERT_NEAR(far.lux[far.Index(i, j)], expected, 0.01 * expected)
          << i << ", " << j << " at " << seen->transpose();
    }
  }
  EXPECT_GT(right_of_a_lamp, 100);
  s.ego.headlights = Headlights::kLowBeam;

  // A white wall across the road 30 m ahead (facing the car): just above the cut-off on the left
  // (500 cd); on the right, 3 to 8 deg right of both lamps, the raised cut-off puts points at
  // el < 15 deg slope * 3 deg - 0.57 deg - 0.1 deg = 0.13 deg still in the 15,000 cd beam.
  const double wall_x = 30.0;
  BodyPart box;
  box.pose.translation() = Eigen::Vector3d(wall_x + 0.5, 0.0, 2.5);
  box.half_extents = Eigen::Vector3d(0.5, 20.0, 2.5);
  const std::vector<std::vector<BodyPart>> parts = {{box}};
  const Frame& lit = renderer.Render(ego, parts);
  int glare = 0;
  int kerb_side = 0;
  for (int j = 0; j < 180; ++j) {
    for (int i = 0; i < 240; ++i) {
      double distance = 0.0;
      const auto seen = HitWall(renderer.camera(), ego, i, j, wall_x, &distance);
      if (!seen || seen->z() < 0.01 || seen->z() > 4.99 || std::abs(seen->y()) > 19.99) continue;
      ASSERT_EQ(lit.object[lit.Index(i, j)], 1u);
      ASSERT_NEAR(lit.depth_m[lit.Index(i, j)], distance, 1e-3 * distance);
      bool left_above = true;
      bool right_raised = true;
      for (const Eigen::Vector3d& lamp : lamps) {
        const Direction d = From(lamp, *seen);
        left_above = left_above && d.el > cutoff + 0.1 * kDeg && d.el < 3.0 * kDeg &&
                     d.az > 0.1 * kDeg && d.az < 10.0 * kDeg;
        right_raised = right_raised && d.az < -3.0 * kDeg && d.az > -8.0 * kDeg &&
                       d.el > cutoff + 0.1 * kDeg &&
                       d.el < cutoff + std::tan(15.0 * kDeg) * 3.0 * kDeg - 0.1 * kDeg;
      }
      if (!left_above && !right_raised) continue;
      double expected = 0.0;
      for (const Eigen::Vector3d& lamp : lamps) {
        const Eigen::Vector3d l = lamp - *seen;
        expected += (left_above ? 500.0 : 15000.0) * (-l.x() / l.norm()) / l.squaredNorm();
      }
      (left_above ? glare : kerb_side) += 1;
      ASSERT_NEAR(lit.lux[lit.Index(i, j)], expected, 0.01 * expected)
          << i << ", " << j << " at " << seen->transpose();
    }
  }
  EXPECT_GT(glare, 50);
  EXPECT_GT(kerb_side, 5);

  // Off: dark.
  s.ego.headlights = Headlights::kOff;
  Renderer off(s, *context, WhiteGround());
  const Frame& dark = off.Render(ego, parts);
  for (float value : dark.lux) ASSERT_EQ(value, 0.0f);
}

// A dark street lit by the low beam alone (and 0.1 lux of ambient), with one white box actor.
Scenario BoxUnderTheLowBeam() {
  Scenario s = Dark();
  s.environment.ambient_lux = 0.1;
  s.ego.headlights = Headlights::kLowBeam;
  Actor box;
  box.id = "box";
  box.kind = ActorKind::kBox;
  box.albedo = 1.0;
  s.actors.push_back(box);
  return s;
}

// The box as a body part: 0.4 m high, 0.2 m deep, 3 m wide, standing at (x, y).
BodyPart LowBox(double x, double y) {
  BodyPart part;
  part.pose.translation() = Eigen::Vector3d(x, y, 0.2);
  part.half_extents = Eigen::Vector3d(0.1, 1.5, 0.2);
  return part;
}

// A low white box (0.4 m high, 0.2 m deep, 3 m wide) across the lane 10 m ahead under the low
// beam: the lamps (0.65 m high, 2.18 m ahead of the body centre) see over its top to the ground
// from 2.18 + 7.92 * 0.65 / 0.25 = 22.8 m on, so the road from 10.1 to 22.8 m is in its shadow;
// the camera (1.3 m high, 1.8 m ahead) sees the road from 1.8 + 8.3 * 1.3 / 0.9 = 13.8 m on.
TEST(RendererTest, ABoxShadowsTheHeadlights) {
  NOCTUA_CONTEXT_OR_SKIP(context, GlBackend::kAuto);
  const Scenario s = BoxUnderTheLowBeam();
  const std::vector<std::vector<BodyPart>> parts = {{LowBox(10.0, 0.0)}};
  const Eigen::Isometry3d ego = Pose(0.0, 0.0, 0.0);
  const double front = 0.5 * s.ego.length_m;
  const Eigen::Vector3d lamps[2] = {{front, 0.6, 0.65}, {front, -0.6, 0.65}};
  for (const bool shadows : {true, false}) {
    Renderer::Options options = WhiteGround();
    options.headlight_shadows = shadows;
    Renderer renderer(s, *context, options);
    const Frame& frame = renderer.Render(ego, parts);
    int shadowed = 0;
    int lit = 0;
    for (int j = 0; j < 180; ++j) {
      for (int i = 0; i < 240; ++i) {
        double distance = 0.0;
        const auto seen = HitHorizontal(renderer.camera(), ego, i, j, 0.0, &distance);
        if (!seen || std::abs(seen->y()) > 0.4) continue;
        const bool in_shadow = seen->x() > 14.5 && seen->x() < 21.5;
        const bool beyond = seen->x() > 24.0 && seen->x() < 40.0;
        if (!in_shadow && !beyond) continue;
        ASSERT_EQ(frame.object[frame.Index(i, j)], 0u) << i << ", " << j;
        double expected = 0.1;
        if (beyond || !shadows) {
          for (const Eigen::Vector3d& lamp : lamps) {
            const Eigen::Vector3d l = lamp - *seen;
            expected += 15000.0 * (l.z() / l.norm()) / l.squaredNorm();
          }
        }
        (in_shadow ? shadowed : lit) += 1;
        ASSERT_NEAR(frame.lux[frame.Index(i, j)], expected, 0.01 * expected)
            << i << ", " << j << " at " << seen->transpose() << (shadows ? "" : " (no shadows)");
      }
    }
    EXPECT_GT(shadowed, 100);
    EXPECT_GT(lit, 20);
  }
}

// Each frame clears only the shadow-map texels the actors covered in the frame before and cover
// now: a box that moved (between frames of one renderer) leaves no shadow where it was, and the
// second frame is the one a new renderer draws.
TEST(RendererTest, AMovedBoxLeavesNoShadowBehind) {
  NOCTUA_CONTEXT_OR_SKIP(context, GlBackend::kAuto);
  const Scenario s = BoxUnderTheLowBeam();
  const std::vector<std::vector<BodyPart>> before = {{LowBox(10.0, 0.0)}};
  const std::vector<std::vector<BodyPart>> after = {{LowBox(12.0, 1.0)}};
  const Eigen::Isometry3d ego = Pose(0.0, 0.0, 0.0);
  Renderer moving(s, *context, WhiteGround());
  const std::vector<float> first = moving.Render(ego, before).lux;
  const std::vector<float> second = moving.Render(ego, after).lux;
  Renderer fresh(s, *context, WhiteGround());
  const std::vector<float> expected = fresh.Render(ego, after).lux;
  EXPECT_NE(first, second);
  EXPECT_EQ(second, expected);
}

// The shadow lookups restricted to the window where an actor's shadow can fall change no pixel:
// a street with lamps, kerbs and markings; a level camera, one pitched up and rolled, one of a
// long focal length; low and high beam; pedestrians walking ahead, crossing, beside the bonnet
// (astride the lamps' plane, the ego's front at x = 0: rays through it run back past the camera,
// the whole image), out of view and behind the lamps (no window), and a box lower than the lamps
// (its shadow ends where the rays over it meet the road).
TEST(RendererTest, TheShadowWindowChangesNoPixel) {
  NOCTUA_CONTEXT_OR_SKIP(context, GlBackend::kAuto);
  enum class Window { kPart, kWhole, kNone };
  struct Case {
    const char* what;
    double x, y;
    ActorKind kind;
    PathKind path;
    Window window;  // With the level camera.
  };
  const Case cases[] = {
      {"walking ahead", 14.0, 0.5, ActorKind::kPedestrian, PathKind::kAlong, Window::kPart},
      {"walking near", 6.0, -1.0, ActorKind::kPedestrian, PathKind::kAlong, Window::kPart},
      {"crossing", 9.0, 0.0, ActorKind::kPedestrian, PathKind::kCrossing, Window::kPart},
      {"beside the bonnet", 0.0, 1.6, ActorKind::kPedestrian, PathKind::kStatic, Window::kWhole},
      {"out of view", 8.0, 9.0, ActorKind::kPedestrian, PathKind::kStatic, Window::kNone},
      {"behind the lamps", -2.5, 2.0, ActorKind::kPedestrian, PathKind::kStatic, Window::kNone},
      {"low box", 10.0, 0.0, ActorKind::kBox, PathKind::kStatic, Window::kPart},
  };
  CameraMount tilted;
  tilted.pitch_rad = 4.0 * kDeg;
  tilted.roll_rad = 3.0 * kDeg;
  CameraMount long_lens;
  long_lens.pixel_pitch_m = 6e-6;  // f = 750 px.
  int cases_run = 0;
  for (const CameraMount& mount : {CameraMount{}, tilted, long_lens}) {
    const bool level = mount.pitch_rad == 0.0 && mount.roll_rad == 0.0;
    for (const Headlights beam : {Headlights::kLowBeam, Headlights::kHighBeam}) {
      Scenario s = LitStreet(beam);
      s.ego.camera = mount;
      s.actors.push_back(Pedestrian(0.0, 0.0));  // A slot for the parts given to Render.
      s.actors.back().albedo = 0.5;
      Renderer windowed(s, *context);
      Renderer::Options everywhere_options;
      everywhere_options.shadow_window = false;
      Renderer everywhere(s, *context, everywhere_options);
      Renderer::Options unshadowed_options;
      unshadowed_options.headlight_shadows = false;
      Renderer unshadowed(s, *context, unshadowed_options);
      for (const Case& c : cases) {
        Scenario with_actor = s;
        Actor& actor = with_actor.actors.back();
        actor = Pedestrian(c.x, c.y);
        actor.kind = c.kind;
        actor.path.kind = c.path;
        actor.path.speed_mps = 1.4;
        actor.path.lateral_start_m = 2.0;  // Crossing: in view from the start.
        if (c.kind == ActorKind::kBox) {
          actor.height_m = 0.4;
          actor.width_m = 3.0;
          actor.depth_m = 0.2;
        }
        World world(with_actor);
        for (int i = 0; i < 300; ++i) world.Step();  // Mid-stride.
        const std::vector<std::vector<BodyPart>> parts = {world.Parts(0)};
        const Eigen::Isometry3d ego = world.ego().pose;
        const std::vector<float> a = windowed.Render(ego, parts).lux;
        const std::array<int, 4> window = windowed.shadow_window();
        const std::vector<float> b = everywhere.Render(ego, parts).lux;
        const std::vector<float> dark = unshadowed.Render(ego, parts).lux;
        const std::string where = std::string(c.what) + ", camera pitch " +
                                  std::to_string(mount.pitch_rad) + ", pitch " +
                                  std::to_string(mount.pixel_pitch_m) + ", beam " +
                                  (beam == Headlights::kLowBeam ? "low" : "high");
        ASSERT_EQ(a.size(), b.size());
        EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(float)), 0) << where;
        if (c.window == Window::kNone) {
          EXPECT_EQ(window[2] * window[3], 0) << where;
          EXPECT_EQ(a, dark) << where;
        }
        if (level && mount.pixel_pitch_m == CameraMount{}.pixel_pitch_m) {
          // The level camera sees the shadows of those ahead of it.
          if (c.window == Window::kPart) {
            EXPECT_NE(a, dark) << where << ": no shadow in view";
          }
          const int area = window[2] * window[3];
          if (c.window == Window::kWhole) {
            EXPECT_EQ(area, 240 * 180) << where;
          }
          if (c.window == Window::kPart) {
            EXPECT_GT(area, 0) << where;
            EXPECT_LT(area, 240 * 180 / 2) << where;
          }
        }
        ++cases_run;
      }
    }
  }
  EXPECT_EQ(cases_run, 3 * 2 * 7);
}

// Culling the actors' faces turned away from the camera changes no pixel (their boxes are closed),
// for a pedestrian walking, crossing and standing, a car-sized box, and a box
// yawed by 30 degrees, each close enough to fill part of the image; and the culled faces are the
// far ones: culling the near faces instead would show the inside of the boxes. With the eye inside
// a box, or a box's face nearer than the near plane (a pedestrian the car runs through), the far
// faces are what shows: culling stays off there, and the box still fills the image.
TEST(RendererTest, CullingTheActorsBackFacesChangesNoPixel) {
  NOCTUA_CONTEXT_OR_SKIP(context, GlBackend::kAuto);
  Scenario s = LitStreet(Headlights::kLowBeam);
  s.actors.push_back(Pedestrian(0.0, 0.0));  // A slot for the parts given to Render.
  // Where the world starts the ego (it stands still here), and its camera's x.
  const Eigen::Isometry3d ego = World(s).ego().pose;
  const double camera_x = ego.translation().x() + s.ego.camera.x_m;
  struct Case {
    const char* what;
    double x, y, yaw;
    ActorKind kind;
    PathKind path;
    bool fills;  // The box fills the image.
  };
  // x from the camera. The boxes are 4 m long, 1.8 m wide and 1.5 m tall, the camera 1.3 m up.
  const Case cases[] = {
      {"walking near", 3.8, -0.5, 0.0, ActorKind::kPedestrian, PathKind::kAlong, false},
      {"crossing", 3.4, 0.0, 0.0, ActorKind::kPedestrian, PathKind::kCrossing, false},
      {"standing ahead", 3.6, 0.8, 0.0, ActorKind::kPedestrian, PathKind::kStatic, false},
      {"box ahead", 6.4, 0.0, 0.0, ActorKind::kBox, PathKind::kStatic, false},
      {"yawed box", 5.4, 0.8, 30.0 * kDeg, ActorKind::kBox, PathKind::kStatic, false},
      {"eye inside a box", 0.2, 0.0, 0.0, ActorKind::kBox, PathKind::kStatic, true},
      {"box face nearer than the near plane", 0.05 + 2.0, 0.0, 0.0, ActorKind::kBox,
       PathKind::kStatic, true},
  };
  Renderer culled(s, *context);
  Renderer::Options both_sides_options;
  both_sides_options.cull_actor_back_faces = false;
  Renderer both_sides(s, *context, both_sides_options);
  for (const Case& c : cases) {
    Scenario with_actor = s;
    Actor& actor = with_actor.actors.back();
    actor = Pedestrian(camera_x + c.x, c.y);
    actor.kind = c.kind;
    actor.path.kind = c.path;
    actor.path.speed_mps = 1.4;
    actor.path.lateral_start_m = 1.0;
    actor.yaw_rad = c.yaw;
    if (c.kind == ActorKind::kBox) {
      actor.height_m = 1.5;
      actor.width_m = 1.8;
      actor.depth_m = 4.0;
    }
    World world(with_actor);
    for (int i = 0; i < 300; ++i) world.Step();  // Mid-stride.
    const std::vector<std::vector<BodyPart>> parts = {world.Parts(0)};
    const Frame a = culled.Render(ego, parts);
    const Frame b = both_sides.Render(ego, parts);
    const int seen = static_cast<int>(std::count(a.object.begin(), a.object.end(), 1u));
    EXPECT_GT(seen, 240 * 180 / 20) << c.what << ": the actor is too small to tell";
    if (c.fills) {
      EXPECT_EQ(seen, 240 * 180) << c.what << ": the box should fill the image";
    }
    EXPECT_EQ(a.lux, b.lux) << c.what;
    EXPECT_EQ(a.depth_m, b.depth_m) << c.what;
    EXPECT_EQ(a.object, b.object) << c.what;
  }
}

// The headlights' light on the road read from the per-pixel ground cache matches the light
// computed at every fragment, to float rounding: on the first frame, after the ego drove on and
// turned (the cache is kept: the body's height and tilt are the same), after it pitched (the body
// moved since the last frame: no cache, the light computed at the fragments; kept, the cache would
// be off by percents), and at the same pitch again (held still: the cache is filled again).
TEST(RendererTest, TheHeadlightCacheMatchesTheLightComputedPerFragment) {
  NOCTUA_CONTEXT_OR_SKIP(context, GlBackend::kAuto);
  for (const Headlights beam : {Headlights::kLowBeam, Headlights::kHighBeam}) {
    Scenario s = LitStreet(beam);
    s.actors.push_back(Pedestrian(12.0, 0.5));
    World world(s);
    const std::vector<std::vector<BodyPart>> parts = {world.Parts(0)};
    Renderer cached(s, *context);
    Renderer::Options per_fragment_options;
    per_fragment_options.ground_headlight_cache = false;
    Renderer per_fragment(s, *context, per_fragment_options);
    Eigen::Isometry3d pitched = Pose(3.0, 0.2, 0.02);
    pitched.linear() =
        pitched.linear() * Eigen::AngleAxisd(0.01, Eigen::Vector3d::UnitY()).toRotationMatrix();
    Eigen::Isometry3d pitched_on = pitched;
    pitched_on.translation().x() += 0.5;
    const Eigen::Isometry3d poses[] = {Pose(0.0, 0.0, 0.0), Pose(3.0, 0.2, 0.02), pitched,
                                       pitched_on};
    const int64_t passes_after[] = {1, 1, 1, 2};
    const int64_t reads_after[] = {1, 2, 2, 3};
    for (int k = 0; k < 4; ++k) {
      const std::vector<float> a = cached.Render(poses[k], parts).lux;
      const std::vector<float> b = per_fragment.Render(poses[k], parts).lux;
      EXPECT_EQ(cached.headlight_cache_passes(), passes_after[k]) << "pose " << k;
      EXPECT_EQ(cached.headlight_cache_reads(), reads_after[k]) << "pose " << k;
      EXPECT_EQ(per_fragment.headlight_cache_passes(), 0);
      EXPECT_EQ(per_fragment.headlight_cache_reads(), 0);
      ASSERT_EQ(a.size(), b.size());
      double worst = 0.0;
      int lit = 0;
      for (std::size_t i = 0; i < a.size(); ++i) {
        worst = std::max(worst, std::abs(a[i] - b[i]) / (b[i] + 1e-3));
        if (b[i] > 1.0f) ++lit;
      }
      EXPECT_LT(worst, 1e-4) << "pose " << k << ", beam " << static_cast<int>(beam);
      EXPECT_GT(lit, 1000) << "pose " << k;
    }
  }
}

// The street lamps' light baked on the ground, the kerbs' faces and the lamp posts against the
// same sum at every fragment, from the road (the kerbs' faces towards it, the posts' sides towards
// the car) and from the nearside verge (the pavement's outer face).
TEST(RendererTest, TheBakedStreetLampLightMatchesTheSumPerFragment) {
  NOCTUA_CONTEXT_OR_SKIP(context, GlBackend::kAuto);
  const Scenario s = LitStreet(Headlights::kOff);
  const Road& road = s.environment.road;
  const double verge_y =
      -0.5 * road.lane_width_m - road.parking_width_m - road.pavement_width_m - 0.5;
  Renderer baked(s, *context);
  Renderer::Options per_fragment_options;
  per_fragment_options.baked_street_lamps = false;
  Renderer per_fragment(s, *context, per_fragment_options);
  const Eigen::Isometry3d poses[] = {Pose(0.0, 0.0, 0.0), Pose(0.0, verge_y, 0.15)};
  for (int k = 0; k < 2; ++k) {
    const Frame a = baked.Render(poses[k], {});
    const Frame b = per_fragment.Render(poses[k], {});
    ASSERT_EQ(a.lux.size(), b.lux.size());
    EXPECT_EQ(a.object, b.object) << "pose " << k;
    double worst = 0.0;
    double sum = 0.0;
    int lit = 0;
    for (std::size_t i = 0; i < a.lux.size(); ++i) {
      if (!std::isfinite(b.depth_m[i])) continue;  // The sky.
      const double d = std::abs(a.lux[i] - b.lux[i]) / (b.lux[i] + 1e-3);
      worst = std::max(worst, d);
      sum += d;
      ++lit;
    }
    EXPECT_GT(lit, 10000) << "pose " << k;
    EXPECT_LT(worst, 0.01) << "pose " << k;
    EXPECT_LT(sum / lit, 1e-3) << "pose " << k;
  }
}

TEST(RendererTest, HeadlightIntensityByDirection) {
  const double c = std::cos(kDeg);
  const double sn = std::sin(kDeg);
  EXPECT_EQ(HeadlightIntensityCd(Headlights::kOff, {1.0, 0.0, -0.1}), 0.0);
  EXPECT_EQ(HeadlightIntensityCd(Headlights::kLowBeam, {-1.0, 0.0, -0.1}), 0.0);  // Behind.
  EXPECT_DOUBLE_EQ(HeadlightIntensityCd(Headlights::kLowBeam, {c, 0.0, -sn}), 15000.0);
  EXPECT_DOUBLE_EQ(HeadlightIntensityCd(Headlights::kLowBeam, {c, 0.0, 0.0}), 500.0);
  // On axis the high beam adds its 60,000 cd peak to the low beam's 500 cd above the cut-off.
  EXPECT_DOUBLE_EQ(HeadlightIntensityCd(Headlights::kHighBeam, {1.0, 0.0, 0.0}), 60500.0);
  // 5 deg up: 500 + 60,000 exp(-(5 / 3)^2 / 2).
  EXPECT_NEAR(
      HeadlightIntensityCd(Headlights::kHighBeam, {std::cos(5 * kDeg), 0.0, std::sin(5 * kDeg)}),
      500.0 + 60000.0 * std::exp(-0.5 * 25.0 / 9.0), 1e-6);
}

TEST(RendererTest, PedestrianAndLampPostIdsCoverTheirProjections) {
  NOCTUA_CONTEXT_OR_SKIP(context, GlBackend::kAuto);
  Scenario s;
  s.id = "renderer_test";
  s.file = "renderer_test.yaml";
  s.environment.street_lamps.present = true;
  Actor ped = Pedestrian(12.0, 0.0);
  ped.albedo = 0.3;
  s.actors.push_back(ped);
  World world(s);
  Renderer renderer(s, *context);
  const Frame& frame = renderer.Render(world);
  const Eigen::Isometry3d ego = world.ego().pose;
  const Camera& camera = renderer.camera();
  const Eigen::Vector3d eye = camera.WorldPose(ego).translation();
  for (const BodyPart& part : world.Parts(0)) {
    const auto p = camera.Project(ego, part.pose.translation());
    ASSERT_TRUE(p.has_value());
    const int i = static_cast<int>(p->x());
    const int j = static_cast<int>(p->y());
    EXPECT_EQ(frame.object[frame.Index(i, j)], 1u) << part.name;
    // Seen on the part's near side: no farther than its centre, no nearer than its half length.
    const double centre = (part.pose.translation() - eye).norm();
    const double depth = frame.depth_m[frame.Index(i, j)];
    EXPECT_LE(depth, centre) << part.name;
    EXPECT_GE(depth, centre - part.half_extents.norm()) << part.name;
    EXPECT_GT(frame.lux[frame.Index(i, j)], 0.0f);
  }
  // Beside the pedestrian at chest height (1 m to its left, 1 m to its right): not it.
  for (double dy : {-1.0, 1.0}) {
    const auto p = camera.Project(ego, {12.0, dy, 1.3});
    const std::uint32_t id =
        frame.object[frame.Index(static_cast<int>(p->x()), static_cast<int>(p->y()))];
    EXPECT_NE(id, 1u);
  }
  // The first street-lamp post (x = 10, nearside) at mid-height.
  const std::vector<LampPost> posts = StreetLampPosts(s);
  ASSERT_FALSE(posts.empty());
  const auto q = camera.Project(ego, {posts[0].x_m, posts[0].y_m, 1.0});
  ASSERT_TRUE(q.has_value());
  ASSERT_TRUE(q->x() >= 0.0 && q->x() < 240.0 && q->y() >= 0.0 && q->y() < 180.0);
  EXPECT_EQ(frame.object[frame.Index(static_cast<int>(q->x()), static_cast<int>(q->y()))],
            kLampPostIdBase);
}

TEST(CameraTest, LensDistortionWorkedOutByHand) {
  CameraMount mount;
  mount.distortion = {-0.3, 0.1, 0.001, -0.002, 0.0};  // k1, k2, p1, p2, k3
  const Camera camera(mount);
  ASSERT_TRUE(camera.distorted());
  // (x, y) = (0.2, 0.1): r^2 = 0.05, radial = 1 - 0.3 * 0.05 + 0.1 * 0.0025 = 0.98525;
  // x_d = 0.19705 + 2 * 0.001 * 0.02 - 0.002 * (0.05 + 0.08) = 0.19683,
  // y_d = 0.098525 + 0.001 * (0.05 + 0.02) - 2 * 0.002 * 0.02 = 0.098515.
  const Eigen::Vector2d d = camera.Distort({0.2, 0.1});
  EXPECT_NEAR(d.x(), 0.19683, 1e-12);
  EXPECT_NEAR(d.y(), 0.098515, 1e-12);
  for (double x = -0.6; x <= 0.6; x += 0.1) {
    for (double y = -0.45; y <= 0.45; y += 0.09) {
      const Eigen::Vector2d back = camera.Undistort(camera.Distort({x, y}));
      EXPECT_NEAR(back.x(), x, 1e-10);
      EXPECT_NEAR(back.y(), y, 1e-10);
    }
  }
  // Project goes through the lens, Ray back through it: a point 10 m ahead, 2 m left, 1 m up
  // of the camera (optical x = -2, y = -1 at z = 10).
  const Eigen::Isometry3d ego = Eigen::Isometry3d::Identity();
  const Eigen::Vector3d eye = camera.WorldPose(ego).translation();
  const Eigen::Vector3d point = eye + Eigen::Vector3d(10.0, 2.0, 1.0);
  const auto uv = camera.Project(ego, point);
  ASSERT_TRUE(uv.has_value());
  const Eigen::Vector2d expected = camera.Distort({-0.2, -0.1});
  EXPECT_NEAR(uv->x(), 120.0 + kFocalPx * expected.x(), 1e-9);
  EXPECT_NEAR(uv->y(), 90.0 + kFocalPx * expected.y(), 1e-9);
  EXPECT_NEAR(camera.Ray(ego, uv->x(), uv->y()).dot((point - eye).normalized()), 1.0, 1e-12);
  // Barrel distortion squeezes a wider field into the image: the pinhole that holds it is larger.
  const Camera pinhole = camera.PinholeCovering();
  EXPECT_FALSE(pinhole.distorted());
  EXPECT_GT(pinhole.width(), 240);
  EXPECT_GT(pinhole.height(), 180);
  EXPECT_EQ(pinhole.focal_px(), camera.focal_px());
  // A lens whose radial map turns back within the field of view is refused.
  CameraMount folding;
  folding.distortion = {-1.0, -1.0, 0.0, 0.0, 0.0};
  EXPECT_THROW(Camera{folding}, Error);
}

TEST(RendererTest, ADistortingLensShowsObjectsWhereProjectPutsThem) {
  NOCTUA_CONTEXT_OR_SKIP(context, GlBackend::kAuto);
  Scenario s;
  s.id = "renderer_test";
  s.file = "renderer_test.yaml";
  s.ego.camera.distortion = {-0.35, 0.0, 0.0, 0.0, 0.0};
  // A pedestrian ahead and well to the left, where barrel distortion moves it towards the centre.
  s.actors.push_back(Pedestrian(9.0, 3.5));
  World world(s);
  Renderer renderer(s, *context);
  const Frame& frame = renderer.Render(world);
  EXPECT_EQ(frame.width, 240);
  EXPECT_EQ(frame.height, 180);
  const Eigen::Isometry3d ego = world.ego().pose;
  const Camera& camera = renderer.camera();
  const Camera pinhole(CameraMount{});
  // Each body part's centre: seen where the lens puts it, at least 2 px from where a pinhole
  // would.
  int checked = 0;
  for (const BodyPart& part : world.Parts(0)) {
    const auto q = camera.Project(ego, part.pose.translation());
    const auto q0 = pinhole.Project(ego, part.pose.translation());
    ASSERT_TRUE(q && q0);
    ASSERT_TRUE(q->x() >= 0.0 && q->x() < 240.0 && q->y() >= 0.0 && q->y() < 180.0) << part.name;
    EXPECT_EQ(frame.object[frame.Index(static_cast<int>(q->x()), static_cast<int>(q->y()))], 1u)
        << part.name;
    if ((*q - *q0).norm() >= 2.0) ++checked;
  }
  EXPECT_GE(checked, 3);
  // The pixels showing it span the columns of its corners as the lens projects them (to within
  // a pixel), not as a pinhole would (over 2 px away).
  double lens_u0 = 1e9, lens_u1 = -1e9, pin_u0 = 1e9, pin_u1 = -1e9;
  for (const BodyPart& part : world.Parts(0)) {
    for (const Eigen::Vector3d& p : BoxCorners(part.pose, part.half_extents)) {
      lens_u0 = std::min(lens_u0, camera.Project(ego, p)->x());
      lens_u1 = std::max(lens_u1, camera.Project(ego, p)->x());
      pin_u0 = std::min(pin_u0, pinhole.Project(ego, p)->x());
      pin_u1 = std::max(pin_u1, pinhole.Project(ego, p)->x());
    }
  }
  int seen_u0 = 240, seen_u1 = -1;
  for (int y = 0; y < 180; ++y) {
    for (int x = 0; x < 240; ++x) {
      if (frame.object[frame.Index(x, y)] != 1u) continue;
      seen_u0 = std::min(seen_u0, x);
      seen_u1 = std::max(seen_u1, x + 1);
    }
  }
  EXPECT_NEAR(seen_u0, lens_u0, 1.0);
  EXPECT_NEAR(seen_u1, lens_u1, 1.0);
  EXPECT_GT(std::abs(pin_u0 - lens_u0), 2.0);
  EXPECT_GT(std::abs(pin_u1 - lens_u1), 2.0);
}

// Supersampling 2 x 2 renders the image of a camera with pixels half the size and averages
// each block of four: the lit street with a pedestrian, its shadow and lane markings, rendered
// through the finer camera itself, gives each pixel's illuminance as the mean of its block (the
// same GL pass, so to float rounding) and its depth and object id as the block's sample below
// and right of the centre. With distortion, each of the four samples comes from where the lens
// maps its cell's centre: the image holds the pedestrian where the pinhole-resampled one does.
TEST(RendererTest, SupersampledPixelsAreTheMeansOfTheirFinerBlocks) {
  NOCTUA_CONTEXT_OR_SKIP(context, GlBackend::kAuto);
  Scenario s = LitStreet(Headlights::kLowBeam);
  s.actors.push_back(Pedestrian(9.0, 0.5));
  s.actors.back().albedo = 0.5;
  World world(s);
  for (int i = 0; i < 200; ++i) world.Step();
  const std::vector<std::vector<BodyPart>> parts = {world.Parts(0)};
  const Eigen::Isometry3d ego = world.ego().pose;
  Renderer::Options two;
  two.supersample = 2;
  Renderer supersampled(s, *context, two);
  const Frame a = supersampled.Render(ego, parts);
  Scenario fine = s;
  fine.ego.camera.width_px = 480;
  fine.ego.camera.height_px = 360;
  fine.ego.camera.pixel_pitch_m = s.ego.camera.pixel_pitch_m / 2.0;
  Renderer finer(fine, *context);
  const Frame b = finer.Render(ego, parts);
  Renderer plain(s, *context);
  const Frame c = plain.Render(ego, parts);
  ASSERT_EQ(a.width, 240);
  ASSERT_EQ(a.height, 180);
  ASSERT_EQ(b.width, 480);
  double worst = 0.0;
  int differs_from_centre_sampling = 0;
  for (int y = 0; y < 180; ++y) {
    for (int x = 0; x < 240; ++x) {
      const std::size_t i = a.Index(x, y);
      const float sum = b.lux[b.Index(2 * x, 2 * y)] + b.lux[b.Index(2 * x + 1, 2 * y)] +
                        b.lux[b.Index(2 * x, 2 * y + 1)] + b.lux[b.Index(2 * x + 1, 2 * y + 1)];
      const double mean = 0.25 * static_cast<double>(sum);
      worst = std::max(worst, std::abs(static_cast<double>(a.lux[i]) - mean) / (mean + 1e-6));
      EXPECT_EQ(a.object[i], b.object[b.Index(2 * x + 1, 2 * y + 1)]) << x << "," << y;
      EXPECT_EQ(a.depth_m[i], b.depth_m[b.Index(2 * x + 1, 2 * y + 1)]) << x << "," << y;
      if (std::abs(a.lux[i] - c.lux[i]) > 0.05f * (c.lux[i] + 0.01f))
        ++differs_from_centre_sampling;
    }
  }
  EXPECT_LT(worst, 1e-6);
  // The area mean differs from the centre's point sample where the image varies within a pixel
  // (edges, texture), but not at most pixels.
  EXPECT_GT(differs_from_centre_sampling, 50);
  EXPECT_LT(differs_from_centre_sampling, 240 * 180 / 4);

  Scenario lens = s;
  lens.ego.camera.distortion = {-0.35, 0.0, 0.0, 0.0, 0.0};
  Renderer lens_plain(lens, *context);
  Renderer lens_supersampled(lens, *context, two);
  const Frame d = lens_plain.Render(ego, parts);
  const Frame e = lens_supersampled.Render(ego, parts);
  int ped_plain = 0;
  int ped_both = 0;
  for (std::size_t i = 0; i < d.object.size(); ++i) {
    if (d.object[i] != 1u) continue;
    ++ped_plain;
    if (e.object[i] == 1u) ++ped_both;
  }
  ASSERT_GT(ped_plain, 100);
  EXPECT_GT(ped_both, 0.9 * ped_plain);
  Renderer::Options nine;
  nine.supersample = 9;
  EXPECT_THROW(Renderer(s, *context, nine), Error);
}

Scenario Night() {
  Scenario s;
  s.id = "renderer_test";
  s.file = "renderer_test.yaml";
  s.environment.street_lamps.present = true;
  s.ego.headlights = Headlights::kLowBeam;
  Actor ped;
  ped.id = "ped";
  ped.x_m = 15.0;
  ped.y_m = -1.0;
  s.actors.push_back(ped);
  return s;
}

std::vector<float> RenderNight(GlContext& context) {
  const Scenario s = Night();
  World world(s);
  Renderer renderer(s, context);
  const Frame& frame = renderer.Render(world);
  std::vector<float> out = frame.lux;
  out.insert(out.end(), frame.depth_m.begin(), frame.depth_m.end());
  for (uint32_t id : frame.object) out.push_back(static_cast<float>(id));
  return out;
}

TEST(RendererTest, RenderingTwiceGivesIdenticalPixels) {
  NOCTUA_CONTEXT_OR_SKIP(context, GlBackend::kAuto);
  const Scenario s = Night();
  World world(s);
  Renderer renderer(s, *context);
  const std::vector<float> first = renderer.Render(world).lux;
  const std::vector<float> second = renderer.Render(world).lux;
  ASSERT_EQ(first.size(), second.size());
  EXPECT_EQ(std::memcmp(first.data(), second.data(), first.size() * sizeof(float)), 0);
  const std::vector<float> a = RenderNight(*context);
  const std::vector<float> b = RenderNight(*context);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(float)), 0);
  EXPECT_EQ(std::memcmp(a.data(), first.data(), first.size() * sizeof(float)), 0);
}

TEST(RendererTest, OsMesaAndEglGiveTheSamePixels) {
  std::vector<float> osmesa;
  {
    NOCTUA_CONTEXT_OR_SKIP(context, GlBackend::kOsMesa);
    osmesa = RenderNight(*context);
  }
  NOCTUA_CONTEXT_OR_SKIP(egl, GlBackend::kEgl);
  const std::vector<float> from_egl = RenderNight(*egl);
  ASSERT_EQ(osmesa.size(), from_egl.size());
  EXPECT_EQ(std::memcmp(osmesa.data(), from_egl.data(), osmesa.size() * sizeof(float)), 0);
}

}  // namespace
}  // namespace noctua::sim
