// FeatureOdometry: the motion between two RGB-D frames from sparse features — ORB keypoints
// (Rublee et al., ICCV 2011) matched by Hamming distance with Lowe's ratio test, and the
// reference frame's matched keypoints (3-D, from its vertex map) registered to the other frame's
// (2-D) by PnP inside RANSAC (OpenCV's solvePnPRansac, SQPnP on the inliers).
//
// Why a second way to measure motion: the dense trackers (frame-to-model ICP + photometric, and
// OpenCV's RgbdICPOdometry) converge only from a guess within a few centimetres and degrees, so a
// camera that moved further between two frames — a sequence recorded at a few frames/s, frames
// dropped — is lost by both (docs/reconstruction.md: the kitchen every 16th frame, ICL-NUIM every
// 12th). Descriptor matching has no such basin: it finds the same corners wherever they moved, as
// long as the two views overlap. Its estimate is coarse (keypoints are pixel-quantised, depth is
// noisy), so it is used as a first guess for the dense tracker, never as a pose by itself.
#pragma once

#include <optional>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "core/status.h"
#include "remote_server/reconstruction/frame_pyramid.h"

namespace fr::recon {

struct FeatureOdometryOptions {
  int max_features = 1000;  // ORB keypoints per frame (over 8 scales, 1.2 apart)
  // Lowe's ratio: a match is kept when its Hamming distance is below this fraction of the
  // second-best candidate's.
  float ratio = 0.8f;
  // RANSAC: a match is an inlier within this reprojection error, in pixels of a 640-wide image
  // (scaled with the width).
  float reprojection_px = 3.0f;
  int ransac_iterations = 300;
  // Fewer inliers than this: no estimate (a handful of matches fit a wrong motion too).
  int min_inliers = 20;
  Status Validate() const;
};

// One frame's keypoints as matching needs them.
struct FeatureView {
  std::vector<cv::Point2f> pixels;      // keypoint positions
  std::vector<Eigen::Vector3f> points;  // camera frame; z == 0 where the keypoint has no depth
  cv::Mat descriptors;                  // CV_8U, one 32-byte ORB row per keypoint
  CameraIntrinsics intrinsics;
  bool empty() const { return pixels.empty(); }
};

struct FeatureMotion {
  Eigen::Isometry3f T_reference_frame = Eigen::Isometry3f::Identity();  // frame → reference
  int matches = 0;  // after the ratio test, with depth in the reference
  int inliers = 0;
};

class FeatureOdometry {
 public:
  explicit FeatureOdometry(const FeatureOdometryOptions& options = {});

  // The keypoints of level 0 of a frame's pyramid (its intensity and vertex maps).
  FeatureView Describe(const PyramidLevel& level) const;

  // The pose of `frame` in `reference`'s camera frame, or nothing when too few matches agree.
  std::optional<FeatureMotion> Estimate(const FeatureView& reference,
                                        const FeatureView& frame) const;

  const FeatureOdometryOptions& options() const { return options_; }

 private:
  FeatureOdometryOptions options_;
};

}  // namespace fr::recon
