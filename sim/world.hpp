#pragma once
/// The simulated world of one run: Bullet (double precision), a fixed step, single-threaded.
///
/// A fresh World per run. The ego is a btRaycastVehicle driven through an actuation model
/// (latency, brake limit and ramp, steering rate); pedestrians are kinematic bodies without
/// contact response moved along their paths, with a gait for the renderer; parked cars, lamp
/// posts and boxes are static bodies. The first contact of the ego with each actor is recorded.
/// Frames as in scenario.hpp: x along the road, y left, z up.

#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "core/control.hpp"
#include "sim/scenario.hpp"

namespace noctua::sim {

/// The ego's true state after the last step.
struct EgoState {
  double x_m = 0.0;  ///< Body centre (the front bumper is length_m / 2 ahead along the yaw).
  double y_m = 0.0;
  double z_m = 0.0;
  double yaw_rad = 0.0;
  double vx_mps = 0.0;  ///< World-frame velocity of the body centre.
  double vy_mps = 0.0;
  double vz_mps = 0.0;     ///< Heave: the body centre's vertical velocity.
  double speed_mps = 0.0;  ///< Signed along the heading.
  /// The body's angular velocity in world axes (rad/s): yaw rate about z, and the pitch and roll
  /// of braking, accelerating and cornering about the horizontal axes.
  Eigen::Vector3d angular_velocity_rps = Eigen::Vector3d::Zero();
  double accel_mps2 = 0.0;  ///< Longitudinal, over the last step (negative when braking).
  double steer_rad = 0.0;   ///< Front-wheel angle applied.
  double brake_mps2 = 0.0;  ///< Deceleration demand applied (after latency and ramp).
  double throttle = 0.0;    ///< Throttle applied.
  /// Body frame to world; its origin is at road level under the body centre when at rest (the
  /// frame CameraMount uses), and z_m is that origin's height (0 at rest).
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();

  [[nodiscard]] double yaw_rate_rps() const { return angular_velocity_rps.z(); }
};

/// An actor's true state after the last step.
struct ActorState {
  double x_m = 0.0;  ///< Centre of the bounding box at ground level.
  double y_m = 0.0;
  double yaw_rad = 0.0;  ///< Facing direction (pedestrians face where they walk).
  double vx_mps = 0.0;
  double vy_mps = 0.0;
  bool moving = false;
  double gait_phase_rad = 0.0;  ///< Pedestrians: advances with distance walked.
};

/// One rigid part of an actor for drawing (a pedestrian has head, torso, arms and legs).
struct BodyPart {
  std::string_view name;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  ///< Part centre to world.
  Eigen::Vector3d half_extents = Eigen::Vector3d::Zero();  ///< Box half sizes in the part frame.
};

/// The eight corners of the box of half sizes half_extents placed by pose: corner k takes the
/// positive half along x, y and z where bit 0, 1 and 2 of k are set.
inline std::array<Eigen::Vector3d, 8> BoxCorners(const Eigen::Isometry3d& pose,
                                                 const Eigen::Vector3d& half_extents) {
  std::array<Eigen::Vector3d, 8> corners;
  for (std::size_t k = 0; k < 8; ++k) {
    const Eigen::Vector3d local((k & 1) != 0 ? half_extents.x() : -half_extents.x(),
                                (k & 2) != 0 ? half_extents.y() : -half_extents.y(),
                                (k & 4) != 0 ? half_extents.z() : -half_extents.z());
    corners[k] = pose * local;
  }
  return corners;
}

/// A street-lamp post of environment.street_lamps: a static pole on the pavement.
struct LampPost {
  double x_m = 0.0;
  double y_m = 0.0;
  double height_m = 0.0;
  double diameter_m = 0.15;
};

/// The posts of the scenario's street lamps along the road (none when street_lamps is absent):
/// from first_x_m every spacing_m to the road's end, setback_m behind the kerb on the lamps'
/// side(s).
std::vector<LampPost> StreetLampPosts(const Scenario& scenario);

/// The first touch of the ego with one actor or one street-lamp post.
struct Contact {
  double t_s = 0.0;            ///< Time of the step in which the contact appeared.
  std::size_t actor = 0;       ///< Index into Scenario::actors (unused for a street-lamp post).
  int street_lamp = -1;        ///< Index into StreetLampPosts() when a post was hit, else -1.
  double ego_speed_mps = 0.0;  ///< Taken before the contact step.
  double actor_vx_mps = 0.0;   ///< Actor velocity before the contact step.
  double actor_vy_mps = 0.0;
  /// Lateral position of the actor's centre across the ego's front, from its nearside (right)
  /// edge, in % of the ego's width, at the contact (may fall outside 0-100 for a side swipe).
  double impact_pct = 0.0;
  double ego_x_m = 0.0;  ///< Ego body centre at the contact.
  double ego_y_m = 0.0;
};

/// The parts of `actor` in `state` (World::Parts for an actor's state at any time).
[[nodiscard]] std::vector<BodyPart> ActorParts(const Actor& actor, const ActorState& state);

/// The state a fraction f (0..1) of the way from a to b, for a time between two steps: positions,
/// velocities and the gait phase linear, the heading along the shorter turn (in [-pi, pi]);
/// `moving` from the nearer of the two.
[[nodiscard]] ActorState Interpolate(const ActorState& a, const ActorState& b, double f);
/// The same for the ego: the pose's translation linear and its rotation spherical (slerp), the
/// heading that of the interpolated pose, the velocities linear; the actuation (accel, steer,
/// brake, throttle) from b, which applied over the step.
[[nodiscard]] EgoState Interpolate(const EgoState& a, const EgoState& b, double f);

class World {
 public:
  explicit World(const Scenario& scenario);
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  /// Hands a command to the actuation model: it takes effect latency_s after command.t_us.
  void Apply(const Command& command);

  /// Advances by one fixed step.
  void Step();

  [[nodiscard]] double time_s() const;
  [[nodiscard]] int64_t steps() const;
  [[nodiscard]] const Scenario& scenario() const;
  [[nodiscard]] const EgoState& ego() const;
  /// One per Scenario::actors, same order.
  [[nodiscard]] std::span<const ActorState> actors() const;
  /// Contacts in the order they happened, at most one per actor and one per street-lamp post.
  [[nodiscard]] std::span<const Contact> contacts() const;

  /// The parts of actor `index` as they are now (a pedestrian's limbs follow its gait; other
  /// actors are a single box).
  [[nodiscard]] std::vector<BodyPart> Parts(std::size_t index) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The path an actor follows, as a function of time: exact kinematics, independent of Bullet.
/// Used by the World to drive kinematic actors and by scenario resolution to time a start.
class ActorMotion {
 public:
  /// Resolves the actor's path, placing and timing it for a Start::kImpact against the ego.
  ActorMotion(const Actor& actor, const Ego& ego);
  /// Position, heading and velocity at time t_s.
  [[nodiscard]] ActorState At(double t_s) const;
  /// When it starts moving.
  [[nodiscard]] double start_time_s() const;

 private:
  struct Segment {
    double t0_s, t1_s;      ///< Time span (t1_s is +infinity for a walk that never stops).
    double x0_m, y0_m;      ///< Position at t0.
    double ux, uy;          ///< Unit direction.
    double v0_mps, a_mps2;  ///< Speed at t0 and constant acceleration over the segment.
    double s0_m;            ///< Distance walked before t0 (drives the gait phase).
  };
  /// Appends a straight walk from (x0, y0) along (ux, uy) starting from rest at t0: constant
  /// acceleration over accel_m up to speed, then constant speed, for length_m (infinite: never
  /// stops).
  void AddWalk(double t0_s, double x0_m, double y0_m, double ux, double uy, double speed_mps,
               double accel_m, double length_m);
  std::vector<Segment> segments_;
  double start_time_s_ = 0.0;
  double x_m_ = 0.0;  ///< Where it stands before its start (static actors: always).
  double y_m_ = 0.0;
  double yaw_rad_ = 0.0;
  double stride_m_ = 1.4;  ///< Distance per gait cycle (0: no gait).
};

}  // namespace noctua::sim
