#include "remote_server/sources/tum_layout_writer.h"

#include <cmath>
#include <filesystem>
#include <iomanip>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace fr {
namespace fs = std::filesystem;

StatusOr<std::unique_ptr<TumLayoutWriter>> TumLayoutWriter::Create(
    const std::string& dir, const CameraIntrinsics& intrinsics, double depth_scale) {
  FR_RETURN_IF_ERROR(intrinsics.Validate());
  std::error_code ec;
  fs::create_directories(fs::path(dir) / "rgb", ec);
  fs::create_directories(fs::path(dir) / "depth", ec);
  if (ec) return IoError(dir + ": cannot create directories: " + ec.message());
  auto w = std::unique_ptr<TumLayoutWriter>(new TumLayoutWriter());
  w->dir_ = dir;
  w->depth_scale_ = depth_scale;
  w->associations_.open(fs::path(dir) / "associations.txt", std::ios::trunc);
  if (!w->associations_) return IoError(dir + "/associations.txt: cannot write");
  std::ofstream calib(fs::path(dir) / "calibration.txt", std::ios::trunc);
  calib << std::setprecision(10) << intrinsics.fx << " " << intrinsics.fy << " " << intrinsics.cx
        << " " << intrinsics.cy;
  if (intrinsics.HasDistortion()) {
    calib << " " << intrinsics.k1 << " " << intrinsics.k2 << " " << intrinsics.p1 << " "
          << intrinsics.p2;
  }
  calib << "\n";
  if (!calib) return IoError(dir + "/calibration.txt: cannot write");
  return w;
}

Status TumLayoutWriter::Append(const RgbdFrame& frame) {
  const std::string n = std::to_string(frames_);
  cv::Mat depth_raw(frame.height(), frame.width(), CV_16UC1);
  for (int v = 0; v < frame.height(); ++v) {
    const float* src = frame.depth_m.ptr<float>(v);
    auto* dst = depth_raw.ptr<std::uint16_t>(v);
    for (int u = 0; u < frame.width(); ++u) {
      const double units = std::round(static_cast<double>(src[u]) * depth_scale_);
      dst[u] = (src[u] > 0.0f && units < 65535.0) ? static_cast<std::uint16_t>(units) : 0;
    }
  }
  const std::string depth_rel = "depth/" + n + ".png", rgb_rel = "rgb/" + n + ".png";
  cv::Mat bgr;
  cv::cvtColor(frame.rgb, bgr, cv::COLOR_RGB2BGR);
  if (!cv::imwrite((fs::path(dir_) / depth_rel).string(), depth_raw) ||
      !cv::imwrite((fs::path(dir_) / rgb_rel).string(), bgr)) {
    return IoError(dir_ + ": cannot write frame " + n);
  }
  const double t_s = frame.timestamp_us * 1e-6;
  associations_ << std::fixed << std::setprecision(6) << t_s << " " << depth_rel << " " << t_s
                << " " << rgb_rel << "\n";
  if (frame.T_world_camera) {
    if (!groundtruth_.is_open()) {
      groundtruth_.open(fs::path(dir_) / "groundtruth.txt", std::ios::trunc);
      groundtruth_ << "# timestamp tx ty tz qx qy qz qw (camera to world)\n";
    }
    const Eigen::Quaterniond q(frame.T_world_camera->linear());
    const Eigen::Vector3d t = frame.T_world_camera->translation();
    groundtruth_ << std::fixed << std::setprecision(6) << t_s << std::setprecision(9) << " "
                 << t.x() << " " << t.y() << " " << t.z() << " " << q.x() << " " << q.y() << " "
                 << q.z() << " " << q.w() << "\n";
  }
  associations_.flush();
  if (!associations_) return IoError(dir_ + "/associations.txt: write failed");
  ++frames_;
  return Status::Ok();
}

}  // namespace fr
