#pragma once
/// The night scene renderer: the world as the ego's camera sees it, in photometric units.
///
/// Per pixel the frame holds E_equiv = pi * L (lux), L the luminance of the surface seen there:
/// for a Lambertian surface of albedo rho under illuminance E_incident, L = rho * E_incident / pi,
/// so E_equiv = rho * E_incident, the illuminance at which a white diffuse surface looks as
/// bright. E_incident = ambient_lux (moonlight and sky, uniform, on every surface) + the street
/// lamps + the ego's headlights, each a point source giving I(direction) cos(theta) / d^2 with
/// theta the angle between the surface normal and the direction to the lamp. The actors shadow
/// the headlights (Options::headlight_shadows); nothing shadows the street lamps or ambient.
///
/// Lights:
/// - Street lamps: one per StreetLampPosts() post, at the post's top (height_m above its base),
///   emitting intensity_cd in every direction below its horizontal and nothing above (a full
///   cut-off lantern); none when `on` is false.
/// - Headlights: two lamps at the ego's front corners (kHeadlightHeightM high,
///   kHeadlightHalfSpacingM either side of the centreline), each giving, by direction in the
///   ego's body frame (azimuth positive to the left, elevation positive up):
///   low beam kLowBeamCd below a sharp cut-off kCutoffRad below the horizon (raised on the kerb
///   side: to the right of the axis the cut-off line rises at kKerbRiseRad, up to
///   kKerbRiseMaxRad above the horizon), kGlareCd above it; horizontally the beam is flat within
///   kBeamFlatRad of the axis and falls off beyond as a Gaussian of sigma kBeamSpreadRad.
///   High beam adds kHighBeamCd * exp(-(az / 5 deg)^2 / 2 - (el / 3 deg)^2 / 2). Nothing behind
///   the lamps (body x <= 0).
///
/// Scene (world frame of scenario.hpp): the carriageway from the nearside kerb to the farside kerb
/// (road.albedo with a hashed value-noise texture of +-road_texture_amplitude, filtered by the
/// pixel footprint so that the far road does not alias; lane markings of marking_albedo: edge
/// lines and dashed lane lines), the nearside kerb face and pavement (pavement_albedo), a verge
/// beyond each pavement, the lamp posts and every actor's World::Parts() boxes (albedo from the
/// actor). The road runs from x = -50 m to road.length_m - 50 m.
///
/// Speed (llvmpipe runs both sides of every branch of a block of fragments): the fragment shader
/// is compiled in variants with each feature fixed; the shadow maps are looked up only inside the
/// window where an actor's shadow can fall (Options::shadow_window); the headlights' light on the
/// road, the pavement and the verges is read per pixel from a cache of their light on the ground
/// plane and on the kerb's plane, filled again once the body's height or tilt has moved and held
/// still for a frame, and computed per fragment while they move (Options::ground_headlight_cache);
/// the street lamps' light on the ground, the kerbs' faces and the lamp posts is baked once
/// (Options::baked_street_lamps); the actors are drawn first, so that what they hide fails the
/// depth test unshaded, with their faces turned away culled (Options::cull_actor_back_faces).
///
/// Channels (FloatTarget): luminance = E_equiv (lux); depth = the distance from the camera centre
/// to the surface along the pixel's ray (metres, +infinity where nothing is hit); object id = 0
/// for background and static scenery, 1 + i for Scenario::actors[i], kLampPostIdBase + j for
/// StreetLampPosts()[j].

#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "sim/camera.hpp"
#include "sim/gl_context.hpp"
#include "sim/scenario.hpp"
#include "sim/world.hpp"

namespace noctua::sim {

inline constexpr double kHeadlightHeightM = 0.65;
inline constexpr double kHeadlightHalfSpacingM = 0.6;
inline constexpr double kLowBeamCd = 15000.0;
inline constexpr double kGlareCd = 500.0;
inline constexpr double kHighBeamCd = 60000.0;
inline constexpr double kCutoffRad = 0.57 * 3.14159265358979323846 / 180.0;
inline constexpr double kKerbRiseRad = 15.0 * 3.14159265358979323846 / 180.0;
inline constexpr double kKerbRiseMaxRad = 2.0 * 3.14159265358979323846 / 180.0;
inline constexpr double kBeamFlatRad = 15.0 * 3.14159265358979323846 / 180.0;
inline constexpr double kBeamSpreadRad = 15.0 * 3.14159265358979323846 / 180.0;
inline constexpr double kHighBeamSigmaAzRad = 5.0 * 3.14159265358979323846 / 180.0;
inline constexpr double kHighBeamSigmaElRad = 3.0 * 3.14159265358979323846 / 180.0;
/// Object ids of street-lamp posts start here (actors use 1 .. actors.size()).
inline constexpr uint32_t kLampPostIdBase = 1u << 20;

/// Intensity (cd) of one headlight towards a direction given in the ego's body frame (need not
/// be unit), as the shader computes it; exposed for tests and for the design of scenarios.
[[nodiscard]] double HeadlightIntensityCd(Headlights beam, const Eigen::Vector3d& direction_body);

/// The two headlight positions in the ego's body frame (left, then right).
[[nodiscard]] std::array<Eigen::Vector3d, 2> HeadlightPositions(const Ego& ego);

/// One rendered frame, read back: row-major, row 0 at the top, pixel (x, y) at y * width + x.
struct Frame {
  int width = 0;
  int height = 0;
  std::vector<float> lux;        ///< E_equiv = pi * L, lux.
  std::vector<float> depth_m;    ///< Distance along the pixel's ray; +infinity for none.
  std::vector<uint32_t> object;  ///< See the ids above.

  [[nodiscard]] std::size_t Index(int x, int y) const {
    return static_cast<std::size_t>(y) * static_cast<std::size_t>(width) +
           static_cast<std::size_t>(x);
  }
};

class Renderer {
 public:
  /// Largest Options::supersample.
  static constexpr int kMaxSupersample = 8;

  struct Options {
    double road_texture_amplitude = 0.2;  ///< Relative albedo variation of the asphalt.
    double pavement_albedo = 0.2;         ///< Pavement, kerb and verge.
    double pavement_texture_amplitude = 0.1;
    double verge_albedo = 0.1;  ///< Ground beyond the pavements.
    double lamp_post_albedo = 0.3;
    double sky_lux = 0.0;         ///< E_equiv where nothing is hit.
    bool draw_lamp_posts = true;  ///< The poles themselves (their light is there regardless).
    /// Actors cast shadows of the headlights (a shadow map per lamp, 120 x 60 deg about the
    /// body's x, 512 x 256 texels); street lamps cast none.
    bool headlight_shadows = true;
    /// Look the shadow maps up only inside the window where an actor's shadow can fall (the
    /// image of its shadow volume); false looks them up at every pixel. The pixels are the
    /// same either way; the window saves most of the lookups' cost.
    bool shadow_window = true;
    /// The headlights' light on the road, the pavement and the verges read per pixel from a
    /// cache of their light on the ground plane and on the plane at the kerb's height, filled
    /// again only when the body's height or tilt moved (the camera and the lamps ride on the
    /// body, so each pixel sees the same point of each plane relative to them) and has held
    /// still since the frame before; a frame whose body moved since the last one (braking
    /// pitches it) computes the light at the fragments, as false does at every frame. The two
    /// differ by float rounding only. (The pavement and
    /// verges take it with street lamps on, whose light on them is baked, and with the camera
    /// above the kerb.)
    bool ground_headlight_cache = true;
    /// The actors' faces turned away from the camera are culled (their boxes are closed, so the
    /// pixels are the same; the hidden faces are not shaded first). false draws both sides.
    bool cull_actor_back_faces = true;
    /// The street lamps' light on the ground, the kerbs' faces and the lamp posts' sides baked
    /// once into textures (0.25 m texels along the road, bilinear; 32 heights up a post); false
    /// sums the lamps at every fragment there, as on the actors.
    bool baked_street_lamps = true;
    double near_m = 0.1;  ///< Clip planes.
    double far_m = 1000.0;
    int max_street_lamps = 64;  ///< The nearest ones to the camera light each frame (1 .. 64).
    /// Samples per pixel along each axis (1 .. kMaxSupersample): with n > 1 the scene is
    /// rendered at the centres of n x n cells of each pixel and a pixel's illuminance is their
    /// mean, as a photodiode integrates its area (an edge crossing it ramps instead of stepping);
    /// depth and object id are the centre cell's (for even n, of the cell below and right of
    /// the centre, a 1 / (2n) px offset). The cost grows about as n^2.
    int supersample = 1;

    /// Throws noctua::Error naming the bad field.
    void Validate() const;
  };

  /// Builds the static scene of the scenario and the shaders in the (current) context. The frame
  /// is the camera's size; the context must outlive the renderer and be current when it is used.
  /// With lens distortion (CameraMount::distortion) the scene is rendered through a larger
  /// pinhole camera (Camera::PinholeCovering) and resampled per sensor pixel: the illuminance
  /// bilinearly, depth and object id from the nearest pinhole pixel.
  Renderer(const Scenario& scenario, GlContext& context, Options options);
  Renderer(const Scenario& scenario, GlContext& context);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  [[nodiscard]] const Camera& camera() const { return camera_; }

  /// Renders the world as it is now (ego pose, every actor's parts) and reads the frame back.
  const Frame& Render(const World& world);
  /// Renders with the ego at ego_pose (body to world) and actor i made of parts[i] (one entry per
  /// Scenario::actors, or fewer: the rest are not drawn).
  const Frame& Render(const Eigen::Isometry3d& ego_pose,
                      std::span<const std::vector<BodyPart>> parts);

  /// The last frame rendered.
  [[nodiscard]] const Frame& frame() const { return frame_; }
  /// Where the last frame looked the headlight shadow maps up (Options::shadow_window), in
  /// pixels of the rendered image with rows counted from the bottom, as GL counts them: x, y,
  /// width, height; empty when it looked up none, the whole image when it could not bound them.
  /// (With supersampling or a distorting lens the rendered image is larger than the frame.)
  [[nodiscard]] std::array<int, 4> shadow_window() const { return shadow_window_; }
  /// How often the headlight cache was filled (Options::ground_headlight_cache).
  [[nodiscard]] int64_t headlight_cache_passes() const;
  /// How many frames read their ground's headlight light from the cache (the others, while the
  /// body moved, computed it per fragment).
  [[nodiscard]] int64_t headlight_cache_reads() const;

 private:
  struct Gl;
  /// Whether the GL image is resampled into frame_ (a distorting lens or supersampling).
  [[nodiscard]] bool Resamples() const { return camera_.distorted() || options_.supersample > 1; }

  Scenario scenario_;
  GlContext& context_;
  Options options_;
  Camera camera_;
  /// The pinhole camera the GL pass renders through: camera_ itself, or, for a distorting lens
  /// or supersampling, a larger (or finer) pinhole image resampled into frame_.
  Camera render_camera_;
  /// When resampling: per sensor pixel, the four pinhole pixels around where its ray falls and
  /// their bilinear weights (the illuminance through a distorting lens without supersampling),
  /// and the one whose depth and object id it takes (the nearest, or the centre cell's).
  struct Resample {
    std::array<uint32_t, 4> index{};
    std::array<float, 4> weight{};
    uint32_t nearest = 0;
  };
  std::vector<Resample> resample_;
  /// With supersampling: per sensor pixel, the pinhole pixels of its n x n samples (n^2 entries
  /// per pixel, in pixel order), averaged for the illuminance; resample_'s nearest gives depth
  /// and object id.
  std::vector<uint32_t> box_;
  Frame pinhole_frame_;
  std::unique_ptr<Gl> gl_;
  Frame frame_;
  std::array<int, 4> shadow_window_{};
};

}  // namespace noctua::sim
