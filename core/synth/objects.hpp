#pragma once
/// Seeded synthetic scenes of moving objects on an event sensor, with exact ground truth.
///
/// Objects are filled rectangles and ellipses translating at constant image velocity over a
/// uniform background. Each pixel's log intensity is the objects painted in order (later ones
/// occlude earlier ones) with an edge blur; a pixel fires an ON/OFF event each time its log
/// intensity moves a threshold away from its reference (per-pixel frozen threshold mismatch,
/// a refractory period, timestamp jitter), with crossing times interpolated within each time step.
/// A Poisson shot noise per pixel is added. Coordinates: pixel centres at integer x, y.

#include <cstdint>
#include <vector>

#include "core/types.hpp"

namespace noctua::synth {

enum class Shape : uint8_t { kRectangle, kEllipse };

/// A filled shape translating at constant image velocity.
struct MovingObject {
  Shape shape = Shape::kRectangle;
  double x0_px = 0.0;           ///< Centre x at t = 0.
  double y0_px = 0.0;           ///< Centre y at t = 0.
  double half_width_px = 10.0;  ///< Half the extent along x (semi-axis for an ellipse).
  double half_height_px = 10.0;
  double vx_px_s = 0.0;
  double vy_px_s = 0.0;
  /// Object log intensity minus the background's; > 0 is brighter (ON events at its leading edge).
  double contrast = 1.0;
};

/// The exact ground truth of one object at one time (box unclipped by the sensor).
struct ObjectState {
  double cx = 0.0;
  double cy = 0.0;
  double x_min = 0.0;
  double y_min = 0.0;
  double x_max = 0.0;
  double y_max = 0.0;
  double vx_px_s = 0.0;
  double vy_px_s = 0.0;
};

/// The object's box, centre and velocity at t_us.
ObjectState StateAt(const MovingObject& object, int64_t t_us);

/// A scene: the sensor, its duration and the objects, painted in order.
struct Scene {
  Resolution resolution = kDavis240;
  int64_t duration_us = 200000;
  std::vector<MovingObject> objects;

  /// Throws noctua::Error naming the first invalid field.
  void Validate() const;
};

/// Ranges from which RandomScene draws a scene.
struct SceneParams {
  Resolution resolution = kDavis240;
  int64_t duration_us = 200000;
  int min_objects = 2;
  int max_objects = 4;
  double min_half_size_px = 6.0;  ///< Half width and half height are drawn independently.
  double max_half_size_px = 20.0;
  double min_speed_px_s = 150.0;
  double max_speed_px_s = 900.0;
  double min_abs_contrast = 0.6;  ///< |log contrast|; the sign is drawn with probability 1/2.
  double max_abs_contrast = 1.2;
  double ellipse_fraction = 0.5;  ///< Probability that an object is an ellipse.
  /// Every pair of objects differs in velocity by at least this (vector difference).
  double min_velocity_separation_px_s = 150.0;
  /// Boxes inflated by this never overlap during the scene (checked every millisecond); a
  /// negative value allows overlaps.
  double min_gap_px = 3.0;
  /// At mid-scene every box lies inside the sensor with this margin; at the start and the end the
  /// centre lies on the sensor.
  double margin_px = 2.0;
  /// Placement attempts per object; an object that finds no place is left out.
  int max_attempts = 300;

  /// Throws noctua::Error naming the first invalid field.
  void Validate() const;
};

/// A scene drawn from the ranges with noctua::Rng(seed, "synth/scene").
Scene RandomScene(const SceneParams& params, uint64_t seed);

/// The sensor model used to turn a scene into events.
struct EventParams {
  double threshold_on = 0.25;     ///< Log-intensity step per ON event.
  double threshold_off = 0.25;    ///< Log-intensity step per OFF event.
  double threshold_sigma = 0.03;  ///< Per-pixel frozen mismatch (sigma, log units).
  double edge_blur_px = 1.0;      ///< Width of the linear intensity ramp across an edge.
  int64_t step_us = 250;          ///< Time step; crossings are interpolated within it.
  int64_t refractory_us = 100;    ///< A pixel's events closer than this to its last are dropped.
  double timestamp_jitter_us = 10.0;  ///< Sigma of the Gaussian latency jitter.
  double noise_rate_hz = 0.2;         ///< Poisson shot-noise rate per pixel.
  double noise_on_fraction = 0.574;   ///< ON share of the noise events (ON:OFF = 1.35).

  /// Throws noctua::Error naming the first invalid field.
  void Validate() const;
};

/// The label of a noise event.
inline constexpr int32_t kNoiseLabel = -1;

/// Events sorted by time, with the index of the object that caused each one (or kNoiseLabel).
struct LabelledEvents {
  std::vector<Event> events;
  std::vector<int32_t> labels;
};

/// The scene's events over [0, duration_us), seeded from seed (streams "synth/thresholds",
/// "synth/jitter", "synth/noise").
LabelledEvents GenerateEvents(const Scene& scene, const EventParams& params, uint64_t seed);

}  // namespace noctua::synth
