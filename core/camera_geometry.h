// Camera geometry in one place: the pinhole projection and its inverse, the Brown–Conrady lens
// model (k1, k2, p1, p2 of CameraIntrinsics), and a cached table of every pixel's ray. Every
// projection and back-projection of the project goes through here — raw clouds
// (BackProjector), the frame pyramid, the surfel map's prediction and fusion, the tracker, the
// lens undistorter — so that they all see the same geometry.
//
//   pinhole:  u = fx x/z + cx,  v = fy y/z + cy;      ray(u, v) = ((u - cx)/fx, (v - cy)/fy, 1)
//   lens:     x_d = x (1 + k1 r² + k2 r⁴) + 2 p1 x y + p2 (r² + 2 x²)
//             y_d = y (1 + k1 r² + k2 r⁴) + p1 (r² + 2 y²) + 2 p2 x y,      r² = x² + y²
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "core/camera_intrinsics.h"

namespace fr {

// The pinhole part of CameraIntrinsics in float, for the per-pixel loops (surfel prediction,
// fusion, tracking). Distortion is not applied: those loops run on undistorted (pinhole-grid)
// frames (LensUndistorter), and RayTable carries the lens model where raw pixels are used.
//
// The per-pixel loops call these millions of times per frame: the inverse focal lengths are
// precomputed and a caller that already has 1/z passes it (reconstruction_bench: BM_Pyramid and
// BM_Track lost 20 % with a division per call).
struct PinholeProjection {
  float fx = 1.0f, fy = 1.0f, cx = 0.0f, cy = 0.0f;
  float inv_fx = 1.0f, inv_fy = 1.0f;

  PinholeProjection() = default;
  explicit PinholeProjection(const CameraIntrinsics& k)
      : fx(static_cast<float>(k.fx)),
        fy(static_cast<float>(k.fy)),
        cx(static_cast<float>(k.cx)),
        cy(static_cast<float>(k.cy)),
        inv_fx(static_cast<float>(1.0 / k.fx)),
        inv_fy(static_cast<float>(1.0 / k.fy)) {}

  // Sub-pixel image coordinates of a camera-frame point with z > 0 (inv_z = 1 / z).
  Eigen::Vector2f Project(const Eigen::Vector3f& p) const { return Project(p, 1.0f / p.z()); }
  Eigen::Vector2f Project(const Eigen::Vector3f& p, float inv_z) const {
    return {fx * p.x() * inv_z + cx, fy * p.y() * inv_z + cy};
  }
  // The ray through pixel (u, v) at depth 1, and the point on it at depth z.
  Eigen::Vector3f Ray(float u, float v) const {
    return {(u - cx) * inv_fx, (v - cy) * inv_fy, 1.0f};
  }
  Eigen::Vector3f Unproject(float u, float v, float z) const { return Ray(u, v) * z; }
  // Pixels covered by a length `size_m` seen face-on at depth z (mean focal length), and the
  // length one pixel covers there.
  float PixelsAt(float size_m, float z) const { return size_m * 0.5f * (fx + fy) / z; }
  float PixelSizeAt(float z) const { return z / (0.5f * (fx + fy)); }
};

// The pinhole model in double, for the code outside the per-pixel hot loops (the sensor model,
// the synthetic renderer, the lens maps): pixel -> normalised coordinate (the ray at z = 1),
// camera-frame point -> pixel, normalised coordinate -> pixel.
inline Eigen::Vector2d PixelToNormalised(const CameraIntrinsics& k, double u, double v) {
  return {(u - k.cx) / k.fx, (v - k.cy) / k.fy};
}
inline Eigen::Vector2d ProjectToPixel(const CameraIntrinsics& k, const Eigen::Vector3d& p) {
  return {k.fx * p.x() / p.z() + k.cx, k.fy * p.y() / p.z() + k.cy};
}
inline Eigen::Vector2d NormalisedToPixel(const CameraIntrinsics& k, const Eigen::Vector2d& x) {
  return {x.x() * k.fx + k.cx, x.y() * k.fy + k.cy};
}

// Where the lens images the ideal normalised coordinate `x` (the model above).
Eigen::Vector2d DistortNormalised(const CameraIntrinsics& k, const Eigen::Vector2d& x);
// The model is one-to-one only while the distorted radius r (1 + k1 r² + k2 r⁴) still grows with
// r: up to the smallest r² > 0 where 1 + 3 k1 r² + 5 k2 r⁴ = 0 (infinity when it never turns).
// Beyond it a calibration fitted on the image's interior folds back: TUM fr1's k2 = -0.95 turns
// at r² = 0.55, inside its image corners (r² = 0.62).
double MaxValidRadius2(const CameraIntrinsics& k);
// The ideal normalised coordinate that the lens images at `x_distorted` (Newton's method on the
// model), or nothing where no ray inside the one-to-one region is imaged there.
std::optional<Eigen::Vector2d> UndistortNormalised(const CameraIntrinsics& k,
                                                   const Eigen::Vector2d& x_distorted);

// The normalised ray (x, y, 1) of every pixel of one camera, undistorted once at construction
// when the intrinsics carry a lens model. Pixels that no ray inside the model's one-to-one
// region reaches are invalid (valid() false) and give no point.
class RayTable {
 public:
  explicit RayTable(const CameraIntrinsics& intrinsics);

  const CameraIntrinsics& intrinsics() const { return intrinsics_; }
  std::size_t Index(int u, int v) const {
    return static_cast<std::size_t>(v) * static_cast<std::size_t>(intrinsics_.width) +
           static_cast<std::size_t>(u);
  }
  bool valid(std::size_t i) const { return valid_[i] != 0; }
  float x(std::size_t i) const { return ray_x_[i]; }
  float y(std::size_t i) const { return ray_y_[i]; }
  // The point at depth z on pixel i's ray (camera frame).
  Eigen::Vector3f Point(std::size_t i, float z) const { return {ray_x_[i] * z, ray_y_[i] * z, z}; }
  bool Matches(const CameraIntrinsics& k) const { return SameCamera(intrinsics_, k); }

 private:
  CameraIntrinsics intrinsics_;
  std::vector<float> ray_x_, ray_y_;
  std::vector<std::uint8_t> valid_;
};

}  // namespace fr
