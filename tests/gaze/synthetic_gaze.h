// Hand-built gaze traces with known events, for the detector and predictor tests.
#pragma once

#include <cmath>
#include <random>

#include "gaze/trace.h"

namespace fr::gaze::testing {

// Head-frame direction for yaw (towards +x) and pitch (up, towards −y), degrees.
inline Eigen::Vector3f Direction(double yaw_deg, double pitch_deg) {
  const double y = yaw_deg * M_PI / 180, p = pitch_deg * M_PI / 180;
  return Eigen::Vector3d(std::sin(y) * std::cos(p), -std::sin(p), std::cos(y) * std::cos(p))
      .normalized()
      .cast<float>();
}

// Main-sequence duration (Carpenter 1988) and a smooth (cosine-velocity) profile.
inline double SaccadeDurationS(double amplitude_deg) { return (2.2 * amplitude_deg + 21) / 1000; }
inline double SaccadeFraction(double u) {
  return u <= 0 ? 0 : u >= 1 ? 1 : 0.5 - 0.5 * std::cos(M_PI * u);
}

// Builds a trace sample by sample: yaw/pitch as functions of time, plus isotropic jitter.
class TraceBuilder {
 public:
  explicit TraceBuilder(double rate_hz = 120.0, double jitter_deg = 0.0, unsigned seed = 7)
      : dt_(1.0 / rate_hz), jitter_deg_(jitter_deg), rng_(seed) {}
  // Holds (yaw, pitch) for `duration_s`.
  TraceBuilder& Fixate(double duration_s) { return Move(duration_s, 0, 0, false); }
  // Moves at constant angular speed along yaw.
  TraceBuilder& Pursue(double duration_s, double yaw_speed_deg_s) {
    return Move(duration_s, yaw_speed_deg_s, 0, false);
  }
  // A main-sequence saccade of (dyaw, dpitch) degrees.
  TraceBuilder& Saccade(double dyaw, double dpitch) {
    const double amplitude = std::hypot(dyaw, dpitch);
    const double d = SaccadeDurationS(amplitude), t0 = t_;
    const double y0 = yaw_, p0 = pitch_;
    saccade_onsets_.push_back(t0);
    while (t_ < t0 + d) {
      const double f = SaccadeFraction((t_ - t0) / d);
      Add(y0 + f * dyaw, p0 + f * dpitch, true);
    }
    yaw_ = y0 + dyaw;
    pitch_ = p0 + dpitch;
    return *this;
  }
  // Invalid samples (a blink) for `duration_s`.
  TraceBuilder& Blink(double duration_s) { return Move(duration_s, 0, 0, true); }
  Trace Build() const { return trace_; }
  const std::vector<double>& saccade_onsets() const { return saccade_onsets_; }
  double yaw() const { return yaw_; }
  double pitch() const { return pitch_; }
  double time() const { return t_; }

 private:
  TraceBuilder& Move(double duration_s, double yaw_speed, double pitch_speed, bool invalid) {
    const double end = t_ + duration_s;
    while (t_ < end) {
      Add(yaw_, pitch_, !invalid);
      yaw_ += yaw_speed * dt_;
      pitch_ += pitch_speed * dt_;
    }
    return *this;
  }
  void Add(double yaw, double pitch, bool valid) {
    TraceSample s;
    s.t_s = t_;
    s.valid = valid;
    std::normal_distribution<double> n(0.0, jitter_deg_ / std::sqrt(2.0));
    s.direction = Direction(yaw + (jitter_deg_ > 0 ? n(rng_) : 0.0),
                            pitch + (jitter_deg_ > 0 ? n(rng_) : 0.0));
    trace_.samples.push_back(s);
    t_ += dt_;
  }
  double dt_, jitter_deg_;
  std::mt19937 rng_;
  double t_ = 0, yaw_ = 0, pitch_ = 0;
  Trace trace_{{}, true, std::nullopt};
  std::vector<double> saccade_onsets_;
};

}  // namespace fr::gaze::testing
