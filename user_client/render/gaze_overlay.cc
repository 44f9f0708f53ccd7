#include "user_client/render/gaze_overlay.h"

#include <cmath>

#include <Eigen/Geometry>

#include "core/units.h"

namespace fr::gl {

std::vector<OverlayPoint> GazeOverlayPoints(const Eigen::Vector3f& eye,
                                            const Eigen::Vector3f& direction,
                                            const std::vector<float>& bounds_deg, float distance_m,
                                            int dots) {
  const Eigen::Vector3f d = direction.normalized();
  const Eigen::Vector3f helper =
      std::abs(d.x()) < 0.9f ? Eigen::Vector3f::UnitX() : Eigen::Vector3f::UnitY();
  const Eigen::Vector3f e1 = d.cross(helper).normalized(), e2 = d.cross(e1).normalized();
  std::vector<OverlayPoint> out;
  // The fovea's ring yellow, the others cyan, the gaze cross white.
  for (std::size_t b = 0; b < bounds_deg.size(); ++b) {
    const float e = DegToRad(bounds_deg[b]);
    const std::array<std::uint8_t, 3> colour = b == 0 ? std::array<std::uint8_t, 3>{255, 220, 0}
                                                      : std::array<std::uint8_t, 3>{0, 220, 255};
    for (int i = 0; i < dots; ++i) {
      const float phi =
          2.0f * static_cast<float>(kPi) * static_cast<float>(i) / static_cast<float>(dots);
      const Eigen::Vector3f ray =
          std::cos(e) * d + std::sin(e) * (std::cos(phi) * e1 + std::sin(phi) * e2);
      out.push_back({eye + distance_m * ray, colour});
    }
  }
  const float arm = DegToRad(0.6f);  // ±0.6°
  for (int i = -6; i <= 6; ++i) {
    const float s = arm * i / 6.0f;
    for (const Eigen::Vector3f& axis : {e1, e2})
      out.push_back({eye + distance_m * (d + s * axis).normalized(), {255, 255, 255}});
  }
  return out;
}

}  // namespace fr::gl
