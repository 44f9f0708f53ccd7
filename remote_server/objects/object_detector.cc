#include "remote_server/objects/object_detector.h"
#include "core/validate.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>

#include <opencv2/imgproc.hpp>

namespace fr::objects {
namespace {

namespace fs = std::filesystem;

std::vector<std::string> ReadNames(const fs::path& file) {
  std::vector<std::string> names;
  std::ifstream in(file);
  for (std::string line; std::getline(in, line);) {
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
    if (!line.empty()) names.push_back(line);
  }
  return names;
}

// "width=320" / "height=320" of the [net] section of a Darknet cfg.
int CfgInt(const fs::path& cfg, const std::string& key) {
  std::ifstream in(cfg);
  for (std::string line; std::getline(in, line);) {
    line.erase(std::remove_if(line.begin(), line.end(), ::isspace), line.end());
    if (line.rfind(key + "=", 0) == 0) return std::atoi(line.c_str() + key.size() + 1);
  }
  return 0;
}

cv::Rect ClampBox(float cx, float cy, float w, float h, cv::Size frame) {
  const int x0 = std::clamp(static_cast<int>(std::lround(cx - w / 2)), 0, frame.width - 1);
  const int y0 = std::clamp(static_cast<int>(std::lround(cy - h / 2)), 0, frame.height - 1);
  const int x1 = std::clamp(static_cast<int>(std::lround(cx + w / 2)), x0 + 1, frame.width);
  const int y1 = std::clamp(static_cast<int>(std::lround(cy + h / 2)), y0 + 1, frame.height);
  return {x0, y0, x1 - x0, y1 - y0};
}

}  // namespace

StatusOr<std::unique_ptr<ObjectDetector>> ObjectDetector::Load(
    const ObjectDetectorOptions& options) {
  std::unique_ptr<ObjectDetector> d(new ObjectDetector());
  d->options_ = options;
  const fs::path path(options.model_path);
  std::error_code ec;
  if (options.model_path.empty() || !fs::exists(path, ec)) {
    return NotFoundError("detector model '" + options.model_path + "' does not exist");
  }
  fs::path names_file;
  try {
    if (fs::is_directory(path)) {
      fs::path cfg, weights;
      for (const auto& e : fs::directory_iterator(path)) {
        if (e.path().extension() == ".cfg") cfg = e.path();
        if (e.path().extension() == ".weights") weights = e.path();
        if (e.path().extension() == ".onnx" && weights.empty()) weights = e.path();
        if (e.path().extension() == ".names") names_file = e.path();
      }
      if (weights.extension() == ".onnx") {
        d->net_ = cv::dnn::readNetFromONNX(weights.string());
        d->onnx_ = true;
        d->description_ = weights.string();
      } else {
        if (cfg.empty() || weights.empty()) {
          return InvalidArgumentError("detector model directory '" + path.string() +
                                      "' has no Darknet .cfg + .weights pair nor an .onnx file");
        }
        d->net_ = cv::dnn::readNetFromDarknet(cfg.string(), weights.string());
        d->description_ = cfg.string();
        if (d->options_.input_width <= 0) d->options_.input_width = CfgInt(cfg, "width");
        if (d->options_.input_height <= 0) d->options_.input_height = CfgInt(cfg, "height");
      }
    } else if (path.extension() == ".onnx") {
      d->net_ = cv::dnn::readNetFromONNX(path.string());
      d->onnx_ = true;
      d->description_ = path.string();
      if (fs::exists(path.parent_path() / "coco.names"))
        names_file = path.parent_path() / "coco.names";
    } else {
      return InvalidArgumentError("detector model '" + path.string() +
                                  "': expected a Darknet model directory or an .onnx file");
    }
  } catch (const cv::Exception& e) {
    return InvalidArgumentError("detector model '" + path.string() + "' does not load: " + e.msg);
  }
  if (d->net_.empty())
    return InvalidArgumentError("detector model '" + path.string() + "' is empty");
  if (d->options_.input_width <= 0) d->options_.input_width = d->onnx_ ? 640 : 320;
  if (d->options_.input_height <= 0) d->options_.input_height = d->onnx_ ? 640 : 320;
  d->net_.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  d->net_.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
  d->output_names_ = d->net_.getUnconnectedOutLayersNames();
  if (!names_file.empty()) d->names_ = ReadNames(names_file);
  return d;
}

std::vector<Detection> ObjectDetector::DecodeRegionRows(const cv::Mat& rows, cv::Size frame,
                                                        float confidence) {
  std::vector<Detection> out;
  if (rows.dims != 2 || rows.cols < 6) return out;
  for (int i = 0; i < rows.rows; ++i) {
    const float* r = rows.ptr<float>(i);
    if (r[4] < confidence) continue;  // class scores below never pass
    const cv::Mat scores(1, rows.cols - 5, CV_32F, const_cast<float*>(r + 5));
    cv::Point best;
    double score = 0;
    cv::minMaxLoc(scores, nullptr, &score, nullptr, &best);
    if (score < confidence) continue;
    Detection d;
    d.class_id = best.x;
    d.confidence = static_cast<float>(score);
    d.box = ClampBox(r[0] * frame.width, r[1] * frame.height, r[2] * frame.width,
                     r[3] * frame.height, frame);
    out.push_back(d);
  }
  return out;
}

std::vector<Detection> ObjectDetector::DecodeYoloV8Seg(const cv::Mat& output, const cv::Mat& protos,
                                                       cv::Size input, cv::Size frame,
                                                       float confidence) {
  std::vector<Detection> out;
  // output [1, 4 + C + M, A]; protos [1, M, ph, pw]
  if (output.dims != 3 || protos.dims != 4) return out;
  const int features = output.size[1], anchors = output.size[2];
  const int m = protos.size[1], ph = protos.size[2], pw = protos.size[3];
  const int classes = features - 4 - m;
  if (classes <= 0) return out;
  const cv::Mat rows =
      cv::Mat(features, anchors, CV_32F, const_cast<float*>(output.ptr<float>())).t();
  const cv::Mat proto_mat(m, ph * pw, CV_32F, const_cast<float*>(protos.ptr<float>()));
  const float sx = static_cast<float>(frame.width) / input.width;
  const float sy = static_cast<float>(frame.height) / input.height;
  for (int i = 0; i < anchors; ++i) {
    const float* r = rows.ptr<float>(i);
    const cv::Mat scores(1, classes, CV_32F, const_cast<float*>(r + 4));
    cv::Point best;
    double score = 0;
    cv::minMaxLoc(scores, nullptr, &score, nullptr, &best);
    if (score < confidence) continue;
    Detection d;
    d.class_id = best.x;
    d.confidence = static_cast<float>(score);
    d.box = ClampBox(r[0] * sx, r[1] * sy, r[2] * sx, r[3] * sy, frame);
    const cv::Mat coef(1, m, CV_32F, const_cast<float*>(r + 4 + classes));
    const cv::Mat product = coef * proto_mat;
    const cv::Mat logits = product.reshape(1, ph);
    cv::Mat prob;
    cv::exp(-logits, prob);
    prob = 1.0 / (1.0 + prob);
    cv::Mat full;
    cv::resize(prob, full, frame, 0, 0, cv::INTER_LINEAR);
    d.mask = cv::Mat(frame, CV_8U, cv::Scalar(0));
    cv::Mat inside = full(d.box) > 0.5f;
    inside.copyTo(d.mask(d.box));
    out.push_back(d);
  }
  return out;
}

std::vector<Detection> ObjectDetector::NonMaximumSuppression(std::vector<Detection> detections,
                                                             float iou) {
  std::sort(detections.begin(), detections.end(),
            [](const Detection& a, const Detection& b) { return a.confidence > b.confidence; });
  std::vector<Detection> kept;
  for (auto& d : detections) {
    bool suppressed = false;
    for (const auto& k : kept) {
      if (k.class_id != d.class_id) continue;
      const double inter = (k.box & d.box).area();
      const double uni = k.box.area() + d.box.area() - inter;
      if (uni > 0 && inter / uni > iou) {
        suppressed = true;
        break;
      }
    }
    if (!suppressed) kept.push_back(std::move(d));
  }
  return kept;
}

StatusOr<std::vector<Detection>> ObjectDetector::Detect(const cv::Mat& rgb) {
  if (rgb.empty() || rgb.type() != CV_8UC3) {
    return InvalidArgumentError("detector input: expected a CV_8UC3 RGB image");
  }
  const cv::Size input(options_.input_width, options_.input_height);
  std::vector<cv::Mat> outputs;
  try {
    // The frame is RGB already: no channel swap.
    const cv::Mat blob =
        cv::dnn::blobFromImage(rgb, 1.0 / 255.0, input, cv::Scalar(), false, false);
    net_.setInput(blob);
    net_.forward(outputs, output_names_);
  } catch (const cv::Exception& e) {
    return InternalError("detector '" + description_ + "' failed: " + e.msg);
  }
  std::vector<Detection> all;
  if (outputs.size() == 2 && outputs[1].dims == 4 && outputs[0].dims == 3) {
    all = DecodeYoloV8Seg(outputs[0], outputs[1], input, rgb.size(), options_.confidence);
  } else {
    for (const cv::Mat& o : outputs) {
      const cv::Mat rows =
          o.dims == 2 ? o : o.reshape(1, static_cast<int>(o.total() / o.size[o.dims - 1]));
      auto d = DecodeRegionRows(rows, rgb.size(), options_.confidence);
      all.insert(all.end(), d.begin(), d.end());
    }
  }
  all = NonMaximumSuppression(std::move(all), options_.nms_iou);
  for (auto& d : all) {
    d.class_name = d.class_id >= 0 && d.class_id < static_cast<int>(names_.size())
                       ? names_[static_cast<std::size_t>(d.class_id)]
                       : "class_" + std::to_string(d.class_id);
  }
  return all;
}

Status ObjectDetectorOptions::Validate() const {
  FR_RETURN_IF_ERROR(
      RequireInRange("detector.input_width (0 = the model's)", input_width, 0, 4096));
  FR_RETURN_IF_ERROR(
      RequireInRange("detector.input_height (0 = the model's)", input_height, 0, 4096));
  FR_RETURN_IF_ERROR(RequireInRange("detector.confidence", confidence, 0.0, 1.0));
  FR_RETURN_IF_ERROR(RequireInRange("detector.nms_iou", nms_iou, 0.0, 1.0));
  return RequireInRange("detector.threads (0 = OpenCV's default)", threads, 0, 256);
}

}  // namespace fr::objects
