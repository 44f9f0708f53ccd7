// SyntheticScene: a procedurally modelled room rendered into exact RGB-D frames by ray casting.
//
// The embedded default source: needs no data file and is deterministic for a seed. World frame:
// metres, z up, floor at z = 0, room interior [-3, 3] x [-2.5, 2.5] x [0, 2.8]. Contents:
// textured floor, walls and ceiling; furniture-like boxes against the walls; a table (top and
// four legs) near the centre; and a ball flying through the room on a smooth path (the thesis'
// balloon scene). The camera moves on a smooth loop inside the room looking at its centre.
// Depth is exact (no noise, no quantisation): back-projection lies on the surfaces to float
// precision, which the tests use as an oracle.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "core/camera_intrinsics.h"
#include "core/point_cloud.h"
#include "core/status.h"

namespace fr {

struct SyntheticSceneOptions {
  std::uint32_t seed = 1;       // perturbs furniture placement, colours and the ball's path
  bool with_ball = true;        // false: a fully static scene ("room-static")
  CameraIntrinsics intrinsics;  // default 640x480, 525/525/319.5/239.5
  double rate_hz = 30.0;        // frame rate the trajectory is sampled at
  // > 0: Render() ray casts on threads of this lower scheduling priority (nice value, 1..19).
  // The server's live source: a camera's own hardware makes its frames at no cost to the host,
  // so the emulated sensor should not take the CPU from the pipeline it feeds (docs/rendering.md).
  int render_nice = 0;
  Status Validate() const;
};

class SyntheticScene {
 public:
  // Object ids as written to the label image (0 = no hit).
  enum ObjectId : std::uint16_t {
    kNoObject = 0,
    kFloor = 1,
    kCeiling = 2,
    kWall = 3,  // all four walls
    kTable = 4,
    kFirstBox = 5,  // kFirstBox + i for box i
    kBall = 20,
  };

  struct Box {
    Eigen::Vector3d min, max;
    Rgb8 albedo;
    std::uint16_t id;
  };
  struct Hit {
    double distance = 0.0;  // along the unit ray, metres
    Eigen::Vector3d point = Eigen::Vector3d::Zero();
    Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // facing the ray origin
    std::uint16_t object = kNoObject;
    int box = -1;  // index into boxes() when the hit is a box
  };

  explicit SyntheticScene(const SyntheticSceneOptions& options);

  // Scene names accepted by synthetic:<scene>: "room" (default) and "room-static".
  static StatusOr<SyntheticSceneOptions> OptionsForScene(const std::string& name);

  const SyntheticSceneOptions& options() const { return options_; }
  const std::vector<Box>& boxes() const { return boxes_; }  // table parts and furniture
  // Ball centre at time t_s (seconds); the radius is kBallRadiusM.
  Eigen::Vector3d BallCentre(double t_s) const;
  static constexpr double kBallRadiusM = 0.15;

  // Camera-to-world pose at time t_s (x right, y down, z forward).
  Eigen::Isometry3d CameraPose(double t_s) const;

  // First surface hit by the ray origin + s * dir_unit, s > 0, at time t_s.
  std::optional<Hit> CastRay(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir_unit,
                             double t_s) const;

  // Renders the view from T_world_camera at time t_s: rgb CV_8UC3 (RGB), depth CV_32FC1
  // (metres along the optical axis), labels CV_16UC1 (ObjectId); labels may be null.
  // Uses up to two threads; the output does not depend on the thread count.
  void Render(double t_s, const Eigen::Isometry3d& T_world_camera, cv::Mat* rgb, cv::Mat* depth_m,
              cv::Mat* labels) const;
  // The same through another camera `k` (any size and lens; a viewer's eye, the truth a
  // renderer is measured against). Pixels that see nothing are black with depth 0.
  void Render(double t_s, const Eigen::Isometry3d& T_world_camera, const CameraIntrinsics& k,
              cv::Mat* rgb, cv::Mat* depth_m, cv::Mat* labels) const;

 private:
  // The boxes (and whether the ball) a ray may hit: per screen tile, those whose projected
  // bounds overlap it. Exact: a convex solid in front of the camera projects inside the hull of
  // its projected corners.
  struct Candidates {
    std::vector<int> boxes;
    bool ball = true;
  };
  static constexpr int kTilePx = 16;
  std::vector<Candidates> TileCandidates(double t_s, const Eigen::Isometry3d& T_world_camera,
                                         const CameraIntrinsics& k, int* tiles_x) const;
  std::optional<Hit> CastRayAmong(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir_unit,
                                  double t_s, const Candidates* candidates) const;
  Rgb8 Shade(const Hit& hit, double t_s) const;
  void RenderRows(int row_begin, int row_end, double t_s, const Eigen::Isometry3d& T_world_camera,
                  const CameraIntrinsics& k, const std::vector<Candidates>& tiles, int tiles_x,
                  cv::Mat* rgb, cv::Mat* depth_m, cv::Mat* labels) const;

  SyntheticSceneOptions options_;
  std::vector<Box> boxes_;
  double ball_phase_ = 0.0;
  double camera_phase_ = 0.0;
};

}  // namespace fr
