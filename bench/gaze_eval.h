// Gaze-to-photon error: a gaze trace replayed against a latency model, per prediction method.
// A frame displayed at t_d was foveated with the Gaze message sent at t_d − L (L its
// gaze-to-photon latency; fixed, or each frame's from a recorded client run); that message
// carried the method's prediction for its target time from the samples seen so far. Compared
// with the true gaze at t_d: the angular error, whether the true gaze lay in the displayed
// fovea (widened by the prediction's uncertainty), and the acuity the eye actually got there.
// No I/O: fr_gaze_eval (gaze_eval_main.cc) loads, writes and plots. docs/gaze.md.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/status.h"
#include "foveation/condition.h"
#include "gaze/event_detector.h"
#include "gaze/gaze_predictor.h"
#include "gaze/trace.h"

namespace fr::bench {

struct FrameLatency {
  double display_s = 0.0;  // display time, seconds from the trace's start (or the run's)
  double latency_s = 0.0;  // its gaze-to-photon latency
};

struct GazeEvalOptions {
  // Fixed latency at `display_rate_hz`, unless `frames` is given (a recorded run's display
  // times and latencies; they are replayed over the trace, repeated to cover it).
  double latency_s = 0.05;
  double display_rate_hz = 30.0;
  std::vector<FrameLatency> frames;
  double gaze_rate_hz = 120.0;  // Gaze messages per second (the client's default)
  // The horizon the client predicts for; < 0: the latency (fixed) or the recorded median.
  double horizon_s = -1.0;
  double post_saccade_window_s = 0.15;
  // A frame displayed in a saccade, the suppression after its landing (gaze::SeenAt) or a blink
  // is not seen: it does not count among the visible frames.
  double suppression_after_landing_s = gaze::kSuppressionAfterLandingS;
  std::string condition = "F2";  // its fovea bounds and acuity model give the seen acuity
  std::vector<gaze::PredictionMethod> methods = {gaze::PredictionMethod::kNone,
                                                 gaze::PredictionMethod::kVelocity,
                                                 gaze::PredictionMethod::kSaccade};
  gaze::PredictorOptions predictor;
  gaze::EventDetectorOptions events;
  Status Validate() const;
};

struct FrameGazeEval {
  double display_s = 0, sent_s = 0;
  double error_deg = 0, uncertainty_deg = 0;
  gaze::EyeEvent event = gaze::EyeEvent::kFixation;       // the true eye's state at display
  gaze::EyeEvent sent_event = gaze::EyeEvent::kFixation;  // ... when the message was sent
  bool post_saccade = false;   // within the window after a saccade's onset
  bool unforeseeable = false;  // a saccade began after the message's newest sample
  bool visible = true;         // displayed outside saccadic suppression and blinks
  bool hit = false, hit_unwidened = false, hit_8deg = false;
  double seen_voxel_ratio = 1;   // voxel size at the true gaze / the fovea's (MAR model)
  double fovea_area_factor = 1;  // the widened fovea's solid angle / the unwidened one's
};

struct ErrorStats {
  double mean = 0, p95 = 0;
  std::size_t n = 0;
};

struct MethodGazeEval {
  gaze::PredictionMethod method = gaze::PredictionMethod::kNone;
  std::vector<FrameGazeEval> frames;
  ErrorStats error, fixation_error, post_saccade_error;
  double foveal_hit_rate = 0, foveal_hit_rate_unwidened = 0, foveal_hit_rate_8deg = 0;
  std::size_t misses = 0, unforeseeable_misses = 0;
  // Over the visible frames only (FrameGazeEval::visible): the misses the eye can notice.
  std::size_t visible_frames = 0, visible_misses = 0;
  double visible_hit_rate = 0;
  ErrorStats seen_voxel_ratio;
  double fovea_area_factor_mean = 1;
};

// What no causal predictor can beat: one that foresaw every frame whose saccade had begun by
// the time its Gaze was sent (it misses none of those), and for a saccade that began later
// could only hold the gaze it had (the fovea margin, if any, still covers small ones).
struct ForesightBound {
  std::size_t frames = 0, misses = 0;
  double foveal_hit_rate = 0;
  std::size_t visible_frames = 0, visible_misses = 0;  // the same, over the visible frames
  double visible_hit_rate = 0;
};

struct TraceSummary {
  double duration_s = 0, valid_fraction = 0, median_interval_s = 0;
  std::optional<gaze::EyeCounts> eyes;  // a binocular log's rows by the eyes seen
  double short_loss_fraction = 0;       // samples lost but bridged (SamplesWithoutShortLosses)
  std::size_t saccades = 0;
  double saccades_per_s = 0, median_amplitude_deg = 0, median_peak_speed_deg_s = 0;
  double fixation_fraction = 0, saccade_fraction = 0, pursuit_fraction = 0;
};

struct GazeEvalResult {
  std::string trace_name;
  GazeEvalOptions options;
  double horizon_s = 0;
  TraceSummary trace;
  gaze::EventClassification events;
  std::vector<MethodGazeEval> methods;
  ForesightBound bound;
  // The same with one tracker sample to detect an onset: a saccade that began within one sample
  // interval before the message is unforeseen too (its first sample moves the eye 0.3–1°, as
  // much as the tracker's jitter; docs/gaze.md).
  ForesightBound detection_bound;
};

StatusOr<GazeEvalResult> EvaluateGaze(const gaze::Trace& trace, const GazeEvalOptions& options);

// The JSON fr_gaze_eval writes: per method name foveal_hit_rate, error_deg {mean, p95},
// post_saccade_error_deg {mean, p95}, ...; and the trace summary.
nlohmann::json GazeEvalToJson(const GazeEvalResult& r);
// One markdown table row per method.
std::string GazeEvalTable(const GazeEvalResult& r);
// The frames (display time, per method: error and uncertainty) and the saccades, as CSV.
std::string GazeEvalFramesCsv(const GazeEvalResult& r);
std::string GazeEvalSaccadesCsv(const GazeEvalResult& r);

// Per-frame display times and gaze-to-photon latencies of a user_client --stats-json file (its
// "frames" list); frames without a latency are skipped.
StatusOr<std::vector<FrameLatency>> FrameLatenciesFromStats(const nlohmann::json& stats,
                                                            const std::string& name);

}  // namespace fr::bench
