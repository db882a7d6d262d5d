#include "sim/camera.hpp"

#include <algorithm>
#include <cmath>

#include "core/check.hpp"

namespace noctua::sim {
namespace {

void CheckFinite(std::string_view where, const char* field, double value) {
  NOCTUA_THROW_UNLESS(std::isfinite(value),
                      where << "." << field << ": expected a finite value, got " << value);
}

// Column-major 4 x 4 float matrix from a double Eigen matrix.
std::array<float, 16> ToGl(const Eigen::Matrix4d& m) {
  std::array<float, 16> out{};
  for (int c = 0; c < 4; ++c) {
    for (int r = 0; r < 4; ++r)
      out[static_cast<std::size_t>(4 * c + r)] = static_cast<float>(m(r, c));
  }
  return out;
}

}  // namespace

Camera::Camera(const CameraMount& mount, std::string_view where) {
  NOCTUA_THROW_UNLESS(mount.width_px > 0 && mount.height_px > 0,
                      where << ".width_px, height_px: expected positive sizes, got "
                            << mount.width_px << " x " << mount.height_px);
  NOCTUA_THROW_UNLESS(
      std::isfinite(mount.focal_length_m) && mount.focal_length_m > 0.0,
      where << ".focal_length_m: expected a positive length, got " << mount.focal_length_m);
  NOCTUA_THROW_UNLESS(
      std::isfinite(mount.pixel_pitch_m) && mount.pixel_pitch_m > 0.0,
      where << ".pixel_pitch_m: expected a positive length, got " << mount.pixel_pitch_m);
  CheckFinite(where, "x_m", mount.x_m);
  CheckFinite(where, "y_m", mount.y_m);
  CheckFinite(where, "z_m", mount.z_m);
  CheckFinite(where, "pitch_rad", mount.pitch_rad);
  CheckFinite(where, "yaw_rad", mount.yaw_rad);
  CheckFinite(where, "roll_rad", mount.roll_rad);
  width_ = mount.width_px;
  height_ = mount.height_px;
  focal_px_ = mount.focal_length_m / mount.pixel_pitch_m;
  mount_settings_ = mount;
  k_ = mount.distortion;
  for (std::size_t i = 0; i < k_.size(); ++i) {
    NOCTUA_THROW_UNLESS(std::isfinite(k_[i]), where << ".distortion: expected finite coefficients, "
                                                       "got "
                                                    << k_[i] << " at index " << i);
    distorted_ = distorted_ || k_[i] != 0.0;
  }
  if (distorted_) {
    // The lens must map the image's rays one to one: the radial map r (1 + k1 r^2 + k2 r^4 +
    // k3 r^6) increasing out to the corners (with a margin), and its inverse found everywhere.
    const double corner = std::hypot(0.5 * width_, 0.5 * height_) / focal_px_;
    for (int i = 1; i <= 200; ++i) {
      const double r = 1.5 * corner * i / 200.0;
      const double r2 = r * r;
      const double slope =
          1.0 + 3.0 * k_[0] * r2 + 5.0 * k_[1] * r2 * r2 + 7.0 * k_[4] * r2 * r2 * r2;
      NOCTUA_THROW_UNLESS(slope > 0.05, where << ".distortion: the lens folds the image over "
                                                 "(the radial map stops increasing at r = "
                                              << r << ", within the image's field of view)");
    }
  }
  // A camera frame aligned with the body (x forward, y left, z up) turned by yaw about z, then
  // pitch about its y (positive pitch looks up, so the rotation angle is -pitch), then roll about
  // its x; the optical axes in that frame: x right = -y, y down = -z, z forward = +x.
  const Eigen::Matrix3d turn = (Eigen::AngleAxisd(mount.yaw_rad, Eigen::Vector3d::UnitZ()) *
                                Eigen::AngleAxisd(-mount.pitch_rad, Eigen::Vector3d::UnitY()) *
                                Eigen::AngleAxisd(mount.roll_rad, Eigen::Vector3d::UnitX()))
                                   .toRotationMatrix();
  Eigen::Matrix3d optical;
  optical << 0.0, 0.0, 1.0,  //
      -1.0, 0.0, 0.0,        //
      0.0, -1.0, 0.0;
  mount_.linear() = turn * optical;
  mount_.translation() = Eigen::Vector3d(mount.x_m, mount.y_m, mount.z_m);
}

Eigen::Isometry3d Camera::WorldPose(const Eigen::Isometry3d& ego_pose) const {
  return ego_pose * mount_;
}

std::array<float, 16> Camera::ViewMatrix(const Eigen::Isometry3d& ego_pose) const {
  // Optical (x right, y down, z forward) to GL eye (x right, y up, z backward).
  Eigen::Matrix4d flip = Eigen::Matrix4d::Identity();
  flip(1, 1) = -1.0;
  flip(2, 2) = -1.0;
  return ToGl(flip * WorldPose(ego_pose).inverse().matrix());
}

std::array<float, 16> Camera::ProjectionMatrix(double near_m, double far_m) const {
  NOCTUA_THROW_UNLESS(
      std::isfinite(near_m) && std::isfinite(far_m) && near_m > 0.0 && far_m > near_m,
      "Camera::ProjectionMatrix: expected 0 < near < far, got near " << near_m << ", far "
                                                                     << far_m);
  // x_ndc = 2 f x / (W z) puts the principal point at the image centre: window x = W / 2 +
  // f X / Z = u; likewise window y = H / 2 - f Y / Z = H - v (GL's rows count from the bottom).
  Eigen::Matrix4d p = Eigen::Matrix4d::Zero();
  p(0, 0) = 2.0 * focal_px_ / width_;
  p(1, 1) = 2.0 * focal_px_ / height_;
  p(2, 2) = -(far_m + near_m) / (far_m - near_m);
  p(2, 3) = -2.0 * far_m * near_m / (far_m - near_m);
  p(3, 2) = -1.0;
  return ToGl(p);
}

std::optional<Eigen::Vector2d> Camera::Project(const Eigen::Isometry3d& ego_pose,
                                               const Eigen::Vector3d& world) const {
  const Eigen::Vector3d c = WorldPose(ego_pose).inverse() * world;
  if (!(c.z() > 0.0)) return std::nullopt;
  Eigen::Vector2d n(c.x() / c.z(), c.y() / c.z());
  if (distorted_) n = Distort(n);
  return Eigen::Vector2d(0.5 * width_ + focal_px_ * n.x(), 0.5 * height_ + focal_px_ * n.y());
}

Eigen::Vector3d Camera::Ray(const Eigen::Isometry3d& ego_pose, double u, double v) const {
  Eigen::Vector2d n((u - 0.5 * width_) / focal_px_, (v - 0.5 * height_) / focal_px_);
  if (distorted_) n = Undistort(n);
  const Eigen::Vector3d c(n.x(), n.y(), 1.0);
  return (WorldPose(ego_pose).linear() * c).normalized();
}

Eigen::Vector2d Camera::Distort(const Eigen::Vector2d& p) const {
  const double x = p.x();
  const double y = p.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (k_[0] + r2 * (k_[1] + r2 * k_[4]));
  return {x * radial + 2.0 * k_[2] * x * y + k_[3] * (r2 + 2.0 * x * x),
          y * radial + k_[2] * (r2 + 2.0 * y * y) + 2.0 * k_[3] * x * y};
}

std::array<double, 4> Camera::DistortJacobian(const Eigen::Vector2d& p) const {
  if (!distorted_) return {1.0, 0.0, 0.0, 1.0};
  const double x = p.x();
  const double y = p.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (k_[0] + r2 * (k_[1] + r2 * k_[4]));
  // d radial / d(r2); d(r2) / dx = 2 x.
  const double slope = k_[0] + r2 * (2.0 * k_[1] + 3.0 * r2 * k_[4]);
  const double p1 = k_[2];
  const double p2 = k_[3];
  const double cross = 2.0 * x * y * slope + 2.0 * p1 * x + 2.0 * p2 * y;
  return {radial + 2.0 * x * x * slope + 2.0 * p1 * y + 6.0 * p2 * x, cross, cross,
          radial + 2.0 * y * y * slope + 6.0 * p1 * y + 2.0 * p2 * x};
}

Eigen::Vector2d Camera::Undistort(const Eigen::Vector2d& d) const {
  if (!distorted_) return d;
  // Newton's method on Distort(p) = d, from p = d.
  Eigen::Vector2d p = d;
  for (int i = 0; i < 50; ++i) {
    const Eigen::Vector2d f = Distort(p) - d;
    if (f.norm() < 1e-13) break;
    const std::array<double, 4> j = DistortJacobian(p);
    Eigen::Matrix2d m;
    m << j[0], j[1], j[2], j[3];
    p -= m.inverse() * f;
  }
  return p;
}

Camera Camera::Subdivided(int n) const {
  NOCTUA_THROW_UNLESS(n >= 1, "Camera::Subdivided: expected n >= 1, got " << n);
  if (n == 1) return *this;
  CameraMount finer = mount_settings_;
  finer.width_px = width_ * n;
  finer.height_px = height_ * n;
  finer.pixel_pitch_m = mount_settings_.pixel_pitch_m / n;
  return Camera(finer);
}

Camera Camera::PinholeCovering() const {
  if (!distorted_) return *this;
  // The undistorted footprint of the image's border, one pixel beyond it on every side.
  double max_x = 0.0;
  double max_y = 0.0;
  auto extend = [&](double u, double v) {
    const Eigen::Vector2d n =
        Undistort(Eigen::Vector2d((u - 0.5 * width_) / focal_px_, (v - 0.5 * height_) / focal_px_));
    max_x = std::max(max_x, std::abs(n.x()));
    max_y = std::max(max_y, std::abs(n.y()));
  };
  for (int u = -1; u <= width_ + 1; ++u) {
    extend(u, -1.0);
    extend(u, height_ + 1.0);
  }
  for (int v = -1; v <= height_ + 1; ++v) {
    extend(-1.0, v);
    extend(width_ + 1.0, v);
  }
  CameraMount pinhole = mount_settings_;
  pinhole.distortion = {};
  pinhole.width_px = 2 * static_cast<int>(std::ceil(max_x * focal_px_)) + 2;
  pinhole.height_px = 2 * static_cast<int>(std::ceil(max_y * focal_px_)) + 2;
  return Camera(pinhole);
}

}  // namespace noctua::sim
