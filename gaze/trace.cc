#include "gaze/trace.h"

#include <algorithm>

#include "gaze/angles.h"

namespace fr::gaze {

std::optional<Eigen::Vector3f> DirectionAt(const Trace& trace, double t_s, double max_gap_s) {
  const auto& s = trace.samples;
  if (s.empty() || t_s < s.front().t_s || t_s > s.back().t_s) return std::nullopt;
  auto it = std::lower_bound(s.begin(), s.end(), t_s,
                             [](const TraceSample& x, double v) { return x.t_s < v; });
  // `it` is the first sample at or after t_s: walk to the valid neighbours on either side.
  auto after = it;
  while (after != s.end() && !after->valid) ++after;
  if (after == s.end()) return std::nullopt;
  if (after->t_s == t_s) return after->direction;
  auto before = it;
  do {
    if (before == s.begin()) return std::nullopt;
    --before;
  } while (!before->valid);
  if (after->t_s - before->t_s > max_gap_s) return std::nullopt;
  const float u = static_cast<float>((t_s - before->t_s) / (after->t_s - before->t_s));
  return Slerp(before->direction, after->direction, u);
}

std::vector<std::size_t> SamplesWithoutShortLosses(const Trace& trace, double max_gap_s) {
  const auto& s = trace.samples;
  std::vector<std::size_t> kept;
  kept.reserve(s.size());
  for (std::size_t i = 0; i < s.size();) {
    if (s[i].valid) {
      kept.push_back(i++);
      continue;
    }
    std::size_t j = i;  // the invalid run [i, j)
    while (j < s.size() && !s[j].valid) ++j;
    const bool bridged = i > 0 && j < s.size() && s[j].t_s - s[i - 1].t_s <= max_gap_s;
    if (!bridged) {
      for (std::size_t k = i; k < j; ++k) kept.push_back(k);
    }
    i = j;
  }
  return kept;
}

std::optional<Eigen::Isometry3f> HeadAt(const Trace& trace, double t_s) {
  const auto& s = trace.samples;
  if (s.empty() || t_s < s.front().t_s || t_s > s.back().t_s) return std::nullopt;
  // The first sample at or after t_s; then the head-carrying samples on either side.
  const auto it = std::lower_bound(s.begin(), s.end(), t_s,
                                   [](const TraceSample& x, double v) { return x.t_s < v; });
  const TraceSample* before = nullptr;
  const TraceSample* after = nullptr;
  for (auto a = it; a != s.end(); ++a) {
    if (a->has_head) {
      after = &*a;
      break;
    }
  }
  if (after != nullptr && after->t_s == t_s) return after->T_world_head;
  for (auto b = it; b != s.begin();) {
    --b;
    if (b->has_head) {
      before = &*b;
      break;
    }
  }
  if (before == nullptr && after == nullptr) return std::nullopt;
  if (before == nullptr) return after->T_world_head;
  if (after == nullptr) return before->T_world_head;
  const float u = static_cast<float>((t_s - before->t_s) / (after->t_s - before->t_s));
  const Eigen::Quaternionf qa(before->T_world_head.linear()), qb(after->T_world_head.linear());
  Eigen::Isometry3f out = Eigen::Isometry3f::Identity();
  out.linear() = qa.slerp(u, qb).toRotationMatrix();
  out.translation() = before->T_world_head.translation() +
                      u * (after->T_world_head.translation() - before->T_world_head.translation());
  return out;
}

Trace WorldGazeTrace(const Trace& trace) {
  Trace out = trace;
  const auto first = std::find_if(trace.samples.begin(), trace.samples.end(),
                                  [](const TraceSample& s) { return s.has_head; });
  if (first == trace.samples.end()) return out;
  const Eigen::Matrix3f start = first->T_world_head.linear();
  for (auto& s : out.samples) {
    if (!s.has_head) continue;
    // The head's turn since the start, applied to the eye-in-head direction.
    s.direction = (start.transpose() * s.T_world_head.linear() * s.direction).normalized();
  }
  out.head_frame = trace.head_frame;
  return out;
}

double MedianIntervalS(const Trace& trace) {
  const auto& s = trace.samples;
  if (s.size() < 2) return 0.0;
  std::vector<double> d(s.size() - 1);
  for (std::size_t i = 1; i < s.size(); ++i) d[i - 1] = s[i].t_s - s[i - 1].t_s;
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return d[d.size() / 2];
}

}  // namespace fr::gaze
