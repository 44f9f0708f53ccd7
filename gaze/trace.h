// A recorded gaze trace: time-stamped samples of the eye's direction, some of them invalid
// (blinks, the tracker losing the pupil). Parsed by trace_io.h; replayed by RecordedGazeSource,
// classified by event_detector.h and replayed against latency by gaze_eval.h.
#pragma once

#include <optional>
#include <vector>

#include <Eigen/Geometry>

namespace fr::gaze {

struct TraceSample {
  double t_s = 0.0;                                      // from the trace's first row
  Eigen::Vector3f origin = Eigen::Vector3f::Zero();      // eye position (CSV: world; Vive: head, m)
  Eigen::Vector3f direction = Eigen::Vector3f::UnitZ();  // unit; meaningless when !valid
  bool valid = true;
  bool has_head = false;
  Eigen::Isometry3f T_world_head = Eigen::Isometry3f::Identity();
};

// A binocular tracker's rows by which eyes it saw (gaze::CyclopeanGaze combines them).
struct EyeCounts {
  std::size_t binocular = 0, left_only = 0, right_only = 0, lost = 0;
  std::size_t rows() const { return binocular + left_only + right_only + lost; }
};

struct Trace {
  std::vector<TraceSample> samples;  // time strictly increasing
  // Directions are eye-in-head (Vive, scanpath), placed with the client's head pose; otherwise
  // they are world-frame (CSV).
  bool head_frame = false;
  std::optional<EyeCounts> eyes;  // rows of a binocular log (Vive), before stale ones dropped
};

// Longest interval between two valid samples that is still interpolated; longer gaps are
// treated as missing data (a 60 ms gap at 120 Hz is seven lost samples: a blink).
inline constexpr double kMaxInterpolatedGapS = 0.05;

// The direction at `t_s`, spherically interpolated between the valid samples around it; nothing
// when `t_s` lies outside the trace or in a gap longer than `max_gap_s`.
std::optional<Eigen::Vector3f> DirectionAt(const Trace& trace, double t_s,
                                           double max_gap_s = kMaxInterpolatedGapS);

// The samples of `trace` that are not a short loss: an invalid sample whose nearest valid
// samples on either side are at most `max_gap_s` apart is a tracker dropout (one to a few
// samples: a reflection, a flicker), not a blink (100–400 ms), and is left out so that the valid
// samples around it join, as DirectionAt joins them. Indices into trace.samples, increasing.
// The one rule by which every consumer tells a lost sample from a blink: DirectionAt (the
// truth), the event detector, and — causally, once a loss has lasted `max_gap_s` — the
// predictor.
std::vector<std::size_t> SamplesWithoutShortLosses(const Trace& trace,
                                                   double max_gap_s = kMaxInterpolatedGapS);

// The head pose at `t_s` (rotation slerped, position interpolated) from the samples that carry
// one; nothing when none does or `t_s` is outside the trace.
std::optional<Eigen::Isometry3f> HeadAt(const Trace& trace, double t_s);

// The trace with every direction in the world frame: eye-in-head directions turned by their
// sample's head pose (relative to the first one's, so the trace starts looking where it did),
// and the head kept. A trace without head poses is returned as it is.
Trace WorldGazeTrace(const Trace& trace);

// Median interval between consecutive samples (0 for fewer than two samples).
double MedianIntervalS(const Trace& trace);

}  // namespace fr::gaze
