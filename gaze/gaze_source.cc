#include "gaze/gaze_source.h"

#include <cmath>
#include <fstream>
#include <random>
#include <sstream>

#include "core/units.h"
#include "core/validate.h"
#include "gaze/angles.h"
#include "gaze/trace_io.h"

namespace fr {
namespace {

Eigen::Vector3f DirectionFromAngles(float yaw_deg, float pitch_deg) {
  // Yaw about the head's y (down) axis towards +x, pitch towards -y (up).
  const float yaw = DegToRad(yaw_deg), pitch = DegToRad(pitch_deg);
  return Eigen::Vector3f(std::sin(yaw) * std::cos(pitch), -std::sin(pitch),
                         std::cos(yaw) * std::cos(pitch))
      .normalized();
}

GazeSample FromHead(const Eigen::Isometry3f& head, const Eigen::Vector3f& dir_head) {
  GazeSample s;
  s.T_world_head = head;
  s.origin_m = head.translation();
  s.direction = (head.linear() * dir_head).normalized();
  return s;
}

using gaze::Slerp;

}  // namespace

FixedGazeSource::FixedGazeSource(const Eigen::Isometry3f& T_world_head, float yaw_deg,
                                 float pitch_deg)
    : head_(T_world_head), yaw_deg_(yaw_deg), pitch_deg_(pitch_deg) {}

GazeSample FixedGazeSource::Sample(double) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return FromHead(head_, DirectionFromAngles(yaw_deg_, pitch_deg_));
}

void FixedGazeSource::SetAngles(float yaw_deg, float pitch_deg) {
  std::lock_guard<std::mutex> lock(mutex_);
  yaw_deg_ = yaw_deg;
  pitch_deg_ = pitch_deg;
}

ScanpathGazeSource::ScanpathGazeSource(const Eigen::Isometry3f& T_world_head,
                                       const ScanpathOptions& o)
    : head_(T_world_head) {
  std::mt19937 rng(o.seed);
  std::uniform_real_distribution<double> fixation(o.fixation_min_s, o.fixation_max_s);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  auto target = [&] {
    // Uniform over the cone's solid angle.
    const double cos_max = std::cos(DegToRad(o.max_eccentricity_deg));
    const double z = cos_max + (1.0 - cos_max) * unit(rng);
    const double phi = 2 * kPi * unit(rng);
    const double r = std::sqrt(1 - z * z);
    return Eigen::Vector3f(static_cast<float>(r * std::cos(phi)),
                           static_cast<float>(r * std::sin(phi)), static_cast<float>(z));
  };
  Eigen::Vector3f current = Eigen::Vector3f::UnitZ();
  double t = 0.0;
  while (t < o.duration_s) {
    const Eigen::Vector3f next = target();
    const double amplitude_deg = RadToDeg(std::acos(std::clamp(current.dot(next), -1.0f, 1.0f)));
    // Main sequence: saccade duration ≈ 2.2 ms/deg + 21 ms (Carpenter 1988).
    const double saccade_s = (2.2 * amplitude_deg + 21.0) / 1000.0;
    segments_.push_back({t, t + saccade_s, t + saccade_s + fixation(rng), current, next});
    t = segments_.back().end_s;
    current = next;
  }
  period_s_ = t;
}

GazeSample ScanpathGazeSource::Sample(double t_s) const {
  const double t = std::fmod(std::max(0.0, t_s), period_s_);
  auto it = std::upper_bound(segments_.begin(), segments_.end(), t,
                             [](double v, const Segment& s) { return v < s.end_s; });
  if (it == segments_.end()) it = segments_.end() - 1;
  Eigen::Vector3f dir = it->to;
  if (t < it->saccade_end_s) {
    // Smooth (cosine) velocity profile through the saccade.
    const double u = (t - it->start_s) / (it->saccade_end_s - it->start_s);
    dir = Slerp(it->from, it->to,
                static_cast<float>(0.5 - 0.5 * std::cos(kPi * std::clamp(u, 0.0, 1.0))));
  }
  return FromHead(head_, dir);
}

std::optional<bool> ScanpathGazeSource::SeenAt(double t_s) const {
  const double t = std::fmod(std::max(0.0, t_s), period_s_);
  for (const Segment& s : segments_) {
    if (s.start_s <= t && t <= s.saccade_end_s + gaze::kSuppressionAfterLandingS) return false;
  }
  return true;
}

RecordedGazeSource::RecordedGazeSource(gaze::Trace trace, const Eigen::Isometry3f& T_world_head)
    : trace_(std::move(trace)),
      world_(gaze::WorldGazeTrace(trace_)),
      events_(gaze::ClassifyEyeMovements(world_)),
      head_(T_world_head) {
  for (const auto& s : trace_.samples) {
    if (s.has_head) {
      first_head_ = s.T_world_head;
      break;
    }
  }
}

std::optional<bool> RecordedGazeSource::SeenAt(double t_s) const {
  if (trace_.samples.empty()) return std::nullopt;
  return gaze::SeenAt(world_, events_, trace_.samples.front().t_s + std::max(0.0, t_s));
}

GazeSample RecordedGazeSource::Sample(double t_s) const {
  const auto& s = trace_.samples;
  // The last valid sample at or before t (the first valid one before the trace's first).
  const double t = s.empty() ? 0.0 : s.front().t_s + std::max(0.0, t_s);
  auto it = std::upper_bound(s.begin(), s.end(), t,
                             [](double v, const gaze::TraceSample& x) { return v < x.t_s; });
  const gaze::TraceSample* held = nullptr;
  for (auto r = it; r != s.begin();) {
    --r;
    if (r->valid) {
      held = &*r;
      break;
    }
  }
  if (held == nullptr) {
    for (auto f = it; f != s.end() && held == nullptr; ++f)
      if (f->valid) held = &*f;
  }
  if (held == nullptr) return FromHead(head_, Eigen::Vector3f::UnitZ());
  const double at = std::min(t, s.back().t_s);
  const Eigen::Vector3f dir = gaze::DirectionAt(trace_, at).value_or(held->direction);
  if (trace_.head_frame) {
    // The recorded head's motion since its first pose, applied to the client's start pose.
    Eigen::Isometry3f head = head_;
    if (const auto recorded = gaze::HeadAt(trace_, at); recorded && first_head_)
      head = head_ * (first_head_->inverse() * *recorded);
    return FromHead(head, dir);
  }
  GazeSample out;
  out.origin_m = held->origin;
  out.direction = dir;
  out.T_world_head = held->has_head ? held->T_world_head : head_;
  if (!held->has_head) out.T_world_head.translation() = out.origin_m;
  return out;
}

MouseGazeSource::MouseGazeSource(const Eigen::Isometry3f& T_world_head, float vertical_fov_deg,
                                 float aspect)
    : head_(T_world_head), tan_half_v_(std::tan(DegToRad(vertical_fov_deg) / 2)), aspect_(aspect) {}

GazeSample MouseGazeSource::Sample(double) const {
  std::lock_guard<std::mutex> lock(mutex_);
  // Through the cursor: image x right, y down in the head's camera frame.
  const Eigen::Vector3f dir(ndc_x_ * tan_half_v_ * aspect_, -ndc_y_ * tan_half_v_, 1.0f);
  return FromHead(head_, dir.normalized());
}

void MouseGazeSource::SetCursor(float x, float y) {
  std::lock_guard<std::mutex> lock(mutex_);
  ndc_x_ = std::clamp(x, -1.0f, 1.0f);
  ndc_y_ = std::clamp(y, -1.0f, 1.0f);
}

void MouseGazeSource::SetHead(const Eigen::Isometry3f& T_world_head) {
  std::lock_guard<std::mutex> lock(mutex_);
  head_ = T_world_head;
}

Eigen::Isometry3f MouseGazeSource::head() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return head_;
}

StatusOr<std::unique_ptr<GazeSource>> MakeGazeSource(const std::string& spec,
                                                     const Eigen::Isometry3f& T_world_head) {
  const auto colon = spec.find(':');
  const std::string kind = spec.substr(0, colon);
  const std::string arg = colon == std::string::npos ? "" : spec.substr(colon + 1);
  if (kind == "fixed") {
    float yaw = 0, pitch = 0;
    if (!arg.empty() && std::sscanf(arg.c_str(), "%f,%f", &yaw, &pitch) != 2) {
      return InvalidArgumentError("gaze 'fixed:" + arg + "': expected fixed:<yaw_deg>,<pitch_deg>");
    }
    return std::unique_ptr<GazeSource>(std::make_unique<FixedGazeSource>(T_world_head, yaw, pitch));
  }
  if (kind == "scanpath") {
    ScanpathOptions o;
    if (!arg.empty()) o.seed = static_cast<std::uint32_t>(std::strtoul(arg.c_str(), nullptr, 10));
    FR_RETURN_IF_ERROR(o.Validate());
    return std::unique_ptr<GazeSource>(std::make_unique<ScanpathGazeSource>(T_world_head, o));
  }
  if (kind == "csv" || kind == "vive") {
    if (arg.empty())
      return InvalidArgumentError("gaze '" + kind + "' needs a file: " + kind + ":<path>");
    auto trace = kind == "csv" ? gaze::LoadGazeCsv(arg) : gaze::LoadViveGaze(arg);
    if (!trace.ok()) return trace.status();
    return std::unique_ptr<GazeSource>(
        std::make_unique<RecordedGazeSource>(std::move(trace).value(), T_world_head));
  }
  return InvalidArgumentError(
      "unknown gaze source '" + spec +
      "' (fixed[:yaw,pitch], scanpath[:seed], csv:<file>, vive:<file>, mouse)");
}

StatusOr<gaze::Trace> GazeTraceFromSpec(const std::string& spec, double duration_s,
                                        double rate_hz) {
  const auto colon = spec.find(':');
  const std::string kind = spec.substr(0, colon);
  const std::string arg = colon == std::string::npos ? "" : spec.substr(colon + 1);
  if (kind == "csv" || kind == "vive") {
    if (arg.empty())
      return InvalidArgumentError("gaze '" + kind + "' needs a file: " + kind + ":<path>");
    auto trace = kind == "csv" ? gaze::LoadGazeCsv(arg) : gaze::LoadViveGaze(arg);
    if (trace.ok() && kind == "csv") {
      // CSV directions are already in the world frame: their head poses do not turn them.
      for (auto& s : trace->samples) s.has_head = false;
    }
    if (trace.ok()) trace->head_frame = true;
    return trace;
  }
  if (kind == "mouse") return InvalidArgumentError("gaze 'mouse' has no trace to replay");
  if (!(rate_hz > 0) || !(duration_s > 0))
    return InvalidArgumentError("gaze trace: rate and duration must be positive");
  FR_ASSIGN_OR_RETURN(auto source, MakeGazeSource(spec, Eigen::Isometry3f::Identity()));
  gaze::Trace trace;
  trace.head_frame = true;
  const int n = static_cast<int>(duration_s * rate_hz) + 1;
  for (int i = 0; i < n; ++i) {
    gaze::TraceSample s;
    s.t_s = i / rate_hz;
    s.direction = source->Sample(s.t_s).direction;
    trace.samples.push_back(s);
  }
  return trace;
}

Status ScanpathOptions::Validate() const {
  FR_RETURN_IF_ERROR(
      RequireInRange("scanpath.max_eccentricity_deg", max_eccentricity_deg, 0.0, 90.0));
  FR_RETURN_IF_ERROR(RequirePositive("scanpath.fixation_min_s", fixation_min_s));
  FR_RETURN_IF_ERROR(
      RequireInRange("scanpath.fixation_max_s", fixation_max_s, fixation_min_s, 60.0));
  return RequireInRange("scanpath.duration_s", duration_s, fixation_max_s, 86400.0);
}

}  // namespace fr
