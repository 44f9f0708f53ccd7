// Per-frame measurements of the client (thesis Table 3.9 stages, end to end, points, bytes) and
// their summary: medians, 95th percentiles, bandwidth; printed as a table and written as JSON.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/statistics.h"
#include "core/visual_field.h"

namespace fr {

// Points of one object received in one frame (object-level conditions).
struct ObjectPoints {
  std::uint32_t id = 0;
  std::uint8_t kind = 0;
  std::string class_name;
  std::size_t points = 0;
};

struct FrameRecord {
  std::uint64_t frame_id = 0;
  std::vector<ObjectPoints> objects;  // by object id; empty without an object layer
  bool complete = true;
  int regions_received = 0, region_count = 0, failed_regions = 0;
  std::vector<std::size_t> points_per_region;  // by region index (0 where missing)
  std::size_t points = 0, payload_bytes = 0;
  // Server stages (ms)
  double log_read_ms = 0, conversion_server_ms = 0, partition_ms = 0, sampling_ms = 0,
         encoding_ms = 0;
  // Network and client stages (ms)
  double transfer_ms = 0, decoding_ms = 0, conversion_client_ms = 0, rendering_ms = 0;
  // The scene's publication on the server (after reading and conversion, server clock) ->
  // frame rendered (client clock + offset).
  double e2e_ms = 0;
  // The frame's times arrived (a partial delta frame may have lost the chunk that carries them):
  // only then are transfer, e2e and gaze-to-photon measured.
  bool timed = true;
  // Capture -> rendered: e2e plus the server's conversion stage (back-projection and block
  // binning, or tracking, fusion and map extraction) that precedes the publication.
  double CaptureToPhotonMs() const { return e2e_ms + conversion_server_ms; }
  double rendered_at_s = 0;  // since the client started
  // Display time minus the time of the Gaze message the frame was foveated with (client clock);
  // < 0 when the frame was foveated before the server had any gaze.
  double gaze_to_photon_ms = -1;
  // With a replayed gaze (a trace, scanpath, fixed): the angle between the true gaze at display
  // and the (predicted) gaze the frame was foveated with; < 0 when unknown. The uncertainty the
  // server widened the fovea by.
  double gaze_error_deg = -1;
  double gaze_uncertainty_deg = 0;
  // Whether the eye saw the frame (gaze::SeenAt: not in a saccade, its suppression or a blink):
  // 1, 0, or -1 when the gaze source cannot tell.
  int gaze_seen = -1;
  // Rate control (auto conditions): the frame's quality factor and ladder stage, the server's
  // rate estimate (bytes/s); bytes this frame brought over the wire.
  double quality_scale = 1;
  int quality_stage = 0;
  double rate_estimate_bytes_per_s = 0;
  // Delta map streaming: a map frame, and the client's block map after it (blocks, points).
  bool map_frame = false;
  std::size_t map_blocks = 0, map_points = 0;
  // Drawn (not --no-render), and the points handed to the rasteriser: those of the frame (or
  // held map) the head could see.
  bool drawn = false;
  std::size_t points_drawn = 0;
};

// Each quantity's median, p95 and mean (core/statistics.h: one definition of the quantiles).
using Percentiles = Summary;

struct ClientSummary {
  std::string condition, stream_mode, source;
  std::size_t frames_rendered = 0, frames_partial = 0, frames_dropped = 0, late_chunks = 0;
  std::size_t failed_regions = 0;
  double wall_s = 0;
  std::uint64_t rx_bytes = 0, tx_bytes = 0;
  double rx_bytes_per_s = 0, tx_bytes_per_s = 0;
  double clock_offset_ms = 0, best_rtt_ms = 0;
  Percentiles e2e_ms, points_per_frame, bytes_per_frame;
  Percentiles capture_to_photon_ms;  // FrameRecord::CaptureToPhotonMs
  Percentiles points_drawn;          // frames that were rendered
  Percentiles gaze_to_photon_ms;
  // Frames with a known gaze error: the error, and the share of frames whose true gaze lay in
  // the displayed fovea (5° + the uncertainty it was widened by; and without the widening).
  std::size_t gaze_error_frames = 0;
  Percentiles gaze_error_deg, gaze_uncertainty_deg;
  double foveal_hit_rate = 0, foveal_hit_rate_unwidened = 0;
  // Of those, the frames the eye saw, and how many of them missed the displayed fovea.
  std::size_t visible_frames = 0, visible_misses = 0;
  // Auto conditions (adaptive = some frame carried a rate estimate).
  bool adaptive = false;
  Percentiles rate_estimate_bps;  // bits/s
  double quality_scale_median = 1, quality_scale_min = 1;
  std::size_t condition_switches = 0;  // changes of the quality ladder's stage between frames
  std::map<std::string, Percentiles> stage_ms;  // per stage name
  std::vector<double> points_per_region_median;
  struct ObjectSeen {
    std::uint8_t kind = 0;
    std::string class_name;
    std::size_t frames = 0, points = 0;
  };
  std::map<std::uint32_t, ObjectSeen> objects;  // every object id received
  // Delta map streaming (some frame was a map frame): the block map's size after each frame,
  // and how often the client asked for it again.
  bool map_delta = false;
  Percentiles map_points, map_blocks;
  std::uint64_t map_resyncs = 0;
  // Map frames applied but not rendered because a newer one was already waiting (catch-up).
  std::uint64_t map_frames_caught_up = 0;
};

// The summary of frames as they are rendered, in bounded memory (core/statistics.h
// RunningSummary: exact for the first 65,536 frames, a uniform sample's quantiles beyond; at most
// kMaxRegions regions and kMaxObjects object ids are tracked).
class ClientStatsAccumulator {
 public:
  static constexpr std::size_t kMaxRegions = 64;
  static constexpr std::size_t kMaxObjects = 4096;
  ClientStatsAccumulator();
  void Add(const FrameRecord& frame);
  // The summary so far (the wall time, bytes and counters of the session are the caller's).
  ClientSummary Summary() const;
  std::size_t frames() const { return frames_; }

 private:
  ClientSummary counts_;  // counters and objects
  std::size_t frames_ = 0, hits_ = 0, hits_unwidened_ = 0;
  int last_stage_ = -1;
  double quality_min_ = 0;
  RunningSummary e2e_, capture_to_photon_, points_, bytes_, g2p_, rate_, quality_, gaze_error_,
      uncertainty_, map_points_, map_blocks_, drawn_;
  std::vector<RunningSummary> stages_;      // by StageNames() index
  std::vector<RunningSummary> per_region_;  // by region index, < kMaxRegions
};

ClientSummary Summarise(const std::vector<FrameRecord>& frames);
// The JSON scripts read: frames_rendered, frames_partial, frames_dropped, e2e_ms{median,p95,
// mean}, stage_ms{<stage>: median}, stage_ms_p95, rx_bytes_per_s, tx_bytes_per_s,
// points_per_frame{median,...}, points_per_region_median, ...; with `frames` the per-frame list.
nlohmann::json SummaryToJson(const ClientSummary& s, const std::vector<FrameRecord>* frames);
std::string SummaryTable(const ClientSummary& s);

// Stage names in the thesis' order (Table 3.9).
const std::vector<std::string>& StageNames();

}  // namespace fr
