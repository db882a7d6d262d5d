#pragma once
/// The ego's pinhole camera: intrinsics and mount from a CameraMount, GL matrices, projection.
///
/// Frames: the body frame is the ego's (x forward, y left, z up, origin at road level under the
/// body centre); the camera looks along the body's +x when pitch, yaw and roll are zero. Pixel
/// coordinates are continuous with x to the right and y down from the top-left corner of the
/// image, so pixel (i, j) covers [i, i + 1) x [j, j + 1) and its centre is (i + 0.5, j + 0.5);
/// the principal point is the image centre (width / 2, height / 2). With lens distortion
/// (CameraMount::distortion), a point at normalised pinhole coordinates (x, y) = (X / Z, Y / Z)
/// appears at the pixel of Distort(x, y): r^2 = x^2 + y^2, radial factor 1 + k1 r^2 + k2 r^4 +
/// k3 r^6, x_d = x * radial + 2 p1 x y + p2 (r^2 + 2 x^2), y_d = y * radial + p1 (r^2 + 2 y^2) +
/// 2 p2 x y (OpenCV's model). The GL matrices are the pinhole's: a distorted image is rendered
/// through PinholeCovering() and resampled (Renderer).

#include <Eigen/Geometry>
#include <array>
#include <optional>
#include <string_view>

#include "sim/scenario.hpp"

namespace noctua::sim {

class Camera {
 public:
  /// Checks the mount (positive size, focal length and pixel pitch; finite pose) and throws
  /// noctua::Error naming the field otherwise, after `where` (the mount's place, e.g.
  /// "cpna.yaml:12:3: ego.camera").
  explicit Camera(const CameraMount& mount, std::string_view where = "ego.camera");

  [[nodiscard]] int width() const { return width_; }
  [[nodiscard]] int height() const { return height_; }
  /// Focal length in pixels (focal_length_m / pixel_pitch_m).
  [[nodiscard]] double focal_px() const { return focal_px_; }

  /// Optical frame (x right, y down, z along the view) to the ego's body frame.
  [[nodiscard]] const Eigen::Isometry3d& mount() const { return mount_; }
  /// Optical frame to world for the ego at ego_pose (body to world): ego_pose * mount().
  [[nodiscard]] Eigen::Isometry3d WorldPose(const Eigen::Isometry3d& ego_pose) const;

  /// GL view matrix (world to GL eye space: x right, y up, looking along -z), column-major.
  [[nodiscard]] std::array<float, 16> ViewMatrix(const Eigen::Isometry3d& ego_pose) const;
  /// GL projection matrix for this camera with near and far planes (metres, 0 < near < far),
  /// column-major: window x = u, window y = height - v for a point that projects to (u, v).
  [[nodiscard]] std::array<float, 16> ProjectionMatrix(double near_m, double far_m) const;

  /// The pixel coordinates (u, v) at which a world point appears, or nothing when it is not in
  /// front of the camera (optical z <= 0). The point may fall outside the image.
  [[nodiscard]] std::optional<Eigen::Vector2d> Project(const Eigen::Isometry3d& ego_pose,
                                                       const Eigen::Vector3d& world) const;
  /// Unit direction, in world, of the ray through pixel coordinates (u, v).
  [[nodiscard]] Eigen::Vector3d Ray(const Eigen::Isometry3d& ego_pose, double u, double v) const;

  /// Whether the lens distorts (any coefficient of CameraMount::distortion non-zero).
  [[nodiscard]] bool distorted() const { return distorted_; }
  /// Normalised pinhole coordinates (X / Z, Y / Z) to where the lens puts them (Brown-Conrady).
  [[nodiscard]] Eigen::Vector2d Distort(const Eigen::Vector2d& undistorted) const;
  /// The Jacobian of Distort at `undistorted` (row-major: d x_d / d x, d x_d / d y, d y_d / d x,
  /// d y_d / d y); the identity for a pinhole.
  [[nodiscard]] std::array<double, 4> DistortJacobian(const Eigen::Vector2d& undistorted) const;
  /// The inverse of Distort, by Newton's method (to 1e-12 inside the image).
  [[nodiscard]] Eigen::Vector2d Undistort(const Eigen::Vector2d& distorted) const;
  /// A pinhole camera on the same mount with the same focal length, large enough that its image
  /// holds every ray of this one's (for rendering a distorted image by resampling); this camera
  /// itself when it does not distort.
  [[nodiscard]] Camera PinholeCovering() const;
  /// The same camera with each pixel split into n x n (n times the width and height, pixels
  /// n times smaller, the same field of view and lens); throws noctua::Error unless n >= 1.
  [[nodiscard]] Camera Subdivided(int n) const;

 private:
  int width_ = 0;
  int height_ = 0;
  double focal_px_ = 0.0;
  Eigen::Isometry3d mount_ = Eigen::Isometry3d::Identity();
  CameraMount mount_settings_;
  std::array<double, 5> k_{};  ///< k1, k2, p1, p2, k3.
  bool distorted_ = false;
};

}  // namespace noctua::sim
