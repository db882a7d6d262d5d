#pragma once
/// The ego's night camera along a run: the renderer, the DAVIS-240 event emulator and the
/// conventional (APS) frame camera, fed from the world at adaptively chosen times.
///
/// Sampling. NightCamera::Observe is called with the world after every physics step. A sample
/// comes at its due time: one due between two steps is rendered in the world as interpolated
/// between the states of the step before and of this one (Interpolate: the ego's pose and the
/// actors' positions and gait; a due time within 1 us of a step takes the step). Every
/// ground-truth time (a multiple of 1 / ground_truth_hz) is a due time, and so is the run's last
/// state, so that the events cover the whole run. After each sample the next one is due after
///   min(threshold_fraction * threshold * dt / smooth_change, max_flow_px / max_flow),
/// clamped to [1 / max_rate_hz, 1 / min_rate_hz], and never later than the next ground-truth
/// time: the time left to it is cut into the fewest equal parts no longer than that interval and
/// the next sample comes after the first part. So, to within the 1 us a due time may move to a
/// step, no interval is longer than the bounds ask, and none is shorter than the lesser of half
/// of 1 / max_rate_hz and 1 / ground_truth_hz but the one ending at the run's last state: a part
/// is at least half the interval, and what is left after a part is at least a part.
/// smooth_change is the emulator's largest change of the input log intensity over the last
/// interval dt among the pixels that changed by less than a threshold
/// (EventEmulator::last_smooth_change): the log criterion of the sensor model. A moving edge makes
/// its pixels jump by its whole contrast whatever the interval; those jumps are bounded instead by
/// the motion: max_flow is the largest image speed (pixels per second) of any visible point
/// (ImageFlowBound: from the depth buffer, through the lens's distortion), the camera's whole
/// rigid-body motion (CameraMotionOf) and each actor's velocity (three times the body's for a
/// pedestrian, whose feet swing ahead of it), so that no image point moves more than max_flow_px
/// between samples.
///
/// Ground truth. At every ground-truth time: the ego's and the camera's pose and, per actor, its
/// state, its box as projected (the image box of its parts' corners, clipped to the image) and as
/// seen (the box and count of the pixels whose object id is the actor's), and its nearest visible
/// depth.

#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "core/types.hpp"
#include "sim/aps_camera.hpp"
#include "sim/event_emulator.hpp"
#include "sim/renderer.hpp"
#include "sim/scenario.hpp"
#include "sim/world.hpp"

namespace noctua::sim {

/// The sensor of a scenario: its `sensor` section applied to the preset it names.
struct SensorConfig {
  std::string preset = "davis240-night";
  EventEmulator::Params events;
  AdaptiveSampling sampling;
  double ground_truth_hz = 100.0;  ///< Ground-truth rows per second (each gets a sample).
  /// Renderer::Options::supersample: n x n samples over each pixel's area (1 .. 8).
  int supersample = 1;
  bool aps_enabled = true;  ///< Conventional frames beside the events.
  ApsCamera::Params aps;
};

/// The sampling defaults of a rendered run: adaptive between 50 and 500 Hz, at one threshold
/// (the log bound then only limits how fast intervals grow: a pixel changing by a threshold or
/// more counts as an edge's jump) and with image points moving at most 2 px between samples.
[[nodiscard]] AdaptiveSampling DefaultRenderSampling();

/// Applies the scenario's `sensor` section: the preset, then every override (names as in
/// scenarios/README.md: emulator.*, emulator.noise.*, sampling.*, aps.*). Throws noctua::Error
/// prefixed with the file position of the offending value (or of the section) for an unknown
/// preset or name, a non-integer where an integer is expected, or a value its group rejects.
[[nodiscard]] SensorConfig ResolveSensor(const Scenario& scenario);

/// Throws noctua::Error naming the field unless the sampling bounds and the ground-truth rate
/// are valid (rates of 0.1 Hz to 100 kHz).
void CheckSampling(const SensorConfig& config);

/// The camera's velocity for the ego in state ego: linear (world frame, m/s) and angular (world
/// frame, rad/s) of the optical frame.
struct CameraMotion {
  Eigen::Vector3d linear = Eigen::Vector3d::Zero();
  Eigen::Vector3d angular = Eigen::Vector3d::Zero();
};
[[nodiscard]] CameraMotion CameraMotionOf(const Camera& camera, const EgoState& ego);

/// The largest image speed (px/s) over a camera's pixels, sampled every `stride` pixels in x and
/// y: each pixel's surface point (from the frame's depth; at infinity only the rotation counts)
/// moving with its actor's velocity (actor_velocity[object id - 1], world frame, m/s; none for
/// other ids) seen by the camera at camera_pose (optical to world) moving with motion. Through a
/// distorting lens each pixel's ray is the undistorted one and its speed on the sensor is the
/// pinhole image's speed times the distortion's Jacobian there. The rays and Jacobians are
/// computed once, at construction.
class ImageFlowBound {
 public:
  explicit ImageFlowBound(const Camera& camera, int stride = 2);
  [[nodiscard]] double Max(const Eigen::Isometry3d& camera_pose, const CameraMotion& motion,
                           const Frame& frame,
                           std::span<const Eigen::Vector3d> actor_velocity) const;

 private:
  struct Ray {
    uint32_t index = 0;  ///< Of the pixel in a frame.
    double x = 0.0;      ///< The ray (x, y, 1) in the optical frame, undistorted.
    double y = 0.0;
    double norm = 1.0;                                      ///< |(x, y, 1)|.
    std::array<double, 4> jacobian = {1.0, 0.0, 0.0, 1.0};  ///< Row-major; identity for a pinhole.
  };
  int width_ = 0;
  int height_ = 0;
  double focal_px_ = 0.0;
  std::vector<Ray> rays_;
  /// Max's scratch, velocities by object id (so one object's Max is not for concurrent calls).
  mutable std::vector<Eigen::Vector3d> lin_;
};

/// ImageFlowBound(camera, stride).Max(camera_pose, motion, frame, actor_velocity).
[[nodiscard]] double MaxImageFlow(const Camera& camera, const Eigen::Isometry3d& camera_pose,
                                  const CameraMotion& motion, const Frame& frame,
                                  std::span<const Eigen::Vector3d> actor_velocity, int stride = 2);

/// One actor at a ground-truth time.
struct ActorTruth {
  std::size_t index = 0;   ///< In Scenario::actors.
  uint32_t object_id = 0;  ///< 1 + index, as in the renderer's id buffer and the event labels.
  ActorState state;
  /// Image box [u0, v0, u1, v1) of the parts' corners in front of the camera, clipped to the
  /// image; empty when none falls in it.
  std::optional<std::array<double, 4>> projected_box;
  /// Box [u0, v0, u1, v1) of the pixels showing the actor, and their count (0: not visible).
  std::optional<std::array<int, 4>> visible_box;
  int visible_pixels = 0;
  double min_depth_m = 0.0;  ///< Nearest visible pixel's distance (0 when not visible).
};

struct GroundTruthRow {
  int64_t t_us = 0;
  EgoState ego;
  Eigen::Isometry3d camera_pose = Eigen::Isometry3d::Identity();  ///< Optical frame to world.
  std::vector<ActorTruth> actors;
};

struct NightCameraCounters {
  uint64_t samples = 0;
  // Which bound asked for each interval, before the cut to the next ground-truth time (which
  // sets most intervals when they are a few times shorter than its period).
  uint64_t samples_at_max_rate = 0;  ///< The bounds asked for less than 1 / max_rate_hz.
  uint64_t samples_by_flow = 0;      ///< The motion bound asked for the interval.
  uint64_t samples_by_log = 0;       ///< The log-change bound asked for the interval.
  /// Intervals over which some pixel's input log intensity changed by more than
  /// threshold_fraction of a threshold (but less than a whole one: EventEmulator::
  /// last_smooth_change): the first interval (which nothing predicted), one whose change the
  /// interval before under-predicted, or one that max_rate_hz kept from being shorter.
  uint64_t samples_over_fraction = 0;
  double min_interval_s = 0.0;
  double max_interval_s = 0.0;
  double render_s = 0.0;   ///< Wall time in the renderer.
  double emulate_s = 0.0;  ///< Wall time in the event emulator.
  double aps_s = 0.0;      ///< Wall time in the frame camera.
  double other_s = 0.0;    ///< Flow, ground truth, conversions.
};

class NightCamera {
 public:
  /// Builds the renderer in context (current, sized to the camera; renderer_options with
  /// config's supersample) and the emulator and frame camera from config; the random streams
  /// derive from seed. Throws noctua::Error naming the field for invalid sampling.
  NightCamera(const Scenario& scenario, GlContext& context, const SensorConfig& config,
              uint64_t seed, Renderer::Options renderer_options = {});

  /// Takes the world after a physics step: renders, emulates and records every sample due since
  /// the last call, those before this step's time in the world interpolated linearly between the
  /// last call's state and this one, and this step's when due or, with last (the run's final
  /// state), whenever the world has moved on since the last sample, so that the events cover the
  /// whole run. Returns whether it sampled.
  bool Observe(const World& world, bool last = false);
  /// Ends the run: the events held back by latency and readout come out.
  void Finish();

  /// Events (time-sorted, us) and their labels since the last TakeEvents, moved out.
  void TakeEvents(std::vector<Event>& events, std::vector<EventLabel>& labels);
  /// Moves the oldest completed conventional frame into out; false if none.
  bool PopFrame(ApsFrame& out);
  /// Ground-truth rows since the last call, moved out.
  void TakeGroundTruth(std::vector<GroundTruthRow>& rows);

  [[nodiscard]] const SensorConfig& config() const { return config_; }
  [[nodiscard]] const Camera& camera() const { return renderer_.camera(); }
  [[nodiscard]] const EventEmulator& emulator() const { return emulator_; }
  [[nodiscard]] const NightCameraCounters& counters() const { return counters_; }

 private:
  /// Renders, emulates, takes the ground truth when due and schedules the next sample, at t_ns
  /// with the ego and the actors in the given states.
  void Sample(const EgoState& ego, std::span<const ActorState> actors, int64_t t_ns);
  /// The ground-truth row of the sample just rendered (its frame and parts_).
  GroundTruthRow Truth(const EgoState& ego, std::span<const ActorState> actors, int64_t t_ns) const;

  Scenario scenario_;
  SensorConfig config_;
  Renderer renderer_;
  EventEmulator emulator_;
  std::optional<ApsCamera> aps_;
  int64_t next_sample_ns_ = 0;  ///< Due time of the next sample.
  /// The world's state at the last Observe, to interpolate samples due before the next step.
  struct StepState {
    int64_t t_ns = 0;
    EgoState ego;
    std::vector<ActorState> actors;
  };
  StepState previous_;
  std::vector<ActorState> between_;           ///< The actors' states at a sample between steps.
  std::vector<std::vector<BodyPart>> parts_;  ///< The actors' parts at the sample.
  int64_t next_truth_ns_ = 0;
  int64_t truth_period_ns_ = 0;
  int64_t last_sample_ns_ = -1;
  std::vector<int32_t> ids_;
  std::vector<Eigen::Vector3d> actor_velocity_;
  ImageFlowBound flow_bound_;
  std::vector<Event> events_;
  std::vector<EventLabel> labels_;
  std::vector<GroundTruthRow> truth_;
  NightCameraCounters counters_;
};

}  // namespace noctua::sim
