#include "bench/gaze_eval.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "core/statistics.h"
#include "core/units.h"
#include "core/validate.h"
#include "foveation/acuity.h"
#include "foveation/gaze_cone_partitioner.h"
#include "gaze/angles.h"

namespace fr::bench {
namespace {

ErrorStats Stats(const std::vector<double>& v) {
  ErrorStats s;
  s.n = v.size();
  if (v.empty()) return s;
  const Summary d = Summarise(v);
  s.mean = d.mean;
  s.p95 = d.p95;
  return s;
}

double SolidAngleFactor(double bound_deg, double widened_deg) {
  const double r = DegToRad(1.0);
  return (1.0 - std::cos(widened_deg * r)) / (1.0 - std::cos(bound_deg * r));
}

// The display schedule over [t0, t1]: fixed rate and latency, or a recorded run repeated.
std::vector<FrameLatency> Schedule(const GazeEvalOptions& o, double t0, double t1) {
  std::vector<FrameLatency> out;
  if (o.frames.empty()) {
    const double start = t0 + o.latency_s + 0.1;
    for (double t = start; t <= t1; t += 1.0 / o.display_rate_hz) out.push_back({t, o.latency_s});
    return out;
  }
  double max_latency = 0;
  for (const auto& f : o.frames) max_latency = std::max(max_latency, f.latency_s);
  const double span = o.frames.back().display_s - o.frames.front().display_s +
                      1.0 / std::max(1.0, o.display_rate_hz);
  double offset = t0 + max_latency + 0.1 - o.frames.front().display_s;
  while (true) {
    for (const auto& f : o.frames) {
      const double t = f.display_s + offset;
      if (t > t1) return out;
      out.push_back({t, f.latency_s});
    }
    offset += span;
  }
}

}  // namespace

StatusOr<GazeEvalResult> EvaluateGaze(const gaze::Trace& trace, const GazeEvalOptions& o) {
  FR_RETURN_IF_ERROR(o.Validate());
  if (trace.samples.size() < 2) return InvalidArgumentError("gaze trace: fewer than two samples");
  if (!(o.gaze_rate_hz > 0) || !(o.display_rate_hz > 0))
    return InvalidArgumentError("gaze eval: rates must be positive");
  if (o.frames.empty() && !(o.latency_s >= 0))
    return InvalidArgumentError("gaze eval: latency must be >= 0");
  FR_ASSIGN_OR_RETURN(foveation::Condition condition, foveation::ParseCondition(o.condition));
  if (condition.kind != foveation::ConditionKind::kBanded || condition.bounds_deg.empty())
    return InvalidArgumentError("gaze eval: condition '" + o.condition + "' has no fovea bands");
  GazeEvalResult r;
  r.options = o;
  const auto& samples = trace.samples;
  const double t0 = samples.front().t_s, t1 = samples.back().t_s;

  // The trace: events and their summary.
  r.events = gaze::ClassifyEyeMovements(trace, o.events);
  {
    TraceSummary& s = r.trace;
    s.duration_s = t1 - t0;
    s.median_interval_s = gaze::MedianIntervalS(trace);
    std::size_t valid = 0, fix = 0, sac = 0, pur = 0;
    for (std::size_t i = 0; i < samples.size(); ++i) {
      valid += samples[i].valid;
      fix += r.events.labels[i] == gaze::EyeEvent::kFixation;
      sac += r.events.labels[i] == gaze::EyeEvent::kSaccade;
      pur += r.events.labels[i] == gaze::EyeEvent::kPursuit;
    }
    const double n = static_cast<double>(samples.size());
    s.valid_fraction = valid / n;
    s.eyes = trace.eyes;
    s.short_loss_fraction =
        1.0 - gaze::SamplesWithoutShortLosses(trace, o.events.max_gap_s).size() / n;
    s.fixation_fraction = fix / n;
    s.saccade_fraction = sac / n;
    s.pursuit_fraction = pur / n;
    std::vector<double> amplitude, peak;
    for (const auto& e : r.events.saccades()) {
      amplitude.push_back(e.amplitude_deg);
      peak.push_back(e.peak_speed_deg_s);
    }
    s.saccades = amplitude.size();
    s.saccades_per_s = s.duration_s > 0 ? s.saccades / s.duration_s : 0.0;
    if (!amplitude.empty()) {
      s.median_amplitude_deg = Summarise(amplitude).median;
      s.median_peak_speed_deg_s = Summarise(peak).median;
    }
  }
  const std::vector<gaze::EyeMovement> saccades = r.events.saccades();
  auto label_at = [&](double t) {
    auto at = std::lower_bound(samples.begin(), samples.end(), t,
                               [](const gaze::TraceSample& s, double v) { return s.t_s < v; });
    return r.events.labels[std::min<std::size_t>(at - samples.begin(), samples.size() - 1)];
  };
  auto visible_at = [&](double t) {
    return gaze::SeenAt(trace, r.events, t, o.suppression_after_landing_s);
  };

  const std::vector<FrameLatency> schedule = Schedule(o, t0, t1);
  if (schedule.empty())
    return InvalidArgumentError("gaze eval: the trace is shorter than the latency");
  if (o.horizon_s >= 0) {
    r.horizon_s = o.horizon_s;
  } else if (o.frames.empty()) {
    r.horizon_s = o.latency_s;
  } else {
    std::vector<double> l;
    for (const auto& f : o.frames) l.push_back(f.latency_s);
    r.horizon_s = Summarise(l).median;
  }

  // The Gaze messages: message k is sent at t0 + k / rate with the newest samples up to then.
  const std::size_t messages = static_cast<std::size_t>((t1 - t0) * o.gaze_rate_hz) + 1;
  const double fovea = condition.bounds_deg.front();
  const foveation::AcuityModel acuity;
  // The foresight bound (ForesightBound): only frames whose saccade began after the message's
  // newest sample can miss, with the error of holding that sample.
  {
    gaze::GazePredictor hold(gaze::PredictionMethod::kNone);
    std::size_t next = 0, k = 0;
    std::vector<gaze::GazePrediction> held(messages);
    for (; k < messages; ++k) {
      const double t = t0 + k / o.gaze_rate_hz;
      for (; next < samples.size() && samples[next].t_s <= t; ++next)
        hold.Observe(samples[next].t_s, samples[next].direction, samples[next].valid);
      held[k] = hold.Predict(t);
    }
    // `detection_s`: a saccade that began less than this before the message counts as unforeseen
    // too (0: the bound; one sample interval: the detection bound).
    auto bound = [&](double detection_s) {
      ForesightBound b;
      for (const FrameLatency& f : schedule) {
        const double sent = f.display_s - f.latency_s;
        if (sent < t0) continue;
        const std::size_t m =
            std::min(messages - 1, static_cast<std::size_t>((sent - t0) * o.gaze_rate_hz));
        const auto truth = gaze::DirectionAt(trace, f.display_s);
        if (!held[m].valid || !truth) continue;
        const double sent_s = t0 + m / o.gaze_rate_hz;
        bool unforeseeable = false;
        for (const auto& sac : saccades)
          unforeseeable |= sac.start_s > sent_s - detection_s && sac.start_s <= f.display_s;
        const bool miss = unforeseeable && gaze::AngleDeg(*truth, held[m].direction) >
                                               fovea + o.predictor.fovea_margin_deg;
        ++b.frames;
        b.misses += miss;
        if (visible_at(f.display_s)) {
          ++b.visible_frames;
          b.visible_misses += miss;
        }
      }
      if (b.frames > 0) b.foveal_hit_rate = 1.0 - static_cast<double>(b.misses) / b.frames;
      if (b.visible_frames > 0)
        b.visible_hit_rate = 1.0 - static_cast<double>(b.visible_misses) / b.visible_frames;
      return b;
    };
    r.bound = bound(0.0);
    r.detection_bound = bound(r.trace.median_interval_s);
  }
  for (gaze::PredictionMethod method : o.methods) {
    gaze::GazePredictor predictor(method, o.predictor);
    std::vector<gaze::GazePrediction> predictions(messages);
    std::size_t next = 0;
    for (std::size_t k = 0; k < messages; ++k) {
      const double t = t0 + k / o.gaze_rate_hz;
      while (next < samples.size() && samples[next].t_s <= t) {
        predictor.Observe(samples[next].t_s, samples[next].direction, samples[next].valid);
        ++next;
      }
      predictions[k] = predictor.Predict(t + r.horizon_s);
    }
    MethodGazeEval m;
    m.method = method;
    std::vector<double> all, fixation, post, voxel;
    double area = 0;
    for (const FrameLatency& f : schedule) {
      const double sent = f.display_s - f.latency_s;
      if (sent < t0) continue;
      const std::size_t k =
          std::min(messages - 1, static_cast<std::size_t>((sent - t0) * o.gaze_rate_hz));
      const gaze::GazePrediction& p = predictions[k];
      const auto truth = gaze::DirectionAt(trace, f.display_s);
      if (!p.valid || !truth) continue;  // a blink at display, or nothing seen yet
      FrameGazeEval e;
      e.display_s = f.display_s;
      e.sent_s = t0 + k / o.gaze_rate_hz;
      e.error_deg = gaze::AngleDeg(*truth, p.direction);
      e.uncertainty_deg = p.uncertainty_deg;
      e.event = label_at(f.display_s);
      e.visible = visible_at(f.display_s);
      for (const auto& s : saccades) {
        if (s.start_s <= f.display_s && f.display_s <= s.start_s + o.post_saccade_window_s)
          e.post_saccade = true;
        if (s.start_s > e.sent_s && s.start_s <= f.display_s) e.unforeseeable = true;
      }
      e.hit = e.error_deg <= fovea + e.uncertainty_deg;
      e.hit_unwidened = e.error_deg <= fovea;
      e.hit_8deg = e.error_deg <= 8.0 + e.uncertainty_deg;
      // The acuity the eye got: the voxel of the region the true gaze fell in (the widened
      // bounds place it; the unwidened region's inner edge sets its voxel), over the fovea's.
      const std::vector<double> bounds =
          foveation::WidenedBoundsDeg(condition.bounds_deg, e.uncertainty_deg);
      int region = static_cast<int>(bounds.size());
      for (std::size_t i = 0; i < bounds.size(); ++i) {
        if (e.error_deg <= bounds[i]) {
          region = static_cast<int>(i);
          break;
        }
      }
      double lo = 0, hi = 0;
      condition.RegionRangeDeg(region, &lo, &hi);
      e.seen_voxel_ratio = acuity.MarDeg(foveation::RepresentativeEccentricityDeg(
                               lo, hi, foveation::EccentricitySample::kInnerEdge)) /
                           acuity.MarDeg(0.0);
      e.fovea_area_factor = SolidAngleFactor(fovea, fovea + e.uncertainty_deg);
      all.push_back(e.error_deg);
      // "In a fixation": the eye was fixating when the message was sent and still is at
      // display, with no saccade in between (the predictor's own drift and noise).
      e.sent_event = label_at(e.sent_s);
      const gaze::EyeEvent sent_event = e.sent_event;
      bool saccade_between = false;
      for (const auto& s : saccades)
        saccade_between |= s.end_s >= e.sent_s && s.start_s <= f.display_s;
      if (e.event == gaze::EyeEvent::kFixation && sent_event == gaze::EyeEvent::kFixation &&
          !saccade_between) {
        fixation.push_back(e.error_deg);
      }
      if (e.post_saccade) post.push_back(e.error_deg);
      voxel.push_back(e.seen_voxel_ratio);
      area += e.fovea_area_factor;
      m.foveal_hit_rate += e.hit;
      m.foveal_hit_rate_unwidened += e.hit_unwidened;
      m.foveal_hit_rate_8deg += e.hit_8deg;
      if (!e.hit) {
        ++m.misses;
        m.unforeseeable_misses += e.unforeseeable;
      }
      m.visible_frames += e.visible;
      m.visible_misses += e.visible && !e.hit;
      m.frames.push_back(e);
    }
    if (m.frames.empty()) return InvalidArgumentError("gaze eval: no frame could be evaluated");
    const double n = static_cast<double>(m.frames.size());
    m.foveal_hit_rate /= n;
    m.foveal_hit_rate_unwidened /= n;
    m.foveal_hit_rate_8deg /= n;
    if (m.visible_frames > 0) {
      m.visible_hit_rate = 1.0 - static_cast<double>(m.visible_misses) / m.visible_frames;
    }
    m.fovea_area_factor_mean = area / n;
    m.error = Stats(all);
    m.fixation_error = Stats(fixation);
    m.post_saccade_error = Stats(post);
    m.seen_voxel_ratio = Stats(voxel);
    r.methods.push_back(std::move(m));
  }
  return r;
}

nlohmann::json GazeEvalToJson(const GazeEvalResult& r) {
  auto stats = [](const ErrorStats& s) {
    return nlohmann::json{{"mean", s.mean}, {"p95", s.p95}, {"frames", s.n}};
  };
  nlohmann::json methods = nlohmann::json::object();
  for (const auto& m : r.methods) {
    methods[gaze::PredictionMethodName(m.method)] = {
        {"frames", m.frames.size()},
        {"foveal_hit_rate", m.foveal_hit_rate},
        {"foveal_hit_rate_unwidened", m.foveal_hit_rate_unwidened},
        {"foveal_hit_rate_8deg", m.foveal_hit_rate_8deg},
        {"misses", m.misses},
        {"unforeseeable_misses", m.unforeseeable_misses},
        {"visible_frames", m.visible_frames},
        {"visible_misses", m.visible_misses},
        {"visible_hit_rate", m.visible_hit_rate},
        {"error_deg", stats(m.error)},
        {"fixation_error_deg", stats(m.fixation_error)},
        {"post_saccade_error_deg", stats(m.post_saccade_error)},
        {"seen_voxel_ratio", stats(m.seen_voxel_ratio)},
        {"fovea_area_factor", m.fovea_area_factor_mean}};
  }
  const TraceSummary& t = r.trace;
  return {{"trace", r.trace_name},
          {"latency_ms", r.options.frames.empty() ? r.options.latency_s * 1e3 : -1.0},
          {"latency_from_run", !r.options.frames.empty()},
          {"horizon_ms", r.horizon_s * 1e3},
          {"condition", r.options.condition},
          {"trace_summary",
           {{"duration_s", t.duration_s},
            {"valid_fraction", t.valid_fraction},
            {"short_loss_fraction", t.short_loss_fraction},
            {"eyes", t.eyes ? nlohmann::json{{"binocular", t.eyes->binocular},
                                             {"left_only", t.eyes->left_only},
                                             {"right_only", t.eyes->right_only},
                                             {"lost", t.eyes->lost}}
                            : nlohmann::json(nullptr)},
            {"median_interval_ms", t.median_interval_s * 1e3},
            {"saccades", t.saccades},
            {"saccades_per_s", t.saccades_per_s},
            {"median_saccade_amplitude_deg", t.median_amplitude_deg},
            {"median_peak_speed_deg_s", t.median_peak_speed_deg_s},
            {"fixation_fraction", t.fixation_fraction},
            {"saccade_fraction", t.saccade_fraction},
            {"pursuit_fraction", t.pursuit_fraction}}},
          {"fovea_margin_deg", r.options.predictor.fovea_margin_deg},
          {"suppression_after_landing_ms", r.options.suppression_after_landing_s * 1e3},
          {"foresight_bound",
           {{"frames", r.bound.frames},
            {"misses", r.bound.misses},
            {"foveal_hit_rate", r.bound.foveal_hit_rate},
            {"visible_frames", r.bound.visible_frames},
            {"visible_misses", r.bound.visible_misses},
            {"visible_hit_rate", r.bound.visible_hit_rate}}},
          {"detection_bound",
           {{"frames", r.detection_bound.frames},
            {"misses", r.detection_bound.misses},
            {"visible_misses", r.detection_bound.visible_misses},
            {"detection_ms", r.trace.median_interval_s * 1e3}}},
          {"methods", methods}};
}

std::string GazeEvalTable(const GazeEvalResult& r) {
  std::ostringstream os;
  char line[512];
  os << "| method | frames | error mean / p95 ° | fixation mean / p95 ° | post-saccade mean / p95 "
        "° "
        "| foveal hit rate (unwidened) | 8° hit rate | misses (unforeseeable) | visible misses / "
        "frames | seen voxel ratio mean / p95 | fovea area × |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& m : r.methods) {
    std::snprintf(line, sizeof(line),
                  "| %s | %zu | %.2f / %.2f | %.2f / %.2f | %.2f / %.2f | %.3f (%.3f) | %.3f | "
                  "%zu (%zu) | %zu / %zu | %.2f / %.2f | %.3f |\n",
                  gaze::PredictionMethodName(m.method), m.frames.size(), m.error.mean, m.error.p95,
                  m.fixation_error.mean, m.fixation_error.p95, m.post_saccade_error.mean,
                  m.post_saccade_error.p95, m.foveal_hit_rate, m.foveal_hit_rate_unwidened,
                  m.foveal_hit_rate_8deg, m.misses, m.unforeseeable_misses, m.visible_misses,
                  m.visible_frames, m.seen_voxel_ratio.mean, m.seen_voxel_ratio.p95,
                  m.fovea_area_factor_mean);
    os << line;
  }
  std::snprintf(
      line, sizeof(line),
      "| foresight bound | %zu | – | – | – | %.3f | – | %zu (%zu) | %zu / %zu | – | – |\n",
      r.bound.frames, r.bound.foveal_hit_rate, r.bound.misses, r.bound.misses,
      r.bound.visible_misses, r.bound.visible_frames);
  os << line;
  return os.str();
}

std::string GazeEvalFramesCsv(const GazeEvalResult& r) {
  std::ostringstream os;
  os << "display_s,display_event,sent_event,unforeseeable,visible";
  for (const auto& m : r.methods) {
    const std::string n = gaze::PredictionMethodName(m.method);
    os << "," << n << "_error_deg," << n << "_uncertainty_deg";
  }
  os << "\n";
  // Every method evaluates the same frames (same schedule, same validity of the truth), but a
  // method may skip frames before its first prediction: align on display time.
  const auto& base = r.methods.front().frames;
  for (std::size_t i = 0; i < base.size(); ++i) {
    os << base[i].display_s << "," << gaze::EyeEventName(base[i].event) << ","
       << gaze::EyeEventName(base[i].sent_event) << "," << base[i].unforeseeable << ","
       << base[i].visible;
    for (const auto& m : r.methods) {
      const auto it =
          std::lower_bound(m.frames.begin(), m.frames.end(), base[i].display_s,
                           [](const FrameGazeEval& f, double v) { return f.display_s < v; });
      if (it != m.frames.end() && it->display_s == base[i].display_s) {
        os << "," << it->error_deg << "," << it->uncertainty_deg;
      } else {
        os << ",,";
      }
    }
    os << "\n";
  }
  return os.str();
}

std::string GazeEvalSaccadesCsv(const GazeEvalResult& r) {
  std::ostringstream os;
  os << "start_s,end_s,amplitude_deg,peak_speed_deg_s\n";
  for (const auto& s : r.events.saccades())
    os << s.start_s << "," << s.end_s << "," << s.amplitude_deg << "," << s.peak_speed_deg_s
       << "\n";
  return os.str();
}

StatusOr<std::vector<FrameLatency>> FrameLatenciesFromStats(const nlohmann::json& stats,
                                                            const std::string& name) {
  if (!stats.is_object() || !stats.contains("frames") || !stats["frames"].is_array()) {
    return MalformedError(name +
                          ": no \"frames\" list (user_client --stats-json writes one per frame)");
  }
  std::vector<FrameLatency> out;
  std::size_t index = 0;
  for (const auto& f : stats["frames"]) {
    const std::string where = name + ": frames[" + std::to_string(index++) + "]";
    if (!f.is_object() || !f.contains("rendered_at_s") || !f.contains("gaze_to_photon_ms") ||
        !f["rendered_at_s"].is_number() || !f["gaze_to_photon_ms"].is_number()) {
      return MalformedError(where + ": needs numbers rendered_at_s and gaze_to_photon_ms");
    }
    const double t = f["rendered_at_s"].get<double>(), l = f["gaze_to_photon_ms"].get<double>();
    if (!std::isfinite(t) || !std::isfinite(l)) return MalformedError(where + ": not finite");
    if (l < 0) continue;  // foveated before the server had a gaze
    if (l > 10'000) return MalformedError(where + ": gaze_to_photon_ms " + std::to_string(l));
    if (!out.empty() && t < out.back().display_s)
      return MalformedError(where + ": rendered_at_s goes backwards");
    out.push_back({t, l * 1e-3});
  }
  if (out.empty()) return MalformedError(name + ": no frame with a gaze-to-photon latency");
  return out;
}

Status GazeEvalOptions::Validate() const {
  FR_RETURN_IF_ERROR(RequireNonNegative("latency_s", latency_s));
  FR_RETURN_IF_ERROR(RequireInRange("display_rate_hz", display_rate_hz, 1.0, 1000.0));
  FR_RETURN_IF_ERROR(RequireInRange("gaze_rate_hz", gaze_rate_hz, 1.0, 10000.0));
  FR_RETURN_IF_ERROR(RequireNonNegative("post_saccade_window_s", post_saccade_window_s));
  FR_RETURN_IF_ERROR(
      RequireInRange("suppression_after_landing_s", suppression_after_landing_s, 0.0, 0.5));
  if (methods.empty()) return InvalidArgumentError("methods: at least one prediction method");
  FR_RETURN_IF_ERROR(predictor.Validate());
  return events.Validate();
}

}  // namespace fr::bench
