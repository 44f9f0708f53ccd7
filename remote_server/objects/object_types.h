// Object-level data shared by segmentation, detection, merging, tracking and streaming
// (thesis Ch. 4).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace fr::objects {

// What an object instance is. kBackground: pixels in no instance (depth edges, dropped small
// components, holes). kStructure: a geometric segment larger than the structure threshold (a
// wall, the floor): an object for streaming and filtering, but never foreground (Algorithm 2).
enum class ObjectKind : std::uint8_t {
  kBackground = 0,
  kSemantic = 1,
  kGeometric = 2,
  kStructure = 3
};
const char* ObjectKindToString(ObjectKind k);
inline bool IsForeground(ObjectKind k) {
  return k == ObjectKind::kSemantic || k == ObjectKind::kGeometric;
}

// One detector output: a box with class and confidence; `mask` (CV_8U, frame size, 255 inside)
// only from instance-segmentation models.
struct Detection {
  int class_id = -1;
  std::string class_name;
  float confidence = 0.0f;
  cv::Rect box;
  cv::Mat mask;
};

struct GeometricSegment {
  int label = 0;  // value in GeometricSegmentation::labels
  cv::Rect box;
  int area = 0;  // pixels
};

struct GeometricSegmentation {
  cv::Mat edges;   // CV_8U, 255 = edge (concave or depth discontinuity) or invalid depth
  cv::Mat labels;  // CV_32S, 0 = none (edge, invalid, dropped), else a kept segment's label
  std::vector<GeometricSegment> segments;
};

// An instance after merging (§4.2.3) and association over time (§4.3).
struct ObjectInstance {
  std::uint32_t id = 0;  // stable over frames; 0 = the background object
  ObjectKind kind = ObjectKind::kBackground;
  int class_id = -1;  // COCO class for semantic instances
  std::string class_name;
  float confidence = 0.0f;
  cv::Rect box;
  int area = 0;
  int geometric_segments = 0;  // geometric masks merged into it (or 1 for a geometric instance)
};

// Per-pixel result of one frame. `instance_map` (CV_16U): index into `instances` (0 = the
// background entry, always present). `in_segment` (CV_8U): 255 where the pixel belongs to a
// kept geometric segment (the GEOM condition's selection).
struct FrameObjects {
  std::int64_t source_index = -1;
  cv::Mat instance_map;
  cv::Mat in_segment;
  std::vector<ObjectInstance> instances;
  double segmentation_ms = 0.0, detection_age_ms = 0.0, merge_ms = 0.0;
  std::int64_t detection_source_index = -1;  // the frame the detections came from (-1 = none)
};

// The object layer of a streamed scene: the frame's instances and, per scene point, the index of
// its instance and whether it lies in a kept geometric segment.
struct SceneObjects {
  std::vector<ObjectInstance> instances;  // [0] = background
  std::vector<std::uint16_t> point_instance;
  std::vector<std::uint8_t> point_in_segment;
  double segmentation_ms = 0.0, merge_ms = 0.0, detect_ms = 0.0;
  std::int64_t detection_source_index = -1;
};

}  // namespace fr::objects
