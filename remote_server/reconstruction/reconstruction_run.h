// RunReconstruction: SurfelFusion over a whole source, with what a user of a SLAM system asks
// for — trajectory error against the source's poses (ATE/RPE), frames per second and the
// time of each stage, the map's size and memory — and, for comparison in the same run,
// OpenCV contrib's frame-to-frame cv::rgbd::RgbdICPOdometry on the same frames.
#pragma once

#include <functional>
#include <optional>
#include <vector>

#include <Eigen/Geometry>

#include "core/status.h"
#include "remote_server/reconstruction/surfel_fusion.h"
#include "remote_server/reconstruction/trajectory_metrics.h"
#include "remote_server/sources/rgbd_source.h"

namespace fr::recon {

struct ReconstructionRunOptions {
  SurfelFusionOptions fusion;
  std::int64_t first = 0;
  std::int64_t count = 0;  // 0 = to the end of the source
  bool compare_opencv = false;
  std::function<void(std::int64_t done, std::int64_t total)> progress;
  Status Validate() const;
};

struct StageMedians {
  double pyramid_ms = 0, predict_ms = 0, track_ms = 0, fuse_ms = 0, total_ms = 0;
};

struct ReconstructionRun {
  std::vector<std::int64_t> frames;         // source indices processed
  std::vector<Eigen::Isometry3d> estimate;  // one per processed frame
  std::vector<Eigen::Isometry3d> truth;     // same length when every frame has a pose
  std::optional<TrajectoryError> error;     // when the source has poses
  std::int64_t lost = 0, bad_frames = 0;
  std::int64_t relocalised = 0;  // frames tracked again from a keyframe after the guess failed
  std::int64_t recovered = 0;    // frames tracked again from the features' motion (then fused)
  std::int64_t feature_tries =
      0;                      // frames whose features' motion was measured (rejected or suspicious)
  std::size_t keyframes = 0;  // keyframes remembered for relocalisation at the end
  std::int64_t predicted_all = 0;  // frames tracked against every surfel (too little stable map)
  double fps = 0;                  // tracking + fusion only (the stages' times, not reading)
  double wall_fps = 0;  // frames processed per second of wall-clock, reading and decoding included
  StageMedians median;
  // Reading a frame (decoding, or rendering a synthetic one), done on a second thread beside
  // the previous frame's tracking and fusion, and how long the pipeline waited for it: a wait
  // near the read time means the source, not the reconstruction, sets the frame rate.
  double median_read_ms = 0, median_wait_ms = 0;
  std::size_t surfels = 0, stable_surfels = 0, memory_bytes = 0;
  // OpenCV's RgbdICPOdometry on the same frames (when requested).
  std::optional<TrajectoryError> opencv_error;
  // The two trackers' trajectories compared with each other (the estimate aligned to OpenCV's),
  // with or without source poses: where two independent trackers agree far more closely than
  // either agrees with the source's poses, those poses are the larger error
  // (docs/reconstruction.md, "How far apart the two trackers are").
  std::optional<TrajectoryError> versus_opencv;
  double opencv_fps = 0;
  std::int64_t opencv_failures = 0;
};

// Processes frames [first, first + count) of `source` into `fusion` (created by the caller so
// that it can write the map afterwards).
StatusOr<ReconstructionRun> RunReconstruction(RgbdSource* source, SurfelFusion* fusion,
                                              const ReconstructionRunOptions& options);

}  // namespace fr::recon
