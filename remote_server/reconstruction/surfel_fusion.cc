#include "remote_server/reconstruction/surfel_fusion.h"

#include <opencv2/core.hpp>

#include "core/clock.h"
#include "core/statistics.h"
#include "core/units.h"
#include "core/validate.h"

namespace fr::recon {

StatusOr<PoseMode> PoseModeFromString(const std::string& s) {
  if (s == "track") return PoseMode::kTrack;
  if (s == "gt") return PoseMode::kGroundTruth;
  return InvalidArgumentError("pose mode '" + s + "': expected 'track' or 'gt'");
}

StatusOr<TrackerBackend> TrackerBackendFromString(const std::string& s) {
  if (s == "opencv") return TrackerBackend::kOpenCv;
  if (s == "model") return TrackerBackend::kFrameToModel;
  return InvalidArgumentError("tracker '" + s + "': expected 'opencv' or 'model'");
}

SurfelFusion::SurfelFusion(const SurfelFusionOptions& options, ParallelExecutor* pool)
    : options_(options),
      owned_pool_(pool == nullptr ? std::make_unique<ParallelExecutor>() : nullptr),
      pool_(pool != nullptr ? pool : owned_pool_.get()),
      map_(options.map, pool_),
      tracker_(options.tracker, pool_),
      options_status_(options.Validate()),
      keyframes_(options.relocalisation),
      features_(options.features) {}

StatusOr<FusionFrameResult> SurfelFusion::Process(const RgbdFrame& frame) {
  FR_ASSIGN_OR_RETURN(PreparedFrame prepared, Prepare(frame));
  return Process(prepared);
}

StatusOr<PreparedFrame> SurfelFusion::Prepare(const RgbdFrame& input) {
  FR_RETURN_IF_ERROR(options_status_);
  if (input.depth_m.empty() || input.depth_m.type() != CV_32FC1) {
    return InvalidArgumentError("frame " + std::to_string(input.index) +
                                ": no CV_32FC1 depth image");
  }
  if (!input.rgb.empty() &&
      (input.rgb.type() != CV_8UC3 || input.rgb.size() != input.depth_m.size())) {
    return InvalidArgumentError("frame " + std::to_string(input.index) +
                                ": colour image does not match depth");
  }
  if (options_.pose == PoseMode::kGroundTruth && !input.T_world_camera.has_value()) {
    return InvalidArgumentError("frame " + std::to_string(input.index) +
                                " has no ground-truth pose (pose mode 'gt')");
  }
  PreparedFrame p;
  // Every later step — the pyramid's back-projection, the tracker's and the map's projections
  // — uses the pinhole model, so a distorted camera's images are resampled onto the pinhole grid
  // first (the raw cloud's BackProjector undistorts per ray: the same model).
  p.frame = undistorter_.Apply(input);
  StageTimer timer;
  p.intrinsics = p.frame.intrinsics;
  p.intrinsics.width = p.frame.width();
  p.intrinsics.height = p.frame.height();
  // Only the frame-to-model tracker uses the coarse levels; fusion needs level 0 alone.
  FramePyramidOptions pyramid_options = options_.pyramid;
  if (options_.pose == PoseMode::kGroundTruth ||
      options_.tracker_backend == TrackerBackend::kOpenCv) {
    pyramid_options.levels = 1;
  }
  p.pyramid = BuildFramePyramid(p.frame.depth_m, p.frame.rgb, p.intrinsics, pyramid_options);
  p.pyramid_ms = timer.ElapsedMs();
  return p;
}

StatusOr<FusionFrameResult> SurfelFusion::Process(const PreparedFrame& prepared) {
  FR_RETURN_IF_ERROR(options_status_);
  const RgbdFrame& frame = prepared.frame;
  const FramePyramid& pyramid = prepared.pyramid;
  const CameraIntrinsics& k = prepared.intrinsics;
  FusionFrameResult r;
  r.source_index = frame.index;
  r.pyramid_ms = prepared.pyramid_ms;
  const bool has_gt = frame.T_world_camera.has_value();
  if (options_.pose == PoseMode::kGroundTruth && !has_gt) {
    return InvalidArgumentError("frame " + std::to_string(frame.index) +
                                " has no ground-truth pose (pose mode 'gt')");
  }
  level0_ = pyramid.levels[0];  // shares the maps: handed on to the object layer

  Eigen::Isometry3f pose = pose_;
  // Whether the frame before this one was fused (then pose_ is a measured pose, not the motion
  // model's).
  const bool previous_fused = consecutive_lost_ == 0;
  FernCode code;  // the frame's, once computed
  const bool remember_keyframes = options_.relocalise && options_.pose == PoseMode::kTrack &&
                                  options_.tracker_backend == TrackerBackend::kFrameToModel;
  if (options_.pose == PoseMode::kGroundTruth) {
    pose = frame.T_world_camera->cast<float>();
  } else if (time_ == 0 || map_.size() == 0) {
    if (time_ == 0 && has_gt && options_.anchor_at_first_ground_truth)
      pose = frame.T_world_camera->cast<float>();
    if (options_.tracker_backend == TrackerBackend::kOpenCv) {
      odometry_ = std::make_unique<OpenCvOdometry>(k, options_.pyramid.max_depth_m);
      odometry_->SetPose(pose.cast<double>());
      odometry_->Step(frame);  // the reference frame
    }
  } else if (options_.tracker_backend == TrackerBackend::kOpenCv) {
    StageTimer track_timer;
    const bool ok = odometry_->Step(frame);
    r.track_ms = track_timer.ElapsedMs();
    const Eigen::Isometry3f estimate = odometry_->pose().cast<float>();
    const Eigen::Isometry3f motion = pose_.inverse() * estimate;
    const float turn = RadToDeg(Eigen::AngleAxisf(motion.linear()).angle());
    std::string reason;
    if (!ok) {
      reason = "OpenCV odometry found no solution";
    } else if (!estimate.matrix().allFinite()) {
      reason = "the solution diverged";
    } else if (motion.translation().norm() > options_.tracker.max_translation_m) {
      reason = "the estimate jumps " + std::to_string(motion.translation().norm()) + " m";
    } else if (turn > options_.tracker.max_rotation_deg) {
      reason = "the estimate turns " + std::to_string(turn) + " deg";
    }
    if (!reason.empty()) {
      r.lost = true;
      r.lost_reason = reason;
      r.T_world_camera = pose_;
      odometry_->SetPose(pose_.cast<double>());  // the next frame continues from the kept pose
      ++lost_;
      ++time_;
      return r;
    }
    pose = estimate;
  } else {
    // The map is rendered at the first guess (constant velocity), so the solver starts from the
    // identity relative to its prediction. Starting from a relative offset instead (rendering at
    // the previous pose) was measured to amplify small pose errors about threefold per frame on
    // the synthetic room (tests/reconstruction: tracking from identity).
    const Eigen::Isometry3f guess = Orthonormalized(pose_ * velocity_);
    StageTimer predict_timer;
    r.predicted_all = PredictAt(guess, pyramid, k);
    r.predict_ms = predict_timer.ElapsedMs();
    StageTimer track_timer;
    TrackResult t = tracker_.Track(pyramid, prediction_, guess, guess);
    r.track_ms = track_timer.ElapsedMs();
    if (!t.ok && options_.relocalise) {
      code = keyframes_.Encode(frame.rgb, frame.depth_m);
      if (const std::optional<KeyframeMatch> match = keyframes_.Nearest(code)) {
        StageTimer relocalise_timer;
        PredictAt(match->T_world_camera, pyramid, k);
        const TrackResult again =
            tracker_.Track(pyramid, prediction_, match->T_world_camera, match->T_world_camera);
        r.track_ms += relocalise_timer.ElapsedMs();
        if (again.ok && again.inlier_fraction >= options_.relocalised_min_inlier_fraction) {
          r.relocalised = true;
          r.keyframe = match->keyframe;
          r.rejected_reason = t.reason;
          t = again;
        }
      }
    }
    if (options_.recover_by_features && (!t.ok || Suspicious(t))) {
      StageTimer recover_timer;
      r.features_tried = true;
      const std::optional<TrackResult> again = TrackFromFeatures(pyramid, k, &r.feature_inliers);
      r.track_ms += recover_timer.ElapsedMs();
      // A rejected frame takes any estimate that passes the health check, a suspicious one only
      // a better one.
      if (again && again->ok && (!t.ok || again->inlier_fraction > t.inlier_fraction)) {
        r.recovered = true;
        r.rejected_reason =
            t.ok ? "only " + std::to_string(static_cast<int>(100 * t.inlier_fraction)) +
                       "% of the frame's pixels match the map, suspiciously fewer than before"
                 : t.reason;
        t = *again;
      }
    }
    r.inlier_fraction = t.inlier_fraction;
    if (!t.ok) {
      // Fall back to the motion model: the frame is not fused, the camera is assumed to keep
      // its last motion for a few frames (a sensor drop-out, a blurred frame) and to have
      // stopped after that, so the next frame is predicted where the camera most likely is.
      r.lost = true;
      r.lost_reason = t.reason;
      ++consecutive_lost_;
      if (consecutive_lost_ > options_.max_extrapolated_frames) {
        velocity_ = Eigen::Isometry3f::Identity();
      } else {
        pose_ = guess;
      }
      r.T_world_camera = pose_;
      ++lost_;
      ++time_;
      return r;
    }
    consecutive_lost_ = 0;
    pose = t.T_world_camera;
  }
  pose = Orthonormalized(pose);
  velocity_ = pose_.inverse() * pose;
  // After a relocalisation the motion from the last pose is a jump, not a velocity; so is a
  // recovery after lost frames (the last pose was the motion model's).
  if (time_ == 0 || r.relocalised || (r.recovered && !previous_fused)) {
    velocity_ = Eigen::Isometry3f::Identity();
  }
  if (r.relocalised) ++relocalised_;
  if (r.recovered) ++recovered_;
  pose_ = pose;
  r.T_world_camera = pose;
  StageTimer fuse_timer;
  r.fuse = map_.Fuse(pyramid.levels[0], frame.rgb, pose, time_);
  r.fuse_ms = fuse_timer.ElapsedMs();
  reference_level_ = pyramid.levels[0];
  reference_pose_ = pose;
  reference_view_.reset();
  if (r.inlier_fraction > 0.0f) {  // a tracked frame (not the first, not placed at its truth)
    inlier_history_.push_back(r.inlier_fraction);
    while (static_cast<int>(inlier_history_.size()) > options_.inlier_history)
      inlier_history_.pop_front();
  }
  if (remember_keyframes) {
    if (code.empty()) code = keyframes_.Encode(frame.rgb, frame.depth_m);
    keyframes_.AddIfNovel(code, pose);
  }
  ++fused_;
  ++time_;
  return r;
}

std::optional<TrackResult> SurfelFusion::TrackFromFeatures(const FramePyramid& pyramid,
                                                           const CameraIntrinsics& k,
                                                           int* feature_inliers) {
  if (reference_level_.vertex.empty()) return std::nullopt;
  if (!reference_view_) reference_view_ = features_.Describe(reference_level_);
  const std::optional<FeatureMotion> motion =
      features_.Estimate(*reference_view_, features_.Describe(pyramid.levels[0]));
  if (!motion) return std::nullopt;
  *feature_inliers = motion->inliers;
  const Eigen::Isometry3f start = Orthonormalized(reference_pose_ * motion->T_reference_frame);
  PredictAt(start, pyramid, k);
  return tracker_.Track(pyramid, prediction_, start, start);
}

bool SurfelFusion::Suspicious(const TrackResult& t) const {
  // Too few fused frames yet for a median worth comparing with (the map is young).
  if (inlier_history_.size() < 5) return false;
  std::vector<double> recent(inlier_history_.begin(), inlier_history_.end());
  return t.inlier_fraction < options_.suspicious_inlier_drop * Median(std::move(recent));
}

bool SurfelFusion::PredictAt(const Eigen::Isometry3f& T, const FramePyramid& pyramid,
                             const CameraIntrinsics& k) {
  bool stable_only = options_.predict_stable_only;
  map_.Predict(T, k, stable_only, options_.prediction_splat_px, &prediction_);
  if (stable_only) {
    cv::Mat z;
    cv::extractChannel(pyramid.levels[0].vertex, z, 2);
    const int with_depth = cv::countNonZero(z > 0.0f);
    const int predicted = cv::countNonZero(prediction_.index >= 0);
    if (predicted < options_.min_stable_coverage * with_depth) {
      stable_only = false;
      map_.Predict(T, k, stable_only, options_.prediction_splat_px, &prediction_);
    }
  }
  return !stable_only;
}

Status SurfelFusionOptions::Validate() const {
  FR_RETURN_IF_ERROR(pyramid.Validate());
  FR_RETURN_IF_ERROR(map.Validate());
  FR_RETURN_IF_ERROR(tracker.Validate());
  if (tracker_backend == TrackerBackend::kFrameToModel && pose == PoseMode::kTrack &&
      tracker.iterations.size() > static_cast<std::size_t>(pyramid.levels)) {
    return InvalidArgumentError("fusion: the tracker iterates on " +
                                std::to_string(tracker.iterations.size()) +
                                " levels, the pyramid has " + std::to_string(pyramid.levels));
  }
  FR_RETURN_IF_ERROR(RequireInRange("fusion.prediction_splat_px", prediction_splat_px, 0, 16));
  FR_RETURN_IF_ERROR(RequireInRange("fusion.min_stable_coverage", min_stable_coverage, 0.0, 1.0));
  FR_RETURN_IF_ERROR(relocalisation.Validate());
  FR_RETURN_IF_ERROR(features.Validate());
  FR_RETURN_IF_ERROR(
      RequireInRange("fusion.suspicious_inlier_drop", suspicious_inlier_drop, 0.0, 1.0));
  FR_RETURN_IF_ERROR(RequireInRange("fusion.inlier_history", inlier_history, 1, 10000));
  FR_RETURN_IF_ERROR(RequireInRange("fusion.relocalised_min_inlier_fraction",
                                    relocalised_min_inlier_fraction, 0.0, 1.0));
  return RequireInRange("fusion.max_extrapolated_frames", max_extrapolated_frames, 0, 1000);
}

}  // namespace fr::recon
