// SceneProducer: the capture side of the server. One thread plays the source (paced), turns each
// frame into the scene cloud handed to foveation and publishes the newest scene to every client
// pipeline. Raw mode: the frame's back-projected cloud (world frame when the source has poses).
// Map mode: the frame is tracked and fused into the surfel map (SurfelFusion) and the scene is
// the current global map — stable surfels by default — with each surfel's radius.
// Pipelines that fall behind simply see the newest scene next (no queue).
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>

#include <Eigen/Geometry>

#include "core/point_cloud.h"
#include "core/sample_spacing.h"
#include "core/status.h"
#include "remote_server/objects/object_maps.h"
#include "remote_server/objects/object_pipeline.h"
#include "remote_server/reconstruction/surfel_fusion.h"
#include "remote_server/sources/back_projection.h"
#include "remote_server/sources/lens_distortion.h"
#include "remote_server/sources/rgbd_source.h"
#include "remote_server/sources/source_player.h"
#include "remote_server/streaming/map_blocks.h"

namespace fr {

struct SceneFrame {
  std::uint64_t frame_id = 0;        // 1, 2, 3, ... in publication order
  std::int64_t source_index = 0;     // frame index in the source
  std::int64_t capture_time_us = 0;  // steady clock, when the frame became available
  PointCloud cloud;                  // world frame (camera frame without poses)
  // Raw mode: how far apart the camera took the cloud's points (the client's splat sizes);
  // map mode: none (each surfel carries its radius).
  CaptureSpacing capture_spacing;
  std::optional<Eigen::Isometry3d> T_world_camera;
  float log_read_ms = 0.0f;    // reading / decoding / rendering the RGB-D frame
  float conversion_ms = 0.0f;  // back-projection (raw) or tracking + fusion + map (map)
  bool tracking_lost = false;  // map mode: this frame was not fused
  // Raw mode with an object pipeline: each point's instance (null without an object layer).
  std::shared_ptr<const objects::SceneObjects> objects;
  // Block streaming (map mode's delta map, raw mode's shared blocks): the scene in versioned
  // blocks (null otherwise).
  std::shared_ptr<const BlockSnapshot> blocks;
};

enum class SceneMode { kRaw, kMap };
StatusOr<SceneMode> SceneModeFromString(const std::string& s);  // "raw" | "map"
const char* SceneModeToString(SceneMode mode);

struct SceneProducerOptions {
  PlaybackOptions playback;  // rate, range, loop, bad-frame policy
  BackProjectionOptions projection;
  SceneMode scene = SceneMode::kRaw;
  recon::SurfelFusionOptions fusion;  // map mode
  bool map_stable_only = true;        // map mode: stream only stable surfels
  // Also cut the scene into versioned blocks (SceneFrame::blocks): map mode's delta map, and in
  // raw mode (without objects) the shared blocks every client selects levels from.
  bool map_blocks = false;
  BlockTrackerOptions blocks;
  Status Validate() const;
};

class SceneProducer {
 public:
  // `source` is owned by the producer. Start() launches the capture thread.
  SceneProducer(std::unique_ptr<RgbdSource> source, const SceneProducerOptions& options);
  ~SceneProducer();

  // Segment every frame into objects (before Start()). Raw mode labels the frame's points; map
  // mode keeps one surfel map per object (ObjectMaps) and streams their union.
  void SetObjectPipeline(std::unique_ptr<objects::ObjectPipeline> pipeline);
  bool has_objects() const { return objects_ != nullptr; }

  void Start();
  void Stop();

  const SourceInfo& source_info() const { return source_->info(); }

  // Blocks until a scene newer than `after_frame_id` is published, the producer finished, or
  // `stop` becomes true (checked on every wake-up); returns null in the latter two cases.
  std::shared_ptr<const SceneFrame> WaitNewer(std::uint64_t after_frame_id,
                                              const std::atomic<bool>& stop);
  std::shared_ptr<const SceneFrame> Latest() const;
  // Wakes every WaitNewer() so that callers re-check their stop flag.
  void WakeAll();

  bool finished() const { return finished_; }
  std::uint64_t frames_published() const { return published_; }
  std::int64_t frames_skipped() const { return skipped_; }
  std::int64_t frames_lost() const { return lost_; }
  // The first delivered frame's camera pose (the client's default view), if any.
  std::optional<Eigen::Isometry3d> first_pose() const;

 private:
  void Loop();

  std::unique_ptr<RgbdSource> source_;
  SceneProducerOptions options_;
  BackProjector projector_;
  LensUndistorter undistorter_;  // map mode
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> finished_{false};
  std::atomic<std::uint64_t> published_{0};
  std::atomic<std::int64_t> skipped_{0};
  std::atomic<std::int64_t> lost_{0};
  std::unique_ptr<recon::SurfelFusion> fusion_;  // map mode
  std::unique_ptr<objects::ObjectPipeline> objects_;
  std::unique_ptr<objects::ObjectMaps> object_maps_;  // map mode with objects
  std::unique_ptr<ParallelExecutor> block_pool_;      // the block tracker's (before it)
  std::unique_ptr<BlockTracker> block_tracker_;       // block streaming (map and raw mode)
  bool grid_logged_ = false;                          // the block grid's offset, once
  std::vector<std::uint32_t> pixels_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::shared_ptr<const SceneFrame> latest_;
  std::optional<Eigen::Isometry3d> first_pose_;
};

}  // namespace fr
