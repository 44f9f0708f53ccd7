#include "remote_server/reconstruction/feature_odometry.h"

#include <algorithm>
#include <cmath>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/core/ocl.hpp>
#include <opencv2/features2d.hpp>

#include "core/validate.h"

namespace fr::recon {
namespace {

// ORB and the brute-force matcher ask OpenCV whether OpenCL is active before their CPU paths, and
// the first such question loads the OpenCL ICD loader and a device runtime — seconds of stall in
// the middle of a session on a machine with a GPU driver, for images that are cv::Mat on the CPU
// anyway (and the loaded runtime's dynamic TLS crashed LeakSanitizer's exit scan). The setting is
// per thread: the calling thread's OpenCV calls run on the CPU.
void UseTheCpu() { cv::ocl::setUseOpenCL(false); }

}  // namespace

FeatureOdometry::FeatureOdometry(const FeatureOdometryOptions& options) : options_(options) {}

FeatureView FeatureOdometry::Describe(const PyramidLevel& level) const {
  FeatureView view;
  view.intrinsics = level.intrinsics;
  if (level.intensity.empty()) return view;
  UseTheCpu();
  cv::Mat grey;
  level.intensity.convertTo(grey, CV_8U, 255.0);
  const cv::Ptr<cv::ORB> orb = cv::ORB::create(options_.max_features);
  std::vector<cv::KeyPoint> keypoints;
  orb->detectAndCompute(grey, cv::noArray(), keypoints, view.descriptors);
  view.pixels.reserve(keypoints.size());
  view.points.reserve(keypoints.size());
  for (const cv::KeyPoint& kp : keypoints) {
    view.pixels.push_back(kp.pt);
    const int u = std::clamp(static_cast<int>(std::lround(kp.pt.x)), 0, level.vertex.cols - 1);
    const int v = std::clamp(static_cast<int>(std::lround(kp.pt.y)), 0, level.vertex.rows - 1);
    const cv::Vec3f& p = level.vertex.at<cv::Vec3f>(v, u);
    view.points.emplace_back(p[0], p[1], p[2]);  // z == 0: no depth there
  }
  return view;
}

std::optional<FeatureMotion> FeatureOdometry::Estimate(const FeatureView& reference,
                                                       const FeatureView& frame) const {
  if (reference.empty() || frame.empty()) return std::nullopt;
  // Only the reference's keypoints with depth can be registered (PnP needs their 3-D position).
  std::vector<int> with_depth;
  for (int i = 0; i < static_cast<int>(reference.points.size()); ++i) {
    if (reference.points[static_cast<std::size_t>(i)].z() > 0.0f) with_depth.push_back(i);
  }
  if (static_cast<int>(with_depth.size()) < options_.min_inliers) return std::nullopt;
  cv::Mat train(static_cast<int>(with_depth.size()), reference.descriptors.cols,
                reference.descriptors.type());
  for (int r = 0; r < train.rows; ++r)
    reference.descriptors.row(with_depth[r]).copyTo(train.row(r));

  UseTheCpu();
  cv::BFMatcher matcher(cv::NORM_HAMMING);
  std::vector<std::vector<cv::DMatch>> knn;
  matcher.knnMatch(frame.descriptors, train, knn, 2);
  std::vector<cv::Point3f> object;
  std::vector<cv::Point2f> image;
  for (const auto& m : knn) {
    if (m.size() < 2 || m[0].distance >= options_.ratio * m[1].distance) continue;
    const Eigen::Vector3f& p =
        reference.points[static_cast<std::size_t>(with_depth[m[0].trainIdx])];
    object.emplace_back(p.x(), p.y(), p.z());
    image.push_back(frame.pixels[static_cast<std::size_t>(m[0].queryIdx)]);
  }
  FeatureMotion motion;
  motion.matches = static_cast<int>(object.size());
  if (motion.matches < options_.min_inliers) return std::nullopt;

  const CameraIntrinsics& k = frame.intrinsics;
  const cv::Matx33d K(k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1);
  const double error_px = options_.reprojection_px * k.width / 640.0;
  cv::Mat rvec, tvec;
  std::vector<int> inliers;
  bool solved = false;
  try {
    solved = cv::solvePnPRansac(object, image, K, cv::noArray(), rvec, tvec, false,
                                options_.ransac_iterations, static_cast<float>(error_px), 0.999,
                                inliers, cv::SOLVEPNP_SQPNP);
  } catch (const cv::Exception&) {
    // OpenCV 4.6's SQPnP asserts on some inlier sets (its point-variance and null-space checks;
    // FeatureOdometryTest.ASetSqpnpRefusesIsNoEstimateNotAnException): no estimate, as too few
    // inliers are — never an exception out of the tracker.
    return std::nullopt;
  }
  if (!solved) return std::nullopt;
  motion.inliers = static_cast<int>(inliers.size());
  if (motion.inliers < options_.min_inliers) return std::nullopt;
  cv::Matx33d R_cv;
  cv::Rodrigues(rvec, R_cv);
  Eigen::Matrix3d R;
  cv::cv2eigen(cv::Mat(R_cv), R);
  Eigen::Vector3d t;
  cv::cv2eigen(tvec, t);
  if (!R.allFinite() || !t.allFinite()) return std::nullopt;
  // Every inlier in front of the camera. Reprojection alone cannot tell: the mirror pose that
  // puts a (near-)planar set of points behind the camera projects them to the same pixels, and
  // EPnP's refinement found it on the synthetic room (103 of 103 inliers behind, a 179° error);
  // SQPnP (Terzakis & Lourakis, ECCV 2020) keeps only solutions in front.
  for (int i : inliers) {
    const cv::Point3f& X = object[static_cast<std::size_t>(i)];
    if ((R * Eigen::Vector3d(X.x, X.y, X.z) + t).z() <= 0.0) return std::nullopt;
  }
  // solvePnP maps reference points into the frame: X_frame = R X_reference + t.
  Eigen::Isometry3d T_frame_reference = Eigen::Isometry3d::Identity();
  T_frame_reference.linear() = R;
  T_frame_reference.translation() = t;
  motion.T_reference_frame = T_frame_reference.inverse().cast<float>();
  return motion;
}

Status FeatureOdometryOptions::Validate() const {
  FR_RETURN_IF_ERROR(RequireInRange("features.max_features", max_features, 50, 100000));
  FR_RETURN_IF_ERROR(RequireInRange("features.ratio", ratio, 0.1f, 1.0f));
  FR_RETURN_IF_ERROR(RequirePositive("features.reprojection_px", reprojection_px));
  FR_RETURN_IF_ERROR(RequireInRange("features.ransac_iterations", ransac_iterations, 10, 100000));
  return RequireInRange("features.min_inliers", min_inliers, 6, 100000);
}

}  // namespace fr::recon
