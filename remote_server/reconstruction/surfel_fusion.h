// SurfelFusion: the reconstruction pipeline of the remote site — each RGB-D frame is tracked
// against the surfel map (or placed at its ground-truth pose) and fused into it.
//
// Pose modes: kTrack estimates every pose with FrameToModelTracker (the first frame anchors the
// map at the source's ground-truth pose when it has one, else at the identity, so that map and
// raw mode share a world frame); kGroundTruth uses the source's poses (the thesis' experiments)
// and reports a frame without one as an error. A frame the tracker rejects is tracked once more
// from the pose of the keyframe it looks most like (relocalisation, FernKeyframes); one rejected
// again is tracked from the motion sparse features measure from the last fused frame
// (FeatureOdometry: a camera that moved further than the dense tracker's basin); one rejected
// again is lost: the motion model's pose, not fused, so a bad frame cannot corrupt the map.
#pragma once

#include <cstdint>
#include <deque>
#include <optional>
#include <string>

#include <Eigen/Geometry>

#include "core/parallel_executor.h"
#include "core/status.h"
#include "remote_server/reconstruction/feature_odometry.h"
#include "remote_server/reconstruction/fern_keyframes.h"
#include "remote_server/reconstruction/frame_pyramid.h"
#include "remote_server/reconstruction/frame_to_model_tracker.h"
#include "remote_server/reconstruction/opencv_odometry.h"
#include "remote_server/reconstruction/surfel_map.h"
#include "remote_server/sources/lens_distortion.h"
#include "remote_server/sources/rgbd_frame.h"

namespace fr::recon {

enum class PoseMode { kTrack, kGroundTruth };
StatusOr<PoseMode> PoseModeFromString(const std::string& s);  // "track" | "gt"

// kFrameToModel (the default): ICP + photometric against the surfel map's prediction; it measured
// better than or equal to kOpenCv, OpenCV contrib's frame-to-frame RgbdICPOdometry, on every
// dataset and faster (docs/reconstruction.md).
enum class TrackerBackend { kOpenCv, kFrameToModel };
StatusOr<TrackerBackend> TrackerBackendFromString(const std::string& s);  // "opencv" | "model"

struct SurfelFusionOptions {
  PoseMode pose = PoseMode::kTrack;
  TrackerBackend tracker_backend = TrackerBackend::kFrameToModel;
  FramePyramidOptions pyramid;
  SurfelMapOptions map;
  TrackerOptions tracker;
  int prediction_splat_px = 2;  // half-width of the surfel splats in the tracking prediction
  // The tracker aligns the frame with the stable map (confidence >= stable_confidence, as
  // ElasticFusion predicts with its confidence threshold): surfels seen only a few times — a
  // moving object's trail, noise, a surface just discovered — are not yet the model, and
  // aligning with them drags the pose along with them (docs/reconstruction.md: the flying ball).
  // While the stable prediction covers less than `min_stable_coverage` of the pixels the frame
  // has depth for (the first frames; a surface explored faster than it becomes stable), every
  // surfel is predicted instead.
  bool predict_stable_only = true;
  float min_stable_coverage = 0.5f;
  // A frame the tracker rejects is not fused; its pose is the motion model's (the last motion
  // continued) for up to this many consecutive rejected frames, then held.
  int max_extrapolated_frames = 5;
  // Relocalisation (frame-to-model tracking only): every tracked frame whose view differs enough
  // from the keyframes' is remembered by its fern code and pose; a frame the tracker rejects is
  // tracked again from the pose of the keyframe that looks most like it, and kept when that
  // estimate passes the health check with at least `relocalised_min_inlier_fraction` of its
  // pixels matching the map (stricter than tracking's: a wrong keyframe must not place a frame).
  bool relocalise = true;
  FernOptions relocalisation;
  float relocalised_min_inlier_fraction = 0.5f;
  // Recovery by features (frame-to-model tracking only): a frame still rejected is tracked once
  // more from the pose FeatureOdometry measures from the last fused frame (ORB + PnP RANSAC), and
  // kept when that estimate passes the tracker's own health check. (No stricter inlier fraction
  // than tracking's, unlike relocalisation: the start is a measured motion, verified by its
  // RANSAC inliers, not a keyframe that only looks alike; 0.35 and 0.5 lost frames that 0.25
  // tracks on the strided kitchen, docs/reconstruction.md.)
  bool recover_by_features = true;
  FeatureOdometryOptions features;
  // A frame the tracker accepts with an inlier fraction below this fraction of the median of the
  // last `inlier_history` fused frames' is checked the same way: tracked again from the features'
  // motion, and that estimate kept when it passes the health check with more pixels matching the
  // map. (A camera that jumped — frames dropped — can converge onto a wrong pose of a scene of
  // planes that still matches half its pixels: the noisy room, 10 frames then 5 skipped, 39 cm off
  // with 54 % matching after 85 % before; docs/reconstruction.md.)
  float suspicious_inlier_drop = 0.75f;
  int inlier_history = 15;
  bool anchor_at_first_ground_truth = true;
  Status Validate() const;
};

struct FusionFrameResult {
  std::int64_t source_index = 0;
  Eigen::Isometry3f T_world_camera = Eigen::Isometry3f::Identity();
  bool lost = false;  // tracking failed: the motion model's pose, frame not fused
  std::string lost_reason;
  // The tracker rejected the frame from the motion model's guess and it was tracked from a
  // keyframe's pose instead (relocalised, fused).
  bool relocalised = false;
  std::size_t keyframe = 0;     // the keyframe it was relocalised from
  std::string rejected_reason;  // why the motion model's guess was rejected
  // The frame was rejected from the motion model's guess (and by relocalisation), or accepted
  // with suspiciously few pixels matching the map, and tracked from the motion sparse features
  // measured from the last fused frame instead (fused).
  bool recovered = false;
  bool features_tried = false;  // rejected or suspicious: the features' motion was measured
  int feature_inliers = 0;      // its RANSAC inliers (0: no motion found)
  float inlier_fraction = 0.0f;
  bool predicted_all = false;  // the stable map covered too little: every surfel was predicted
  FuseStats fuse;
  double pyramid_ms = 0.0, predict_ms = 0.0, track_ms = 0.0, fuse_ms = 0.0;
  double total_ms() const { return pyramid_ms + predict_ms + track_ms + fuse_ms; }
};

// A frame checked, resampled onto the pinhole grid and turned into its pyramid: the part of
// processing that depends on the frame alone.
struct PreparedFrame {
  RgbdFrame frame;  // undistorted
  CameraIntrinsics intrinsics;
  FramePyramid pyramid;
  double pyramid_ms = 0.0;
};

class SurfelFusion {
 public:
  explicit SurfelFusion(const SurfelFusionOptions& options = {}, ParallelExecutor* pool = nullptr);

  // Process(frame) = Process(Prepare(frame)). Prepare touches no map or pose state, so a caller
  // may prepare the next frame on another thread while the current one is processed (one
  // Prepare at a time): RunReconstruction does, and reading, decoding and the pyramid overlap
  // tracking and fusion.
  StatusOr<FusionFrameResult> Process(const RgbdFrame& frame);
  StatusOr<PreparedFrame> Prepare(const RgbdFrame& frame);
  StatusOr<FusionFrameResult> Process(const PreparedFrame& prepared);

  const SurfelMap& map() const { return map_; }
  std::int64_t frames_fused() const { return fused_; }
  std::int64_t frames_lost() const { return lost_; }
  std::int64_t frames_relocalised() const { return relocalised_; }
  std::int64_t frames_recovered() const { return recovered_; }
  std::size_t keyframes() const { return keyframes_.size(); }
  const Eigen::Isometry3f& current_pose() const { return pose_; }
  // The level-0 vertex, normal and intensity maps of the last frame Process() took (pinhole
  // grid, camera frame), so that the object layer segments and fuses the same maps instead of
  // building them again. Empty before the first frame.
  const PyramidLevel& last_level0() const { return level0_; }

 private:
  SurfelFusionOptions options_;
  std::unique_ptr<ParallelExecutor> owned_pool_;
  ParallelExecutor* pool_;
  SurfelMap map_;
  FrameToModelTracker tracker_;
  Status options_status_;  // Validate() of the options: Process() refuses to run on bad ones
  ModelPrediction prediction_;
  PyramidLevel level0_;
  // Renders the map at `T` into prediction_ (the stable surfels, or every surfel where they
  // cover too little of the frame); returns whether every surfel was predicted.
  bool PredictAt(const Eigen::Isometry3f& T, const FramePyramid& pyramid,
                 const CameraIntrinsics& k);
  std::unique_ptr<OpenCvOdometry> odometry_;
  LensUndistorter undistorter_;
  Eigen::Isometry3f pose_ = Eigen::Isometry3f::Identity();
  Eigen::Isometry3f velocity_ = Eigen::Isometry3f::Identity();  // last frame-to-frame motion
  std::int32_t time_ = 0;
  FernKeyframes keyframes_;
  // The frame tracked once more, from the features' motion since the last fused frame (nothing
  // when the features give none); `*feature_inliers` their RANSAC inliers.
  std::optional<TrackResult> TrackFromFeatures(const FramePyramid& pyramid,
                                               const CameraIntrinsics& k, int* feature_inliers);
  // Whether an accepted estimate matches suspiciously fewer pixels than the recent frames did.
  bool Suspicious(const TrackResult& t) const;
  std::deque<float> inlier_history_;  // the last fused frames' inlier fractions
  FeatureOdometry features_;
  PyramidLevel reference_level_;  // level 0 of the last fused frame (shared maps)
  Eigen::Isometry3f reference_pose_ = Eigen::Isometry3f::Identity();
  std::optional<FeatureView> reference_view_;  // its features, described when first needed
  std::int64_t fused_ = 0, lost_ = 0, relocalised_ = 0, recovered_ = 0;
  int consecutive_lost_ = 0;
};

}  // namespace fr::recon
