#include "remote_server/objects/object_pipeline.h"

#include <utility>

#include <opencv2/imgproc.hpp>

#include "core/clock.h"
#include "core/validate.h"

namespace fr::objects {

ObjectPipeline::ObjectPipeline(const ObjectPipelineOptions& options)
    : options_(options),
      segmenter_(options.geometry),
      merger_(options.merge),
      tracker_(options.tracking) {}

StatusOr<std::unique_ptr<ObjectPipeline>> ObjectPipeline::Create(
    const ObjectPipelineOptions& options) {
  FR_RETURN_IF_ERROR(options.Validate());
  std::unique_ptr<ObjectPipeline> p(new ObjectPipeline(options));
  if (!options.detector.model_path.empty()) {
    FR_ASSIGN_OR_RETURN(auto detector, ObjectDetector::Load(options.detector));
    p->names_ = detector->class_names();
    if (options.synchronous_detection) {
      p->detector_ = std::move(detector);
    } else {
      p->async_ = std::make_unique<AsyncDetector>(std::move(detector));
    }
  }
  return p;
}

recon::PyramidLevel SegmentationLevel(const RgbdFrame& frame,
                                      const ObjectPipelineOptions& options) {
  CameraIntrinsics k = frame.intrinsics;
  k.width = frame.width();
  k.height = frame.height();
  cv::Mat depth;  // not the frame's buffer: the filter does not work in place
  if (options.smooth_depth) {
    // Kinect-class depth noise makes per-pixel normals fold everywhere; a bilateral filter
    // (edge-preserving, as ElasticFusion uses for its vertex maps) keeps the real folds.
    cv::bilateralFilter(frame.depth_m, depth, 5, options.smooth_sigma_depth_m, 4.5);
    depth.setTo(0.0f, frame.depth_m <= 0.0f);
  } else {
    depth = frame.depth_m;
  }
  recon::FramePyramidOptions po;  // the reconstruction's pre-filter stays on
  po.levels = 1;
  po.max_depth_m = options.max_depth_m;
  return std::move(recon::BuildFramePyramid(depth, cv::Mat(), k, po).levels[0]);  // no intensity
}

const std::vector<std::string>& ObjectPipeline::class_names() const { return names_; }

StatusOr<FrameObjects> ObjectPipeline::Process(const RgbdFrame& frame,
                                               const recon::PyramidLevel* level0) {
  if (frame.depth_m.empty() || frame.depth_m.type() != CV_32FC1) {
    return InvalidArgumentError("frame " + std::to_string(frame.index) +
                                ": no CV_32FC1 depth image for segmentation");
  }
  std::vector<Detection> detections;
  std::int64_t detection_index = -1;
  double detection_age_ms = 0.0;
  if (async_ != nullptr && !frame.rgb.empty()) async_->Submit(frame.index, frame.rgb);

  StageTimer timer;
  recon::PyramidLevel own_level;
  if (level0 == nullptr) {
    own_level = SegmentationLevel(frame, options_);
    level0 = &own_level;
  }
  const GeometricSegmentation geometry = segmenter_.Segment(*level0);
  const double segmentation_ms = timer.ElapsedMs();

  if (detector_ != nullptr && !frame.rgb.empty()) {
    const StageTimer detect_timer;
    FR_ASSIGN_OR_RETURN(detections, detector_->Detect(frame.rgb));
    last_detect_ms_ = detect_timer.ElapsedMs();
    detection_index = frame.index;
  } else if (async_ != nullptr) {
    if (auto latest = async_->Latest(); latest != nullptr && latest->status.ok()) {
      detections = latest->detections;
      detection_index = latest->source_index;
      detection_age_ms = static_cast<double>(SteadyNowMicros() - latest->finished_us) / 1000.0;
      last_detect_ms_ = latest->detect_ms;
    }
  }
  timer.Restart();
  const auto masks = merger_.SemanticMasks(detections, geometry, frame.depth_m);
  FrameObjects objects = merger_.Merge(detections, masks, geometry, frame.depth_m);
  tracker_.Track(&objects);
  objects.merge_ms = timer.ElapsedMs();
  objects.segmentation_ms = segmentation_ms;
  objects.source_index = frame.index;
  objects.detection_source_index = detection_index;
  objects.detection_age_ms = detection_age_ms;
  return objects;
}

Status ObjectPipelineOptions::Validate() const {
  FR_RETURN_IF_ERROR(geometry.Validate());
  FR_RETURN_IF_ERROR(merge.Validate());
  FR_RETURN_IF_ERROR(tracking.Validate());
  FR_RETURN_IF_ERROR(detector.Validate());
  FR_RETURN_IF_ERROR(RequirePositive("objects.max_depth_m", max_depth_m));
  return RequirePositive("objects.smooth_sigma_depth_m", smooth_sigma_depth_m);
}

}  // namespace fr::objects
