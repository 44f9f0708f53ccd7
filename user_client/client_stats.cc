#include "user_client/client_stats.h"

#include <algorithm>
#include <cstdio>
#include <sstream>

namespace fr {

const std::vector<std::string>& StageNames() {
  static const std::vector<std::string> kNames = {"log_read", "conversion_server", "partitioning",
                                                  "sampling", "encoding",          "transfer",
                                                  "decoding", "conversion_client", "rendering"};
  return kNames;
}

ClientStatsAccumulator::ClientStatsAccumulator() : stages_(StageNames().size()) {}

void ClientStatsAccumulator::Add(const FrameRecord& f) {
  ClientSummary& s = counts_;
  ++frames_;
  s.frames_partial += !f.complete;
  s.failed_regions += f.failed_regions;
  if (f.timed) {
    e2e_.Add(f.e2e_ms);
    capture_to_photon_.Add(f.CaptureToPhotonMs());
  }
  if (f.gaze_to_photon_ms >= 0) g2p_.Add(f.gaze_to_photon_ms);
  if (f.gaze_error_deg >= 0) {
    gaze_error_.Add(f.gaze_error_deg);
    uncertainty_.Add(f.gaze_uncertainty_deg);
    hits_ += f.gaze_error_deg <= kFoveaBoundDeg + f.gaze_uncertainty_deg;
    hits_unwidened_ += f.gaze_error_deg <= kFoveaBoundDeg;
    if (f.gaze_seen == 1) {
      ++s.visible_frames;
      s.visible_misses += f.gaze_error_deg > kFoveaBoundDeg + f.gaze_uncertainty_deg;
    }
  }
  if (f.rate_estimate_bytes_per_s > 0) {
    s.adaptive = true;
    rate_.Add(f.rate_estimate_bytes_per_s * 8.0);
    quality_min_ =
        quality_.count() == 0 ? f.quality_scale : std::min(quality_min_, f.quality_scale);
    quality_.Add(f.quality_scale);
    if (last_stage_ >= 0 && f.quality_stage != last_stage_) ++s.condition_switches;
    last_stage_ = f.quality_stage;
  }
  points_.Add(static_cast<double>(f.points));
  if (f.drawn) drawn_.Add(static_cast<double>(f.points_drawn));
  bytes_.Add(static_cast<double>(f.payload_bytes));
  if (f.map_frame) {
    s.map_delta = true;
    map_points_.Add(static_cast<double>(f.map_points));
    map_blocks_.Add(static_cast<double>(f.map_blocks));
  }
  const double values[] = {f.log_read_ms, f.conversion_server_ms, f.partition_ms,
                           f.sampling_ms, f.encoding_ms,          f.transfer_ms,
                           f.decoding_ms, f.conversion_client_ms, f.rendering_ms};
  for (std::size_t i = 0; i < stages_.size(); ++i) stages_[i].Add(values[i]);
  for (const auto& o : f.objects) {
    auto it = s.objects.find(o.id);
    if (it == s.objects.end()) {
      if (s.objects.size() >= kMaxObjects) continue;
      it = s.objects.emplace(o.id, ClientSummary::ObjectSeen{}).first;
    }
    auto& seen = it->second;
    seen.kind = o.kind;
    if (!o.class_name.empty()) seen.class_name = o.class_name;
    ++seen.frames;
    seen.points += o.points;
  }
  const std::size_t regions = std::min(f.points_per_region.size(), kMaxRegions);
  if (per_region_.size() < regions) per_region_.resize(regions, RunningSummary(8192));
  for (std::size_t r = 0; r < regions; ++r) {
    per_region_[r].Add(static_cast<double>(f.points_per_region[r]));
  }
}

ClientSummary ClientStatsAccumulator::Summary() const {
  ClientSummary s = counts_;
  s.frames_rendered = frames_;
  s.e2e_ms = e2e_.summary();
  s.capture_to_photon_ms = capture_to_photon_.summary();
  s.gaze_to_photon_ms = g2p_.summary();
  s.gaze_error_frames = gaze_error_.count();
  if (gaze_error_.count() > 0) {
    s.gaze_error_deg = gaze_error_.summary();
    s.gaze_uncertainty_deg = uncertainty_.summary();
    s.foveal_hit_rate = static_cast<double>(hits_) / gaze_error_.count();
    s.foveal_hit_rate_unwidened = static_cast<double>(hits_unwidened_) / gaze_error_.count();
  }
  s.rate_estimate_bps = rate_.summary();
  if (quality_.count() > 0) {
    s.quality_scale_median = quality_.summary().median;
    s.quality_scale_min = quality_min_;
  }
  s.map_points = map_points_.summary();
  s.map_blocks = map_blocks_.summary();
  s.points_per_frame = points_.summary();
  s.points_drawn = drawn_.summary();
  s.bytes_per_frame = bytes_.summary();
  for (std::size_t i = 0; i < stages_.size(); ++i)
    s.stage_ms[StageNames()[i]] = stages_[i].summary();
  for (const auto& r : per_region_) s.points_per_region_median.push_back(r.summary().median);
  return s;
}

ClientSummary Summarise(const std::vector<FrameRecord>& frames) {
  ClientStatsAccumulator accumulator;
  for (const auto& f : frames) accumulator.Add(f);
  return accumulator.Summary();
}

nlohmann::json SummaryToJson(const ClientSummary& s, const std::vector<FrameRecord>* frames) {
  nlohmann::json stage_median = nlohmann::json::object(), stage_p95 = nlohmann::json::object();
  for (const auto& name : StageNames()) {
    auto it = s.stage_ms.find(name);
    stage_median[name] = it == s.stage_ms.end() ? 0.0 : it->second.median;
    stage_p95[name] = it == s.stage_ms.end() ? 0.0 : it->second.p95;
  }
  auto pct = [](const Percentiles& p) {
    return nlohmann::json{{"median", p.median}, {"p95", p.p95}, {"mean", p.mean}};
  };
  nlohmann::json j = {{"condition", s.condition},
                      {"stream_mode", s.stream_mode},
                      {"source", s.source},
                      {"frames_rendered", s.frames_rendered},
                      {"frames_partial", s.frames_partial},
                      {"frames_dropped", s.frames_dropped},
                      {"late_chunks", s.late_chunks},
                      {"failed_regions", s.failed_regions},
                      {"wall_s", s.wall_s},
                      {"rx_bytes", s.rx_bytes},
                      {"tx_bytes", s.tx_bytes},
                      {"rx_bytes_per_s", s.rx_bytes_per_s},
                      {"tx_bytes_per_s", s.tx_bytes_per_s},
                      {"clock_offset_ms", s.clock_offset_ms},
                      {"best_rtt_ms", s.best_rtt_ms},
                      {"e2e_ms", pct(s.e2e_ms)},
                      {"capture_to_photon_ms", pct(s.capture_to_photon_ms)},
                      {"gaze_to_photon_ms", pct(s.gaze_to_photon_ms)},
                      {"stage_ms", stage_median},
                      {"stage_ms_p95", stage_p95},
                      {"points_per_frame", pct(s.points_per_frame)},
                      {"points_drawn", pct(s.points_drawn)},
                      {"bytes_per_frame", pct(s.bytes_per_frame)},
                      {"points_per_region_median", s.points_per_region_median}};
  if (s.gaze_error_frames > 0) {
    j["gaze_error_deg"] = pct(s.gaze_error_deg);
    j["gaze_uncertainty_deg"] = pct(s.gaze_uncertainty_deg);
    j["foveal_hit_rate"] = s.foveal_hit_rate;
    j["foveal_hit_rate_unwidened"] = s.foveal_hit_rate_unwidened;
    j["gaze_error_frames"] = s.gaze_error_frames;
    j["visible_frames"] = s.visible_frames;
    j["visible_misses"] = s.visible_misses;
  }
  if (s.adaptive) {
    j["rate_estimate_bps"] = {{"median", s.rate_estimate_bps.median}};
    j["quality_scale"] = {{"median", s.quality_scale_median}, {"min", s.quality_scale_min}};
    j["condition_switches"] = s.condition_switches;
  }
  if (s.map_delta) {
    j["map_points"] = pct(s.map_points);
    j["map_blocks"] = pct(s.map_blocks);
    j["map_resyncs"] = s.map_resyncs;
    j["map_frames_caught_up"] = s.map_frames_caught_up;
  }
  if (!s.objects.empty()) {
    static const char* kKinds[] = {"background", "semantic", "geometric", "structure"};
    nlohmann::json objects = nlohmann::json::array();
    for (const auto& [id, o] : s.objects) {
      objects.push_back(
          {{"id", id},
           {"kind", kKinds[o.kind < 4 ? o.kind : 0]},
           {"class", o.class_name},
           {"frames", o.frames},
           {"mean_points", o.frames > 0 ? static_cast<double>(o.points) / o.frames : 0.0}});
    }
    j["objects"] = objects;
  }
  if (frames != nullptr) {
    nlohmann::json list = nlohmann::json::array();
    for (const auto& f : *frames) {
      list.push_back({{"frame_id", f.frame_id},
                      {"complete", f.complete},
                      {"regions", f.regions_received},
                      {"points", f.points},
                      {"bytes", f.payload_bytes},
                      {"points_per_region", f.points_per_region},
                      {"map_points", f.map_points},
                      {"map_blocks", f.map_blocks},
                      {"points_drawn", f.points_drawn},
                      {"e2e_ms", f.e2e_ms},
                      {"rendered_at_s", f.rendered_at_s},
                      {"gaze_to_photon_ms", f.gaze_to_photon_ms},
                      {"gaze_error_deg", f.gaze_error_deg},
                      {"gaze_uncertainty_deg", f.gaze_uncertainty_deg},
                      {"gaze_seen", f.gaze_seen},
                      {"quality_scale", f.quality_scale},
                      {"quality_stage", f.quality_stage},
                      {"rate_estimate_bps", f.rate_estimate_bytes_per_s * 8.0},
                      {"stage_ms",
                       {{"log_read", f.log_read_ms},
                        {"conversion_server", f.conversion_server_ms},
                        {"partitioning", f.partition_ms},
                        {"sampling", f.sampling_ms},
                        {"encoding", f.encoding_ms},
                        {"transfer", f.transfer_ms},
                        {"decoding", f.decoding_ms},
                        {"conversion_client", f.conversion_client_ms},
                        {"rendering", f.rendering_ms}}}});
    }
    j["frames"] = list;
  }
  return j;
}

std::string SummaryTable(const ClientSummary& s) {
  std::ostringstream os;
  char line[256];
  std::snprintf(line, sizeof(line), "condition %s, %s streams, source %s\n", s.condition.c_str(),
                s.stream_mode.c_str(), s.source.c_str());
  os << line;
  std::snprintf(
      line, sizeof(line),
      "frames rendered %zu (partial %zu, dropped %zu), %.1f s, %.3f MB/s in, %.4f MB/s out\n",
      s.frames_rendered, s.frames_partial, s.frames_dropped, s.wall_s, s.rx_bytes_per_s / 1e6,
      s.tx_bytes_per_s / 1e6);
  os << line;
  std::snprintf(line, sizeof(line), "points/frame median %.0f, bytes/frame median %.0f\n",
                s.points_per_frame.median, s.bytes_per_frame.median);
  os << line;
  os << "| stage | median ms | p95 ms |\n|---|---|---|\n";
  for (const auto& name : StageNames()) {
    auto it = s.stage_ms.find(name);
    if (it == s.stage_ms.end()) continue;
    std::snprintf(line, sizeof(line), "| %s | %.2f | %.2f |\n", name.c_str(), it->second.median,
                  it->second.p95);
    os << line;
  }
  std::snprintf(line, sizeof(line), "| end to end | %.2f | %.2f |\n", s.e2e_ms.median,
                s.e2e_ms.p95);
  os << line;
  std::snprintf(line, sizeof(line), "| capture to photon | %.2f | %.2f |\n",
                s.capture_to_photon_ms.median, s.capture_to_photon_ms.p95);
  os << line;
  std::snprintf(line, sizeof(line), "| gaze to photon | %.2f | %.2f |\n",
                s.gaze_to_photon_ms.median, s.gaze_to_photon_ms.p95);
  os << line;
  if (s.gaze_error_frames > 0) {
    std::snprintf(line, sizeof(line),
                  "gaze error at display: mean %.2f°, p95 %.2f°; foveal hit rate %.3f (%.3f "
                  "without widening), mean widening %.2f°; visible misses %zu of %zu\n",
                  s.gaze_error_deg.mean, s.gaze_error_deg.p95, s.foveal_hit_rate,
                  s.foveal_hit_rate_unwidened, s.gaze_uncertainty_deg.mean, s.visible_misses,
                  s.visible_frames);
    os << line;
  }
  if (s.adaptive) {
    std::snprintf(line, sizeof(line),
                  "auto: rate estimate median %.2f Mbit/s, quality median %.2f (min %.2f), %zu "
                  "stage switches\n",
                  s.rate_estimate_bps.median / 1e6, s.quality_scale_median, s.quality_scale_min,
                  s.condition_switches);
    os << line;
  }
  if (s.map_delta) {
    std::snprintf(line, sizeof(line),
                  "delta map: %.0f blocks, %.0f points held (median), %llu resyncs, %llu frames "
                  "caught up (applied, not rendered)\n",
                  s.map_blocks.median, s.map_points.median,
                  static_cast<unsigned long long>(s.map_resyncs),
                  static_cast<unsigned long long>(s.map_frames_caught_up));
    os << line;
  }
  if (!s.objects.empty()) {
    static const char* kKinds[] = {"background", "semantic", "geometric", "structure"};
    os << "\n| object id | kind | class | frames | mean points |\n|---|---|---|---|---|\n";
    for (const auto& [id, o] : s.objects) {
      std::snprintf(line, sizeof(line), "| %u | %s | %s | %zu | %.0f |\n", id,
                    kKinds[o.kind < 4 ? o.kind : 0],
                    o.class_name.empty() ? "-" : o.class_name.c_str(), o.frames,
                    o.frames > 0 ? static_cast<double>(o.points) / o.frames : 0.0);
      os << line;
    }
  }
  return os.str();
}

}  // namespace fr
