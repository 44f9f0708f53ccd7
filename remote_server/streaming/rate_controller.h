// RateController: the per-client link model and byte budget of the `auto` conditions; and
// AdaptivePlanner, which turns that budget into the quality ladder's factor for each frame.
// The control law, its estimators and why it is stable are in docs/rate_control.md.
//
// Inputs (all times on the server's steady clock, microseconds):
//   * OnFrameSent   — a frame's wire bytes, when it was handed to the socket and when the kernel
//                     took its last byte;
//   * OnReceipt     — the client's FrameReceipt: when the frame's first and last byte arrived;
//   * OnTcpSample   — TCP_INFO of the client's connections (bytes acknowledged, unacknowledged
//                     and not yet sent), sampled while frames are in flight.
// Output: BudgetBytes() — how many bytes the next frame may have so that it is delivered within
// the frame interval (no queue grows) and the client's latency target.
//
// No clocks, threads or I/O: deterministic, driven by the session or by a simulated link.
#pragma once

#include <cstdint>
#include <deque>
#include <optional>
#include <vector>

#include "core/status.h"
#include "foveation/foveated_sampler.h"
#include "foveation/region_byte_model.h"
#include "proto/messages.h"

namespace fr {

struct RateControllerOptions {
  // η: the share of the estimated capacity a frame interval's budget uses. Default 0.85.
  double utilisation = 0.85;
  // θ: a frame whose arrival took at least θ of a frame interval was paced by the link, so its
  // dispersion measures the capacity. Default 0.2.
  double link_paced_fraction = 0.2;
  // Growth of the capacity estimate per frame while no frame is link-paced: g_s before the
  // first link-paced frame (start-up), g_p afterwards (probing). Defaults 0.4 and 0.08.
  double startup_growth = 0.4;
  double probe_growth = 0.08;
  // What is still ahead of a frame (queued, unacknowledged) may shrink its budget to no less
  // than this share of the sustainable budget: a backlog is drained over a few frames rather
  // than by one starved frame. Default 0.5.
  double min_budget_share = 0.5;
  // Ĉ before any measurement, bytes/s. Default 1.25e6 (10 Mbit/s).
  double initial_rate_bytes_per_s = 1.25e6;
  double max_rate_bytes_per_s = 1.25e9;
  double min_budget_bytes = 2048;
  Status Validate() const;
};

struct LinkSample {
  std::int64_t time_us = 0;
  std::uint64_t bytes_acked = 0;      // summed over the session's connections
  std::uint64_t in_flight_bytes = 0;  // unacknowledged + not yet sent
  std::uint32_t rtt_us = 0;           // smoothed RTT (the largest of the connections')
};

class RateController {
 public:
  explicit RateController(const RateControllerOptions& options = {});

  void OnFrameSent(std::uint64_t frame_id, std::size_t wire_bytes, std::int64_t dispatch_us,
                   std::int64_t written_us);
  void OnReceipt(const proto::FrameReceipt& receipt);
  void OnTcpSample(const LinkSample& sample);

  // Bytes the next frame may have. `frame_interval_s`: the source's frame period;
  // `transfer_limit_s`: the longest transfer the client's latency target leaves (target minus
  // the pipeline's own processing); `queued_bytes`: bytes of this client's frames still waiting
  // in the server's queues (sent first); `lead_time_s`: how long until this frame is sent (its
  // encoding), during which what is ahead of it keeps draining.
  double BudgetBytes(double frame_interval_s, double transfer_limit_s, std::size_t queued_bytes,
                     double lead_time_s = 0.0);

  double rate_bytes_per_s() const { return rate_; }
  bool link_paced_seen() const { return link_paced_seen_; }
  std::uint64_t link_paced_samples() const { return link_paced_samples_; }
  // The unacknowledged bytes in the kernel at the latest TCP sample.
  std::uint64_t in_flight_bytes() const { return in_flight_; }
  // The client's processing time per frame from its latest receipt, seconds.
  double client_processing_s() const { return client_processing_s_; }

 private:
  struct PacedSample {
    double bytes = 0.0, dispersion_s = 0.0, gap_s = 0.0;
    bool gap_known = false;  // the predecessor was paced: the bucket was empty at its end
    double upper = 0.0;      // bytes / dispersion, bytes/s
  };
  static constexpr std::size_t kPacedWindow = 9;
  void AddPacedSample(const PacedSample& sample);
  // The capacity the recent link-paced frames agree on (docs/rate_control.md §1.2).
  double PacedEstimate() const;
  void Grow();
  // A capacity sample: `exact` ones replace the estimate, upper bounds only lower it.
  void Sample(double rate_bytes_per_s, bool exact);
  double Budget() const;  // η·Ĉ·T_f, the full-frame budget before subtracting what is ahead

  RateControllerOptions options_;
  double rate_;
  double frame_interval_s_ = 1.0 / 30.0;
  bool link_paced_seen_ = false;
  std::uint64_t link_paced_samples_ = 0;
  std::uint64_t in_flight_ = 0;
  double client_processing_s_ = 0.0;
  std::optional<LinkSample> backlog_start_;  // start of the current backlogged interval
  // Receipts of the last second, for the goodput floor of the estimate.
  std::deque<std::pair<std::int64_t, std::uint32_t>> delivered_;
  struct Sent {
    std::uint64_t frame_id;
    std::size_t wire_bytes;
    std::int64_t dispatch_us;
    double budget_bytes;  // the full-frame budget when it was sent
  };
  std::deque<Sent> sent_;  // awaiting receipts (bounded)
  std::uint64_t last_receipt_frame_ = 0;
  std::int64_t last_complete_us_ = 0;
  bool last_paced_ = false;
  std::deque<PacedSample> paced_;
};

// The QualityPlanner of an adaptive session: the largest quality factor whose predicted bytes
// (RegionByteModel) fit the budget set for the frame; it falls at once and rises by at most
// `max_rise` per frame, so the periphery does not flicker between levels.
class AdaptivePlanner : public foveation::QualityPlanner {
 public:
  // `max_rise_doublings`: how far up the ladder one frame may climb. `spacing_per_metre`: the
  // byte model's prior for how far apart a source's points are per metre of distance (1/fx for
  // a camera's back-projected pixels).
  explicit AdaptivePlanner(double max_rise_doublings = 1.0, double spacing_per_metre = 1.0 / 525.0)
      : max_rise_doublings_(max_rise_doublings), model_(0.3, spacing_per_metre) {}
  void set_budget_bytes(double bytes) { budget_ = bytes; }
  double ChooseQuality(const std::vector<foveation::RegionPlan>& regions,
                       const foveation::QualityLadder& ladder) override;
  // Learns from the frame just encoded.
  void Observe(const std::vector<foveation::RegionObservation>& regions);
  double last_quality() const { return quality_; }
  // Predicted bytes of `regions` at quality `q`.
  double PredictBytes(const std::vector<foveation::RegionPlan>& regions,
                      const foveation::QualityLadder& ladder, double q) const;

 private:
  double max_rise_doublings_;
  double budget_ = 0.0;
  double quality_ = 1.0;
  bool first_ = true;
  foveation::RegionByteModel model_;
};

}  // namespace fr
