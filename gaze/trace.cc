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

double MedianIntervalS(const Trace& trace) {
  const auto& s = trace.samples;
  if (s.size() < 2) return 0.0;
  std::vector<double> d(s.size() - 1);
  for (std::size_t i = 1; i < s.size(); ++i) d[i - 1] = s[i].t_s - s[i - 1].t_s;
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return d[d.size() / 2];
}

}  // namespace fr::gaze
