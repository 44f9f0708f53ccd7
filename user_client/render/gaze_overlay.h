// The window's gaze overlay as points in the world: a cross at the gaze point and one ring per
// region bound around it (the fovea's 5°, the parafovea's 8°, ...), placed `distance_m` along
// the gaze so that the renderer draws them like scene points, on top (depth test off).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace fr::gl {

struct OverlayPoint {
  Eigen::Vector3f position;  // world frame
  std::array<std::uint8_t, 3> rgb;
};

// `direction` unit; bounds in degrees, increasing. Each ring has `dots` points at exactly its
// eccentricity from the gaze ray.
std::vector<OverlayPoint> GazeOverlayPoints(const Eigen::Vector3f& eye,
                                            const Eigen::Vector3f& direction,
                                            const std::vector<float>& bounds_deg,
                                            float distance_m = 1.0f, int dots = 180);

}  // namespace fr::gl
