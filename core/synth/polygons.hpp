#pragma once
/// Seeded scenes of moving polygons on an event sensor, with exact vertex positions at any time:
/// ground truth for corner detectors.
///
/// Image coordinates: x right, y down; pixel (x, y) covers [x - 0.5, x + 0.5] x [y - 0.5, y + 0.5],
/// so an event's (x, y) is its pixel's centre. Each polygon is a rigid body with a constant
/// translation velocity and rotation rate about its centre:
///   vertex_i(t) = center + velocity * t + R(angle + angular_velocity * t) * body_i.
/// The image is the background intensity with each polygon's intensity painted over its area;
/// a pixel's intensity is the exact area-weighted mean over its square (polygons clipped to it).
/// Polygons are meant not to overlap (RandomPolygonScene keeps them apart); where they do, their
/// contrasts add.
/// Events follow the DVS model: a pixel fires ON (OFF) each time its log intensity rises (falls) by
/// the contrast threshold from its reference level, the crossing time interpolated linearly
/// between simulation steps small enough that no vertex moves more than max_step_px.

#include <cstdint>
#include <string_view>
#include <vector>

#include "core/types.hpp"

namespace noctua::synth {

/// A point or a velocity in image coordinates (px, px/s).
struct Vec2 {
  double x = 0.0;
  double y = 0.0;
};

/// The shapes RandomPolygonScene draws from.
enum class ShapeKind {
  kTriangle,  ///< Equilateral, 60 degree corners.
  kSquare,    ///< 90 degree corners.
  kPentagon,  ///< 108 degree corners.
  kStar,      ///< Five points (45 degree tips) and five reflex inner corners (243 degrees).
};

/// "triangle", "square", "pentagon", "star".
std::string_view ShapeName(ShapeKind kind);

/// The vertices of a shape of circumradius radius_px about the origin, pointing up at angle 0.
std::vector<Vec2> ShapeVertices(ShapeKind kind, double radius_px);

/// A rigidly moving polygon.
struct MovingPolygon {
  ShapeKind kind = ShapeKind::kSquare;
  std::vector<Vec2> body;               ///< Vertices about the centre (px), a simple polygon.
  Vec2 center;                          ///< Centre at t = 0 (px).
  Vec2 velocity_pps;                    ///< Translation (px/s).
  double angle_rad = 0.0;               ///< Rotation at t = 0.
  double angular_velocity_radps = 0.0;  ///< Rotation rate (rad/s), positive turns x toward y.
  double intensity = 0.3;               ///< Linear intensity inside (> 0).

  /// Position of vertex i at time t_s (seconds).
  [[nodiscard]] Vec2 VertexAt(std::size_t i, double t_s) const;
  /// Velocity of vertex i at time t_s (px/s).
  [[nodiscard]] Vec2 VertexVelocityAt(std::size_t i, double t_s) const;
  /// Largest distance of a vertex from the centre (px).
  [[nodiscard]] double Radius() const;
};

/// A scene: immutable once built; events and vertices are functions of it.
struct PolygonScene {
  Resolution resolution = kDavis240;
  double duration_s = 0.5;
  double background = 1.0;  ///< Linear intensity of the background (> 0).
  std::vector<MovingPolygon> polygons;
  /// Throws noctua::Error naming the first invalid field.
  void Validate() const;
};

/// A polygon vertex at some time: the ground truth a corner detector should find.
struct TrueVertex {
  Vec2 position;                    ///< px
  Vec2 velocity_pps;                ///< px/s
  int polygon = 0;                  ///< Index in PolygonScene::polygons.
  int index = 0;                    ///< Vertex index in the polygon.
  double interior_angle_rad = 0.0;  ///< Inside angle, in (0, 2 pi); above pi for reflex corners.
};

/// Every vertex of every polygon at time t_s, polygon by polygon (out is cleared first).
void VerticesAt(const PolygonScene& scene, double t_s, std::vector<TrueVertex>& out);
std::vector<TrueVertex> VerticesAt(const PolygonScene& scene, double t_s);

/// Parameters of RandomPolygonScene.
struct PolygonSceneParams {
  Resolution resolution = kDavis240;
  int polygons = 3;
  double duration_s = 0.5;
  double min_radius_px = 16.0;  ///< Circumradius range.
  double max_radius_px = 30.0;
  bool translate = true;
  bool rotate = true;
  double max_speed_pps = 60.0;              ///< Translation speed range is [0, max].
  double max_angular_velocity_radps = 1.5;  ///< Rotation rate range is [-max, max].
  double min_vertex_speed_pps = 15.0;       ///< Every vertex moves at least this fast at all times.
  double margin_px = 6.0;  ///< Circumcircles stay this far inside the sensor throughout.
  double gap_px = 6.0;     ///< and this far from each other.
  double background = 1.0;
  double min_contrast = 0.8;  ///< |ln(polygon / background)| range.
  double max_contrast = 1.6;
  double bright_fraction = 0.5;  ///< Fraction of polygons brighter than the background.
  std::vector<ShapeKind> kinds = {ShapeKind::kTriangle, ShapeKind::kSquare, ShapeKind::kPentagon,
                                  ShapeKind::kStar};
  /// Throws noctua::Error naming the first invalid field.
  void Validate() const;
};

/// A seeded random scene (noctua::Rng, stream "synth.polygons"): polygons placed and given motions
/// by rejection sampling so that they stay inside the sensor, never come within gap_px of each
/// other and every vertex keeps moving. Throws noctua::Error when no placement is found.
PolygonScene RandomPolygonScene(const PolygonSceneParams& params, uint64_t seed);

/// Parameters of GeneratePolygonEvents.
struct PolygonEventParams {
  double contrast_threshold = 0.25;  ///< Log-intensity change per event.
  double max_step_px = 0.05;         ///< Largest vertex displacement per simulation step (px).
  /// Start each pixel's reference level uniformly within half a threshold of its log intensity
  /// (seeded, stream "synth.polygons.reference"), as a real sensor's arbitrary reset levels;
  /// otherwise at it exactly.
  bool random_reference = true;
  double noise_rate_hz = 0.0;  ///< Uniform background activity per pixel (stream "synth.noise").
  uint64_t seed = 1;
  /// Throws noctua::Error naming the first invalid field.
  void Validate() const;
};

/// The scene's events over (0, duration], sorted by time (ties by y, x, polarity), times in
/// microseconds (the signal's crossing times rounded to the nearest microsecond).
std::vector<Event> GeneratePolygonEvents(const PolygonScene& scene,
                                         const PolygonEventParams& params);

}  // namespace noctua::synth
