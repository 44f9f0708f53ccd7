// Eye-movement events from a gaze trace: fixations, saccades, smooth pursuit and invalid
// stretches (blinks, lost tracking), by velocity thresholds with hysteresis (I-VT with a pursuit
// band; Salvucci & Goldberg 2000, Komogortsev & Karpov 2013). docs/gaze.md gives the rules and
// why the thresholds are what they are.
#pragma once

#include <cstdint>
#include <vector>

#include "core/status.h"
#include "gaze/trace.h"

namespace fr::gaze {

enum class EyeEvent : std::uint8_t { kFixation, kSaccade, kPursuit, kInvalid };
const char* EyeEventName(EyeEvent e);

struct EventDetectorOptions {
  // A saccade begins when the speed (a 5-sample fitted line, median of three) exceeds
  // `saccade_onset_deg_s` and lasts while it stays above `saccade_offset_deg_s`. Trackers jitter
  // by 0.1–0.5° per sample — up to ~60 °/s between neighbours at 120 Hz; the fit brings that to
  // ~10–15 °/s, while saccades of 2° and more peak above 100 °/s.
  double saccade_onset_deg_s = 75.0;
  double saccade_offset_deg_s = 35.0;
  // Both thresholds ride on the eye's recent speed (the median over `baseline_window_s` before
  // the sample, saccades excluded): between saccades the eye may already move smoothly — pursuit,
  // or the vestibulo-ocular reflex that turns the eye in the head at 30–100 °/s while the head
  // turns — and a saccade is a jump above that, not any fast stretch. No saccade lasts longer
  // than `max_saccade_s` (the main sequence gives 130 ms for 50°).
  double baseline_window_s = 0.1;
  double max_saccade_s = 0.15;
  // Slower movement that is sustained for `pursuit_min_duration_s` is pursuit; shorter
  // excursions (drift, noise) are part of the fixation.
  double pursuit_min_deg_s = 20.0;
  double pursuit_min_duration_s = 0.06;
  // Two valid samples further apart than this bound an invalid stretch (missing samples).
  double max_gap_s = kMaxInterpolatedGapS;
  Status Validate() const;
};

struct EyeMovement {
  EyeEvent type = EyeEvent::kFixation;
  std::size_t first = 0, last = 0;  // sample indices, inclusive
  double start_s = 0, end_s = 0;    // times of the first and last sample
  double amplitude_deg = 0;         // first to last sample (saccades: from the sample before)
  double peak_speed_deg_s = 0;
};

struct EventClassification {
  std::vector<EyeEvent> labels;     // one per sample
  std::vector<double> speed_deg_s;  // filtered speed per sample (0 for invalid samples)
  std::vector<EyeMovement> events;  // maximal runs of one label, in time order
  std::vector<EyeMovement> saccades() const;
};

// The onset and offset thresholds over a baseline speed (the rule above, in one place).
struct SaccadeThresholds {
  double onset_deg_s, offset_deg_s;
};
SaccadeThresholds ThresholdsOverBaseline(double baseline_deg_s, const EventDetectorOptions& o);

// The median of `speeds` (0 when empty): the baseline of the rule above.
double BaselineSpeedDegS(std::vector<double> speeds);

EventClassification ClassifyEyeMovements(const Trace& trace,
                                         const EventDetectorOptions& options = {});

// Saccadic suppression: vision is suppressed from a saccade's onset until about 50 ms after it
// lands (Ross, Morrone, Goldberg & Burr 2001, "Changes in visual perception at the time of
// saccades", Trends Neurosci. 24:113–121; Matin 1974, Psychol. Bull. 81:899–917).
inline constexpr double kSuppressionAfterLandingS = 0.05;

// Whether a frame displayed at `t_s` is seen: not in a saccade or the `suppression_s` after its
// landing, not in a blink (an invalid stretch), by `events` — the classification of `trace`
// (offline: it knows the future). Outside the trace: by its first or last sample.
bool SeenAt(const Trace& trace, const EventClassification& events, double t_s,
            double suppression_s = kSuppressionAfterLandingS);

}  // namespace fr::gaze
