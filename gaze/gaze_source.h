// Gaze sources for the client: where the eye is, where it looks and where the head is, in the
// stream's world frame, as a function of time. Head frames follow the camera convention
// (x right, y down, z forward); T_world_head maps head to world coordinates.
//
//   fixed            the head at its start pose, looking straight ahead (or at a given offset)
//   scanpath[:seed]  synthetic fixations of 200–600 ms joined by main-sequence saccades
//   csv:<file>       "t, ox, oy, oz, dx, dy, dz[, 16 head pose values row-major]" per line
//   vive:<file>      an HTC Vive Pro Eye SRanipal recording (../shared/gaze): the recorded
//                    eye-in-head direction, with the head held at its start pose
//   mouse            the window's cursor (window mode only)
//
// Sample() is thread-safe: the network thread sends gaze while the render thread draws.
#pragma once

#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "core/status.h"
#include "gaze/event_detector.h"
#include "gaze/trace.h"

namespace fr {

struct GazeSample {
  Eigen::Vector3f origin_m = Eigen::Vector3f::Zero();
  Eigen::Vector3f direction = Eigen::Vector3f::UnitZ();  // unit, world frame
  Eigen::Isometry3f T_world_head = Eigen::Isometry3f::Identity();
};

class GazeSource {
 public:
  virtual ~GazeSource() = default;
  // The gaze `t_s` seconds after the client started.
  virtual GazeSample Sample(double t_s) const = 0;
  // Whether a frame displayed `t_s` seconds after the start is seen (gaze::SeenAt: not in a
  // saccade, its suppression or a blink), where the source knows its future (a recording, a
  // scanpath); nothing where it does not (live, the mouse).
  virtual std::optional<bool> SeenAt(double /*t_s*/) const { return std::nullopt; }
};

// Looks along the head's z axis rotated by (yaw, pitch) degrees (x right, y down).
class FixedGazeSource final : public GazeSource {
 public:
  FixedGazeSource(const Eigen::Isometry3f& T_world_head, float yaw_deg = 0, float pitch_deg = 0);
  GazeSample Sample(double t_s) const override;
  // Changes the direction (e.g. a test's gaze jump). Thread-safe.
  void SetAngles(float yaw_deg, float pitch_deg);

 private:
  Eigen::Isometry3f head_;
  mutable std::mutex mutex_;
  float yaw_deg_, pitch_deg_;
};

struct ScanpathOptions {
  std::uint32_t seed = 1;
  double max_eccentricity_deg = 20.0;  // fixation targets within this cone of head forward
  double fixation_min_s = 0.2, fixation_max_s = 0.6;
  double duration_s = 600.0;  // the path is precomputed for this long, then repeats
  Status Validate() const;
};

class ScanpathGazeSource final : public GazeSource {
 public:
  ScanpathGazeSource(const Eigen::Isometry3f& T_world_head, const ScanpathOptions& options);
  GazeSample Sample(double t_s) const override;
  std::optional<bool> SeenAt(double t_s) const override;

  struct Segment {
    double start_s, saccade_end_s, end_s;
    Eigen::Vector3f from, to;  // head-frame unit directions
  };
  const std::vector<Segment>& segments() const { return segments_; }

 private:
  Eigen::Isometry3f head_;
  std::vector<Segment> segments_;
  double period_s_ = 1.0;
};

// A recorded trace (trace_io.h), interpolated between valid samples; holds the last valid
// sample through blinks and after the end. A trace with head poses moves the head as recorded,
// relative to where it started.
class RecordedGazeSource final : public GazeSource {
 public:
  // Eye-in-head traces (trace.head_frame) are placed with `T_world_head` (their start pose).
  RecordedGazeSource(gaze::Trace trace, const Eigen::Isometry3f& T_world_head);
  GazeSample Sample(double t_s) const override;
  std::optional<bool> SeenAt(double t_s) const override;
  const gaze::Trace& trace() const { return trace_; }

 private:
  gaze::Trace trace_;
  gaze::Trace world_;                 // the world gaze (events are judged on what is seen)
  gaze::EventClassification events_;  // of world_
  Eigen::Isometry3f head_;
  std::optional<Eigen::Isometry3f> first_head_;  // the recorded head's first pose
};

// The cursor in window mode: a ray through the given normalised image point.
class MouseGazeSource final : public GazeSource {
 public:
  explicit MouseGazeSource(const Eigen::Isometry3f& T_world_head, float vertical_fov_deg,
                           float aspect);
  GazeSample Sample(double t_s) const override;
  // ndc in [-1, 1], y up (OpenGL window convention); head moves with mouse-look / WASD.
  void SetCursor(float ndc_x, float ndc_y);
  void SetHead(const Eigen::Isometry3f& T_world_head);
  Eigen::Isometry3f head() const;

 private:
  mutable std::mutex mutex_;
  Eigen::Isometry3f head_;
  float tan_half_v_, aspect_;
  float ndc_x_ = 0, ndc_y_ = 0;
};

// Builds a source from its spec (see the file comment). `T_world_head` is the start head pose.
StatusOr<std::unique_ptr<GazeSource>> MakeGazeSource(const std::string& spec,
                                                     const Eigen::Isometry3f& T_world_head);

// The trace of a spec: the file of `vive:` (eye-in-head, with the recorded head poses; see
// gaze::WorldGazeTrace) or `csv:` (its directions as they are, no head), or `fixed`/`scanpath`
// sampled at `rate_hz` for `duration_s` seconds.
StatusOr<gaze::Trace> GazeTraceFromSpec(const std::string& spec, double duration_s = 60.0,
                                        double rate_hz = 120.0);

}  // namespace fr
