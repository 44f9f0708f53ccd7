// AsyncDetector: runs an ObjectDetector beside the capture pipeline so that detection never
// stalls it. Submit() hands over the newest frame (an unstarted older one is replaced, not
// queued); Latest() returns the newest finished result, whatever frame it came from.
#pragma once

#include <condition_variable>
#include <memory>
#include <mutex>
#include <thread>

#include "remote_server/objects/object_detector.h"

namespace fr::objects {

struct DetectionResult {
  std::int64_t source_index = -1;
  std::vector<Detection> detections;
  double detect_ms = 0.0;
  std::int64_t finished_us = 0;  // steady clock
  Status status;
};

class AsyncDetector {
 public:
  explicit AsyncDetector(std::unique_ptr<ObjectDetector> detector);
  ~AsyncDetector();
  AsyncDetector(const AsyncDetector&) = delete;
  AsyncDetector& operator=(const AsyncDetector&) = delete;

  void Submit(std::int64_t source_index, const cv::Mat& rgb);  // copies the image
  std::shared_ptr<const DetectionResult> Latest() const;
  // Blocks until a result for a frame >= source_index exists (tests, synchronous benchmarks).
  std::shared_ptr<const DetectionResult> WaitFor(std::int64_t source_index) const;
  std::int64_t completed() const;

 private:
  void Loop();
  std::unique_ptr<ObjectDetector> detector_;
  mutable std::mutex mutex_;
  mutable std::condition_variable cv_;
  bool stop_ = false;
  bool pending_ = false;
  std::int64_t pending_index_ = -1;
  cv::Mat pending_rgb_;
  std::shared_ptr<const DetectionResult> latest_;
  std::int64_t completed_ = 0;
  std::thread thread_;
};

}  // namespace fr::objects
