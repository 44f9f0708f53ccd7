// Open3dSource: the Open3D / Redwood RGB-D folder layout (Open3D's tutorials and sample data,
// the Redwood indoor scans, Augmented ICL-NUIM as Open3D's dataset module downloads it):
//   color/ (or colors/, image/, rgb/)   colour images, PNG or JPG
//   depth/                     16-bit depth PNGs (millimetres unless --depth-scale); another
//                              folder with ?depth=NAME (Augmented ICL-NUIM's depth_noisy/)
//   trajectory.log or odometry.log, else one <sequence>-traj.txt (optional)   Redwood log: per
//                              frame a line "id id n" and the 4x4 camera-to-world matrix in
//                              four rows
//   camera_intrinsic.json or intrinsic.json (optional)   as Open3D writes a
//                              PinholeCameraIntrinsic: width, height, intrinsic_matrix (3x3,
//                              column-major); absent: Open3D's PrimeSense default
// Colour and depth are paired by sorted name (digit runs compare as numbers), so the i-th
// colour image goes with the i-th depth image; frame i of the stream keeps the number in its
// depth file's name as RgbdFrame::source_id and the i-th trajectory block as its pose. No
// timestamps: frames are stamped at 30 Hz (the sensors' rate) from their position.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "remote_server/sources/rgbd_source.h"
#include "remote_server/sources/source_options.h"

namespace fr {

class Open3dSource final : public RgbdSource {
 public:
  static StatusOr<std::unique_ptr<Open3dSource>> Open(const std::string& dir,
                                                      const SourceOptions& options,
                                                      const std::string& uri);

  const SourceInfo& info() const override { return info_; }
  StatusOr<RgbdFrame> ReadFrame(std::int64_t index) override;

 private:
  Open3dSource() = default;

  struct Frame {
    std::string colour, depth;  // paths
    std::int64_t number = -1;   // from the depth file's name, -1 without digits
  };
  static constexpr double kRateHz = 30.0;

  SourceInfo info_;
  std::vector<Frame> frames_;
  std::vector<Eigen::Isometry3d> poses_;  // the trajectory's blocks in order (may be empty)
  double depth_scale_ = 1000.0;
};

// Redwood .log trajectory: blocks of a metadata line (three integers) and four rows of four
// numbers, a camera-to-world pose. Errors name file:line. Exposed for tests.
StatusOr<std::vector<Eigen::Isometry3d>> LoadRedwoodLog(const std::string& path);

// Open3D PinholeCameraIntrinsic JSON. Errors name the file and the field.
StatusOr<CameraIntrinsics> LoadOpen3dIntrinsicJson(const std::string& path);

}  // namespace fr
