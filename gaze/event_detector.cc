#include "gaze/event_detector.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "core/validate.h"
#include "gaze/angles.h"

namespace fr::gaze {

const char* EyeEventName(EyeEvent e) {
  switch (e) {
    case EyeEvent::kFixation:
      return "fixation";
    case EyeEvent::kSaccade:
      return "saccade";
    case EyeEvent::kPursuit:
      return "pursuit";
    case EyeEvent::kInvalid:
      return "invalid";
  }
  return "?";
}

std::vector<EyeMovement> EventClassification::saccades() const {
  std::vector<EyeMovement> out;
  for (const auto& e : events)
    if (e.type == EyeEvent::kSaccade) out.push_back(e);
  return out;
}

SaccadeThresholds ThresholdsOverBaseline(double baseline_deg_s, const EventDetectorOptions& o) {
  const double b = std::max(0.0, baseline_deg_s);
  return {o.saccade_onset_deg_s + b, o.saccade_offset_deg_s + b};
}

double BaselineSpeedDegS(std::vector<double> speeds) {
  if (speeds.empty()) return 0.0;
  std::nth_element(speeds.begin(), speeds.begin() + speeds.size() / 2, speeds.end());
  return speeds[speeds.size() / 2];
}

namespace {

// The classification of a trace without short losses (ClassifyEyeMovements maps it back).
EventClassification ClassifyJoinedSamples(const Trace& trace, const EventDetectorOptions& o) {
  const auto& s = trace.samples;
  const std::size_t n = s.size();
  EventClassification out;
  out.labels.assign(n, EyeEvent::kFixation);
  out.speed_deg_s.assign(n, 0.0);
  // A sample is usable when it is valid and joined to a valid neighbour by a short interval;
  // the valid samples next to a blink are dropped too (the closing lid bends the estimate).
  std::vector<bool> usable(n, false);
  for (std::size_t i = 0; i < n; ++i) {
    if (!s[i].valid) continue;
    const bool prev_ok = i > 0 && s[i - 1].valid && s[i].t_s - s[i - 1].t_s <= o.max_gap_s;
    const bool next_ok = i + 1 < n && s[i + 1].valid && s[i + 1].t_s - s[i].t_s <= o.max_gap_s;
    const bool prev_blink = i > 0 && !s[i - 1].valid;
    const bool next_blink = i + 1 < n && !s[i + 1].valid;
    usable[i] = (prev_ok || next_ok) && !prev_blink && !next_blink;
  }
  // Speed: the slope of a least-squares line through the usable samples within ±2 of each one
  // (in the tangent plane at the sample), then the median of three. Trackers jitter by 0.1–0.5°
  // per sample; a 5-sample fit divides that noise's speed by about four, a plain difference
  // between neighbours would not (docs/gaze.md).
  std::vector<double> raw(n, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    if (!usable[i]) continue;
    std::size_t a = i, b = i;
    while (a > 0 && i - a < 2 && usable[a - 1] && s[a].t_s - s[a - 1].t_s <= o.max_gap_s) --a;
    while (b + 1 < n && b - i < 2 && usable[b + 1] && s[b + 1].t_s - s[b].t_s <= o.max_gap_s) ++b;
    if (a == b) {
      usable[i] = false;
      continue;
    }
    std::vector<double> t;
    std::vector<Eigen::Vector3f> d;
    for (std::size_t k = a; k <= b; ++k) {
      t.push_back(s[k].t_s);
      d.push_back(s[k].direction);
    }
    raw[i] = FittedSpeedDegS(t, d, s[i].direction);
  }
  // Median of three over consecutive usable samples: one outlier makes no saccade.
  for (std::size_t i = 0; i < n; ++i) {
    if (!usable[i]) {
      out.labels[i] = EyeEvent::kInvalid;
      continue;
    }
    std::array<double, 3> w = {raw[i], raw[i], raw[i]};
    if (i > 0 && usable[i - 1]) w[0] = raw[i - 1];
    if (i + 1 < n && usable[i + 1]) w[2] = raw[i + 1];
    std::sort(w.begin(), w.end());
    out.speed_deg_s[i] = w[1];
  }
  // Saccades: hysteresis on the filtered speed, over the baseline of the samples before.
  bool in_saccade = false;
  double onset_s = 0.0;
  SaccadeThresholds at_onset{};
  for (std::size_t i = 0; i < n; ++i) {
    if (!usable[i]) {
      in_saccade = false;
      continue;
    }
    const double v = out.speed_deg_s[i];
    if (in_saccade) {
      in_saccade = v > at_onset.offset_deg_s && s[i].t_s - onset_s <= o.max_saccade_s;
    } else {
      std::vector<double> before;
      for (std::size_t k = i; k-- > 0 && s[k].t_s >= s[i].t_s - o.baseline_window_s;) {
        if (usable[k] && out.labels[k] != EyeEvent::kSaccade) before.push_back(out.speed_deg_s[k]);
      }
      const SaccadeThresholds th = ThresholdsOverBaseline(BaselineSpeedDegS(before), o);
      if (v > th.onset_deg_s) {
        in_saccade = true;
        onset_s = s[i].t_s;
        at_onset = th;
        // The samples just before that are already above the offset belong to the saccade.
        for (std::size_t k = i; k-- > 0;) {
          if (!usable[k] || out.labels[k] != EyeEvent::kFixation ||
              out.speed_deg_s[k] <= th.offset_deg_s || onset_s - s[k].t_s > 0.02) {
            break;
          }
          out.labels[k] = EyeEvent::kSaccade;
        }
      }
    }
    if (in_saccade) out.labels[i] = EyeEvent::kSaccade;
  }
  // Pursuit: sustained runs of moderate speed among the non-saccade samples.
  for (std::size_t i = 0; i < n;) {
    if (out.labels[i] != EyeEvent::kFixation || out.speed_deg_s[i] < o.pursuit_min_deg_s) {
      ++i;
      continue;
    }
    std::size_t j = i;
    while (j + 1 < n && out.labels[j + 1] == EyeEvent::kFixation &&
           out.speed_deg_s[j + 1] >= o.pursuit_min_deg_s) {
      ++j;
    }
    if (s[j].t_s - s[i].t_s >= o.pursuit_min_duration_s) {
      for (std::size_t k = i; k <= j; ++k) out.labels[k] = EyeEvent::kPursuit;
    }
    i = j + 1;
  }
  // A saccade that touches an invalid stretch is part of a blink, not an eye movement.
  for (std::size_t i = 0; i < n;) {
    if (out.labels[i] != EyeEvent::kSaccade) {
      ++i;
      continue;
    }
    std::size_t j = i;
    while (j + 1 < n && out.labels[j + 1] == EyeEvent::kSaccade) ++j;
    const bool blink = (i > 0 && out.labels[i - 1] == EyeEvent::kInvalid) ||
                       (j + 1 < n && out.labels[j + 1] == EyeEvent::kInvalid);
    if (blink) {
      for (std::size_t k = i; k <= j; ++k) out.labels[k] = EyeEvent::kInvalid;
    }
    i = j + 1;
  }
  // Events: maximal runs.
  for (std::size_t i = 0; i < n;) {
    std::size_t j = i;
    while (j + 1 < n && out.labels[j + 1] == out.labels[i]) ++j;
    EyeMovement e;
    e.type = out.labels[i];
    e.first = i;
    e.last = j;
    e.start_s = s[i].t_s;
    e.end_s = s[j].t_s;
    if (e.type != EyeEvent::kInvalid) {
      const std::size_t from = (e.type == EyeEvent::kSaccade && i > 0 && usable[i - 1]) ? i - 1 : i;
      e.amplitude_deg = AngleDeg(s[from].direction, s[j].direction);
      for (std::size_t k = i; k <= j; ++k)
        e.peak_speed_deg_s = std::max(e.peak_speed_deg_s, out.speed_deg_s[k]);
    }
    out.events.push_back(e);
    i = j + 1;
  }
  return out;
}

}  // namespace

EventClassification ClassifyEyeMovements(const Trace& trace, const EventDetectorOptions& o) {
  const std::vector<std::size_t> kept = SamplesWithoutShortLosses(trace, o.max_gap_s);
  if (kept.size() == trace.samples.size()) return ClassifyJoinedSamples(trace, o);
  Trace joined;
  joined.head_frame = trace.head_frame;
  for (std::size_t i : kept) joined.samples.push_back(trace.samples[i]);
  const EventClassification c = ClassifyJoinedSamples(joined, o);
  // Back onto every sample: a short loss takes the label of the event it falls in (or of the
  // sample before it, between two events), at speed 0.
  EventClassification out;
  out.labels.assign(trace.samples.size(), EyeEvent::kFixation);
  out.speed_deg_s.assign(trace.samples.size(), 0.0);
  for (std::size_t k = 0; k < kept.size(); ++k) {
    const std::size_t end = k + 1 < kept.size() ? kept[k + 1] : trace.samples.size();
    for (std::size_t i = kept[k]; i < end; ++i) out.labels[i] = c.labels[k];
    out.speed_deg_s[kept[k]] = c.speed_deg_s[k];
  }
  for (std::size_t i = 0; !kept.empty() && i < kept.front(); ++i) out.labels[i] = c.labels[0];
  for (EyeMovement e : c.events) {
    e.first = kept[e.first];
    e.last = kept[e.last];
    out.events.push_back(e);
  }
  return out;
}

bool SeenAt(const Trace& trace, const EventClassification& events, double t_s,
            double suppression_s) {
  const auto& s = trace.samples;
  if (s.empty() || events.labels.size() != s.size()) return true;
  const auto at = std::lower_bound(s.begin(), s.end(), t_s,
                                   [](const TraceSample& x, double v) { return x.t_s < v; });
  const EyeEvent e = events.labels[std::min<std::size_t>(at - s.begin(), s.size() - 1)];
  if (e == EyeEvent::kSaccade || e == EyeEvent::kInvalid) return false;
  for (const EyeMovement& m : events.events) {
    if (m.type == EyeEvent::kSaccade && m.start_s <= t_s && t_s <= m.end_s + suppression_s)
      return false;
  }
  return true;
}

Status EventDetectorOptions::Validate() const {
  FR_RETURN_IF_ERROR(RequirePositive("events.saccade_offset_deg_s", saccade_offset_deg_s));
  if (!(saccade_onset_deg_s > saccade_offset_deg_s)) {
    return InvalidArgumentError("events: saccade_onset_deg_s must exceed saccade_offset_deg_s");
  }
  FR_RETURN_IF_ERROR(RequirePositive("events.baseline_window_s", baseline_window_s));
  FR_RETURN_IF_ERROR(RequirePositive("events.max_saccade_s", max_saccade_s));
  FR_RETURN_IF_ERROR(RequireNonNegative("events.pursuit_min_deg_s", pursuit_min_deg_s));
  FR_RETURN_IF_ERROR(RequireNonNegative("events.pursuit_min_duration_s", pursuit_min_duration_s));
  return RequireNonNegative("events.max_gap_s", max_gap_s);
}

}  // namespace fr::gaze
