// OpenCvOdometry: OpenCV contrib's frame-to-frame cv::rgbd::RgbdICPOdometry, with its pose
// chained from a start pose. Measured against FrameToModelTracker in docs/reconstruction.md;
// it is the default tracker of SurfelFusion because it measured better there.
#pragma once

#include <memory>

#include <Eigen/Geometry>

#include "core/camera_intrinsics.h"
#include "remote_server/sources/rgbd_frame.h"

namespace fr::recon {

class OpenCvOdometry {
 public:
  OpenCvOdometry(const CameraIntrinsics& intrinsics, float max_depth_m);
  ~OpenCvOdometry();

  // Estimates the frame's pose from the previous frame's. Returns false when OpenCV reports a
  // failure; the pose is then kept and the frame becomes the new reference.
  bool Step(const RgbdFrame& frame);
  void SetPose(const Eigen::Isometry3d& T_world_camera) { pose_ = T_world_camera; }
  const Eigen::Isometry3d& pose() const { return pose_; }
  bool has_reference() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  Eigen::Isometry3d pose_ = Eigen::Isometry3d::Identity();
};

}  // namespace fr::recon
