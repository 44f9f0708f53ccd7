#include "remote_server/objects/object_tracker.h"
#include "core/validate.h"

#include <algorithm>
#include <tuple>

namespace fr::objects {
namespace {

// Two semantic instances must share their class; otherwise any two objects may match, so that an
// object keeps its id through a frame where the detector misses it (it is geometric meanwhile).
bool Compatible(const ObjectInstance& a, const ObjectInstance& b) {
  if (a.kind == ObjectKind::kSemantic && b.kind == ObjectKind::kSemantic) {
    return a.class_id == b.class_id;
  }
  return a.kind != ObjectKind::kBackground && b.kind != ObjectKind::kBackground;
}

}  // namespace

ObjectTracker::ObjectTracker(const ObjectTrackerOptions& options) : options_(options) {}

void ObjectTracker::Track(FrameObjects* objects) {
  const std::size_t n = objects->instances.size();
  std::vector<cv::Mat> masks(n);
  std::vector<int> areas(n, 0);
  for (std::size_t i = 1; i < n; ++i) {
    masks[i] = objects->instance_map == static_cast<int>(i);
    areas[i] = cv::countNonZero(masks[i]);
  }
  std::vector<std::tuple<double, std::size_t, std::size_t>> pairs;  // iou, current, known
  for (std::size_t i = 1; i < n; ++i) {
    for (std::size_t k = 0; k < known_.size(); ++k) {
      if (!Compatible(objects->instances[i], known_[k].instance)) continue;
      const cv::Rect overlap = objects->instances[i].box & known_[k].instance.box;
      if (overlap.area() == 0) continue;
      const double inter = cv::countNonZero(masks[i](overlap) & known_[k].mask(overlap));
      const double uni = areas[i] + known_[k].area - inter;
      const double iou = uni > 0 ? inter / uni : 0.0;
      if (iou >= options_.min_iou) pairs.emplace_back(iou, i, k);
    }
  }
  std::sort(pairs.begin(), pairs.end(),
            [](const auto& a, const auto& b) { return std::get<0>(a) > std::get<0>(b); });
  std::vector<char> cur_done(n, 0), known_done(known_.size(), 0);
  objects->instances[0].id = 0;
  for (const auto& [iou, i, k] : pairs) {
    if (cur_done[i] || known_done[k]) continue;
    cur_done[i] = known_done[k] = 1;
    objects->instances[i].id = known_[k].instance.id;
  }
  for (std::size_t i = 1; i < n; ++i) {
    if (!cur_done[i]) objects->instances[i].id = next_id_++;
  }
  // Remember: seen now (fresh masks) + unseen ones still within memory.
  std::vector<Remembered> next;
  for (std::size_t i = 1; i < n; ++i)
    next.push_back({objects->instances[i], masks[i], areas[i], 0});
  for (std::size_t k = 0; k < known_.size(); ++k) {
    if (known_done[k] || known_[k].age + 1 > options_.memory_frames) continue;
    Remembered r = std::move(known_[k]);
    ++r.age;
    next.push_back(std::move(r));
  }
  known_ = std::move(next);
}

Status ObjectTrackerOptions::Validate() const {
  FR_RETURN_IF_ERROR(RequireInRange("tracking.min_iou", min_iou, 0.0, 1.0));
  return RequireInRange("tracking.memory_frames", memory_frames, 0, 100000);
}

}  // namespace fr::objects
