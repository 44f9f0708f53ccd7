// ObjectDetector: semantic detection through OpenCV DNN (thesis §4.2.1, whose YOLACT role is
// played here by a COCO-80 detector on the CPU).
//
// Model path: a directory holding a Darknet `*.cfg` + `*.weights` pair (e.g.
// ../shared/models/yolo-fastest-1.1-xl) and optionally `coco.names`; or an `.onnx` file (with
// `coco.names` beside it, optionally). Output layouts understood:
//  * YOLO region rows (Darknet): per row cx, cy, w, h (normalised), objectness, class scores;
//  * YOLOv8-seg (ONNX, two outputs): [1, 4 + C + M, A] rows of cx, cy, w, h (input pixels),
//    C class scores and M mask coefficients, plus prototypes [1, M, h, w]; the instance mask is
//    sigmoid(coefficients · prototypes), cropped to the box, > 0.5.
// Detections are kept above `confidence` (the thesis' 0.5) and pass class-wise non-maximum
// suppression.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/dnn.hpp>

#include "core/status.h"
#include "remote_server/objects/object_types.h"

namespace fr::objects {

struct ObjectDetectorOptions {
  std::string model_path;
  int input_width = 0, input_height = 0;  // 0 = from the Darknet cfg, else 320 (ONNX: 640)
  float confidence = 0.5f;
  float nms_iou = 0.45f;
  int threads = 0;  // OpenCV DNN threads; 0 = OpenCV's default
  Status Validate() const;
};

class ObjectDetector {
 public:
  static StatusOr<std::unique_ptr<ObjectDetector>> Load(const ObjectDetectorOptions& options);

  // `rgb` CV_8UC3 in RGB order. Not thread-safe (one network per detector).
  StatusOr<std::vector<Detection>> Detect(const cv::Mat& rgb);

  const std::vector<std::string>& class_names() const { return names_; }
  const std::string& description() const { return description_; }

  // Decodes raw network outputs (exposed for tests of the two layouts).
  static std::vector<Detection> DecodeRegionRows(const cv::Mat& rows, cv::Size frame,
                                                 float confidence);
  static std::vector<Detection> DecodeYoloV8Seg(const cv::Mat& output, const cv::Mat& protos,
                                                cv::Size input, cv::Size frame, float confidence);
  static std::vector<Detection> NonMaximumSuppression(std::vector<Detection> detections, float iou);

 private:
  ObjectDetector() = default;
  ObjectDetectorOptions options_;
  cv::dnn::Net net_;
  std::vector<std::string> output_names_;
  std::vector<std::string> names_;
  std::string description_;
  bool onnx_ = false;
};

}  // namespace fr::objects
