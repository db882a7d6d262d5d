// The night camera's parts against answers worked out by hand: the sensor section applied to
// its preset (and its errors, with file positions), the image-motion bound from the motion-field
// equations, the adaptive sampling of a still and a moving scene, and the ground truth of a
// pedestrian standing ahead.

#include "sim/night_camera.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <memory>
#include <string>

#include "core/check.hpp"
#include "sim/gl_context.hpp"
#include "sim/world.hpp"

namespace noctua::sim {
namespace {

constexpr double kFocalPx = 4.5e-3 / 18.5e-6;

Scenario FromText(const std::string& body) {
  return ResolveSingle(ParseScenarioText("format: noctua/1\nid: t\n" + body, "t.yaml"), 1);
}

std::string ErrorOf(const std::string& body) {
  try {
    (void)ResolveSensor(FromText(body));
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

TEST(ResolveSensorTest, DefaultsAreTheNightPresetAndTheRenderSampling) {
  const SensorConfig c = ResolveSensor(FromText(""));
  const EventEmulator::Params night = EventEmulator::Preset("davis240-night");
  EXPECT_EQ(c.preset, "davis240-night");
  EXPECT_EQ(c.events.threshold_on, night.threshold_on);
  EXPECT_EQ(c.events.noise.shot_rate_hz, night.noise.shot_rate_hz);
  EXPECT_EQ(c.sampling.max_rate_hz, DefaultRenderSampling().max_rate_hz);
  // The documented defaults (scenarios/README.md).
  EXPECT_EQ(c.sampling.threshold_fraction, 1.0);
  EXPECT_EQ(c.sampling.min_rate_hz, 50.0);
  EXPECT_EQ(c.sampling.max_rate_hz, 500.0);
  EXPECT_EQ(c.sampling.max_flow_px, 2.0);
  EXPECT_EQ(c.supersample, 1);
  EXPECT_TRUE(c.aps_enabled);
}

TEST(ResolveSensorTest, OverridesReachTheirFields) {
  const SensorConfig c = ResolveSensor(FromText(R"(sensor:
  preset: ideal
  emulator: {threshold_on: 0.3, low_pass: true, noise: {hot_pixels: 2, shot_rate_hz: 7}}
  sampling: {max_rate_hz: 500, max_flow_px: 0.5, ground_truth_hz: 50, supersample: 2}
  aps: {enabled: false, exposure_s: 0.01}
)"));
  EXPECT_EQ(c.preset, "ideal");
  EXPECT_EQ(c.events.threshold_on, 0.3);
  EXPECT_EQ(c.events.threshold_off, EventEmulator::Preset("ideal").threshold_off);
  EXPECT_TRUE(c.events.low_pass);  // off in the ideal preset, switched on here
  EXPECT_EQ(c.events.noise.hot_pixels, 2);
  EXPECT_EQ(c.events.noise.shot_rate_hz, 7.0);
  EXPECT_EQ(c.sampling.max_rate_hz, 500.0);
  EXPECT_EQ(c.sampling.max_flow_px, 0.5);
  EXPECT_EQ(c.ground_truth_hz, 50.0);
  EXPECT_EQ(c.supersample, 2);
  EXPECT_FALSE(c.aps_enabled);
  EXPECT_EQ(c.aps.exposure_s, 0.01);
}

TEST(ResolveSensorTest, ErrorsNameTheValueAndItsPosition) {
  EXPECT_EQ(ErrorOf("sensor:\n  preset: davis999\n").rfind("t.yaml:4:11: sensor.preset: ", 0), 0u)
      << ErrorOf("sensor:\n  preset: davis999\n");
  const std::string unknown = ErrorOf("sensor:\n  emulator: {threshold: 0.3}\n");
  EXPECT_EQ(unknown.rfind("t.yaml:4:25: sensor.emulator.threshold: unknown sensor field", 0), 0u)
      << unknown;
  EXPECT_NE(unknown.find("emulator.threshold_on"), std::string::npos) << unknown;
  EXPECT_EQ(ErrorOf("sensor:\n  emulator: {noise: {hot_pixels: 2.5}}\n"),
            "t.yaml:4:34: sensor.emulator.noise.hot_pixels: expected an integer, got 2.5");
  EXPECT_EQ(ErrorOf("sensor:\n  aps: {enabled: 3}\n"),
            "t.yaml:4:18: sensor.aps.enabled: expected true or false, got 3");
  // A value its group rejects: the message of the group, at the value's position.
  const std::string negative = ErrorOf("sensor:\n  emulator: {threshold_on: -1}\n");
  EXPECT_EQ(negative.rfind("t.yaml:4:28: sensor.emulator.threshold_on: expected > 0", 0), 0u)
      << negative;
  const std::string rates = ErrorOf("sensor:\n  sampling: {min_rate_hz: 100, max_rate_hz: 50}\n");
  EXPECT_EQ(rates.rfind("t.yaml:4:45: sensor.sampling.max_rate_hz: expected a rate >= ", 0), 0u)
      << rates;
  const std::string supersample = ErrorOf("sensor:\n  sampling: {supersample: 9}\n");
  EXPECT_EQ(supersample,
            "t.yaml:4:27: sensor.sampling.supersample: expected an integer 1 to 8, got 9")
      << supersample;
  EXPECT_EQ(ErrorOf("sensor:\n  sampling: {supersample: 1.5}\n"),
            "t.yaml:4:27: sensor.sampling.supersample: expected an integer, got 1.5");
  const std::string exposure = ErrorOf("sensor:\n  aps: {exposure_s: 0.5}\n");
  EXPECT_EQ(exposure.rfind("t.yaml:4:21: sensor.aps.exposure_s: must be > 0 and <= 1 / ", 0), 0u)
      << exposure;
}

// A frame of a given depth everywhere (and object ids), for the motion bound.
Frame DepthFrame(int w, int h, float depth, uint32_t id = 0) {
  Frame f;
  f.width = w;
  f.height = h;
  f.lux.assign(static_cast<std::size_t>(w * h), 1.0f);
  f.depth_m.assign(static_cast<std::size_t>(w * h), depth);
  f.object.assign(static_cast<std::size_t>(w * h), id);
  return f;
}

// Optical frame looking along world +x from the origin: x_opt = -y_world, y_opt = -z_world.
Eigen::Isometry3d LookingAlongX() {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  Eigen::Matrix3d r;
  r.col(0) = Eigen::Vector3d(0, -1, 0);
  r.col(1) = Eigen::Vector3d(0, 0, -1);
  r.col(2) = Eigen::Vector3d(1, 0, 0);
  pose.linear() = r;
  return pose;
}

TEST(MaxImageFlowTest, ForwardMotionTowardsAWallMatchesTheMotionField) {
  const Camera camera{CameraMount{}};
  // A wall at optical depth Z = 10 m: the depth along the ray is Z |ray|, ray = (x/f, y/f, 1).
  Frame frame = DepthFrame(240, 180, 0.0f);
  const double z = 10.0;
  for (int y = 0; y < 180; ++y) {
    for (int x = 0; x < 240; ++x) {
      const double rx = (x + 0.5 - 120.0) / kFocalPx;
      const double ry = (y + 0.5 - 90.0) / kFocalPx;
      frame.depth_m[frame.Index(x, y)] = static_cast<float>(z * std::sqrt(rx * rx + ry * ry + 1));
    }
  }
  CameraMotion motion;
  motion.linear = Eigen::Vector3d(5.0, 0.0, 0.0);  // 5 m/s along the view
  // Expansion from the centre: |flow| = r_px * v / Z, largest at the sampled pixel farthest from
  // the centre: (0.5, 0.5) with stride 2 (x - 120 = -119.5, y - 90 = -89.5).
  const double expected = std::hypot(119.5, 89.5) * 5.0 / z;
  EXPECT_NEAR(MaxImageFlow(camera, LookingAlongX(), motion, frame, {}), expected, 1e-6 * expected);
}

// The camera moves with the whole body: yaw, and the pitch and heave of braking.
TEST(CameraMotionTest, PitchAndHeaveOfTheBodyMoveTheCamera) {
  const Camera camera{CameraMount{}};
  EgoState ego;
  ego.vx_mps = 10.0;
  ego.vz_mps = -0.2;
  ego.angular_velocity_rps = Eigen::Vector3d(0.0, 0.15, 0.05);  // nose down, turning left
  const CameraMotion m = CameraMotionOf(camera, ego);
  EXPECT_EQ(m.angular, ego.angular_velocity_rps);
  // The camera sits at o on the body (identity pose): v = v_body + w x o, by components.
  const Eigen::Vector3d o = camera.WorldPose(ego.pose).translation();
  ASSERT_GT(o.z(), 0.5);  // mounted above the road, so the pitch moves it forward
  EXPECT_NEAR(m.linear.x(), 10.0 + 0.15 * o.z() - 0.05 * o.y(), 1e-12);
  EXPECT_NEAR(m.linear.y(), 0.05 * o.x(), 1e-12);
  EXPECT_NEAR(m.linear.z(), -0.2 - 0.15 * o.x(), 1e-12);
}

TEST(MaxImageFlowTest, YawAtInfinityAndAnActorsOwnMotion) {
  const Camera camera{CameraMount{}};
  const Frame sky = DepthFrame(240, 180, std::numeric_limits<float>::infinity());
  CameraMotion yaw;
  yaw.angular = Eigen::Vector3d(0.0, 0.0, 0.2);  // 0.2 rad/s to the left
  // A rotation about the optical y axis: du = f w (1 + x^2 / f^2), dv = f w x y / f^2; the
  // sampled pixel with the largest flow is a corner, (0.5, 0.5).
  const double x = -119.5 / kFocalPx;
  const double y = -89.5 / kFocalPx;
  const double expected = kFocalPx * 0.2 * std::hypot(1.0 + x * x, x * y);
  EXPECT_NEAR(MaxImageFlow(camera, LookingAlongX(), yaw, sky, {}), expected, 1e-6 * expected);

  // A still camera, an actor at 20 m along every ray walking 1.5 m/s across the view: du =
  // f v / Z, Z = 20 m / |ray| smallest at the sampled corner pixel (0.5, 0.5).
  Frame actor = DepthFrame(240, 180, 20.0f, 1);
  const std::vector<Eigen::Vector3d> v = {Eigen::Vector3d(0.0, 1.5, 0.0)};
  const double corner_ray = std::sqrt(1.0 + x * x + y * y);
  const double expected_actor = kFocalPx * 1.5 * corner_ray / 20.0;
  EXPECT_NEAR(MaxImageFlow(camera, LookingAlongX(), CameraMotion{}, actor, v), expected_actor,
              1e-5 * expected_actor);
  // Its motion counts only on its own pixels.
  actor.object.assign(actor.object.size(), 0u);
  EXPECT_EQ(MaxImageFlow(camera, LookingAlongX(), CameraMotion{}, actor, v), 0.0);
}

// Through a distorting lens a pixel moves on the sensor by the distortion's Jacobian times its
// pinhole motion: for a yawing camera and the sky, the bound matches central differences of where
// Distort puts each sampled pixel's rotated ray, and differs from a pinhole's by more than 5 %.
TEST(MaxImageFlowTest, ThroughADistortingLensTheSensorMotion) {
  for (const std::array<double, 5> k : {std::array<double, 5>{0.3, 0.1, 0.0, 0.0, 0.0},
                                        std::array<double, 5>{-0.25, 0.05, 0.004, -0.003, 0.0}}) {
    CameraMount mount;
    mount.distortion = k;
    const Camera camera{mount};
    const Frame sky = DepthFrame(240, 180, std::numeric_limits<float>::infinity());
    CameraMotion yaw;
    yaw.angular = Eigen::Vector3d(0.0, 0.05, 0.2);
    const Eigen::Isometry3d pose = LookingAlongX();
    const Eigen::Vector3d w = pose.linear().transpose() * yaw.angular;  // Optical frame.
    const double f = camera.focal_px();
    double expected = 0.0;
    for (int y = 0; y < 180; y += 2) {
      for (int x = 0; x < 240; x += 2) {
        const Eigen::Vector2d nd((x + 0.5 - 120.0) / f, (y + 0.5 - 90.0) / f);
        const Eigen::Vector3d q(camera.Undistort(nd).x(), camera.Undistort(nd).y(), 1.0);
        // A direction fixed in the world turns the other way in the camera: dq/dt = -w x q.
        auto on_sensor = [&](double t) {
          const Eigen::Vector3d r = q - t * w.cross(q);
          return Eigen::Vector2d(f * camera.Distort(Eigen::Vector2d(r.x() / r.z(), r.y() / r.z())));
        };
        constexpr double kDt = 1e-5;
        expected = std::max(expected, ((on_sensor(kDt) - on_sensor(-kDt)) / (2.0 * kDt)).norm());
      }
    }
    const double bound = MaxImageFlow(camera, pose, yaw, sky, {});
    EXPECT_NEAR(bound, expected, 1e-5 * expected);
    const double pinhole = MaxImageFlow(Camera{CameraMount{}}, pose, yaw, sky, {});
    EXPECT_GT(std::abs(bound - pinhole), 0.05 * pinhole);
  }
}

class NightCameraTest : public ::testing::Test {
 protected:
  void SetUp() override { context_ = GlContext::Create(GlBackend::kAuto, 240, 180, 0); }
  std::unique_ptr<GlContext> context_;
};

// A road at night with one pedestrian standing in the lane 20 m ahead of the bumper.
Scenario StandingPedestrian(double speed_kph, const std::string& sensor) {
  return FromText("sim: {duration_s: 0.5}\nego: {speed_kph: " + std::to_string(speed_kph) +
                  ", controller: {name: none}}\nactors:\n  - {id: ped, type: pedestrian, x_m: 20, "
                  "y_m: 0, path: {kind: static}}\n" +
                  sensor);
}

// Shows camera the world at time 0 and after each of `steps` physics steps, the last as the run's
// final state when final_state.
void Drive(NightCamera& camera, World& world, int steps, bool final_state = false) {
  camera.Observe(world);
  for (int i = 0; i < steps; ++i) {
    world.Step();
    camera.Observe(world, final_state && i == steps - 1);
  }
}

TEST_F(NightCameraTest, AStillSceneIsSampledAtTheSlowestRateAndGivesNoIdealEvents) {
  const Scenario s = StandingPedestrian(
      0.0, "sensor: {preset: ideal, aps: {enabled: false}, sampling: {ground_truth_hz: 10}}\n");
  const SensorConfig config = ResolveSensor(s);
  NightCamera camera(s, *context_, config, 1);
  World world(s);
  Drive(camera, world, 500, true);
  camera.Finish();
  std::vector<Event> events;
  std::vector<EventLabel> labels;
  camera.TakeEvents(events, labels);
  EXPECT_TRUE(events.empty());
  // Nothing moves: a sample every 1 / min_rate_hz = 20 ms (the ground-truth times, every
  // 100 ms, fall on them), so 26 samples over 0 .. 500 ms, the last at the run's end.
  EXPECT_EQ(camera.counters().samples, 26u);
  EXPECT_NEAR(camera.counters().min_interval_s, 0.02, 1e-9);
  EXPECT_NEAR(camera.counters().max_interval_s, 0.02, 1e-9);
  std::vector<GroundTruthRow> truth;
  camera.TakeGroundTruth(truth);
  ASSERT_EQ(truth.size(), 6u);
  EXPECT_EQ(truth[3].t_us, 300'000);
  // The pedestrian 20 m ahead: 1.8 m tall, 0.5 m wide, centred (y = 0) on the image's columns.
  const ActorTruth& ped = truth[0].actors.at(0);
  ASSERT_TRUE(ped.visible_box && ped.projected_box);
  const double centre = 0.5 * ((*ped.visible_box)[0] + (*ped.visible_box)[2]);
  EXPECT_NEAR(centre, 120.0, 1.0);
  const double distance = 20.0 + 0.5 * s.ego.length_m - s.ego.camera.x_m - 0.3;  // to its front
  EXPECT_NEAR(ped.min_depth_m, distance, 0.4);
  EXPECT_NEAR((*ped.projected_box)[2] - (*ped.projected_box)[0], kFocalPx * 0.5 / distance, 2.0);
  EXPECT_GT(ped.visible_pixels, 50);
}

TEST_F(NightCameraTest, AnIntervalBetweenStepsEndsAtItsDueTime) {
  // Nothing moves, so every interval is 1 / min_rate_hz = 2.5 ms, which falls between two 1 ms
  // physics steps: the sample comes at 2.5 ms, from the world between the steps at 2 and 3 ms,
  // not at either step. Ground truth every 100 ms falls on that grid.
  const Scenario s = StandingPedestrian(
      0.0,
      "sensor: {preset: ideal, aps: {enabled: false}, sampling: {ground_truth_hz: 10, "
      "min_rate_hz: 400}}\n");
  const SensorConfig config = ResolveSensor(s);
  ASSERT_DOUBLE_EQ(s.sim.step_s, 0.001);
  NightCamera camera(s, *context_, config, 1);
  World world(s);
  Drive(camera, world, 500, true);
  EXPECT_EQ(camera.counters().samples, 201u);
  EXPECT_NEAR(camera.counters().min_interval_s, 0.0025, 1e-9);
  EXPECT_NEAR(camera.counters().max_interval_s, 0.0025, 1e-9);
  EXPECT_EQ(camera.counters().samples_over_fraction, 0u);
  std::vector<Event> events;
  std::vector<EventLabel> labels;
  camera.Finish();
  camera.TakeEvents(events, labels);
  EXPECT_TRUE(events.empty());
}

TEST_F(NightCameraTest, TheTimeToAGroundTruthTimeIsCutIntoEqualIntervals) {
  // Nothing moves, ground truth every 10 ms, 100 ms driven; the interval the bounds ask is
  // 1 / min_rate_hz.
  auto run = [&](const std::string& min_rate_hz, std::vector<GroundTruthRow>& truth) {
    const Scenario s = StandingPedestrian(
        0.0,
        "sensor: {preset: ideal, aps: {enabled: false}, sampling: {ground_truth_hz: 100, "
        "min_rate_hz: " +
            min_rate_hz + "}}\n");
    NightCamera camera(s, *context_, ResolveSensor(s), 1);
    World world(s);
    Drive(camera, world, 100, true);
    camera.TakeGroundTruth(truth);
    return camera.counters();
  };
  // 4 ms: each 10 ms is cut into three equal intervals of 3.33 ms (not 4, 4 and a short 2).
  std::vector<GroundTruthRow> truth;
  const NightCameraCounters thirds = run("250", truth);
  EXPECT_EQ(thirds.samples, 31u);  // 0 ms, then 3 per 10 ms up to 100 ms
  EXPECT_NEAR(thirds.min_interval_s, 0.01 / 3.0, 1e-8);
  EXPECT_NEAR(thirds.max_interval_s, 0.01 / 3.0, 1e-8);
  ASSERT_EQ(truth.size(), 11u);
  for (std::size_t i = 0; i < truth.size(); ++i)
    EXPECT_EQ(truth[i].t_us, 10'000 * static_cast<int64_t>(i));

  // 5.1 ms: two intervals of 5 ms (not 5.1 and 4.9).
  truth.clear();
  const NightCameraCounters halves = run("196.07843137254903", truth);
  EXPECT_EQ(halves.samples, 21u);
  EXPECT_NEAR(halves.min_interval_s, 0.005, 1e-8);
  EXPECT_NEAR(halves.max_interval_s, 0.005, 1e-8);
  EXPECT_EQ(truth.size(), 11u);
}

TEST_F(NightCameraTest, AMaximumRateAboveTheStepRateSamplesBetweenSteps) {
  // min_rate_hz = max_rate_hz = 4 kHz on a 1 ms step: four samples a step, 0.25 ms apart.
  const Scenario s = StandingPedestrian(
      0.0,
      "sensor: {preset: ideal, aps: {enabled: false}, sampling: {ground_truth_hz: 10, "
      "min_rate_hz: 4000, max_rate_hz: 4000}}\n");
  NightCamera camera(s, *context_, ResolveSensor(s), 1);
  World world(s);
  Drive(camera, world, 10);
  EXPECT_EQ(camera.counters().samples, 41u);  // 0, 0.25, ..., 10 ms
  EXPECT_NEAR(camera.counters().min_interval_s, 0.00025, 1e-9);
  EXPECT_NEAR(camera.counters().max_interval_s, 0.00025, 1e-9);
}

TEST_F(NightCameraTest, AGroundTruthTimeBetweenStepsGetsASampleAtItsOwnTime) {
  // Ground truth at 300 Hz: every 3.333 ms (3,333,333 ns), between the 1 ms steps. Nothing moves,
  // so the bounds ask for a sample only every 20 ms: each ground-truth time gets one sample, at
  // that time, and no other.
  const Scenario s = StandingPedestrian(
      0.0, "sensor: {preset: ideal, aps: {enabled: false}, sampling: {ground_truth_hz: 300}}\n");
  NightCamera camera(s, *context_, ResolveSensor(s), 1);
  World world(s);
  Drive(camera, world, 99);
  std::vector<GroundTruthRow> truth;
  camera.TakeGroundTruth(truth);
  ASSERT_EQ(truth.size(), 30u);  // k * 3,333,333 ns for k = 0 .. 29 (96.7 ms)
  for (std::size_t k = 0; k < truth.size(); ++k) {
    int64_t due_ns = static_cast<int64_t>(k) * 3'333'333;
    // A time within the 1 us tolerance of a step (every third, a few ns short of it) takes it.
    if (due_ns % 1'000'000 > 999'000) due_ns += 1'000'000 - due_ns % 1'000'000;
    EXPECT_EQ(truth[k].t_us, due_ns / 1000) << "row " << k;
  }
  EXPECT_EQ(camera.counters().samples, 30u);
  EXPECT_NEAR(camera.counters().min_interval_s, 0.0033333, 2e-6);
  EXPECT_NEAR(camera.counters().max_interval_s, 0.0033333, 2e-6);
}

TEST_F(NightCameraTest, GroundTruthBetweenStepsHoldsTheInterpolatedWorld) {
  // At 50 km/h with ground truth every 0.75 ms, the rows between the 1 ms steps (a quarter, half
  // and three quarters of the way) hold the ego where a world stepped every 0.25 ms has it then.
  const std::string sensor =
      "sensor: {aps: {enabled: false}, sampling: {ground_truth_hz: 1333.3333333333}}\n";
  const Scenario s = StandingPedestrian(50.0, sensor);
  NightCamera camera(s, *context_, ResolveSensor(s), 1);
  World world(s);
  Drive(camera, world, 30);
  std::vector<GroundTruthRow> truth;
  camera.TakeGroundTruth(truth);
  ASSERT_EQ(truth.size(), 41u);  // 0, 0.75, ..., 30 ms
  Scenario fine_scenario = s;
  fine_scenario.sim.step_s = 0.00025;
  World fine(fine_scenario);
  std::size_t between = 0;
  for (const GroundTruthRow& row : truth) {
    while (std::llround(fine.time_s() * 1e6) < row.t_us) fine.Step();
    ASSERT_EQ(std::llround(fine.time_s() * 1e6), row.t_us);
    between += row.t_us % 1000 != 0 ? 1 : 0;
    EXPECT_NEAR(row.ego.x_m, fine.ego().x_m, 2e-4) << "t = " << row.t_us << " us";
    EXPECT_NEAR(row.camera_pose.translation().x(),
                camera.camera().WorldPose(fine.ego().pose).translation().x(), 2e-4);
  }
  EXPECT_EQ(between, 30u);
}

TEST_F(NightCameraTest, IntervalsOverTheFractionAreCounted) {
  // At 50 km/h with a hundredth of a threshold (0.0025 log units) allowed per interval and at
  // most 1 kHz, the road's texture changes by more than that in every 1 ms interval: the cap
  // holds the rate and nearly every interval is over the fraction; with half a threshold only
  // some are, and with the default whole threshold none can be (a change of a threshold or more
  // counts as an edge's jump).
  auto run = [&](const std::string& sampling) {
    const Scenario s = StandingPedestrian(
        50.0, "sensor: {aps: {enabled: false}, sampling: {ground_truth_hz: 10" + sampling + "}}\n");
    NightCamera camera(s, *context_, ResolveSensor(s), 1);
    World world(s);
    Drive(camera, world, 100);
    return camera.counters();
  };
  const NightCameraCounters tight = run(", threshold_fraction: 0.01, max_rate_hz: 1000");
  EXPECT_GE(tight.samples, 95u);
  EXPECT_GE(tight.samples_over_fraction, 90u);
  EXPECT_GE(tight.samples_at_max_rate, 90u);
  const NightCameraCounters loose = run(", threshold_fraction: 0.5, max_rate_hz: 1000");
  EXPECT_GT(loose.samples_over_fraction, 0u);
  EXPECT_LT(static_cast<double>(loose.samples_over_fraction),
            0.8 * static_cast<double>(loose.samples));
  EXPECT_LT(loose.samples_over_fraction, tight.samples_over_fraction);
  EXPECT_LT(loose.samples, tight.samples);
  EXPECT_EQ(run("").samples_over_fraction, 0u);
}

TEST_F(NightCameraTest, AMovingCarSamplesFasterAndItsEventsAreReproducible) {
  const Scenario s = StandingPedestrian(
      50.0, "sensor: {aps: {enabled: false}, sampling: {ground_truth_hz: 10}}\n");
  const SensorConfig config = ResolveSensor(s);
  auto run = [&](uint64_t seed, NightCameraCounters* counters) {
    NightCamera camera(s, *context_, config, seed);
    World world(s);
    Drive(camera, world, 200);
    camera.Finish();
    std::vector<Event> events;
    std::vector<EventLabel> labels;
    camera.TakeEvents(events, labels);
    if (counters != nullptr) *counters = camera.counters();
    return events;
  };
  NightCameraCounters c;
  const std::vector<Event> a = run(3, &c);
  EXPECT_FALSE(a.empty());
  // 50 km/h: the road below the camera moves hundreds of pixels per second, so the bounds set
  // intervals far below 1 / min_rate_hz (20 ms), but mostly above 1 / max_rate_hz (2 ms): the
  // filtered signal still settling after a step needs no samples.
  EXPECT_GT(c.samples, 40u);
  // No interval shorter than half of 1 / max_rate_hz (the time to a ground-truth time is cut
  // into equal parts, each more than half the interval the bounds ask).
  EXPECT_GE(c.min_interval_s, 0.5 / config.sampling.max_rate_hz - 1e-9);
  EXPECT_LT(c.max_interval_s, 0.01);
  EXPECT_GT(c.samples_by_flow + c.samples_by_log, c.samples / 2);
  EXPECT_LT(c.samples_at_max_rate, c.samples / 2);
  EXPECT_TRUE(a == run(3, nullptr));
  EXPECT_FALSE(a == run(4, nullptr));
}

}  // namespace
}  // namespace noctua::sim
