// The Bullet world: a btRaycastVehicle ego on a flat road, kinematic pedestrians without contact
// response, static parked cars, lamp posts, boxes and the street lamps' posts, and the first
// contact with each actor and each post.
//
// Vehicle model. The chassis is a box of the ego's length and width whose underside sits
// kChassisClearance above the road; its centre of mass is lower than the box centre (at
// kComHeightFraction of the ego's height), so that braking at 10 m/s^2 moves load to the front
// axle without lifting the rear. The four wheels sit at +-wheelbase / 2 and are placed so that
// at t = 0 every suspension carries exactly a quarter of the weight: the ego starts at rest
// vertically, at speed horizontally, with no transient. The wheels find the road with
// FlatRoadRaycaster, which intersects the plane z = 0 analytically (the road is flat
// everywhere), instead of Bullet's general ray test through the broadphase.
//
// Longitudinal forces. Bullet's raycast vehicle applies a wheel's brake value as a per-step
// impulse limit, and its engine force as a force. The actuation turns the deceleration demand
// into a total force mass * demand, split over the wheels in proportion to their current normal
// loads (an ideal brake-force distribution), each wheel's share limited to
// kFrictionSlip * its load: the ego decelerates at the demand until the tyres saturate at about
// kFrictionSlip * g. Throttle works the same way with mass * max_accel_mps2 at full throttle.
// (Bullet's own friction check halves the forward impulse, which would let a wheel brake at
// twice its friction; the per-wheel limit here is what bounds the deceleration.)
//
// Contacts. Bullet detects collisions at the start of a step, before the chassis moves; so that a
// contact is dated by the step in which it appears, the world runs Bullet's detection once more
// after a step whenever the chassis's bounding box overlaps that of an actor or post not yet
// touched, then reads the dispatcher's manifolds of the chassis.
//
// Errors. Every error about the scenario starts with the SourceMark of the actor or the ego it
// concerns ("file:line:column: actors[0]") followed by the field (".start.impact_time_s"); the
// World fills a missing mark with the scenario's file and the entry's path.

#include "sim/world.hpp"

#include <BulletDynamics/Vehicle/btRaycastVehicle.h>
#include <BulletDynamics/Vehicle/btVehicleRaycaster.h>
#include <btBulletDynamicsCommon.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <numbers>
#include <sstream>

#include "core/check.hpp"

namespace noctua::sim {
namespace {

constexpr double kGravity = 9.81;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPi = std::numbers::pi;

// Vehicle geometry and tuning.
constexpr double kWheelRadius = 0.3;
constexpr double kSuspensionRest = 0.3;    // Suspension rest length.
constexpr double kSuspensionTravel = 0.2;  // Each way from the rest length.
// Bullet's suspension stiffness is per unit of chassis mass (force = k * mass * compression):
// 4 * 30 s^-2 gives a body bounce of sqrt(120) / (2 pi) = 1.7 Hz and a static sag of 8.2 cm.
constexpr double kSuspensionStiffness = 30.0;
// Damping ratios of the body bounce; Bullet's damping is per unit mass like the stiffness, and
// c = zeta * sqrt(k) gives the ratio zeta (x'' = -4 k x - 4 c x').
constexpr double kDampingRatioCompression = 0.5;
constexpr double kDampingRatioRelaxation = 0.7;
constexpr double kFrictionSlip = 1.0;  // Tyre-road friction coefficient.
constexpr double kChassisClearance = 0.15;
constexpr double kComHeightFraction = 0.35;  // Centre of mass height / ego height.
constexpr double kWheelInset = 0.12;         // Wheel centre inboard of the body side.
// Commands due within this much of a step's start take effect in that step.
constexpr double kTimeEpsilon = 1e-9;

Eigen::Isometry3d ToEigen(const btTransform& t) {
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  const btMatrix3x3& b = t.getBasis();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) out.linear()(r, c) = b[r][c];
  }
  out.translation() = Eigen::Vector3d(t.getOrigin().x(), t.getOrigin().y(), t.getOrigin().z());
  return out;
}

// Time to walk distance d from rest: constant acceleration over accel_m up to speed, then speed.
double TimeToDistance(double d, double speed, double accel_m) {
  if (accel_m > 0.0 && d <= accel_m) return 2.0 * std::sqrt(d * accel_m) / speed;
  return (accel_m > 0.0 ? 2.0 * accel_m / speed : 0.0) + (d - std::max(accel_m, 0.0)) / speed;
}

// Distance walked from rest after time t with the same profile, stopping at length.
double DistanceAtTime(double t, double speed, double accel_m, double length) {
  if (t <= 0.0) return 0.0;
  const double t_acc = accel_m > 0.0 ? 2.0 * accel_m / speed : 0.0;
  double d = 0.0;
  if (t < t_acc) {
    d = 0.5 * (speed * speed / (2.0 * accel_m)) * t * t;
  } else {
    d = std::max(accel_m, 0.0) + speed * (t - t_acc);
  }
  return std::min(d, length);
}

// "file:line:column: path.field": SourceMark::Prefix() (built here, this library does not link
// the scenario loader) and the field; the parts missing from the mark are left out, and without
// a path the fallback names the entry ("fallback: field").
std::string Where(const SourceMark& mark, const std::string& fallback, std::string_view field) {
  std::ostringstream out;
  out << mark.file;
  if (mark.line > 0) out << ':' << mark.line << ':' << mark.column;
  const std::string& path = mark.path.empty() ? fallback : mark.path;
  const char* separator = mark.path.empty() ? ": " : ".";
  if (!path.empty()) out << (mark.file.empty() ? "" : ": ") << path;
  if (!field.empty()) out << (path.empty() ? (mark.file.empty() ? "" : ": ") : separator) << field;
  return out.str();
}

std::string Where(const Actor& actor, std::string_view field) {
  return Where(actor.mark, "actor '" + actor.id + "'", field);
}

// The wheels' ray test against the road plane z = 0 (the road is flat everywhere).
class FlatRoadRaycaster : public btVehicleRaycaster {
 public:
  explicit FlatRoadRaycaster(btRigidBody* road) : road_(road) {}
  void* castRay(const btVector3& from, const btVector3& to,
                btVehicleRaycasterResult& result) override {
    const double dz = from.z() - to.z();
    if (from.z() < 0.0 || to.z() > 0.0 || dz <= 0.0) return nullptr;
    const double fraction = from.z() / dz;
    result.m_hitPointInWorld = from + (to - from) * fraction;
    result.m_hitPointInWorld.setZ(0.0);
    result.m_hitNormalInWorld = btVector3(0.0, 0.0, 1.0);
    result.m_distFraction = fraction;
    return road_;
  }

 private:
  btRigidBody* road_;
};

// A kinematic actor's pose as the ActorMotion sets it; Bullet derives its velocity from it.
class KinematicMotionState : public btMotionState {
 public:
  explicit KinematicMotionState(const btTransform& t) : transform_(t) {}
  void getWorldTransform(btTransform& t) const override { t = transform_; }
  void setWorldTransform(const btTransform& t) override { transform_ = t; }

 private:
  btTransform transform_;
};

btTransform ActorTransform(double x, double y, double yaw, double height) {
  btTransform t;
  t.setIdentity();
  t.setOrigin(btVector3(x, y, 0.5 * height));
  t.setRotation(btQuaternion(btVector3(0.0, 0.0, 1.0), yaw));
  return t;
}

// The box a limb occupies: hanging from joint (actor frame) at angle (positive: its lower end
// swung forward, +x), of the given length and half thickness (x, y).
BodyPart Limb(std::string_view name, const Eigen::Isometry3d& actor_pose,
              const Eigen::Vector3d& joint, double angle, double length, double half_x,
              double half_y, Eigen::Vector3d* end) {
  const Eigen::Vector3d dir(std::sin(angle), 0.0, -std::cos(angle));
  Eigen::Isometry3d local = Eigen::Isometry3d::Identity();
  local.translation() = joint + 0.5 * length * dir;
  local.linear() = Eigen::AngleAxisd(-angle, Eigen::Vector3d::UnitY()).toRotationMatrix();
  if (end != nullptr) *end = joint + length * dir;
  return {name, actor_pose * local, Eigen::Vector3d(half_x, half_y, 0.5 * length)};
}

void CheckPositive(const std::string& where, double value) {
  NOCTUA_THROW_UNLESS(std::isfinite(value) && value > 0.0,
                      where << ": expected a positive number, got " << value);
}

void CheckNonNegative(const std::string& where, double value) {
  NOCTUA_THROW_UNLESS(std::isfinite(value) && value >= 0.0,
                      where << ": expected a number >= 0, got " << value);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// ActorMotion

void ActorMotion::AddWalk(double t0_s, double x0_m, double y0_m, double ux, double uy,
                          double speed_mps, double accel_m, double length_m) {
  const double s0 = segments_.empty() ? 0.0 : [&] {
    const Segment& last = segments_.back();
    const double dt = last.t1_s - last.t0_s;
    return last.s0_m + last.v0_mps * dt + 0.5 * last.a_mps2 * dt * dt;
  }();
  double walked = 0.0;
  double t = t0_s;
  if (accel_m > 0.0) {
    const double d = std::min(accel_m, length_m);
    const double t1 = t0_s + TimeToDistance(d, speed_mps, accel_m);
    segments_.push_back(
        {t, t1, x0_m, y0_m, ux, uy, 0.0, speed_mps * speed_mps / (2.0 * accel_m), s0});
    walked = d;
    t = t1;
  }
  if (length_m > walked) {
    const double t1 = std::isinf(length_m) ? kInf : t + (length_m - walked) / speed_mps;
    segments_.push_back(
        {t, t1, x0_m + ux * walked, y0_m + uy * walked, ux, uy, speed_mps, 0.0, s0 + walked});
  }
}

ActorMotion::ActorMotion(const Actor& actor, const Ego& ego) {
  const Path& path = actor.path;
  const Start& start = actor.start;
  stride_m_ = actor.kind == ActorKind::kPedestrian ? 0.8 * actor.height_m : 0.0;
  x_m_ = actor.x_m;
  y_m_ = actor.y_m;
  yaw_rad_ = actor.yaw_rad;
  const bool impact = start.kind == Start::Kind::kImpact;
  const bool walks = path.kind != PathKind::kStatic;
  // An impact start places a moving actor on the ego's course; a standing one has nowhere to go
  // (the loader rejects it too).
  NOCTUA_THROW_UNLESS(!impact || walks, Where(actor, "start")
                                            << ": an impact-timed start needs a moving path "
                                            << "(path.kind is static)");
  NOCTUA_THROW_UNLESS(!impact || path.kind != PathKind::kWaypoints,
                      Where(actor, "start") << ": an impact-timed start needs a crossing or an "
                                            << "along path, not waypoints");
  // The impact time: given, or (impact_time_s = 0) when the ego's front, at constant speed,
  // reaches the near side of a crossing actor whose crossing line x_m the file gives.
  const bool at_given_x = impact && start.impact_time_s == 0.0;
  double impact_t = start.impact_time_s;
  if (at_given_x) {
    NOCTUA_THROW_UNLESS(path.kind == PathKind::kCrossing,
                        Where(actor, "start.impact_time_s")
                            << ": expected an impact time for an along path (only a crossing "
                            << "actor can be placed at its x_m)");
    NOCTUA_THROW_UNLESS(ego.speed_mps > 0.0, Where(actor, "start.impact_time_s")
                                                 << ": expected an impact time, the ego does "
                                                 << "not move");
    impact_t = (actor.x_m - 0.5 * actor.width_m - ego.start_x_m) / ego.speed_mps;
    NOCTUA_THROW_UNLESS(impact_t > 0.0, Where(actor, "x_m")
                                            << ": " << actor.x_m << " m lies behind the ego's "
                                            << "front (expected x_m > " << ego.start_x_m
                                            << " + half the actor's width)");
  }
  // Where the ego's front would be at the impact time at constant speed, and the target y.
  const double front_x = ego.start_x_m + ego.speed_mps * impact_t;
  const double y_target =
      ego.start_y_m - 0.5 * ego.width_m + start.impact_at_vehicle_width_pct / 100.0 * ego.width_m;
  if (impact) {
    NOCTUA_THROW_UNLESS(std::isfinite(impact_t) && impact_t >= 0.0,
                        Where(actor, "start.impact_time_s")
                            << ": expected a time >= 0, got " << impact_t);
  }
  if (walks && path.kind != PathKind::kWaypoints) {
    NOCTUA_THROW_UNLESS(std::isfinite(path.speed_mps) && path.speed_mps > 0.0,
                        Where(actor, "path.speed_kph")
                            << ": expected a positive speed for "
                            << (path.kind == PathKind::kCrossing ? "a crossing" : "an along")
                            << " path, got " << path.speed_mps * 3.6);
  }
  const double length = path.stop_after_m >= 0.0 ? path.stop_after_m : kInf;
  const double accel_m = std::max(path.accel_distance_m, 0.0);
  switch (path.kind) {
    case PathKind::kStatic:
      start_time_s_ = 0.0;
      return;
    case PathKind::kCrossing: {
      // It starts lateral_start_m from the ego's centreline at t = 0, on the `from` side.
      const double dir = path.from == Side::kFarside ? -1.0 : 1.0;
      const double y0 = ego.start_y_m - dir * path.lateral_start_m;
      yaw_rad_ = dir * 0.5 * kPi;
      double t0 = start.time_s;
      if (impact) {
        x_m_ = front_x + 0.5 * actor.width_m;  // Faces +-y: its half extent along x is width/2.
        const double d = (y_target - y0) * dir;
        NOCTUA_THROW_UNLESS(d >= 0.0, Where(actor, "start.impact_at_vehicle_width_pct")
                                          << ": the impact point y = " << y_target
                                          << " m lies behind the crossing's start y = " << y0
                                          << " m (expected it ahead of path.lateral_start_m)");
        NOCTUA_THROW_UNLESS(d <= length, Where(actor, "path.stop_after_m")
                                             << ": the actor stops after " << length
                                             << " m, before the impact point " << d
                                             << " m away (expected at least " << d << ")");
        const double walk = TimeToDistance(d, path.speed_mps, accel_m);
        t0 = impact_t - walk;
        NOCTUA_THROW_UNLESS(t0 >= 0.0,
                            Where(actor, "start.impact_time_s")
                                << ": " << impact_t << " s is too early for the walk: reaching the "
                                << "impact point " << d << " m from the start takes " << walk
                                << " s (expected impact_time_s >= " << walk << ")");
      }
      y_m_ = y0;
      AddWalk(t0, x_m_, y0, 0.0, dir, path.speed_mps, accel_m, length);
      break;
    }
    case PathKind::kAlong: {
      const double dir = path.direction == AlongDirection::kToward ? -1.0 : 1.0;
      yaw_rad_ = dir > 0.0 ? 0.0 : kPi;
      double t0 = start.time_s;
      if (impact) {
        t0 = 0.0;
        const double walked = DistanceAtTime(impact_t, path.speed_mps, accel_m, length);
        // Its centre at the impact is half its depth ahead of the ego's front.
        x_m_ = front_x + 0.5 * actor.depth_m - dir * walked;
        y_m_ = y_target;
        NOCTUA_THROW_UNLESS(x_m_ - 0.5 * actor.depth_m > ego.start_x_m,
                            Where(actor, "start.impact_time_s")
                                << ": the ego at " << ego.speed_mps
                                << " m/s never reaches an actor walking "
                                << (dir > 0.0 ? "away" : "toward") << " at " << path.speed_mps
                                << " m/s to strike it at " << impact_t
                                << " s (expected an ego faster than the actor)");
      }
      AddWalk(t0, x_m_, y_m_, dir, 0.0, path.speed_mps, accel_m, length);
      break;
    }
    case PathKind::kWaypoints: {
      double x = actor.x_m;
      double y = actor.y_m;
      double t = start.time_s;
      bool first = true;
      for (std::size_t i = 0; i < path.waypoints.size(); ++i) {
        const Waypoint& wp = path.waypoints[i];
        const double dx = wp.x_m - x;
        const double dy = wp.y_m - y;
        const double len = std::hypot(dx, dy);
        if (len <= 0.0) continue;
        NOCTUA_THROW_UNLESS(std::isfinite(wp.speed_mps) && wp.speed_mps > 0.0,
                            Where(actor, "path.waypoints[" + std::to_string(i) + "].speed_kph")
                                << ": expected a positive speed, got " << wp.speed_mps * 3.6);
        if (first) yaw_rad_ = std::atan2(dy, dx);
        AddWalk(t, x, y, dx / len, dy / len, wp.speed_mps, first ? accel_m : 0.0, len);
        first = false;
        t = segments_.back().t1_s;
        x = wp.x_m;
        y = wp.y_m;
      }
      break;
    }
  }
  start_time_s_ = segments_.empty() ? 0.0 : segments_.front().t0_s;
}

ActorState ActorMotion::At(double t_s) const {
  ActorState s;
  s.x_m = x_m_;
  s.y_m = y_m_;
  s.yaw_rad = yaw_rad_;
  if (segments_.empty() || t_s < segments_.front().t0_s) return s;
  std::size_t i = 0;
  while (i + 1 < segments_.size() && segments_[i + 1].t0_s <= t_s) ++i;
  const Segment& seg = segments_[i];
  const bool done = t_s >= seg.t1_s;  // Only past the last segment.
  const double dt = (done ? seg.t1_s : t_s) - seg.t0_s;
  const double d = seg.v0_mps * dt + 0.5 * seg.a_mps2 * dt * dt;
  s.x_m = seg.x0_m + seg.ux * d;
  s.y_m = seg.y0_m + seg.uy * d;
  s.yaw_rad = std::atan2(seg.uy, seg.ux);
  if (!done) {
    const double v = seg.v0_mps + seg.a_mps2 * dt;
    s.vx_mps = seg.ux * v;
    s.vy_mps = seg.uy * v;
    s.moving = true;
  }
  if (stride_m_ > 0.0) s.gait_phase_rad = 2.0 * kPi * (seg.s0_m + d) / stride_m_;
  return s;
}

double ActorMotion::start_time_s() const { return start_time_s_; }

// ---------------------------------------------------------------------------------------------
// Street lamps

std::vector<LampPost> StreetLampPosts(const Scenario& scenario) {
  const StreetLamps& lamps = scenario.environment.street_lamps;
  if (!lamps.present) return {};
  const Road& road = scenario.environment.road;
  const std::string where = scenario.file.string() + ": environment.";
  NOCTUA_THROW_UNLESS(
      std::isfinite(lamps.spacing_m) && lamps.spacing_m > 0.0,
      where << "street_lamps.spacing_m: expected a positive distance, got " << lamps.spacing_m);
  CheckPositive(where + "street_lamps.height_m", lamps.height_m);
  CheckNonNegative(where + "street_lamps.setback_m", lamps.setback_m);
  NOCTUA_THROW_UNLESS(
      std::isfinite(lamps.first_x_m),
      where << "street_lamps.first_x_m: expected a finite position, got " << lamps.first_x_m);
  CheckPositive(where + "road.length_m", road.length_m);
  // The road runs from x = -50 m to length_m - 50 m; the posts stand at first_x_m + k spacing_m
  // for k >= 0 within it.
  const double x_lo = -50.0;
  const double x_hi = road.length_m - 50.0;
  const double k_lo = std::max(0.0, std::ceil((x_lo - lamps.first_x_m) / lamps.spacing_m));
  const double k_hi = std::floor((x_hi - lamps.first_x_m) / lamps.spacing_m);
  constexpr double kMaxPostsPerRow = 10000.0;
  NOCTUA_THROW_UNLESS(k_hi - k_lo < kMaxPostsPerRow,
                      where << "street_lamps.spacing_m: " << lamps.spacing_m << " m puts more "
                            << "than " << kMaxPostsPerRow << " posts along the " << road.length_m
                            << " m road (expected a wider spacing)");
  std::vector<double> rows;  // The nearside row first.
  if (lamps.side != Side::kFarside) {
    rows.push_back(-0.5 * road.lane_width_m - road.parking_width_m - lamps.setback_m);
  }
  if (lamps.side != Side::kNearside) {
    rows.push_back(static_cast<double>(road.lanes) * road.lane_width_m - 0.5 * road.lane_width_m +
                   lamps.setback_m);
  }
  std::vector<LampPost> posts;
  for (const double y : rows) {
    for (double k = k_lo; k <= k_hi; k += 1.0) {
      const double x = lamps.first_x_m + k * lamps.spacing_m;
      if (x < x_lo || x > x_hi) continue;  // Rounding at the ends.
      posts.push_back(LampPost{x, y, lamps.height_m, 0.15});
    }
  }
  return posts;
}

// ---------------------------------------------------------------------------------------------
// World

struct World::Impl {
  struct Command {
    double due_s;
    noctua::Command command;
  };
  struct ActorBody {
    explicit ActorBody(const ActorMotion& m) : motion(m) {}
    ActorMotion motion;
    bool kinematic = false;
    std::unique_ptr<btBoxShape> shape;
    std::unique_ptr<KinematicMotionState> motion_state;
    std::unique_ptr<btRigidBody> body;
    bool touched = false;
  };
  // A street-lamp post: a static cylinder standing on the pavement.
  struct PostBody {
    LampPost post;
    std::unique_ptr<btCylinderShapeZ> shape;
    std::unique_ptr<btRigidBody> body;
    btVector3 aabb_min, aabb_max;  // Fixed: the post never moves.
    bool touched = false;
  };

  explicit Impl(const Scenario& s);
  ~Impl();
  void Validate() const;
  void BuildEgo();
  void BuildActors();
  void BuildPosts();
  void UpdateActuation(double t_s);
  void ApplyWheelForces();
  void FillEgo(double speed_before_mps);
  void FillActors(double t_s);
  void DetectContacts(double speed_before_mps, const std::vector<ActorState>& before);

  Scenario scenario;
  double dt = 0.001;
  int64_t steps = 0;

  btDefaultCollisionConfiguration config;
  btCollisionDispatcher dispatcher{&config};
  btDbvtBroadphase broadphase;
  btSequentialImpulseConstraintSolver solver;
  btDiscreteDynamicsWorld world{&dispatcher, &broadphase, &solver, &config};

  btStaticPlaneShape road_shape{btVector3(0.0, 0.0, 1.0), 0.0};
  std::unique_ptr<btRigidBody> road;
  std::unique_ptr<FlatRoadRaycaster> raycaster;

  std::unique_ptr<btBoxShape> chassis_box;
  std::unique_ptr<btCompoundShape> chassis_shape;
  std::unique_ptr<btRigidBody> chassis;
  std::unique_ptr<btRaycastVehicle> vehicle;
  btRaycastVehicle::btVehicleTuning tuning;
  double com_height_m = 0.5;  // Centre of mass above the road at rest.

  std::vector<ActorBody> actors;
  std::vector<PostBody> posts;  // Their bodies' user index is actors.size() + post index.
  std::vector<ActorState> actor_states;
  std::vector<Contact> contacts;
  EgoState ego;

  std::deque<Command> pending;  // Sorted by due time.
  noctua::Command target;       // The command in effect.
  double brake_mps2 = 0.0;      // Applied demand.
  double steer_rad = 0.0;
  double throttle = 0.0;
  std::vector<ActorState> before;  // Actor states before the current step.
};

World::Impl::Impl(const Scenario& s) : scenario(s) {
  // Marks for errors: a scenario built in code has none; name the file and the entry's path.
  auto fill = [&](SourceMark& mark, const std::string& path) {
    if (mark.file.empty()) mark.file = scenario.file.string();
    if (mark.path.empty()) mark.path = path;
  };
  fill(scenario.ego.mark, "ego");
  fill(scenario.ego.controller.mark, "ego.controller");
  for (std::size_t i = 0; i < scenario.actors.size(); ++i) {
    fill(scenario.actors[i].mark, "actors[" + std::to_string(i) + "]");
  }
  Validate();
  dt = scenario.sim.step_s;
  world.setGravity(btVector3(0.0, 0.0, -kGravity));
  // Only moving bodies need their bounding boxes updated each step; static ones (parked cars,
  // posts) keep the box they were added with.
  world.setForceUpdateAllAabbs(false);
  btRigidBody::btRigidBodyConstructionInfo road_info(0.0, nullptr, &road_shape);
  road = std::make_unique<btRigidBody>(road_info);
  road->setUserIndex(-1);
  world.addRigidBody(road.get());
  raycaster = std::make_unique<FlatRoadRaycaster>(road.get());
  BuildEgo();
  BuildActors();
  BuildPosts();
  FillEgo(scenario.ego.speed_mps);
  FillActors(0.0);
}

World::Impl::~Impl() {
  if (vehicle) world.removeAction(vehicle.get());
  for (ActorBody& a : actors) {
    if (a.body) world.removeRigidBody(a.body.get());
  }
  for (PostBody& p : posts) {
    if (p.body) world.removeRigidBody(p.body.get());
  }
  if (chassis) world.removeRigidBody(chassis.get());
  if (road) world.removeRigidBody(road.get());
}

void World::Impl::Validate() const {
  const Scenario& s = scenario;
  const std::string file = s.file.string();
  CheckPositive(file + ": sim.step_s", s.sim.step_s);
  const Ego& e = s.ego;
  auto ego_field = [&](std::string_view field) { return Where(e.mark, "ego", field); };
  CheckPositive(ego_field("length_m"), e.length_m);
  CheckPositive(ego_field("width_m"), e.width_m);
  CheckPositive(ego_field("mass_kg"), e.mass_kg);
  CheckPositive(ego_field("wheelbase_m"), e.wheelbase_m);
  NOCTUA_THROW_UNLESS(std::isfinite(e.height_m) && e.height_m > 2.0 * kChassisClearance,
                      ego_field("height_m") << ": expected more than " << 2.0 * kChassisClearance
                                            << " m, got " << e.height_m);
  NOCTUA_THROW_UNLESS(e.wheelbase_m < e.length_m,
                      ego_field("wheelbase_m") << ": expected less than ego.length_m ("
                                               << e.length_m << " m), got " << e.wheelbase_m);
  NOCTUA_THROW_UNLESS(std::isfinite(e.speed_mps) && e.speed_mps >= 0.0,
                      ego_field("speed_kph")
                          << ": expected a speed >= 0, got " << e.speed_mps * 3.6);
  const Actuation& a = e.actuation;
  CheckNonNegative(ego_field("actuation.latency_s"), a.latency_s);
  CheckPositive(ego_field("actuation.max_decel_mps2"), a.max_decel_mps2);
  CheckPositive(ego_field("actuation.brake_ramp_mps3"), a.brake_ramp_mps3);
  CheckNonNegative(ego_field("actuation.max_steer_rad"), a.max_steer_rad);
  CheckPositive(ego_field("actuation.steer_rate_rps"), a.steer_rate_rps);
  CheckNonNegative(ego_field("actuation.max_accel_mps2"), a.max_accel_mps2);
  for (const Actor& actor : s.actors) {
    CheckPositive(Where(actor, "height_m"), actor.height_m);
    CheckPositive(Where(actor, "width_m"), actor.width_m);
    CheckPositive(Where(actor, "depth_m"), actor.depth_m);
  }
}

void World::Impl::BuildEgo() {
  const Ego& e = scenario.ego;
  const double box_height = e.height_m - kChassisClearance;
  com_height_m = kComHeightFraction * e.height_m;
  const double box_centre_z = kChassisClearance + 0.5 * box_height;  // Above the road, at rest.
  chassis_box =
      std::make_unique<btBoxShape>(btVector3(0.5 * e.length_m, 0.5 * e.width_m, 0.5 * box_height));
  chassis_shape = std::make_unique<btCompoundShape>(false, 1);
  btTransform child;
  child.setIdentity();
  child.setOrigin(btVector3(0.0, 0.0, box_centre_z - com_height_m));
  chassis_shape->addChildShape(child, chassis_box.get());
  // The box's inertia about its own centre, moved to the centre of mass.
  const double m = e.mass_kg;
  const double dz = box_centre_z - com_height_m;
  const double l2 = e.length_m * e.length_m;
  const double w2 = e.width_m * e.width_m;
  const double h2 = box_height * box_height;
  const btVector3 inertia(m / 12.0 * (w2 + h2) + m * dz * dz, m / 12.0 * (l2 + h2) + m * dz * dz,
                          m / 12.0 * (l2 + w2));
  btRigidBody::btRigidBodyConstructionInfo info(m, nullptr, chassis_shape.get(), inertia);
  info.m_linearDamping = 0.0;
  info.m_angularDamping = 0.0;
  info.m_friction = 0.5;
  info.m_restitution = 0.0;
  chassis = std::make_unique<btRigidBody>(info);
  btTransform start;
  start.setIdentity();
  start.setOrigin(btVector3(e.start_x_m - 0.5 * e.length_m, e.start_y_m, com_height_m));
  chassis->setWorldTransform(start);
  chassis->setActivationState(DISABLE_DEACTIVATION);
  chassis->setUserIndex(-2);
  // In vertical equilibrium as Bullet integrates it: gravity lowers the velocity by g dt before
  // the position update and the suspensions raise it by as much afterwards.
  chassis->setLinearVelocity(btVector3(e.speed_mps, 0.0, kGravity * dt));
  world.addRigidBody(chassis.get());

  tuning.m_suspensionStiffness = kSuspensionStiffness;
  tuning.m_suspensionCompression = kDampingRatioCompression * std::sqrt(kSuspensionStiffness);
  tuning.m_suspensionDamping = kDampingRatioRelaxation * std::sqrt(kSuspensionStiffness);
  tuning.m_maxSuspensionTravelCm = kSuspensionTravel * 100.0;
  tuning.m_frictionSlip = kFrictionSlip;
  tuning.m_maxSuspensionForce = 100.0 * m * kGravity;
  vehicle = std::make_unique<btRaycastVehicle>(tuning, chassis.get(), raycaster.get());
  vehicle->setCoordinateSystem(1, 2, 0);  // Right: y (the axle points along -y), up z, fwd x.
  // Static sag: each suspension carries a quarter of the weight.
  const double sag = kGravity / (4.0 * kSuspensionStiffness);
  const double hardpoint_z = kSuspensionRest - sag + kWheelRadius - com_height_m;
  const double half_track = 0.5 * e.width_m - kWheelInset;
  for (int i = 0; i < 4; ++i) {
    const bool front = i < 2;
    const double x = (front ? 0.5 : -0.5) * e.wheelbase_m;
    const double y = (i % 2 == 0 ? 1.0 : -1.0) * half_track;
    btWheelInfo& wheel =
        vehicle->addWheel(btVector3(x, y, hardpoint_z), btVector3(0.0, 0.0, -1.0),
                          btVector3(0.0, -1.0, 0.0), kSuspensionRest, kWheelRadius, tuning, front);
    wheel.m_rollInfluence = 1.0;
    wheel.m_deltaRotation = e.speed_mps * dt / kWheelRadius;
  }
  world.addAction(vehicle.get());
}

void World::Impl::BuildActors() {
  actors.reserve(scenario.actors.size());
  for (std::size_t i = 0; i < scenario.actors.size(); ++i) {
    const Actor& actor = scenario.actors[i];
    ActorBody a(ActorMotion(actor, scenario.ego));
    a.kinematic = actor.kind == ActorKind::kPedestrian ||
                  (actor.kind == ActorKind::kBox && actor.path.kind != PathKind::kStatic);
    a.shape = std::make_unique<btBoxShape>(
        btVector3(0.5 * actor.depth_m, 0.5 * actor.width_m, 0.5 * actor.height_m));
    const ActorState s = a.motion.At(0.0);
    const btTransform t = ActorTransform(s.x_m, s.y_m, s.yaw_rad, actor.height_m);
    if (a.kinematic) {
      a.motion_state = std::make_unique<KinematicMotionState>(t);
      btRigidBody::btRigidBodyConstructionInfo info(0.0, a.motion_state.get(), a.shape.get());
      a.body = std::make_unique<btRigidBody>(info);
      a.body->setCollisionFlags(a.body->getCollisionFlags() |
                                btCollisionObject::CF_KINEMATIC_OBJECT |
                                btCollisionObject::CF_NO_CONTACT_RESPONSE);
      a.body->setActivationState(DISABLE_DEACTIVATION);
    } else {
      btRigidBody::btRigidBodyConstructionInfo info(0.0, nullptr, a.shape.get());
      info.m_startWorldTransform = t;
      info.m_friction = 0.5;
      a.body = std::make_unique<btRigidBody>(info);
    }
    a.body->setUserIndex(static_cast<int>(i));
    world.addRigidBody(a.body.get());
    actors.push_back(std::move(a));
  }
  actor_states.resize(actors.size());
}

void World::Impl::BuildPosts() {
  const std::vector<LampPost> lamp_posts = StreetLampPosts(scenario);
  posts.reserve(lamp_posts.size());
  for (std::size_t j = 0; j < lamp_posts.size(); ++j) {
    PostBody p;
    p.post = lamp_posts[j];
    const double r = 0.5 * p.post.diameter_m;
    p.shape = std::make_unique<btCylinderShapeZ>(btVector3(r, r, 0.5 * p.post.height_m));
    btRigidBody::btRigidBodyConstructionInfo info(0.0, nullptr, p.shape.get());
    info.m_startWorldTransform = ActorTransform(p.post.x_m, p.post.y_m, 0.0, p.post.height_m);
    info.m_friction = 0.5;
    p.body = std::make_unique<btRigidBody>(info);
    p.body->setUserIndex(static_cast<int>(actors.size() + j));
    p.shape->getAabb(p.body->getWorldTransform(), p.aabb_min, p.aabb_max);
    world.addRigidBody(p.body.get());
    posts.push_back(std::move(p));
  }
}

void World::Impl::UpdateActuation(double t_s) {
  // The latest due command wins.
  while (!pending.empty() && pending.front().due_s <= t_s + kTimeEpsilon) {
    target = pending.front().command;
    pending.pop_front();
  }
  const Actuation& a = scenario.ego.actuation;
  const double brake_target = std::min(target.brake_mps2, a.max_decel_mps2);
  const double brake_step = a.brake_ramp_mps3 * dt;
  brake_mps2 += std::clamp(brake_target - brake_mps2, -brake_step, brake_step);
  const double steer_target = std::clamp(target.steer_rad, -a.max_steer_rad, a.max_steer_rad);
  const double steer_step = a.steer_rate_rps * dt;
  steer_rad += std::clamp(steer_target - steer_rad, -steer_step, steer_step);
  const bool braking = brake_mps2 > 0.0 || target.brake_mps2 > 0.0;
  throttle = braking ? 0.0 : target.throttle;
}

void World::Impl::ApplyWheelForces() {
  const double m = scenario.ego.mass_kg;
  const int n = vehicle->getNumWheels();
  double total_load = 0.0;
  for (int i = 0; i < n; ++i) total_load += vehicle->getWheelInfo(i).m_wheelsSuspensionForce;
  const bool initial = total_load <= 0.0 && steps == 0;  // No suspension update yet.
  const double brake_force = m * brake_mps2;
  const double drive_force = m * scenario.ego.actuation.max_accel_mps2 * throttle;
  for (int i = 0; i < n; ++i) {
    const btWheelInfo& w = vehicle->getWheelInfo(i);
    const double load = initial ? 0.25 * m * kGravity : w.m_wheelsSuspensionForce;
    const double share = initial ? 0.25 : (total_load > 0.0 ? load / total_load : 0.0);
    const double grip = kFrictionSlip * load;
    vehicle->setBrake(std::min(brake_force * share, grip) * dt, i);
    vehicle->applyEngineForce(std::min(drive_force * share, grip), i);
    vehicle->setSteeringValue(i < 2 ? steer_rad : 0.0, i);
  }
}

void World::Impl::FillEgo(double speed_before_mps) {
  const btTransform& t = chassis->getCenterOfMassTransform();
  Eigen::Isometry3d com = ToEigen(t);
  Eigen::Isometry3d pose = com * Eigen::Translation3d(0.0, 0.0, -com_height_m);
  const Eigen::Vector3d forward = pose.linear().col(0);
  const btVector3& v = chassis->getLinearVelocity();
  ego.pose = pose;
  ego.x_m = pose.translation().x();
  ego.y_m = pose.translation().y();
  ego.z_m = pose.translation().z();
  ego.yaw_rad = std::atan2(forward.y(), forward.x());
  ego.vx_mps = v.x();
  ego.vy_mps = v.y();
  ego.vz_mps = v.z();
  const double heading_norm = std::hypot(forward.x(), forward.y());
  ego.speed_mps = (v.x() * forward.x() + v.y() * forward.y()) / heading_norm;
  const btVector3& w = chassis->getAngularVelocity();
  ego.angular_velocity_rps = Eigen::Vector3d(w.x(), w.y(), w.z());
  ego.accel_mps2 = steps == 0 ? 0.0 : (ego.speed_mps - speed_before_mps) / dt;
  ego.steer_rad = steer_rad;
  ego.brake_mps2 = brake_mps2;
  ego.throttle = throttle;
}

void World::Impl::FillActors(double t_s) {
  for (std::size_t i = 0; i < actors.size(); ++i) {
    const ActorBody& a = actors[i];
    // Kinematic actors take their rates and gait from the path; static bodies (parked cars, lamp
    // posts, boxes) stand still. The pose is the one Bullet holds (a pushed actor would show).
    ActorState s;
    if (a.kinematic) s = a.motion.At(t_s);
    const btTransform& t = a.body->getWorldTransform();
    s.x_m = t.getOrigin().x();
    s.y_m = t.getOrigin().y();
    const btVector3 fwd = t.getBasis().getColumn(0);
    s.yaw_rad = std::atan2(fwd.y(), fwd.x());
    actor_states[i] = s;
  }
}

void World::Impl::DetectContacts(double speed_before_mps, const std::vector<ActorState>& prev) {
  // A contact needs overlapping bounding boxes: run Bullet's detection at the poses after the
  // step only then (the step's own detection ran at the chassis pose before the step).
  btVector3 ego_min;
  btVector3 ego_max;
  chassis->getCollisionShape()->getAabb(chassis->getWorldTransform(), ego_min, ego_max);
  bool near = false;
  for (const ActorBody& a : actors) {
    if (a.touched) continue;
    btVector3 lo;
    btVector3 hi;
    a.body->getCollisionShape()->getAabb(a.body->getWorldTransform(), lo, hi);
    if (TestAabbAgainstAabb2(ego_min, ego_max, lo, hi)) {
      near = true;
      break;
    }
  }
  for (std::size_t j = 0; j < posts.size() && !near; ++j) {
    const PostBody& p = posts[j];
    near = !p.touched && TestAabbAgainstAabb2(ego_min, ego_max, p.aabb_min, p.aabb_max);
  }
  if (!near) return;
  world.performDiscreteCollisionDetection();
  const double t_s = static_cast<double>(steps) * dt;
  const double c = std::cos(ego.yaw_rad);
  const double s = std::sin(ego.yaw_rad);
  const double width = scenario.ego.width_m;
  // The lateral position of a point across the ego's front, in % of its width from the right.
  const auto impact_pct = [&](double x, double y) {
    const double lateral = -s * (x - ego.x_m) + c * (y - ego.y_m);
    return (lateral + 0.5 * width) / width * 100.0;
  };
  const int n = dispatcher.getNumManifolds();
  for (int k = 0; k < n; ++k) {
    const btPersistentManifold* manifold = dispatcher.getManifoldByIndexInternal(k);
    const btCollisionObject* b0 = manifold->getBody0();
    const btCollisionObject* b1 = manifold->getBody1();
    const btCollisionObject* other =
        b0 == chassis.get() ? b1 : (b1 == chassis.get() ? b0 : nullptr);
    if (other == nullptr || other->getUserIndex() < 0) continue;
    const auto index = static_cast<std::size_t>(other->getUserIndex());
    const bool is_post = index >= actors.size();
    bool& touched = is_post ? posts[index - actors.size()].touched : actors[index].touched;
    if (touched) continue;
    bool touching = false;
    for (int p = 0; p < manifold->getNumContacts(); ++p) {
      if (manifold->getContactPoint(p).getDistance() <= 0.0) touching = true;
    }
    if (!touching) continue;
    touched = true;
    Contact contact;
    contact.t_s = t_s;
    contact.ego_speed_mps = speed_before_mps;
    if (is_post) {
      const LampPost& post = posts[index - actors.size()].post;
      contact.street_lamp = static_cast<int>(index - actors.size());
      contact.impact_pct = impact_pct(post.x_m, post.y_m);
    } else {
      const ActorState& now = actor_states[index];
      contact.actor = index;
      contact.actor_vx_mps = prev[index].vx_mps;
      contact.actor_vy_mps = prev[index].vy_mps;
      contact.impact_pct = impact_pct(now.x_m, now.y_m);
    }
    contact.ego_x_m = ego.x_m;
    contact.ego_y_m = ego.y_m;
    contacts.push_back(contact);
  }
}

World::World(const Scenario& scenario) : impl_(std::make_unique<Impl>(scenario)) {}

World::~World() = default;

void World::Apply(const Command& command) {
  const Scenario& s = impl_->scenario;
  // A bad command is the controller's: name its section (built only when throwing).
  const auto who = [&] { return Where(s.ego.controller.mark, "ego.controller", ""); };
  NOCTUA_THROW_UNLESS(
      std::isfinite(command.brake_mps2) && command.brake_mps2 >= 0.0,
      who() << ": Command.brake_mps2: expected a deceleration >= 0, got " << command.brake_mps2);
  NOCTUA_THROW_UNLESS(
      std::isfinite(command.throttle) && command.throttle >= 0.0 && command.throttle <= 1.0,
      who() << ": Command.throttle: expected a value in [0, 1], got " << command.throttle);
  NOCTUA_THROW_UNLESS(
      std::isfinite(command.steer_rad),
      who() << ": Command.steer_rad: expected a finite angle, got " << command.steer_rad);
  const double due = static_cast<double>(command.t_us) * 1e-6 + s.ego.actuation.latency_s;
  auto& pending = impl_->pending;
  auto it = std::upper_bound(pending.begin(), pending.end(), due,
                             [](double d, const Impl::Command& c) { return d < c.due_s; });
  pending.insert(it, Impl::Command{due, command});
}

void World::Step() {
  Impl& w = *impl_;
  const double t0 = static_cast<double>(w.steps) * w.dt;
  const double t1 = static_cast<double>(w.steps + 1) * w.dt;
  w.UpdateActuation(t0);
  w.ApplyWheelForces();
  const double speed_before = w.ego.speed_mps;
  w.before = w.actor_states;
  for (Impl::ActorBody& a : w.actors) {
    if (!a.kinematic) continue;
    const ActorState s = a.motion.At(t1);
    const Actor& actor = w.scenario.actors[static_cast<std::size_t>(a.body->getUserIndex())];
    a.motion_state->setWorldTransform(ActorTransform(s.x_m, s.y_m, s.yaw_rad, actor.height_m));
  }
  w.world.stepSimulation(w.dt, 0, w.dt);
  ++w.steps;
  w.FillEgo(speed_before);
  w.FillActors(t1);
  w.DetectContacts(speed_before, w.before);
}

double World::time_s() const { return static_cast<double>(impl_->steps) * impl_->dt; }
int64_t World::steps() const { return impl_->steps; }
const Scenario& World::scenario() const { return impl_->scenario; }
const EgoState& World::ego() const { return impl_->ego; }
std::span<const ActorState> World::actors() const { return impl_->actor_states; }
std::span<const Contact> World::contacts() const { return impl_->contacts; }

std::vector<BodyPart> World::Parts(std::size_t index) const {
  NOCTUA_THROW_UNLESS(index < impl_->actors.size(), "World::Parts: actor index "
                                                        << index << " out of range (expected < "
                                                        << impl_->actors.size() << ")");
  return ActorParts(impl_->scenario.actors[index], impl_->actor_states[index]);
}

namespace {

double Lerp(double a, double b, double f) { return a + f * (b - a); }

/// a + f times the shorter turn from a to b (rad), in [-pi, pi].
double LerpAngle(double a, double b, double f) {
  return std::remainder(a + f * std::remainder(b - a, 2.0 * kPi), 2.0 * kPi);
}

}  // namespace

ActorState Interpolate(const ActorState& a, const ActorState& b, double f) {
  ActorState s;
  s.x_m = Lerp(a.x_m, b.x_m, f);
  s.y_m = Lerp(a.y_m, b.y_m, f);
  s.yaw_rad = LerpAngle(a.yaw_rad, b.yaw_rad, f);
  s.vx_mps = Lerp(a.vx_mps, b.vx_mps, f);
  s.vy_mps = Lerp(a.vy_mps, b.vy_mps, f);
  s.moving = f < 0.5 ? a.moving : b.moving;
  s.gait_phase_rad = Lerp(a.gait_phase_rad, b.gait_phase_rad, f);
  return s;
}

EgoState Interpolate(const EgoState& a, const EgoState& b, double f) {
  EgoState s = b;
  s.x_m = Lerp(a.x_m, b.x_m, f);
  s.y_m = Lerp(a.y_m, b.y_m, f);
  s.z_m = Lerp(a.z_m, b.z_m, f);
  s.vx_mps = Lerp(a.vx_mps, b.vx_mps, f);
  s.vy_mps = Lerp(a.vy_mps, b.vy_mps, f);
  s.vz_mps = Lerp(a.vz_mps, b.vz_mps, f);
  s.speed_mps = Lerp(a.speed_mps, b.speed_mps, f);
  s.angular_velocity_rps =
      a.angular_velocity_rps + f * (b.angular_velocity_rps - a.angular_velocity_rps);
  const Eigen::Quaterniond qa(a.pose.linear());
  const Eigen::Quaterniond qb(b.pose.linear());
  s.pose = Eigen::Isometry3d::Identity();
  s.pose.linear() = qa.slerp(f, qb).toRotationMatrix();
  s.pose.translation() = a.pose.translation() + f * (b.pose.translation() - a.pose.translation());
  // The heading of the interpolated pose, as a step's comes from its pose.
  const Eigen::Vector3d forward = s.pose.linear().col(0);
  s.yaw_rad = std::atan2(forward.y(), forward.x());
  return s;
}

std::vector<BodyPart> ActorParts(const Actor& actor, const ActorState& s) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(s.x_m, s.y_m, 0.0);
  pose.linear() = Eigen::AngleAxisd(s.yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const double h = actor.height_m;
  const double w = actor.width_m;
  const double d = actor.depth_m;
  if (actor.kind != ActorKind::kPedestrian) {
    Eigen::Isometry3d box = pose * Eigen::Translation3d(0.0, 0.0, 0.5 * h);
    return {BodyPart{"body", box, Eigen::Vector3d(0.5 * d, 0.5 * w, 0.5 * h)}};
  }
  // Proportions of an adult, as fractions of the height (head, torso, arms, legs), and of the
  // bounding width and depth across and along the body.
  std::vector<BodyPart> parts;
  parts.reserve(11);
  const double head_half_z = 0.065 * h;
  Eigen::Isometry3d head = pose * Eigen::Translation3d(0.0, 0.0, h - head_half_z);
  parts.push_back(
      {"head", head,
       Eigen::Vector3d(std::min(0.055 * h, 0.3 * d), std::min(0.045 * h, 0.3 * w), head_half_z)});
  const double hip_z = 0.52 * h;
  const double neck_z = 0.87 * h;
  const double arm_half_y = 0.08 * w;
  const double torso_half_y = 0.5 * w - 2.0 * arm_half_y;
  Eigen::Isometry3d torso = pose * Eigen::Translation3d(0.0, 0.0, 0.5 * (hip_z + neck_z));
  parts.push_back({"torso", torso, Eigen::Vector3d(0.2 * d, torso_half_y, 0.5 * (neck_z - hip_z))});
  const double phase = s.gait_phase_rad;
  // Walking, the limbs swing with the gait; standing (before its start, or stopped) it stands
  // straight, arms and legs hanging without a bend.
  const double gait = s.moving ? 1.0 : 0.0;
  const double leg_swing = gait * 25.0 * kPi / 180.0;
  const double arm_swing = gait * 15.0 * kPi / 180.0;
  const double knee_flex = gait * 35.0 * kPi / 180.0;
  const double elbow_flex = gait * 15.0 * kPi / 180.0;
  const double shoulder_z = 0.82 * h;
  const double shoulder_y = torso_half_y + arm_half_y;
  const double hip_y = 0.2 * w;
  for (int side = 0; side < 2; ++side) {
    const bool left = side == 0;
    const double sign = left ? 1.0 : -1.0;
    const double leg_phase = left ? phase : phase + kPi;  // The right leg half a cycle later.
    const double thigh_angle = leg_swing * std::sin(leg_phase);
    const double arm_angle = -arm_swing * std::sin(leg_phase);  // Counter to the same-side leg.
    Eigen::Vector3d elbow;
    parts.push_back(Limb(left ? "left_upper_arm" : "right_upper_arm", pose,
                         Eigen::Vector3d(0.0, sign * shoulder_y, shoulder_z), arm_angle, 0.19 * h,
                         0.075 * d, arm_half_y, &elbow));
    parts.push_back(Limb(left ? "left_forearm" : "right_forearm", pose, elbow,
                         arm_angle + elbow_flex, 0.25 * h, 0.065 * d, 0.85 * arm_half_y, nullptr));
    Eigen::Vector3d knee;
    parts.push_back(Limb(left ? "left_thigh" : "right_thigh", pose,
                         Eigen::Vector3d(0.0, sign * hip_y, hip_z), thigh_angle, 0.24 * h, 0.12 * d,
                         0.12 * w, &knee));
    // The knee bends while the leg swings forward.
    const double flex = knee_flex * std::max(0.0, std::cos(leg_phase));
    parts.push_back(Limb(left ? "left_shin" : "right_shin", pose, knee, thigh_angle - flex,
                         0.28 * h, 0.09 * d, 0.09 * w, nullptr));
  }
  return parts;
}

}  // namespace noctua::sim
