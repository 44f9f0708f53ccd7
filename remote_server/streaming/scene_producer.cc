#include "remote_server/streaming/scene_producer.h"

#include <cstdio>

#include "core/clock.h"
#include "core/log.h"
#include "core/validate.h"
#include "remote_server/objects/object_scene.h"

namespace fr {

SceneProducer::SceneProducer(std::unique_ptr<RgbdSource> source,
                             const SceneProducerOptions& options)
    : source_(std::move(source)), options_(options), projector_(source_->info().intrinsics) {
  if (options_.scene == SceneMode::kMap)
    fusion_ = std::make_unique<recon::SurfelFusion>(options_.fusion);
  if (options_.map_blocks) {
    // Raw frames resample the same surface at a new density with every camera step: what
    // changes a raw block is its coverage; a map block's surfel count is its detail.
    BlockTrackerOptions blocks = options_.blocks;
    blocks.measure = options_.scene == SceneMode::kRaw ? BlockChangeMeasure::kCoverage
                                                       : BlockChangeMeasure::kPoints;
    // Binning is on the capture path of every frame: both cores (BM_BlockTrackerUpdate).
    block_pool_ = std::make_unique<ParallelExecutor>(0);
    block_tracker_ = std::make_unique<BlockTracker>(blocks, block_pool_.get());
  }
}

SceneProducer::~SceneProducer() { Stop(); }

void SceneProducer::Start() {
  if (thread_.joinable()) return;
  thread_ = std::thread([this] { Loop(); });
}

void SceneProducer::Stop() {
  stop_ = true;
  WakeAll();
  if (thread_.joinable()) thread_.join();
}

void SceneProducer::WakeAll() {
  { std::lock_guard<std::mutex> lock(mutex_); }
  cv_.notify_all();
}

std::shared_ptr<const SceneFrame> SceneProducer::WaitNewer(std::uint64_t after,
                                                           const std::atomic<bool>& stop) {
  std::unique_lock<std::mutex> lock(mutex_);
  cv_.wait(lock, [&] { return stop || finished_ || (latest_ && latest_->frame_id > after); });
  if (stop || !latest_ || latest_->frame_id <= after) return nullptr;
  return latest_;
}

std::shared_ptr<const SceneFrame> SceneProducer::Latest() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return latest_;
}

std::optional<Eigen::Isometry3d> SceneProducer::first_pose() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return first_pose_;
}

StatusOr<SceneMode> SceneModeFromString(const std::string& s) {
  if (s == "raw") return SceneMode::kRaw;
  if (s == "map") return SceneMode::kMap;
  return InvalidArgumentError("scene mode '" + s + "': expected 'raw' or 'map'");
}

const char* SceneModeToString(SceneMode mode) { return mode == SceneMode::kMap ? "map" : "raw"; }

void SceneProducer::SetObjectPipeline(std::unique_ptr<objects::ObjectPipeline> pipeline) {
  objects_ = std::move(pipeline);
}

void SceneProducer::Loop() {
  SourcePlayer player(source_.get(), options_.playback, [this](const Status& s) {
    ++skipped_;
    log::Warn("remote_server: skipped bad frame: {}", s.ToString());
  });
  std::uint64_t next_id = 1;
  while (!stop_) {
    auto frame = player.Next();
    if (!frame.ok()) {
      if (frame.status().code() != StatusCode::kOutOfRange) {
        log::Error("remote_server: source stopped: {}", frame.status().ToString());
      }
      break;
    }
    auto scene = std::make_shared<SceneFrame>();
    scene->log_read_ms = static_cast<float>(player.last_read_ms());
    StageTimer convert_timer;
    if (options_.scene == SceneMode::kMap) {
      // Map mode works on the pinhole grid (recon::SurfelFusion); undistorting here once lets
      // the object layer segment and fuse the same pixels.
      *frame = undistorter_.Apply(*frame);
      auto fused = fusion_->Process(*frame);
      if (!fused.ok()) {
        ++skipped_;
        log::Warn("remote_server: frame {} not fused: {}", frame->index, fused.status().ToString());
        continue;
      }
      if (fused->lost) {
        ++lost_;
        scene->tracking_lost = true;
        log::Warn("remote_server: tracking lost at frame {} ({}); pose kept, frame not fused",
                  frame->index, fused->lost_reason);
      }
      // Until the first surfels become stable (about ten frames), the unstable map is all there is.
      const bool stable_only = options_.map_stable_only && fusion_->map().stable_count() > 0;
      if (objects_ != nullptr) {
        if (object_maps_ == nullptr) {
          object_maps_ = std::make_unique<objects::ObjectMaps>(options_.fusion.map);
        }
        if (!fused->lost) {
          // The segmenter smooths the depth its own way (ObjectPipelineOptions); the object maps
          // fuse the fusion's own level-0 maps of this frame instead of building them again.
          const recon::PyramidLevel& level0 = fusion_->last_level0();
          auto objects = objects_->Process(*frame);
          if (objects.ok()) {
            object_maps_->Fuse(level0, frame->rgb, *objects, fused->T_world_camera,
                               static_cast<std::int32_t>(frame->index));
          } else {
            log::Warn("remote_server: frame {} not segmented: {}", frame->index,
                      objects.status().ToString());
          }
        }
        auto layer = std::make_shared<objects::SceneObjects>();
        object_maps_->Extract(options_.map_stable_only, &scene->cloud, layer.get());
        layer->detect_ms = objects_->last_detect_ms();
        scene->objects = std::move(layer);
      } else {
        scene->cloud = fusion_->map().ExtractCloud(stable_only);
      }
      if (block_tracker_ != nullptr) scene->blocks = block_tracker_->Update(scene->cloud);
      frame->T_world_camera = fused->T_world_camera.cast<double>();
    } else if (objects_ != nullptr) {
      projector_.Project(*frame, options_.projection, &scene->cloud, &pixels_);
      scene->capture_spacing = projector_.Spacing(*frame, options_.projection);
      auto objects = objects_->Process(*frame);
      if (objects.ok()) {
        auto layer =
            std::make_shared<objects::SceneObjects>(objects::MakeSceneObjects(*objects, pixels_));
        layer->detect_ms = objects_->last_detect_ms();
        scene->objects = std::move(layer);
      } else {
        log::Warn("remote_server: frame {} not segmented: {}", frame->index,
                  objects.status().ToString());
      }
    } else {
      projector_.Project(*frame, options_.projection, &scene->cloud);
      scene->capture_spacing = projector_.Spacing(*frame, options_.projection);
      if (block_tracker_ != nullptr) {
        // The camera that saw the cloud, in the cloud's frame (world when posed).
        CaptureView view;
        if (options_.projection.world_frame && frame->T_world_camera.has_value()) {
          view.T_camera_world = frame->T_world_camera->inverse().cast<float>();
        }
        view.intrinsics = frame->intrinsics;
        view.min_depth_m = options_.projection.min_depth_m;
        view.max_depth_m = options_.projection.max_depth_m;
        view.spacing = scene->capture_spacing;
        scene->blocks = block_tracker_->Update(scene->cloud, &view);
      }
    }
    if (block_tracker_ != nullptr && !grid_logged_ && scene->blocks != nullptr &&
        !scene->blocks->blocks.empty()) {
      const Eigen::Vector3f& o = block_tracker_->grid_offset_m();
      log::Info("remote_server: block grid of {} m, faces offset by ({:.4f}, {:.4f}, {:.4f}) m",
                block_tracker_->options().block_size_m, o.x(), o.y(), o.z());
      grid_logged_ = true;
    }
    scene->conversion_ms = static_cast<float>(convert_timer.ElapsedMs());
    scene->frame_id = next_id++;
    scene->source_index = frame->index;
    scene->capture_time_us = SteadyNowMicros();
    scene->T_world_camera = frame->T_world_camera;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!first_pose_ && frame->T_world_camera) first_pose_ = frame->T_world_camera;
      latest_ = std::move(scene);
    }
    ++published_;
    cv_.notify_all();
  }
  finished_ = true;
  WakeAll();
}

Status SceneProducerOptions::Validate() const {
  FR_RETURN_IF_ERROR(playback.Validate());
  FR_RETURN_IF_ERROR(projection.Validate());
  if (scene == SceneMode::kMap) FR_RETURN_IF_ERROR(fusion.Validate());
  return map_blocks ? blocks.Validate() : Status::Ok();
}

}  // namespace fr
