// MaskMerger: semantic instance masks from detections, and the merge of geometric and semantic
// masks (thesis §4.2.3) into one instance map per frame.
//
// Semantic masks: a detection's own mask when the model gives one (YOLOv8-seg); otherwise the
// geometric segments that lie mostly (>= segment_inside_fraction of their pixels) inside the
// box; when none does, the depth-consistent pixels of the box (within depth_band of the median
// depth of the box's central half).
//
// Merging: IoU(g, s) = |g ∩ s| / |g ∪ s| for every geometric segment g and semantic mask s; the
// best s with IoU > iou_threshold (0.5) takes g into its instance; otherwise g becomes a new
// geometric instance made of its pixels that no semantic mask claims — or structure, when it
// covers more than structure_fraction of the valid pixels and runs out of the image on two or
// more sides (walls, floor, ceiling).
#pragma once

#include "core/status.h"
#include "remote_server/objects/object_types.h"

namespace fr::objects {

struct MaskMergerOptions {
  float iou_threshold = 0.5f;
  float segment_inside_fraction = 0.5f;
  float depth_band_m = 0.15f;
  float depth_band_relative = 0.1f;
  int min_area = 400;                // instances smaller than this after merging are dropped
  float structure_fraction = 0.10f;  // of the valid pixels
  Status Validate() const;
};

class MaskMerger {
 public:
  explicit MaskMerger(const MaskMergerOptions& options = {});

  // One CV_8U mask (255 inside) per detection, in the detections' order.
  std::vector<cv::Mat> SemanticMasks(const std::vector<Detection>& detections,
                                     const GeometricSegmentation& geometry,
                                     const cv::Mat& depth_m) const;

  // The frame's instances (ids left 0: ObjectTracker assigns them).
  FrameObjects Merge(const std::vector<Detection>& detections,
                     const std::vector<cv::Mat>& semantic_masks,
                     const GeometricSegmentation& geometry, const cv::Mat& depth_m) const;

  static double Iou(const cv::Mat& a, const cv::Mat& b);

 private:
  MaskMergerOptions options_;
};

}  // namespace fr::objects
