// Gaze prediction for latency hiding: fed the eye-in-head samples as they arrive, it predicts the
// direction at a later time (the frame's display time) and how uncertain that prediction is. The
// server widens the fovea by the uncertainty (foveation::WidenedBoundsDeg). docs/gaze.md holds
// the model and its measured errors.
//
//   none      the newest sample, uncertainty 0 (what the thesis does)
//   velocity  first-order Taylor extrapolation of the recent angular velocity, held still below
//             a fixation dead band (extrapolating tracker jitter only adds error); uncertainty 0
//   saccade   outside saccades as `velocity`; once a saccade is detected, its landing point from
//             the saccade's early profile — amplitude from the peak speed so far through the main
//             sequence (scaled by this viewer's own completed saccades) and from the distance
//             covered at the peak, direction from the samples since onset (Arabadzhiyska et al.
//             2017) — and the position along the main-sequence duration at the target time;
//             uncertainty grows with the predicted amplitude until the eye has landed.
#pragma once

#include <deque>
#include <string>

#include <Eigen/Geometry>

#include "core/status.h"
#include "gaze/event_detector.h"

namespace fr::gaze {

enum class PredictionMethod { kNone, kVelocity, kSaccade };
const char* PredictionMethodName(PredictionMethod m);
StatusOr<PredictionMethod> PredictionMethodFromString(const std::string& s);

struct PredictorOptions {
  // Saccade onset and offset: the event detector's rule (thresholds over the recent baseline
  // speed, a longest duration), applied causally to the newest samples.
  EventDetectorOptions events;
  double fixation_deadband_deg_s = 20.0;  // below: hold the direction
  // The velocity is fitted over this window: at 120 Hz and 0.3° jitter a 50 ms fit leaves
  // ~8 °/s of noise, below the dead band; a 25 ms one would leave ~25 °/s (docs/gaze.md).
  double velocity_window_s = 0.05;
  double max_extrapolation_s = 0.1;  // beyond: hold the extrapolated direction
  // A longer gap restarts the history; a longer loss (invalid samples) is a blink.
  double max_gap_s = kMaxInterpolatedGapS;
  // `saccade` outside saccades: hold the newest sample (false), or extrapolate as `velocity`
  // (true). Holding measured better on every Vive trace at 50 and 100 ms (docs/gaze.md): eye-in-
  // head motion between saccades is mostly jitter and short vestibular corrections.
  bool extrapolate_outside_saccades = false;
  // Main sequence, peak speed V(A) = v_max (1 − exp(−A / a_c)) (Baloh et al. 1975): inverted for
  // the amplitude; duration D(A) = d0 + d1·A (Carpenter 1988).
  double main_sequence_vmax_deg_s = 600.0, main_sequence_ac_deg = 9.0;
  double duration_base_s = 0.021, duration_per_deg_s = 0.0022;
  // Uncertainty while a saccade is in flight: base + share × predicted amplitude (the share
  // before the peak is seen, and after); it decays with `landing_decay_s` after landing.
  double uncertainty_base_deg = 1.0;
  double uncertainty_share_before_peak = 0.5, uncertainty_share_after_peak = 0.3;
  double landing_decay_s = 0.03;
  // While the eye is shut (invalid samples) it may move anywhere nearby, and often does: blinks
  // come with saccades. The fovea widens by this much until it reopens, then decays as after a
  // landing.
  double blink_uncertainty_deg = 6.0;
  // The causal rule needs one to two samples of a saccade (at 120 Hz a third of a small one):
  // when set, a single interval above the onset threshold, not yet a saccade, widens that
  // prediction by what the viewer's typical saccade needs before its peak (base + share × the
  // median of the last landed amplitudes, `typical_saccade_deg` until three have landed). Off:
  // on the shared recordings it removed 4 of 85 visible misses for 4 % more fovea area
  // (docs/gaze.md, "Widening on a suspected onset").
  bool widen_on_suspected_onset = false;
  double typical_saccade_deg = 10.0;
  double max_uncertainty_deg = 10.0;
  // A floor under every prediction's uncertainty, whatever the method (`none` too): a constant
  // widening of the fovea that covers the small gaze shifts no causal predictor can foresee and
  // the tracker's calibration error, at a constant price in bytes (docs/gaze.md, section 6).
  double fovea_margin_deg = 0.0;
  // A floor that follows the prediction horizon H (the gaze-to-photon time) instead: the p95 of
  // the gaze's drift within fixations over H, m(H) = drift_base_deg + drift_rate_deg_s · H,
  // capped at drift_margin_cap_deg — fitted on the six Vive recordings at 25–200 ms (the base is
  // the tracker's jitter; docs/gaze.md "A margin that follows the latency"). The larger of the
  // two floors applies.
  bool latency_margin = false;
  double drift_base_deg = 0.53, drift_rate_deg_s = 10.7, drift_margin_cap_deg = 3.0;
  // The floor under the uncertainty of a prediction `horizon_s` ahead.
  double MarginDeg(double horizon_s) const;
  Status Validate() const;
};

struct GazePrediction {
  Eigen::Vector3f direction = Eigen::Vector3f::UnitZ();  // unit, the frame of the samples
  double uncertainty_deg = 0.0;
  bool in_saccade = false;
  bool valid = false;  // false until the first valid sample
};

class GazePredictor {
 public:
  explicit GazePredictor(PredictionMethod method, const PredictorOptions& options = {});
  // Samples in time order; `valid` false for a blink / lost sample (the direction is ignored).
  void Observe(double t_s, const Eigen::Vector3f& direction, bool valid = true);
  // The direction at `target_t_s` (at or after the newest sample).
  GazePrediction Predict(double target_t_s) const;
  PredictionMethod method() const { return method_; }
  // The main-sequence scale learned from this viewer's completed saccades (1 = the prior).
  double main_sequence_scale() const;

 private:
  struct Sample {
    double t_s;
    Eigen::Vector3f direction;
  };
  struct Landed {
    double peak_deg_s, amplitude_deg;
  };
  GazePrediction Extrapolate(double target_t_s) const;
  GazePrediction PredictSaccade(double target_t_s) const;
  double MainSequenceAmplitudeDeg(double peak_deg_s) const;
  // The median amplitude of the last completed saccades (typical_saccade_deg until 3 are seen).
  double TypicalAmplitudeDeg() const;

  PredictionMethod method_;
  PredictorOptions o_;
  std::deque<Sample> history_;                    // the newest samples within a short window
  std::deque<std::pair<double, double>> speeds_;  // (t, fitted speed) outside saccades: baseline
  double offset_threshold_deg_s_ = 0.0;
  // Saccade state (kSaccade).
  bool in_saccade_ = false;
  double onset_t_s_ = 0.0, peak_deg_s_ = 0.0, covered_at_peak_deg_ = 0.0;
  bool peak_passed_ = false;
  Eigen::Vector3f onset_direction_ = Eigen::Vector3f::UnitZ();
  double landed_t_s_ = -1.0, landed_uncertainty_deg_ = 0.0;
  bool blinking_ = false;
  bool suspected_onset_ = false;  // the newest interval was fast, the saccade not yet confirmed
  std::deque<Landed> landed_;     // the last completed saccades
};

// The head pose at `t_s`, extrapolated at constant velocity from the poses `a` (at `ta_s`) and
// `b` (at `tb_s`, later): the same turn and translation per second, capped at 30° and 0.3 m
// beyond `b` (a head turns at most a few hundred degrees per second).
Eigen::Isometry3f ExtrapolatePose(const Eigen::Isometry3f& a, double ta_s,
                                  const Eigen::Isometry3f& b, double tb_s, double t_s);

}  // namespace fr::gaze
