// The Bullet world against physics worked out by hand: coasting, braking with latency and ramp,
// steady cornering, the actors' exact kinematics, impact timing and placement, contacts and
// determinism, street-lamp posts, standing poses and the errors' messages. Scenarios are built
// directly (no scenario files).

#include "sim/world.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <numbers>
#include <string>
#include <vector>

#include "core/check.hpp"

namespace noctua::sim {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kStep = 0.001;

Scenario MakeScenario(double ego_speed_kph) {
  Scenario s;
  s.id = "world_test";
  s.file = "world_test.yaml";
  s.sim.step_s = kStep;
  s.ego.speed_mps = ego_speed_kph / 3.6;
  return s;
}

Actor Adult(const std::string& id) {
  Actor a;
  a.id = id;
  a.kind = ActorKind::kPedestrian;
  a.height_m = 1.8;
  a.width_m = 0.5;
  a.depth_m = 0.6;
  return a;
}

Actor Crossing(Side from, double speed_kph, double accel_m, double lateral_m) {
  Actor a = Adult("ped");
  a.path.kind = PathKind::kCrossing;
  a.path.from = from;
  a.path.speed_mps = speed_kph / 3.6;
  a.path.accel_distance_m = accel_m;
  a.path.lateral_start_m = lateral_m;
  return a;
}

Actor ParkedCar(const std::string& id, double x, double y) {
  Actor a;
  a.id = id;
  a.kind = ActorKind::kParkedCar;
  a.height_m = 1.5;
  a.width_m = 1.8;
  a.depth_m = 4.4;
  a.x_m = x;
  a.y_m = y;
  return a;
}

// Front bumper x of the ego (body centre plus half the length along the heading).
double FrontX(const World& world) {
  const EgoState& e = world.ego();
  return e.x_m + 0.5 * world.scenario().ego.length_m * std::cos(e.yaw_rad);
}

TEST(WorldTest, CoastingKeepsSpeedAndLane) {
  const double v0 = 60.0 / 3.6;
  World world(MakeScenario(60.0));
  double max_dy = 0.0;
  double max_dz = 0.0;
  while (world.time_s() < 5.0 - 1e-9) {
    world.Step();
    max_dy = std::max(max_dy, std::abs(world.ego().y_m));
    max_dz = std::max(max_dz, std::abs(world.ego().z_m));
  }
  EXPECT_EQ(world.steps(), 5000);
  EXPECT_NEAR(world.ego().speed_mps, v0, 0.005 * v0);
  EXPECT_LT(max_dy, 0.01);
  // The body neither sinks nor bounces: it starts in its static equilibrium.
  EXPECT_LT(max_dz, 0.005);
  // Distance covered at constant speed: v * t (front started at x = 0).
  EXPECT_NEAR(FrontX(world), v0 * 5.0, 0.005 * v0 * 5.0);
}

// Records the longitudinal acceleration of every step until the ego stops.
struct BrakeRun {
  std::vector<double> t_s;
  std::vector<double> accel;
  std::vector<double> pitch_rad;       ///< Nose down positive, from the body pose.
  std::vector<double> pitch_rate_rps;  ///< angular_velocity_rps.y(): nose down positive.
  double max_brake_demand = 0.0;
  double stop_distance_m = 0.0;
  double stop_time_s = 0.0;
};

BrakeRun RunBrake(double speed_kph, double brake_mps2, double duration_s) {
  Scenario s = MakeScenario(speed_kph);
  s.ego.actuation.latency_s = 0.1;
  s.ego.actuation.brake_ramp_mps3 = 30.0;
  s.ego.actuation.max_decel_mps2 = 9.5;
  World world(s);
  world.Apply(Command{0, 0.0, 0.0, brake_mps2});
  BrakeRun run;
  while (world.time_s() < duration_s - 1e-9) {
    world.Step();
    run.t_s.push_back(world.time_s());
    run.accel.push_back(world.ego().accel_mps2);
    run.pitch_rad.push_back(-std::asin(world.ego().pose.linear()(2, 0)));
    run.pitch_rate_rps.push_back(world.ego().angular_velocity_rps.y());
    run.max_brake_demand = std::max(run.max_brake_demand, world.ego().brake_mps2);
    if (world.ego().speed_mps < 0.01) break;
  }
  run.stop_distance_m = FrontX(world);
  run.stop_time_s = world.time_s();
  return run;
}

TEST(WorldTest, EmergencyBrakeFollowsLatencyRampAndLimit) {
  const double v0 = 50.0 / 3.6;
  const BrakeRun run = RunBrake(50.0, 20.0, 6.0);
  double peak = 0.0;
  for (std::size_t i = 0; i < run.t_s.size(); ++i) {
    if (run.t_s[i] <= 0.1 + 1e-9) {
      EXPECT_NEAR(run.accel[i], 0.0, 1e-6) << "decelerating at t = " << run.t_s[i];
    }
    peak = std::max(peak, -run.accel[i]);
  }
  EXPECT_GE(peak, 9.0);
  EXPECT_LE(peak, 10.0);
  EXPECT_DOUBLE_EQ(run.max_brake_demand, 9.5);  // 20 m/s^2 requested, clamped to the limit.
  // By hand: coast through the latency, a linear ramp (jerk j) up to a, then constant a.
  const double latency = 0.1;
  const double j = 30.0;
  const double a = 9.5;
  const double t_ramp = a / j;
  const double v1 = v0 - 0.5 * j * t_ramp * t_ramp;
  const double expected =
      v0 * latency + (v0 * t_ramp - j * t_ramp * t_ramp * t_ramp / 6.0) + v1 * v1 / (2.0 * a);
  EXPECT_NEAR(run.stop_distance_m, expected, 0.03 * expected);
  EXPECT_NEAR(run.stop_time_s, latency + t_ramp + v1 / a, 0.05);
}

// The ego's state carries the body's whole angular velocity: braking dips the nose, and the
// pitch rate reported integrates to the pitch of the body's pose.
TEST(WorldTest, BrakingPitchesTheBodyAndReportsItsRate) {
  const BrakeRun run = RunBrake(50.0, 9.5, 1.0);
  ASSERT_GT(run.t_s.size(), 100u);
  const auto peak = std::max_element(run.pitch_rad.begin(), run.pitch_rad.end());
  EXPECT_GT(*peak, 0.002) << "a 9.5 m/s^2 stop dips the nose";
  const std::size_t k = static_cast<std::size_t>(peak - run.pitch_rad.begin());
  double integral = run.pitch_rad.front();
  for (std::size_t i = 1; i <= k; ++i) {
    integral +=
        0.5 * (run.pitch_rate_rps[i] + run.pitch_rate_rps[i - 1]) * (run.t_s[i] - run.t_s[i - 1]);
  }
  EXPECT_NEAR(integral, *peak, 0.1 * *peak);
  EXPECT_GT(*std::max_element(run.pitch_rate_rps.begin(), run.pitch_rate_rps.end()), 0.01);
}

TEST(WorldTest, PartialBrakeHoldsTheDemand) {
  const BrakeRun run = RunBrake(50.0, 4.0, 3.0);
  // The ramp ends at 0.1 + 4 / 30 s; average over the second after it settles.
  double sum = 0.0;
  int n = 0;
  for (std::size_t i = 0; i < run.t_s.size(); ++i) {
    if (run.t_s[i] > 0.5 && run.t_s[i] <= 1.5) {
      sum += -run.accel[i];
      ++n;
      EXPECT_NEAR(-run.accel[i], 4.0, 0.2) << "at t = " << run.t_s[i];
    }
  }
  ASSERT_GT(n, 900);
  EXPECT_NEAR(sum / n, 4.0, 0.05 * 4.0);
}

TEST(WorldTest, SteadyCorneringMatchesTheBicycleModel) {
  Scenario s = MakeScenario(36.0);  // 10 m/s.
  World world(s);
  const double delta = 0.05;
  world.Apply(Command{0, delta, 0.0, 0.0});
  double steer_mid = -1.0;
  while (world.time_s() < 4.0 - 1e-9) {
    world.Step();
    if (world.steps() == 150) steer_mid = world.ego().steer_rad;
  }
  // Latency 0.1 s, then 0.5 rad/s: 50 steps after the command is due the wheel is at 0.025 rad.
  EXPECT_NEAR(steer_mid, 0.025, 1e-9);
  EXPECT_DOUBLE_EQ(world.ego().steer_rad, delta);
  const double v = world.ego().speed_mps;
  EXPECT_GT(v, 9.5);
  const double expected = v * std::tan(delta) / s.ego.wheelbase_m;
  EXPECT_NEAR(world.ego().yaw_rate_rps(), expected, 0.1 * expected);
  EXPECT_GT(world.ego().y_m, 1.0);  // Positive steer turns left.
}

TEST(WorldTest, ThrottleAcceleratesAndIsIgnoredWhileBraking) {
  Scenario s = MakeScenario(0.0);
  s.ego.actuation.latency_s = 0.0;
  s.ego.actuation.max_accel_mps2 = 3.0;
  {
    World world(s);
    world.Apply(Command{0, 0.0, 1.0, 0.0});
    while (world.time_s() < 2.0 - 1e-9) world.Step();
    // Full throttle: mass * 3 m/s^2 of drive force, so v = 3 t.
    EXPECT_NEAR(world.ego().speed_mps, 6.0, 0.05 * 6.0);
    EXPECT_DOUBLE_EQ(world.ego().throttle, 1.0);
  }
  {
    s.ego.speed_mps = 10.0;
    World world(s);
    world.Apply(Command{0, 0.0, 1.0, 2.0});
    while (world.time_s() < 1.0 - 1e-9) world.Step();
    EXPECT_DOUBLE_EQ(world.ego().throttle, 0.0);
    // Ramp to 2 m/s^2 in 1/15 s, then 2 m/s^2: v = 10 - 2 (1 - 1/30).
    EXPECT_NEAR(world.ego().speed_mps, 10.0 - 2.0 * (1.0 - 1.0 / 30.0), 0.02);
  }
}

TEST(WorldTest, LatestDueCommandWins) {
  Scenario s = MakeScenario(36.0);
  s.ego.actuation.latency_s = 0.05;
  World world(s);
  world.Apply(Command{20'000, 0.0, 0.0, 3.0});  // Due at 0.07 s.
  world.Apply(Command{0, 0.0, 0.0, 1.0});       // Due at 0.05 s.
  while (world.time_s() < 0.06 - 1e-9) world.Step();
  EXPECT_GT(world.ego().brake_mps2, 0.0);
  EXPECT_LE(world.ego().brake_mps2, 1.0);
  while (world.time_s() < 0.5 - 1e-9) world.Step();
  EXPECT_DOUBLE_EQ(world.ego().brake_mps2, 3.0);
  EXPECT_THROW(world.Apply(Command{0, 0.0, 0.0, -1.0}), Error);
  EXPECT_THROW(world.Apply(Command{0, 0.0, 1.5, 0.0}), Error);
  EXPECT_THROW(world.Apply(Command{0, std::nan(""), 0.0, 0.0}), Error);
}

TEST(ActorMotionTest, CrossingFollowsTheFormulas) {
  Actor a = Crossing(Side::kNearside, 5.0, 1.0, 4.0);
  a.x_m = 30.0;
  a.start.kind = Start::Kind::kAtTime;
  a.start.time_s = 1.0;
  a.path.stop_after_m = 6.0;
  const ActorMotion m(a, Ego{});
  const double v = 5.0 / 3.6;
  const double acc = v * v / 2.0;  // Reaches v over 1 m.
  const double t_acc = 2.0 / v;
  EXPECT_DOUBLE_EQ(m.start_time_s(), 1.0);
  const ActorState rest = m.At(0.5);
  EXPECT_DOUBLE_EQ(rest.x_m, 30.0);
  EXPECT_DOUBLE_EQ(rest.y_m, -4.0);
  EXPECT_NEAR(rest.yaw_rad, kPi / 2.0, 1e-12);
  EXPECT_FALSE(rest.moving);
  EXPECT_EQ(rest.vy_mps, 0.0);
  // Accelerating.
  const double ta = 0.7;
  ASSERT_LT(ta, t_acc);
  const ActorState s1 = m.At(1.0 + ta);
  EXPECT_NEAR(s1.x_m, 30.0, 1e-9);
  EXPECT_NEAR(s1.y_m, -4.0 + 0.5 * acc * ta * ta, 1e-9);
  EXPECT_NEAR(s1.vy_mps, acc * ta, 1e-9);
  EXPECT_NEAR(s1.vx_mps, 0.0, 1e-12);
  EXPECT_TRUE(s1.moving);
  // Constant speed.
  const double tc = t_acc + 2.0;
  const ActorState s2 = m.At(1.0 + tc);
  EXPECT_NEAR(s2.y_m, -3.0 + v * 2.0, 1e-9);
  EXPECT_NEAR(s2.vy_mps, v, 1e-9);
  // Stopped after 6 m, at y = 2 m, from t = 1 + t_acc + 5 / v on.
  const double t_stop = 1.0 + t_acc + 5.0 / v;
  const ActorState s3 = m.At(t_stop + 3.0);
  EXPECT_NEAR(s3.y_m, 2.0, 1e-9);
  EXPECT_FALSE(s3.moving);
  EXPECT_EQ(s3.vy_mps, 0.0);
  EXPECT_TRUE(m.At(t_stop - 1e-3).moving);
  // Gait: 2 pi per stride of 0.8 * 1.8 m walked.
  EXPECT_NEAR(s2.gait_phase_rad, 2.0 * kPi * (1.0 + 2.0 * v) / (0.8 * 1.8), 1e-9);
  EXPECT_NEAR(s3.gait_phase_rad, 2.0 * kPi * 6.0 / (0.8 * 1.8), 1e-9);
  EXPECT_GT(s2.gait_phase_rad, s1.gait_phase_rad);
}

TEST(ActorMotionTest, FarsideAlongAndWaypoints) {
  Actor far = Crossing(Side::kFarside, 8.0, 1.5, 6.0);
  far.x_m = 12.0;
  const ActorMotion mf(far, Ego{});
  const double vf = 8.0 / 3.6;
  const double t_acc = 3.0 / vf;
  const ActorState sf = mf.At(t_acc + 1.0);
  EXPECT_NEAR(sf.y_m, 6.0 - 1.5 - vf, 1e-9);
  EXPECT_NEAR(sf.vy_mps, -vf, 1e-9);
  EXPECT_NEAR(sf.yaw_rad, -kPi / 2.0, 1e-12);

  Actor along = Adult("along");
  along.path.kind = PathKind::kAlong;
  along.path.direction = AlongDirection::kToward;
  along.path.speed_mps = 1.0;
  along.path.accel_distance_m = 0.0;
  along.x_m = 50.0;
  along.y_m = 0.3;
  const ActorState sa = ActorMotion(along, Ego{}).At(4.0);
  EXPECT_NEAR(sa.x_m, 46.0, 1e-9);
  EXPECT_NEAR(sa.y_m, 0.3, 1e-12);
  EXPECT_NEAR(sa.vx_mps, -1.0, 1e-12);
  EXPECT_NEAR(std::abs(sa.yaw_rad), kPi, 1e-12);

  Actor wp = Adult("wp");
  wp.path.kind = PathKind::kWaypoints;
  wp.path.accel_distance_m = 0.0;
  wp.x_m = 0.0;
  wp.y_m = 0.0;
  wp.path.waypoints = {{3.0, 4.0, 1.0}, {3.0, 10.0, 2.0}};
  const ActorMotion mw(wp, Ego{});
  const ActorState w1 = mw.At(2.5);  // 2.5 m along (0.6, 0.8).
  EXPECT_NEAR(w1.x_m, 1.5, 1e-9);
  EXPECT_NEAR(w1.y_m, 2.0, 1e-9);
  const ActorState w2 = mw.At(6.0);  // 5 s on the first, then 1 s at 2 m/s up +y.
  EXPECT_NEAR(w2.x_m, 3.0, 1e-9);
  EXPECT_NEAR(w2.y_m, 6.0, 1e-9);
  EXPECT_NEAR(w2.vy_mps, 2.0, 1e-9);
  const ActorState w3 = mw.At(100.0);
  EXPECT_NEAR(w3.y_m, 10.0, 1e-9);
  EXPECT_FALSE(w3.moving);
}

TEST(ActorMotionTest, ImpactStartPlacesAndTimesTheCrossing) {
  Ego ego;
  ego.speed_mps = 40.0 / 3.6;
  ego.start_x_m = 2.0;
  Actor a = Crossing(Side::kNearside, 5.0, 1.0, 4.0);
  a.start.kind = Start::Kind::kImpact;
  a.start.impact_time_s = 4.0;
  a.start.impact_at_vehicle_width_pct = 25.0;
  const ActorMotion m(a, ego);
  const double v = 5.0 / 3.6;
  const double y_target = -ego.width_m / 2.0 + 0.25 * ego.width_m;
  const double walk = 2.0 / v + (y_target + 4.0 - 1.0) / v;
  EXPECT_NEAR(m.start_time_s(), 4.0 - walk, 1e-9);
  const ActorState at = m.At(4.0);
  EXPECT_NEAR(at.x_m, 2.0 + ego.speed_mps * 4.0 + 0.25, 1e-9);
  EXPECT_NEAR(at.y_m, y_target, 1e-9);
}

// The message of the Error that f throws ("" when it does not throw).
template <typename F>
std::string ErrorOf(F f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(ActorMotionTest, ImpactTooEarlyForTheWalkThrows) {
  Actor a = Crossing(Side::kNearside, 5.0, 1.0, 4.0);
  a.start.kind = Start::Kind::kImpact;
  a.start.impact_time_s = 1.0;
  Ego ego;
  ego.speed_mps = 10.0;
  // To the centreline (50 %): 4 m, 1 m accelerating in 2 / v = 1.44 s, then 3 m at v = 1.389 m/s
  // in 2.16 s: 3.6 s.
  const std::string walk =
      "start.impact_time_s: 1 s is too early for the walk: reaching the impact point 4 m from the "
      "start takes 3.6 s (expected impact_time_s >= 3.6)";
  a.mark = {"cpna.yaml", 21, 5, "actors[0]"};
  EXPECT_EQ(ErrorOf([&] { const ActorMotion m(a, ego); }), "cpna.yaml:21:5: actors[0]." + walk);
  Scenario s = MakeScenario(36.0);
  s.actors.push_back(a);
  EXPECT_EQ(ErrorOf([&] { World world(s); }), "cpna.yaml:21:5: actors[0]." + walk);
  // Without a mark: the World names the scenario's file and the entry, ActorMotion the actor.
  s.actors[0].mark = {};
  EXPECT_EQ(ErrorOf([&] { World world(s); }), "world_test.yaml: actors[0]." + walk);
  a.mark = {};
  EXPECT_EQ(ErrorOf([&] { const ActorMotion m(a, ego); }), "actor 'ped': " + walk);
}

TEST(ActorMotionTest, BadPathsThrowWithTheField) {
  Ego ego;
  ego.speed_mps = 10.0;
  Actor along = Adult("along");
  along.mark = {"cpna.yaml", 30, 5, "actors[2]"};
  along.path.kind = PathKind::kAlong;
  along.path.speed_mps = 0.0;
  EXPECT_EQ(ErrorOf([&] { const ActorMotion m(along, ego); }),
            "cpna.yaml:30:5: actors[2].path.speed_kph: expected a positive speed for an along "
            "path, got 0");
  // An impact start needs a moving path, as the loader requires.
  Actor standing = Adult("standing");
  standing.mark = {"cpna.yaml", 40, 5, "actors[3]"};
  standing.start.kind = Start::Kind::kImpact;
  EXPECT_EQ(ErrorOf([&] { const ActorMotion m(standing, ego); }),
            "cpna.yaml:40:5: actors[3].start: an impact-timed start needs a moving path "
            "(path.kind is static)");
  // Placed at its x_m (no impact time): only a crossing.
  along.path.speed_mps = 1.0;
  along.start.kind = Start::Kind::kImpact;
  along.start.impact_time_s = 0.0;
  EXPECT_EQ(ErrorOf([&] { const ActorMotion m(along, ego); }),
            "cpna.yaml:30:5: actors[2].start.impact_time_s: expected an impact time for an along "
            "path (only a crossing actor can be placed at its x_m)");
}

TEST(WorldTest, EgoAndCommandErrorsNameTheirSection) {
  Scenario s = MakeScenario(36.0);
  s.ego.mark = {"cpna.yaml", 12, 3, "ego"};
  s.ego.wheelbase_m = 5.0;
  EXPECT_EQ(ErrorOf([&] { World world(s); }),
            "cpna.yaml:12:3: ego.wheelbase_m: expected less than ego.length_m (4.358 m), got 5");
  s.ego.wheelbase_m = 2.7;
  s.ego.actuation.brake_ramp_mps3 = 0.0;
  EXPECT_EQ(ErrorOf([&] { World world(s); }),
            "cpna.yaml:12:3: ego.actuation.brake_ramp_mps3: expected a positive number, got 0");
  s.ego.actuation.brake_ramp_mps3 = 30.0;
  s.ego.mark = {};
  s.ego.width_m = -1.0;
  EXPECT_EQ(ErrorOf([&] { World world(s); }),
            "world_test.yaml: ego.width_m: expected a positive number, got -1");
  s.ego.width_m = 1.815;
  s.ego.controller.mark = {"cpna.yaml", 17, 3, "ego.controller"};
  World world(s);
  EXPECT_EQ(ErrorOf([&] {
              world.Apply(Command{0, 0.0, 0.0, -1.0});
            }),
            "cpna.yaml:17:3: ego.controller: Command.brake_mps2: expected a deceleration >= 0, "
            "got -1");
}

TEST(ActorMotionTest, CrossingStartsFromTheEgosCentreline) {
  Ego ego;
  ego.speed_mps = 30.0 / 3.6;
  ego.start_y_m = 0.5;
  Actor a = Crossing(Side::kNearside, 5.0, 1.0, 4.0);
  a.x_m = 20.0;
  // A timed start: it waits 4 m to the right of the ego's centreline, y = 0.5 - 4.
  EXPECT_DOUBLE_EQ(ActorMotion(a, ego).At(0.0).y_m, -3.5);
  Actor far = Crossing(Side::kFarside, 5.0, 1.0, 6.0);
  EXPECT_DOUBLE_EQ(ActorMotion(far, ego).At(0.0).y_m, 6.5);
  // An impact start at 75 %: the target is y = 0.5 - w / 2 + 0.75 w, 4 + w / 4 m from the start;
  // the walk takes 2 / v for the first metre and the rest at v.
  a.start.kind = Start::Kind::kImpact;
  a.start.impact_time_s = 4.0;
  a.start.impact_at_vehicle_width_pct = 75.0;
  const ActorMotion m(a, ego);
  const double v = 5.0 / 3.6;
  const double y_target = 0.5 + 0.25 * ego.width_m;
  EXPECT_NEAR(m.start_time_s(), 4.0 - (2.0 / v + (4.0 + 0.25 * ego.width_m - 1.0) / v), 1e-9);
  EXPECT_NEAR(m.At(4.0).y_m, y_target, 1e-9);
}

// Runs until the first contact (or impact time + 0.5 s).
std::optional<Contact> RunToContact(const Scenario& s, double until_s) {
  World world(s);
  while (world.time_s() < until_s - 1e-9) {
    world.Step();
    if (!world.contacts().empty()) return world.contacts().front();
  }
  return std::nullopt;
}

TEST(WorldTest, ImpactTimingAndPointForCrossings) {
  const double tol_pct = 5.0 / 181.5 * 100.0;
  struct Case {
    Side from;
    double speed_kph, accel_m, lateral_m;
  };
  for (const Case c : {Case{Side::kNearside, 5.0, 1.0, 4.0}, Case{Side::kFarside, 8.0, 1.5, 6.0}}) {
    for (const double pct : {25.0, 50.0, 75.0}) {
      for (const double ego_kph : {10.0, 30.0, 60.0}) {
        Scenario s = MakeScenario(ego_kph);
        Actor a = Crossing(c.from, c.speed_kph, c.accel_m, c.lateral_m);
        a.start.kind = Start::Kind::kImpact;
        a.start.impact_time_s = 4.0;
        a.start.impact_at_vehicle_width_pct = pct;
        s.actors.push_back(a);
        const std::optional<Contact> contact = RunToContact(s, 4.5);
        const std::string what = std::string(c.from == Side::kNearside ? "nearside" : "farside") +
                                 " pct " + std::to_string(pct) + " ego " + std::to_string(ego_kph) +
                                 " km/h";
        ASSERT_TRUE(contact.has_value()) << what;
        EXPECT_EQ(contact->actor, 0u);
        EXPECT_NEAR(contact->impact_pct, pct, tol_pct) << what;
        EXPECT_NEAR(contact->t_s, 4.0, 2.0 * kStep) << what;
        EXPECT_NEAR(contact->ego_speed_mps, ego_kph / 3.6, 1e-3) << what;
        const double v = c.speed_kph / 3.6 * (c.from == Side::kNearside ? 1.0 : -1.0);
        EXPECT_NEAR(contact->actor_vy_mps, v, 1e-9) << what;
      }
    }
  }
}

TEST(WorldTest, ImpactPointHoldsForAnOffsetEgo) {
  // The ego drives 0.5 m left of y = 0; the crossings are placed from its own centreline.
  for (const Side from : {Side::kNearside, Side::kFarside}) {
    for (const double pct : {25.0, 75.0}) {
      Scenario s = MakeScenario(30.0);
      s.ego.start_y_m = 0.5;
      Actor a = Crossing(from, 5.0, 1.0, 4.0);
      a.start.kind = Start::Kind::kImpact;
      a.start.impact_time_s = 4.0;
      a.start.impact_at_vehicle_width_pct = pct;
      s.actors.push_back(a);
      const std::optional<Contact> contact = RunToContact(s, 4.5);
      ASSERT_TRUE(contact.has_value()) << pct;
      EXPECT_NEAR(contact->impact_pct, pct, 5.0 / 181.5 * 100.0) << pct;
      EXPECT_NEAR(contact->t_s, 4.0, 2.0 * kStep) << pct;
      EXPECT_NEAR(contact->ego_y_m, 0.5, 1e-3);
    }
  }
}

TEST(StreetLampPostsTest, RowsAlongTheRoad) {
  Scenario s = MakeScenario(0.0);
  EXPECT_TRUE(StreetLampPosts(s).empty());  // No street_lamps section.
  StreetLamps& lamps = s.environment.street_lamps;
  lamps.present = true;
  lamps.side = Side::kNearside;
  lamps.first_x_m = 10.0;
  lamps.spacing_m = 25.0;
  lamps.setback_m = 0.5;
  lamps.height_m = 6.0;
  s.environment.road.parking_width_m = 2.0;
  // 10, 35, ..., 335 on a road ending at 400 - 50 = 350 m: 14 posts, 1.75 + 2 + 0.5 m right.
  std::vector<LampPost> posts = StreetLampPosts(s);
  ASSERT_EQ(posts.size(), 14u);
  for (std::size_t k = 0; k < posts.size(); ++k) {
    EXPECT_DOUBLE_EQ(posts[k].x_m, 10.0 + 25.0 * static_cast<double>(k));
    EXPECT_DOUBLE_EQ(posts[k].y_m, -4.25);
    EXPECT_DOUBLE_EQ(posts[k].height_m, 6.0);
    EXPECT_DOUBLE_EQ(posts[k].diameter_m, 0.15);
  }
  // Farside: the kerb at 2 * 3.5 - 1.75 m, the posts 0.5 m behind it.
  lamps.side = Side::kFarside;
  posts = StreetLampPosts(s);
  ASSERT_EQ(posts.size(), 14u);
  EXPECT_DOUBLE_EQ(posts[0].y_m, 5.75);
  // Both: the nearside row, then the farside row.
  lamps.side = Side::kBoth;
  posts = StreetLampPosts(s);
  ASSERT_EQ(posts.size(), 28u);
  EXPECT_DOUBLE_EQ(posts[13].y_m, -4.25);
  EXPECT_DOUBLE_EQ(posts[14].y_m, 5.75);
  EXPECT_DOUBLE_EQ(posts[14].x_m, 10.0);
  // Only those on the road [-50, 50] m: from -60 every 20 m, the first (-60) is off it.
  lamps.side = Side::kNearside;
  s.environment.road.length_m = 100.0;
  lamps.first_x_m = -60.0;
  lamps.spacing_m = 20.0;
  posts = StreetLampPosts(s);
  ASSERT_EQ(posts.size(), 5u);
  EXPECT_DOUBLE_EQ(posts.front().x_m, -40.0);
  EXPECT_DOUBLE_EQ(posts.back().x_m, 40.0);
  // Both ends belong to the road.
  lamps.first_x_m = -50.0;
  lamps.spacing_m = 25.0;
  posts = StreetLampPosts(s);
  ASSERT_EQ(posts.size(), 5u);
  EXPECT_DOUBLE_EQ(posts.back().x_m, 50.0);
  lamps.spacing_m = 0.0;
  EXPECT_EQ(ErrorOf([&] { StreetLampPosts(s); }),
            "world_test.yaml: environment.street_lamps.spacing_m: expected a positive distance, "
            "got 0");
}

TEST(WorldTest, EgoHitsAStreetLampPost) {
  Scenario s = MakeScenario(20.0);
  StreetLamps& lamps = s.environment.street_lamps;
  lamps.present = true;
  lamps.side = Side::kBoth;
  lamps.first_x_m = -40.0;  // Posts at -40, -15, 10, 35, ...: 16 a row.
  lamps.spacing_m = 25.0;
  lamps.setback_m = 0.5;
  ASSERT_EQ(StreetLampPosts(s).size(), 32u);
  {
    // In its lane the ego passes every post.
    Scenario lane = s;
    lane.ego.speed_mps = 60.0 / 3.6;
    World world(lane);
    while (world.time_s() < 3.0 - 1e-9) world.Step();
    EXPECT_TRUE(world.contacts().empty());
  }
  // On the farside pavement, the post at x = 10 m (row 2, index 16 + 2) 25 % from its right
  // edge: the ego's centre is w / 4 to the left of the post.
  const double post_y = 5.75;
  s.ego.start_y_m = post_y + 0.25 * s.ego.width_m;
  World world(s);
  double max_front = 0.0;
  while (world.time_s() < 3.0 - 1e-9) {
    world.Step();
    max_front = std::max(max_front, FrontX(world));
  }
  ASSERT_EQ(world.contacts().size(), 1u);
  const Contact& c = world.contacts().front();
  EXPECT_EQ(c.street_lamp, 18);
  EXPECT_EQ(c.actor, 0u);
  EXPECT_EQ(c.actor_vx_mps, 0.0);
  EXPECT_EQ(c.actor_vy_mps, 0.0);
  // The front reaches the post's face, 10 - 0.075 m, at 9.925 m / (20 / 3.6 m/s) = 1.7865 s.
  const double v = 20.0 / 3.6;
  EXPECT_NEAR(c.t_s, 9.925 / v, 2.0 * kStep);
  EXPECT_NEAR(c.ego_speed_mps, v, 1e-3);
  EXPECT_NEAR(c.impact_pct, 25.0, 0.5);
  // A static body: the ego stops at it (and rebounds), never more than a step's travel into it.
  EXPECT_LT(world.ego().speed_mps, 0.0);
  EXPECT_LT(max_front, 9.925 + 2.0 * v * kStep);
}

TEST(WorldTest, StandingPedestrianStandsStraight) {
  Scenario s = MakeScenario(0.0);
  Actor waiting = Crossing(Side::kNearside, 5.0, 1.0, 4.0);
  waiting.x_m = 20.0;
  waiting.start.time_s = 5.0;  // Still waiting at its start.
  s.actors.push_back(waiting);
  Actor stopped = Adult("stopped");
  stopped.path.kind = PathKind::kAlong;
  stopped.path.speed_mps = 1.44;
  stopped.path.accel_distance_m = 0.0;
  stopped.path.stop_after_m = 1.0;  // Stops at t = 0.69 s, 1 / 1.44 of a stride into its gait.
  stopped.x_m = 30.0;
  s.actors.push_back(stopped);
  World world(s);
  while (world.time_s() < 1.0 - 1e-9) world.Step();
  const double h = 1.8;
  const double hip_z = 0.52 * h;
  for (std::size_t i = 0; i < 2; ++i) {
    const ActorState& st = world.actors()[i];
    ASSERT_FALSE(st.moving) << i;
    const Eigen::Matrix3d facing =
        Eigen::AngleAxisd(st.yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    for (const BodyPart& p : world.Parts(i)) {
      // Every part upright, in the pedestrian's own orientation, centred on its x-z plane.
      EXPECT_TRUE(p.pose.linear().isApprox(facing, 1e-12)) << i << " " << p.name;
      const Eigen::Vector3d local =
          facing.transpose() * (p.pose.translation() - Eigen::Vector3d(st.x_m, st.y_m, 0.0));
      EXPECT_NEAR(local.x(), 0.0, 1e-12) << i << " " << p.name;
      // The legs hang straight: thigh (0.24 h) centred 0.12 h below the hip, shin (0.28 h)
      // 0.24 h + 0.14 h below it.
      if (p.name == "left_thigh" || p.name == "right_thigh") {
        EXPECT_NEAR(local.z(), hip_z - 0.12 * h, 1e-12) << i << " " << p.name;
      }
      if (p.name == "left_shin" || p.name == "right_shin") {
        EXPECT_NEAR(local.z(), hip_z - 0.38 * h, 1e-12) << i << " " << p.name;
      }
    }
  }
  EXPECT_NEAR(world.actors()[1].x_m, 31.0, 1e-9);
  EXPECT_GT(world.actors()[1].gait_phase_rad, 0.0);  // It walked; its pose still stands.
}

TEST(WorldTest, ImpactWithPedestrianWalkingAway) {
  Scenario s = MakeScenario(30.0);
  Actor a = Adult("ped");
  a.path.kind = PathKind::kAlong;
  a.path.direction = AlongDirection::kAway;
  a.path.speed_mps = 5.0 / 3.6;
  a.path.accel_distance_m = 1.0;
  a.start.kind = Start::Kind::kImpact;
  a.start.impact_time_s = 4.0;
  a.start.impact_at_vehicle_width_pct = 50.0;
  s.actors.push_back(a);
  const std::optional<Contact> contact = RunToContact(s, 4.5);
  ASSERT_TRUE(contact.has_value());
  EXPECT_NEAR(contact->impact_pct, 50.0, 5.0 / 181.5 * 100.0);
  EXPECT_NEAR(contact->t_s, 4.0, 2.0 * kStep);
  EXPECT_NEAR(contact->actor_vx_mps, 5.0 / 3.6, 1e-9);
}

TEST(WorldTest, KinematicPedestrianIsNotPushed) {
  Scenario s = MakeScenario(40.0);
  Actor a = Crossing(Side::kNearside, 5.0, 1.0, 4.0);
  a.start.kind = Start::Kind::kImpact;
  a.start.impact_time_s = 4.0;
  s.actors.push_back(a);
  const ActorMotion motion(a, s.ego);
  World world(s);
  while (world.contacts().empty() && world.time_s() < 4.5) world.Step();
  ASSERT_EQ(world.contacts().size(), 1u);
  const double v_contact = world.ego().speed_mps;
  for (int i = 0; i < 100; ++i) {
    world.Step();
    const ActorState expected = motion.At(world.time_s());
    const ActorState& got = world.actors()[0];
    ASSERT_NEAR(got.x_m, expected.x_m, 1e-9) << "step " << world.steps();
    ASSERT_NEAR(got.y_m, expected.y_m, 1e-9) << "step " << world.steps();
    ASSERT_NEAR(got.yaw_rad, expected.yaw_rad, 1e-9);
  }
  // No contact response: the car drives through at unchanged speed.
  EXPECT_NEAR(world.ego().speed_mps, v_contact, 1e-6);
  EXPECT_NEAR(world.ego().y_m, 0.0, 1e-3);
  EXPECT_EQ(world.contacts().size(), 1u);  // One contact per actor.
}

TEST(WorldTest, ParkedCarStopsTheEgo) {
  Scenario s = MakeScenario(20.0);
  Actor bystander = Crossing(Side::kFarside, 5.0, 1.0, 4.0);
  bystander.x_m = 100.0;
  bystander.start.time_s = 50.0;  // Far away, never moves during the test.
  s.actors.push_back(bystander);
  s.actors.push_back(ParkedCar("car", 12.2, 0.0));  // Rear at 10 m.
  World world(s);
  double max_front = 0.0;
  while (world.time_s() < 4.0 - 1e-9) {
    world.Step();
    max_front = std::max(max_front, FrontX(world));
  }
  ASSERT_EQ(world.contacts().size(), 1u);
  const Contact& c = world.contacts().front();
  EXPECT_EQ(c.actor, 1u);
  // Reached at 10 m / (20 / 3.6) m/s = 1.8 s.
  EXPECT_NEAR(c.t_s, 1.8, 0.01);
  EXPECT_NEAR(c.ego_speed_mps, 20.0 / 3.6, 1e-3);
  EXPECT_NEAR(c.impact_pct, 50.0, 1.0);
  // Static body with contact response: the ego is stopped at its rear (and rebounds), never
  // passing into it by more than a step's travel.
  EXPECT_LT(world.ego().speed_mps, 0.0);
  EXPECT_LT(max_front, 10.0 + 2.0 * 20.0 / 3.6 * kStep);
}

TEST(WorldTest, DeterministicBitIdentical) {
  Scenario s = MakeScenario(50.0);
  Actor a = Crossing(Side::kNearside, 5.0, 1.0, 4.0);
  a.start.kind = Start::Kind::kImpact;
  a.path.lateral_start_m = 2.0;
  a.start.impact_time_s = 2.5;
  s.actors.push_back(a);
  s.actors.push_back(ParkedCar("car", 25.0, -2.8));
  World w1(s);
  World w2(s);
  auto drive = [](World& w, int step) {
    if (step == 300) w.Apply(Command{300'000, 0.01, 0.0, 0.0});
    if (step == 600) w.Apply(Command{600'000, -0.01, 0.0, 0.0});
    if (step == 2000) w.Apply(Command{2'000'000, 0.0, 0.0, 2.0});
    if (step == 2600) w.Apply(Command{2'600'000, 0.0, 0.0, 8.0});
  };
  // Every number of the ego's state but the pose (compared as a matrix).
  auto fields = [](const EgoState& e) {
    return std::array<double, 15>{e.x_m,
                                  e.y_m,
                                  e.z_m,
                                  e.yaw_rad,
                                  e.vx_mps,
                                  e.vy_mps,
                                  e.vz_mps,
                                  e.speed_mps,
                                  e.angular_velocity_rps.x(),
                                  e.angular_velocity_rps.y(),
                                  e.angular_velocity_rps.z(),
                                  e.accel_mps2,
                                  e.steer_rad,
                                  e.brake_mps2,
                                  e.throttle};
  };
  for (int i = 0; i < 3000; ++i) {
    drive(w1, i);
    drive(w2, i);
    w1.Step();
    w2.Step();
    const EgoState& e1 = w1.ego();
    const EgoState& e2 = w2.ego();
    const std::array<double, 15> f1 = fields(e1);
    const std::array<double, 15> f2 = fields(e2);
    ASSERT_EQ(std::memcmp(f1.data(), f2.data(), sizeof(f1)), 0) << "step " << i;
    ASSERT_EQ(std::memcmp(e1.pose.matrix().data(), e2.pose.matrix().data(), 16 * sizeof(double)),
              0);
  }
  // The run did something: it turned, braked and touched the pedestrian.
  EXPECT_GT(std::abs(w1.ego().yaw_rad), 1e-3);
  EXPECT_GT(w1.ego().brake_mps2, 7.0);
  EXPECT_EQ(w1.contacts().size(), w2.contacts().size());
  ASSERT_FALSE(w1.contacts().empty());
  EXPECT_EQ(w1.contacts()[0].t_s, w2.contacts()[0].t_s);
}

TEST(WorldTest, PedestrianPartsFollowTheGait) {
  Scenario s = MakeScenario(0.0);
  Actor a = Adult("ped");
  a.path.kind = PathKind::kAlong;
  a.path.direction = AlongDirection::kAway;
  a.path.speed_mps = 1.44;  // One stride (0.8 * 1.8 m) per second.
  a.path.accel_distance_m = 0.0;
  a.x_m = 20.0;
  s.actors.push_back(a);
  Actor lamp;
  lamp.id = "lamp";
  lamp.kind = ActorKind::kLampPost;
  lamp.height_m = 5.0;
  lamp.width_m = 0.15;
  lamp.depth_m = 0.15;
  lamp.x_m = 10.0;
  lamp.y_m = -4.0;
  s.actors.push_back(lamp);
  World world(s);
  // A quarter stride: the gait phase is pi / 2, the left leg fully forward.
  while (world.time_s() < 0.25 - 1e-9) world.Step();
  const ActorState& st = world.actors()[0];
  EXPECT_NEAR(st.gait_phase_rad, kPi / 2.0, 1e-6);
  const std::vector<BodyPart> parts = world.Parts(0);
  ASSERT_EQ(parts.size(), 10u);  // Head, torso, upper arms, forearms, thighs, shins.
  auto find = [&](std::string_view name) {
    for (const BodyPart& p : parts) {
      if (p.name == name) return p;
    }
    ADD_FAILURE() << "no part " << name;
    return BodyPart{};
  };
  // Local frame of the pedestrian: origin at its ground centre, x where it walks.
  const Eigen::Vector3d origin(st.x_m, st.y_m, 0.0);
  for (const BodyPart& p : parts) {
    const Eigen::Vector3d c = p.pose.translation() - origin;
    EXPECT_LE(std::abs(c.x()), 0.5 * a.depth_m) << p.name;
    EXPECT_LE(std::abs(c.y()), 0.5 * a.width_m) << p.name;
    EXPECT_GT(c.z(), 0.0) << p.name;
    EXPECT_LT(c.z(), a.height_m) << p.name;
  }
  const Eigen::Vector3d head = find("head").pose.translation() - origin;
  EXPECT_GT(head.z(), 0.85 * a.height_m);
  // The left thigh is swung forward by 25 deg, the right back; the arms swing the other way.
  const double lthigh = find("left_thigh").pose.translation().x() - origin.x();
  const double rthigh = find("right_thigh").pose.translation().x() - origin.x();
  EXPECT_NEAR(lthigh, 0.5 * 0.24 * 1.8 * std::sin(25.0 * kPi / 180.0), 1e-6);
  EXPECT_NEAR(rthigh, -lthigh, 1e-6);
  EXPECT_LT(find("left_upper_arm").pose.translation().x() - origin.x(), 0.0);
  EXPECT_GT(find("right_upper_arm").pose.translation().x() - origin.x(), 0.0);
  EXPECT_GT(find("left_thigh").pose.translation().y(), find("right_thigh").pose.translation().y());
  // Other actors: one box of their bounding size, standing on the road.
  const std::vector<BodyPart> post = world.Parts(1);
  ASSERT_EQ(post.size(), 1u);
  EXPECT_TRUE(post[0].half_extents.isApprox(Eigen::Vector3d(0.075, 0.075, 2.5)));
  EXPECT_TRUE(post[0].pose.translation().isApprox(Eigen::Vector3d(10.0, -4.0, 2.5)));
}

TEST(WorldTest, TheStateBetweenTwoStepsIsTheirInterpolation) {
  // The ego at 40 km/h and a pedestrian walking across after its start: the states interpolated
  // half-way between the steps at 1.2 s and 1.201 s of a 1 ms world match the state at 1.2005 s
  // of a 0.5 ms world, up to what the different step makes the physics differ by.
  auto make = [](double step_s) {
    Scenario s = MakeScenario(40.0);
    s.sim.step_s = step_s;
    Actor a = Crossing(Side::kNearside, 5.0, 0.5, 4.0);
    a.x_m = 20.0;
    s.actors.push_back(a);
    return s;
  };
  const Scenario coarse = make(0.001);
  const Scenario fine = make(0.0005);
  World a(coarse);
  World b(fine);
  for (int i = 0; i < 1200; ++i) a.Step();
  const EgoState ego0 = a.ego();
  const ActorState ped0 = a.actors()[0];
  a.Step();
  for (int i = 0; i < 2401; ++i) b.Step();
  ASSERT_NEAR(b.time_s(), 1.2005, 1e-9);
  ASSERT_TRUE(ped0.moving);
  const EgoState ego = Interpolate(ego0, a.ego(), 0.5);
  const ActorState ped = Interpolate(ped0, a.actors()[0], 0.5);
  EXPECT_NEAR(ped.x_m, b.actors()[0].x_m, 1e-9);
  EXPECT_NEAR(ped.y_m, b.actors()[0].y_m, 1e-9);
  EXPECT_NEAR(ped.gait_phase_rad, b.actors()[0].gait_phase_rad, 1e-9);
  // The two ends: f = 0 and 1 give the steps' own states.
  EXPECT_EQ(Interpolate(ped0, a.actors()[0], 0.0).y_m, ped0.y_m);
  EXPECT_EQ(Interpolate(ped0, a.actors()[0], 1.0).y_m, a.actors()[0].y_m);
  EXPECT_TRUE(Interpolate(ego0, a.ego(), 1.0).pose.isApprox(a.ego().pose, 1e-12));
  // The ego moves 5.6 mm a step; half-way lies within 0.1 mm of the finer world's.
  EXPECT_NEAR(ego.pose.translation().x(), 0.5 * (ego0.x_m + a.ego().x_m), 1e-9);
  EXPECT_NEAR(ego.pose.translation().x(), b.ego().pose.translation().x(), 1e-4);
  EXPECT_NEAR(ego.x_m, b.ego().x_m, 1e-4);
  EXPECT_TRUE(ego.pose.linear().isApprox(b.ego().pose.linear(), 1e-6));
  // The parts drawn in the interpolated state are the finer world's parts.
  const std::vector<BodyPart> parts = ActorParts(coarse.actors[0], ped);
  const std::vector<BodyPart> expected = b.Parts(0);
  ASSERT_EQ(parts.size(), expected.size());
  for (std::size_t k = 0; k < parts.size(); ++k) {
    EXPECT_TRUE(parts[k].pose.isApprox(expected[k].pose, 1e-9)) << parts[k].name;
  }
  // A quarter of the way, against a world stepped at a quarter of the step.
  const Scenario quarter = make(0.00025);
  World c(quarter);
  for (int i = 0; i < 4801; ++i) c.Step();
  ASSERT_NEAR(c.time_s(), 1.20025, 1e-9);
  const EgoState ego_q = Interpolate(ego0, a.ego(), 0.25);
  EXPECT_NEAR(ego_q.x_m, c.ego().x_m, 1e-4);
  EXPECT_NEAR(ego_q.pose.translation().x(), c.ego().pose.translation().x(), 1e-4);
  EXPECT_NEAR(ego_q.speed_mps, c.ego().speed_mps, 1e-3);
  EXPECT_NEAR(Interpolate(ped0, a.actors()[0], 0.25).y_m, c.actors()[0].y_m, 1e-9);
  // The rotation a quarter of the way from no turn to a 0.2 rad yaw and 0.02 rad pitch.
  EgoState r0;
  EgoState r1;
  r1.pose.linear() = (Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitZ()) *
                      Eigen::AngleAxisd(0.02, Eigen::Vector3d::UnitY()))
                         .toRotationMatrix();
  const Eigen::AngleAxisd turn(r1.pose.linear());
  const EgoState rq = Interpolate(r0, r1, 0.25);
  EXPECT_TRUE(rq.pose.linear().isApprox(
      Eigen::AngleAxisd(0.25 * turn.angle(), turn.axis()).toRotationMatrix(), 1e-12));
  EXPECT_NEAR(rq.yaw_rad, std::atan2(rq.pose.linear()(1, 0), rq.pose.linear()(0, 0)), 1e-15);
  // The heading takes the shorter turn across +-pi, and stays in [-pi, pi].
  ActorState turn_a;
  ActorState turn_b;
  turn_a.yaw_rad = kPi - 0.1;
  turn_b.yaw_rad = -kPi + 0.1;
  EXPECT_NEAR(std::remainder(Interpolate(turn_a, turn_b, 0.5).yaw_rad - kPi, 2.0 * kPi), 0.0,
              1e-12);
  const double past = Interpolate(turn_a, turn_b, 0.75).yaw_rad;  // 0.05 rad past pi
  EXPECT_NEAR(past, -kPi + 0.05, 1e-12);
}

TEST(WorldTest, BoxCornersAreTheBoxsEightCornersInBitOrder) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.rotate(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1.0, 2.0, 3.0).normalized()));
  pose.pretranslate(Eigen::Vector3d(4.0, -1.0, 0.5));
  const Eigen::Vector3d half(0.3, 0.2, 0.9);
  const auto corners = BoxCorners(pose, half);
  for (std::size_t k = 0; k < 8; ++k) {
    const Eigen::Vector3d local = pose.inverse() * corners[k];
    EXPECT_NEAR(local.x(), (k & 1) != 0 ? 0.3 : -0.3, 1e-12) << k;
    EXPECT_NEAR(local.y(), (k & 2) != 0 ? 0.2 : -0.2, 1e-12) << k;
    EXPECT_NEAR(local.z(), (k & 4) != 0 ? 0.9 : -0.9, 1e-12) << k;
    // Opposite corners (complementary bits) meet at the centre.
    EXPECT_LT((0.5 * (corners[k] + corners[7 - k]) - pose.translation()).norm(), 1e-12) << k;
  }
}

}  // namespace
}  // namespace noctua::sim
