// ObjectPipeline: one frame's object layer — geometric segments (GeometricSegmenter), the newest
// available detections (AsyncDetector beside the pipeline, or inline when synchronous), semantic
// masks and merging (MaskMerger), stable ids (ObjectTracker).
#pragma once

#include <memory>

#include "core/status.h"
#include "remote_server/objects/async_detector.h"
#include "remote_server/objects/geometric_segmenter.h"
#include "remote_server/objects/mask_merger.h"
#include "remote_server/objects/object_tracker.h"
#include "remote_server/reconstruction/frame_pyramid.h"
#include "remote_server/sources/rgbd_frame.h"

namespace fr::objects {

struct ObjectPipelineOptions {
  GeometricSegmenterOptions geometry;
  MaskMergerOptions merge;
  ObjectTrackerOptions tracking;
  ObjectDetectorOptions detector;  // model_path empty = geometric segments only
  // Detect every frame inline (reproducible tests and benchmarks) instead of beside the pipeline.
  bool synchronous_detection = false;
  // Depth cut-off of the segmentation's vertex map (beyond it pixels are background).
  float max_depth_m = 10.0f;
  // Raw mode: an edge-preserving bilateral filter of the depth (range σ in metres at every depth)
  // before the pyramid's own pre-filter (SegmentationLevel).
  bool smooth_depth = true;
  float smooth_sigma_depth_m = 0.03f;
  Status Validate() const;
};

// The level-0 vertex / normal maps the segmentation works on in raw mode (map mode hands over the
// reconstruction's level 0 instead): the depth filtered by the object layer's own bilateral
// filter (`smooth_sigma_depth_m`, none when `smooth_depth` is off), then the reconstruction's
// pyramid with its pre-filter on inverse depth, to `max_depth_m`. Two filters on purpose: on
// Kinect-noisy depth either one alone leaves more objects merged into the floor or lost to
// specks (docs/objects.md, "The depth filters").
recon::PyramidLevel SegmentationLevel(const RgbdFrame& frame, const ObjectPipelineOptions& options);

class ObjectPipeline {
 public:
  static StatusOr<std::unique_ptr<ObjectPipeline>> Create(const ObjectPipelineOptions& options);

  // `level0` may be null (then built here from the frame).
  StatusOr<FrameObjects> Process(const RgbdFrame& frame,
                                 const recon::PyramidLevel* level0 = nullptr);

  bool has_detector() const { return detector_ != nullptr || async_ != nullptr; }
  const std::vector<std::string>& class_names() const;
  double last_detect_ms() const { return last_detect_ms_; }

 private:
  explicit ObjectPipeline(const ObjectPipelineOptions& options);
  ObjectPipelineOptions options_;
  GeometricSegmenter segmenter_;
  MaskMerger merger_;
  ObjectTracker tracker_;
  std::unique_ptr<ObjectDetector> detector_;  // synchronous
  std::unique_ptr<AsyncDetector> async_;
  std::vector<std::string> names_;
  double last_detect_ms_ = 0.0;
};

}  // namespace fr::objects
