#include "remote_server/objects/async_detector.h"

#include "core/clock.h"

namespace fr::objects {

AsyncDetector::AsyncDetector(std::unique_ptr<ObjectDetector> detector)
    : detector_(std::move(detector)), thread_([this] { Loop(); }) {}

AsyncDetector::~AsyncDetector() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

void AsyncDetector::Submit(std::int64_t source_index, const cv::Mat& rgb) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    rgb.copyTo(pending_rgb_);
    pending_index_ = source_index;
    pending_ = true;
  }
  cv_.notify_all();
}

std::shared_ptr<const DetectionResult> AsyncDetector::Latest() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return latest_;
}

std::shared_ptr<const DetectionResult> AsyncDetector::WaitFor(std::int64_t source_index) const {
  std::unique_lock<std::mutex> lock(mutex_);
  cv_.wait(lock, [&] { return stop_ || (latest_ && latest_->source_index >= source_index); });
  return latest_;
}

std::int64_t AsyncDetector::completed() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return completed_;
}

void AsyncDetector::Loop() {
  for (;;) {
    cv::Mat rgb;
    std::int64_t index = -1;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      cv_.wait(lock, [&] { return stop_ || pending_; });
      if (stop_) return;
      rgb = std::move(pending_rgb_);
      pending_rgb_ = cv::Mat();
      index = pending_index_;
      pending_ = false;
    }
    auto result = std::make_shared<DetectionResult>();
    result->source_index = index;
    const StageTimer timer;
    auto detections = detector_->Detect(rgb);
    result->detect_ms = timer.ElapsedMs();
    result->finished_us = SteadyNowMicros();
    if (detections.ok()) {
      result->detections = std::move(detections).value();
    } else {
      result->status = detections.status();
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      latest_ = std::move(result);
      ++completed_;
    }
    cv_.notify_all();
  }
}

}  // namespace fr::objects
