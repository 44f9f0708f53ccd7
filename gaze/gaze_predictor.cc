#include "gaze/gaze_predictor.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/statistics.h"
#include "core/units.h"
#include "core/validate.h"
#include "gaze/angles.h"

namespace fr::gaze {

const char* PredictionMethodName(PredictionMethod m) {
  switch (m) {
    case PredictionMethod::kNone:
      return "none";
    case PredictionMethod::kVelocity:
      return "velocity";
    case PredictionMethod::kSaccade:
      return "saccade";
  }
  return "?";
}

StatusOr<PredictionMethod> PredictionMethodFromString(const std::string& s) {
  for (PredictionMethod m :
       {PredictionMethod::kNone, PredictionMethod::kVelocity, PredictionMethod::kSaccade}) {
    if (s == PredictionMethodName(m)) return m;
  }
  return InvalidArgumentError("unknown gaze prediction '" + s + "' (none, velocity, saccade)");
}

GazePredictor::GazePredictor(PredictionMethod method, const PredictorOptions& options)
    : method_(method), o_(options) {}

double GazePredictor::MainSequenceAmplitudeDeg(double peak_deg_s) const {
  const double v = std::min(peak_deg_s, 0.95 * o_.main_sequence_vmax_deg_s);
  return -o_.main_sequence_ac_deg * std::log(1.0 - v / o_.main_sequence_vmax_deg_s);
}

double GazePredictor::main_sequence_scale() const {
  if (landed_.size() < 3) return 1.0;
  std::vector<double> ratios;
  for (const Landed& l : landed_) {
    const double prior = MainSequenceAmplitudeDeg(l.peak_deg_s);
    if (prior > 0.1) ratios.push_back(l.amplitude_deg / prior);
  }
  if (ratios.size() < 3) return 1.0;
  std::nth_element(ratios.begin(), ratios.begin() + ratios.size() / 2, ratios.end());
  return std::clamp(ratios[ratios.size() / 2], 0.5, 3.0);
}

double GazePredictor::TypicalAmplitudeDeg() const {
  if (landed_.size() < 3) return o_.typical_saccade_deg;
  std::vector<double> a;
  for (const Landed& l : landed_) a.push_back(l.amplitude_deg);
  return Summarise(a).median;
}

void GazePredictor::Observe(double t_s, const Eigen::Vector3f& direction, bool valid) {
  if (!valid) {
    // A loss is a blink once it has lasted longer than max_gap_s (SamplesWithoutShortLosses
    // bridges shorter ones offline): until then the newest sample holds, as it is. A blink
    // ends whatever the eye was doing; the next sample starts afresh.
    if (history_.empty() || t_s - history_.back().t_s > o_.max_gap_s) {
      in_saccade_ = false;
      suspected_onset_ = false;
      blinking_ = true;
    }
    return;
  }
  if (blinking_) {  // the eye reopened: the uncertainty decays from the blink's
    blinking_ = false;
    landed_t_s_ = t_s;
    landed_uncertainty_deg_ = std::min(o_.max_uncertainty_deg, o_.blink_uncertainty_deg);
  }
  if (!history_.empty() && t_s - history_.back().t_s > o_.max_gap_s) {
    history_.clear();
    speeds_.clear();
    in_saccade_ = false;
  }
  if (!history_.empty() && t_s <= history_.back().t_s) return;  // out of order: ignore
  history_.push_back({t_s, direction.normalized()});
  const double keep_s = std::max(o_.velocity_window_s, 0.1);
  while (history_.size() > 3 && history_.front().t_s < t_s - keep_s) history_.pop_front();
  if (method_ != PredictionMethod::kSaccade || history_.size() < 2) return;

  // Speed over the newest three samples (a fitted line: a single jittery sample is no onset).
  const std::size_t m = std::min<std::size_t>(3, history_.size());
  std::vector<double> t;
  std::vector<Eigen::Vector3f> d;
  for (std::size_t k = history_.size() - m; k < history_.size(); ++k) {
    t.push_back(history_[k].t_s);
    d.push_back(history_[k].direction);
  }
  const Sample& prev = history_[history_.size() - 2];
  const Sample& cur = history_.back();
  const double speed = FittedSpeedDegS(t, d, cur.direction);
  // In flight the eye outruns the jitter many times over: the newest interval's own speed
  // follows the profile more closely than the fitted line, which lags by a sample.
  const double interval_speed = AngleDeg(prev.direction, cur.direction) / (cur.t_s - prev.t_s);
  if (!in_saccade_) {
    std::vector<double> before;
    for (const auto& [ts, v] : speeds_) before.push_back(v);
    const SaccadeThresholds th = ThresholdsOverBaseline(BaselineSpeedDegS(before), o_.events);
    speeds_.emplace_back(cur.t_s, speed);
    while (!speeds_.empty() && speeds_.front().first < cur.t_s - o_.events.baseline_window_s)
      speeds_.pop_front();
    // A fast interval alone also starts a saccade when it is far above the threshold: the fit
    // lags a sample behind, and at 120 Hz a sample is a quarter of a small saccade.
    suspected_onset_ = interval_speed > th.onset_deg_s;
    if (speed > th.onset_deg_s || interval_speed > 2.0 * th.onset_deg_s) {
      suspected_onset_ = false;
      in_saccade_ = true;
      offset_threshold_deg_s_ = th.offset_deg_s;
      // The onset: the newest sample before the eye left (the start of the fitted window).
      onset_t_s_ = history_[history_.size() - m].t_s;
      onset_direction_ = history_[history_.size() - m].direction;
      peak_deg_s_ = std::max(speed, interval_speed);
      covered_at_peak_deg_ = 0.5 * (AngleDeg(onset_direction_, prev.direction) +
                                    AngleDeg(onset_direction_, cur.direction));
      peak_passed_ = false;
    }
    return;
  }
  const double covered = AngleDeg(onset_direction_, cur.direction);
  if (interval_speed > peak_deg_s_) {
    peak_deg_s_ = interval_speed;
    // The fitted speed belongs to the window's middle.
    covered_at_peak_deg_ = 0.5 * (AngleDeg(onset_direction_, prev.direction) + covered);
  } else if (interval_speed < 0.85 * peak_deg_s_) {
    peak_passed_ = true;
  }
  if (speed < offset_threshold_deg_s_ || cur.t_s - onset_t_s_ > o_.events.max_saccade_s) {
    speeds_.clear();  // the baseline starts afresh after the saccade
    in_saccade_ = false;
    landed_.push_back({peak_deg_s_, covered});
    if (landed_.size() > 20) landed_.pop_front();
    landed_t_s_ = cur.t_s;
    landed_uncertainty_deg_ =
        std::min(o_.max_uncertainty_deg,
                 o_.uncertainty_base_deg + o_.uncertainty_share_after_peak * covered);
  }
}

GazePrediction GazePredictor::Extrapolate(double target_t_s) const {
  GazePrediction p;
  if (history_.empty()) return p;
  p.valid = true;
  const Sample& newest = history_.back();
  p.direction = newest.direction;
  if (method_ == PredictionMethod::kNone || history_.size() < 2) return p;
  // Least-squares angular velocity over the window, in the tangent plane at the newest sample.
  Eigen::Vector3f e1, e2;
  TangentBasis(newest.direction, &e1, &e2);
  std::vector<double> t;
  std::vector<Eigen::Vector3f> d;
  for (const Sample& s : history_) {
    if (s.t_s < newest.t_s - o_.velocity_window_s) continue;
    t.push_back(s.t_s);
    d.push_back(s.direction);
  }
  if (t.size() < 2) return p;
  const Eigen::Vector2d omega = FittedVelocityDegS(t, d, newest.direction, e1, e2);
  if (omega.norm() < o_.fixation_deadband_deg_s) return p;
  const double h = std::clamp(target_t_s - newest.t_s, 0.0, o_.max_extrapolation_s);
  p.direction = ExpMapDeg(newest.direction, e1, e2, omega * h);
  return p;
}

GazePrediction GazePredictor::PredictSaccade(double target_t_s) const {
  GazePrediction p;
  if (history_.empty()) return p;
  if (o_.extrapolate_outside_saccades || in_saccade_) {
    p = Extrapolate(target_t_s);
  } else {
    p.valid = true;
    p.direction = history_.back().direction;
  }
  const Sample& cur = history_.back();
  if (blinking_) {
    p.uncertainty_deg = std::min(o_.max_uncertainty_deg, o_.blink_uncertainty_deg);
    return p;
  }
  if (!in_saccade_) {
    if (landed_t_s_ >= 0) {
      p.uncertainty_deg =
          landed_uncertainty_deg_ * std::exp(-(cur.t_s - landed_t_s_) / o_.landing_decay_s);
      if (p.uncertainty_deg < 0.05) p.uncertainty_deg = 0.0;
    }
    // One fast interval that is not yet a saccade: the eye may have just left. Widened by what
    // a saccade of this viewer's typical amplitude would need before its peak is seen.
    if (suspected_onset_ && o_.widen_on_suspected_onset) {
      p.uncertainty_deg = std::max(
          p.uncertainty_deg, std::min(o_.max_uncertainty_deg,
                                      o_.uncertainty_base_deg + o_.uncertainty_share_before_peak *
                                                                    TypicalAmplitudeDeg()));
    }
    return p;
  }
  // In flight: the landing amplitude from the main sequence and, once the peak has passed, from
  // the distance covered at the peak (a main-sequence profile peaks near 45 % of its amplitude).
  const double covered = AngleDeg(onset_direction_, cur.direction);
  const double from_peak = main_sequence_scale() * MainSequenceAmplitudeDeg(peak_deg_s_);
  double amplitude = 0;
  if (peak_passed_) {
    amplitude = std::max(covered, 0.5 * (from_peak + covered_at_peak_deg_ / 0.45));
  } else {
    amplitude = std::max({covered, from_peak, 2.0 * covered_at_peak_deg_});
  }
  const double duration = o_.duration_base_s + o_.duration_per_deg_s * amplitude;
  const double u = std::clamp((target_t_s - onset_t_s_) / duration, 0.0, 1.0);
  const double along = std::max(covered, amplitude * (0.5 - 0.5 * std::cos(kPi * u)));
  p.direction = Rotate(onset_direction_, cur.direction, along);
  p.in_saccade = true;
  const double share =
      peak_passed_ ? o_.uncertainty_share_after_peak : o_.uncertainty_share_before_peak;
  p.uncertainty_deg = std::min(o_.max_uncertainty_deg, o_.uncertainty_base_deg + share * amplitude);
  return p;
}

GazePrediction GazePredictor::Predict(double target_t_s) const {
  GazePrediction p =
      method_ == PredictionMethod::kSaccade ? PredictSaccade(target_t_s) : Extrapolate(target_t_s);
  if (p.valid) {
    const double margin = o_.MarginDeg(target_t_s - history_.back().t_s);
    p.uncertainty_deg =
        std::min(std::max(o_.max_uncertainty_deg, margin), std::max(p.uncertainty_deg, margin));
  }
  return p;
}

Eigen::Isometry3f ExtrapolatePose(const Eigen::Isometry3f& a, double ta_s,
                                  const Eigen::Isometry3f& b, double tb_s, double t_s) {
  if (!(tb_s > ta_s) || !(t_s > tb_s)) return b;
  const double k = (t_s - tb_s) / (tb_s - ta_s);
  const Eigen::Quaternionf qa(a.linear()), qb(b.linear());
  const Eigen::AngleAxisf turn(qa.conjugate() * qb);  // a -> b, in a's frame
  const float angle = std::min(static_cast<float>(turn.angle() * k), static_cast<float>(kPi / 6));
  Eigen::Vector3f step = (b.translation() - a.translation()) * static_cast<float>(k);
  if (step.norm() > 0.3f) step *= 0.3f / step.norm();
  Eigen::Isometry3f out = Eigen::Isometry3f::Identity();
  out.linear() =
      (qb * Eigen::Quaternionf(Eigen::AngleAxisf(angle, turn.axis()))).toRotationMatrix();
  out.translation() = b.translation() + step;
  return out;
}

double PredictorOptions::MarginDeg(double horizon_s) const {
  if (!latency_margin) return fovea_margin_deg;
  const double drift =
      std::min(drift_margin_cap_deg, drift_base_deg + drift_rate_deg_s * std::max(0.0, horizon_s));
  return std::max(fovea_margin_deg, drift);
}

Status PredictorOptions::Validate() const {
  FR_RETURN_IF_ERROR(events.Validate());
  FR_RETURN_IF_ERROR(
      RequireNonNegative("predictor.fixation_deadband_deg_s", fixation_deadband_deg_s));
  FR_RETURN_IF_ERROR(RequirePositive("predictor.velocity_window_s", velocity_window_s));
  FR_RETURN_IF_ERROR(RequireNonNegative("predictor.max_extrapolation_s", max_extrapolation_s));
  FR_RETURN_IF_ERROR(RequirePositive("predictor.max_gap_s", max_gap_s));
  FR_RETURN_IF_ERROR(
      RequirePositive("predictor.main_sequence_vmax_deg_s", main_sequence_vmax_deg_s));
  FR_RETURN_IF_ERROR(RequirePositive("predictor.main_sequence_ac_deg", main_sequence_ac_deg));
  FR_RETURN_IF_ERROR(RequireNonNegative("predictor.duration_base_s", duration_base_s));
  FR_RETURN_IF_ERROR(RequireNonNegative("predictor.duration_per_deg_s", duration_per_deg_s));
  FR_RETURN_IF_ERROR(RequireNonNegative("predictor.uncertainty_base_deg", uncertainty_base_deg));
  FR_RETURN_IF_ERROR(RequireInRange("predictor.uncertainty_share_before_peak",
                                    uncertainty_share_before_peak, 0.0, 1.0));
  FR_RETURN_IF_ERROR(RequireInRange("predictor.uncertainty_share_after_peak",
                                    uncertainty_share_after_peak, 0.0, 1.0));
  FR_RETURN_IF_ERROR(RequireNonNegative("predictor.landing_decay_s", landing_decay_s));
  FR_RETURN_IF_ERROR(RequireNonNegative("predictor.blink_uncertainty_deg", blink_uncertainty_deg));
  FR_RETURN_IF_ERROR(RequirePositive("predictor.typical_saccade_deg", typical_saccade_deg));
  FR_RETURN_IF_ERROR(RequireNonNegative("predictor.drift_base_deg", drift_base_deg));
  FR_RETURN_IF_ERROR(RequireNonNegative("predictor.drift_rate_deg_s", drift_rate_deg_s));
  FR_RETURN_IF_ERROR(
      RequireInRange("predictor.drift_margin_cap_deg", drift_margin_cap_deg, 0.0, 10.0));
  FR_RETURN_IF_ERROR(RequireInRange("predictor.max_uncertainty_deg", max_uncertainty_deg,
                                    uncertainty_base_deg, 180.0));
  return RequireNonNegative("predictor.fovea_margin_deg", fovea_margin_deg);
}

}  // namespace fr::gaze
