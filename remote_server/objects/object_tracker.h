// ObjectTracker: stable object ids over a sequence (thesis §4.3). Each frame's instances are
// matched to the previous frame's by mask overlap (IoU of the instance maps, consecutive frames
// move a few pixels at 30 Hz), greedily by IoU, between compatible instances (two semantic ones
// must share their class; a semantic and a geometric one may match, so an object keeps its id
// through a frame where the detector misses it). A matched instance keeps its id; an
// unmatched one gets a new id. An object that leaves the view for more than `memory_frames`
// frames is forgotten. The background keeps id 0.
#pragma once

#include <cstdint>
#include <deque>

#include "core/status.h"
#include "remote_server/objects/object_types.h"

namespace fr::objects {

struct ObjectTrackerOptions {
  float min_iou = 0.3f;
  int memory_frames = 15;
  Status Validate() const;
};

class ObjectTracker {
 public:
  explicit ObjectTracker(const ObjectTrackerOptions& options = {});
  // Assigns `objects->instances[i].id` for i >= 1.
  void Track(FrameObjects* objects);
  std::uint32_t ids_issued() const { return next_id_ - 1; }

 private:
  struct Remembered {
    ObjectInstance instance;
    cv::Mat mask;  // CV_8U, frame size
    int area = 0;
    int age = 0;  // frames since last seen
  };
  ObjectTrackerOptions options_;
  std::vector<Remembered> known_;
  std::uint32_t next_id_ = 1;
};

}  // namespace fr::objects
