#include "remote_server/reconstruction/opencv_odometry.h"

#include <opencv2/imgproc.hpp>
#include <opencv2/rgbd.hpp>

namespace fr::recon {

struct OpenCvOdometry::Impl {
  cv::Ptr<cv::rgbd::RgbdICPOdometry> odometry;
  cv::Ptr<cv::rgbd::OdometryFrame> previous;
};

OpenCvOdometry::OpenCvOdometry(const CameraIntrinsics& k, float max_depth)
    : impl_(std::make_unique<Impl>()) {
  const cv::Mat K = (cv::Mat_<float>(3, 3) << static_cast<float>(k.fx), 0, static_cast<float>(k.cx),
                     0, static_cast<float>(k.fy), static_cast<float>(k.cy), 0, 0, 1);
  impl_->odometry = cv::makePtr<cv::rgbd::RgbdICPOdometry>(K, 0.1f, max_depth);
}

OpenCvOdometry::~OpenCvOdometry() = default;

bool OpenCvOdometry::has_reference() const { return !impl_->previous.empty(); }

bool OpenCvOdometry::Step(const RgbdFrame& f) {
  cv::Mat grey;
  if (!f.rgb.empty()) {
    cv::cvtColor(f.rgb, grey, cv::COLOR_RGB2GRAY);
  } else {
    grey = cv::Mat(f.depth_m.size(), CV_8UC1, cv::Scalar(0));
  }
  cv::Ptr<cv::rgbd::OdometryFrame> frame =
      cv::makePtr<cv::rgbd::OdometryFrame>(grey, f.depth_m.clone());
  bool ok = true;
  if (impl_->previous) {
    cv::Mat Rt;
    try {
      ok = impl_->odometry->compute(impl_->previous, frame, Rt);
    } catch (const cv::Exception&) {
      ok = false;  // OpenCV's assertions on degenerate frames are a failed step, as false is
    }
    if (ok) {
      // Rt maps points of the source (previous) frame into the destination (current) one.
      Eigen::Matrix4d M;
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) M(r, c) = Rt.at<double>(r, c);
      pose_ = pose_ * Eigen::Isometry3d(M).inverse();
    }
  } else {
    impl_->odometry->prepareFrameCache(frame, cv::rgbd::OdometryFrame::CACHE_ALL);
  }
  impl_->previous = frame;
  return ok;
}

}  // namespace fr::recon
