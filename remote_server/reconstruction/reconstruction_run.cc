#include "remote_server/reconstruction/reconstruction_run.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <future>

#include "core/clock.h"
#include "core/log.h"
#include "core/statistics.h"
#include "core/validate.h"
#include "remote_server/reconstruction/opencv_odometry.h"

namespace fr::recon {

StatusOr<ReconstructionRun> RunReconstruction(RgbdSource* source, SurfelFusion* fusion,
                                              const ReconstructionRunOptions& o) {
  FR_RETURN_IF_ERROR(o.Validate());
  ReconstructionRun run;
  const std::int64_t available = source->info().frame_count;
  std::int64_t end = o.count > 0 ? o.first + o.count : available;
  if (available > 0) end = std::min(end, available);
  if (end <= o.first) {
    return InvalidArgumentError("no frames to reconstruct in [" + std::to_string(o.first) + ", " +
                                std::to_string(end) + ") of " + source->info().uri);
  }
  std::optional<OpenCvOdometry> opencv;
  if (o.compare_opencv) opencv.emplace(source->info().intrinsics, o.fusion.pyramid.max_depth_m);
  std::vector<double> pyr, pred, track, fuse, total, opencv_ms, read, wait;
  bool all_truth = true;
  std::vector<Eigen::Isometry3d> opencv_estimate;
  // Frame i + 1 is read, decoded and prepared (undistortion, pyramid) on a second thread while
  // frame i is tracked and fused: those steps depend on the frame alone, and the second core
  // has idle time while the map's serial parts run.
  struct Loaded {
    StatusOr<RgbdFrame> frame = UnavailableError("not read");
    StatusOr<PreparedFrame> prepared = UnavailableError("not prepared");
    double read_ms = 0.0;
  };
  const auto load = [source, fusion](std::int64_t i) {
    Loaded l;
    StageTimer timer;
    l.frame = source->ReadFrame(i);
    l.read_ms = timer.ElapsedMs();
    if (l.frame.ok()) l.prepared = fusion->Prepare(*l.frame);
    return l;
  };
  const auto started = std::chrono::steady_clock::now();
  std::future<Loaded> next = std::async(std::launch::async, load, o.first);
  for (std::int64_t i = o.first; i < end; ++i) {
    StageTimer wait_timer;
    Loaded loaded = next.get();
    wait.push_back(wait_timer.ElapsedMs());
    read.push_back(loaded.read_ms);
    if (i + 1 < end) next = std::async(std::launch::async, load, i + 1);
    auto& frame = loaded.frame;
    if (!frame.ok()) {
      log::Warn("reconstruction: skipped frame {}: {}", i, frame.status().ToString());
      ++run.bad_frames;
      continue;
    }
    if (!loaded.prepared.ok()) return loaded.prepared.status();
    auto r = fusion->Process(*loaded.prepared);
    if (!r.ok()) return r.status();
    if (r->predicted_all) ++run.predicted_all;
    if (r->lost) {
      ++run.lost;
      log::Warn("reconstruction: tracking lost at frame {}: {}", i, r->lost_reason);
    }
    if (r->relocalised) {
      ++run.relocalised;
      log::Info(
          "reconstruction: frame {} relocalised from keyframe {}, {:.0f} % of its pixels "
          "matching the map (from the motion model's guess: {})",
          i, r->keyframe, 100.0 * r->inlier_fraction, r->rejected_reason);
    }
    log::Debug("reconstruction: frame {}: {}, {:.0f} % of its pixels matching the map", i,
               r->lost ? "lost" : "fused", 100.0 * r->inlier_fraction);
    if (r->features_tried) ++run.feature_tries;
    if (r->recovered) {
      ++run.recovered;
      log::Info(
          "reconstruction: frame {} recovered from the features' motion since the last fused "
          "frame ({} RANSAC inliers), {:.0f} % of its pixels matching the map (from the motion "
          "model's guess: {})",
          i, r->feature_inliers, 100.0 * r->inlier_fraction, r->rejected_reason);
    }
    run.frames.push_back(i);
    run.estimate.push_back(r->T_world_camera.cast<double>());
    if (frame->T_world_camera)
      run.truth.push_back(*frame->T_world_camera);
    else
      all_truth = false;
    pyr.push_back(r->pyramid_ms);
    pred.push_back(r->predict_ms);
    track.push_back(r->track_ms);
    fuse.push_back(r->fuse_ms);
    total.push_back(r->total_ms());
    if (opencv) {
      if (run.frames.size() == 1) opencv->SetPose(run.estimate.front());
      StageTimer timer;
      if (!opencv->Step(*frame)) ++run.opencv_failures;
      opencv_ms.push_back(timer.ElapsedMs());
      opencv_estimate.push_back(opencv->pose());
    }
    if (o.progress) o.progress(i - o.first + 1, end - o.first);
  }
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  run.wall_fps = wall_s > 0 ? static_cast<double>(run.frames.size()) / wall_s : 0.0;
  double sum = 0;
  for (double t : total) sum += t;
  run.fps = sum > 0 ? 1000.0 * total.size() / sum : 0.0;
  run.median = {Median(pyr), Median(pred), Median(track), Median(fuse), Median(total)};
  run.median_read_ms = Median(read);
  run.median_wait_ms = Median(wait);
  run.surfels = fusion->map().size();
  run.keyframes = fusion->keyframes();
  run.stable_surfels = fusion->map().stable_count();
  run.memory_bytes = fusion->map().memory_bytes();
  if (all_truth && run.truth.size() >= 3) {
    FR_ASSIGN_OR_RETURN(TrajectoryError e, CompareTrajectories(run.estimate, run.truth));
    run.error = e;
    if (opencv) {
      FR_ASSIGN_OR_RETURN(TrajectoryError oe, CompareTrajectories(opencv_estimate, run.truth));
      run.opencv_error = oe;
    }
  } else {
    run.truth.clear();
  }
  if (opencv && run.estimate.size() >= 3 && opencv_estimate.size() == run.estimate.size()) {
    FR_ASSIGN_OR_RETURN(TrajectoryError between,
                        CompareTrajectories(run.estimate, opencv_estimate));
    run.versus_opencv = between;
  }
  double osum = 0;
  for (double t : opencv_ms) osum += t;
  run.opencv_fps = osum > 0 ? 1000.0 * opencv_ms.size() / osum : 0.0;
  return run;
}

Status ReconstructionRunOptions::Validate() const {
  FR_RETURN_IF_ERROR(RequireNonNegative("first", static_cast<double>(first)));
  FR_RETURN_IF_ERROR(RequireNonNegative("count (0 = to the end)", static_cast<double>(count)));
  return fusion.Validate();
}

}  // namespace fr::recon
