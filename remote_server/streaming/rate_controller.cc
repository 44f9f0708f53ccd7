#include "remote_server/streaming/rate_controller.h"

#include "core/saturating.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace fr {

Status RateControllerOptions::Validate() const {
  if (!(utilisation > 0.1 && utilisation <= 1.0))
    return InvalidArgumentError("rate control: utilisation must be in (0.1, 1]");
  if (!(link_paced_fraction > 0.0 && link_paced_fraction < 1.0))
    return InvalidArgumentError("rate control: link_paced_fraction must be in (0, 1)");
  if (!(startup_growth >= 0.0 && startup_growth <= 1.0) ||
      !(probe_growth >= 0.0 && probe_growth <= 1.0))
    return InvalidArgumentError("rate control: growth factors must be in [0, 1]");
  if (!(initial_rate_bytes_per_s > 0.0) || !(max_rate_bytes_per_s >= initial_rate_bytes_per_s))
    return InvalidArgumentError("rate control: rates must satisfy 0 < initial <= max");
  if (!(min_budget_bytes >= 0.0))
    return InvalidArgumentError("rate control: min_budget_bytes must be >= 0");
  if (!(min_budget_share >= 0.0 && min_budget_share <= 1.0))
    return InvalidArgumentError("rate control: min_budget_share must be in [0, 1]");
  return Status::Ok();
}

RateController::RateController(const RateControllerOptions& options)
    : options_(options), rate_(options.initial_rate_bytes_per_s) {}

void RateController::OnFrameSent(std::uint64_t frame_id, std::size_t wire_bytes,
                                 std::int64_t dispatch_us, std::int64_t /*written_us*/) {
  sent_.push_back({frame_id, wire_bytes, dispatch_us, Budget()});
  while (sent_.size() > 64) sent_.pop_front();
}

void RateController::OnReceipt(const proto::FrameReceipt& receipt) {
  // Only receipts of frames this controller saw go out, once, in order.
  if (receipt.frame_id <= last_receipt_frame_) return;
  while (!sent_.empty() && sent_.front().frame_id < receipt.frame_id) sent_.pop_front();
  if (sent_.empty() || sent_.front().frame_id != receipt.frame_id) return;
  const Sent sent = sent_.front();
  sent_.pop_front();
  last_receipt_frame_ = receipt.frame_id;
  client_processing_s_ =
      std::clamp(static_cast<double>(receipt.client_processing_ms), 0.0, 1e4) * 1e-3;
  if (receipt.complete_server_us == 0 || receipt.bytes == 0) return;  // no clock offset yet
  // Goodput of the last second: whatever the link delivered, it can carry.
  delivered_.emplace_back(receipt.complete_server_us, receipt.bytes);
  while (!delivered_.empty() &&
         delivered_.front().first < SaturatingSub(receipt.complete_server_us, 1'000'000)) {
    delivered_.pop_front();
  }
  // Dispersion: both ends on the client's clock, so the offset's error cancels.
  const double dispersion_s =
      static_cast<double>(SaturatingSub(receipt.complete_server_us, receipt.first_rx_server_us)) *
      1e-6;
  // A link-paced frame brackets the capacity. Its B bytes took d: at most B / d (a token
  // bucket may have carried part of them). If its predecessor was paced too, the bucket was
  // empty when that one ended, so only the gap g between them refilled it: at least
  // B / (d + g). A serializing link meets the upper bound, a token bucket the lower one.
  const bool paced = dispersion_s >= options_.link_paced_fraction * frame_interval_s_;
  const double gap_s = std::max(
      0.0,
      static_cast<double>(SaturatingSub(receipt.first_rx_server_us, last_complete_us_)) * 1e-6);
  const bool lower_bound_valid = last_paced_ && last_complete_us_ > 0;
  last_complete_us_ = receipt.complete_server_us;
  last_paced_ = paced;
  if (paced) {
    PacedSample p;
    p.bytes = static_cast<double>(receipt.bytes);
    p.dispersion_s = dispersion_s;
    p.gap_s = gap_s;
    p.gap_known = lower_bound_valid;
    p.upper = p.bytes / dispersion_s;
    AddPacedSample(p);
    if (p.upper < rate_) {
      Sample(p.upper, /*exact=*/true);  // below the estimate: the link got slower, follow now
    } else {
      // Towards what the window agrees on: down at once, up no faster than probing.
      const double estimate = PacedEstimate();
      Sample(std::min(estimate, rate_ * (1.0 + options_.probe_growth)), /*exact=*/true);
    }
  } else {
    if (static_cast<double>(sent.wire_bytes) >= 0.5 * sent.budget_bytes) {
      // The link carried a frame that used its budget without pacing it: probe for more.
      // (A frame far below its budget says nothing about the capacity: application-limited.)
      Grow();
    }
    // Never below what the link evidently delivered over the last second.
    if (delivered_.size() >= 2) {
      double bytes = 0.0;
      for (const auto& d : delivered_) bytes += d.second;
      const double span_s =
          static_cast<double>(SaturatingSub(delivered_.back().first, delivered_.front().first)) *
          1e-6;
      if (span_s > 0.25) rate_ = std::max(rate_, bytes / (span_s + frame_interval_s_));
    }
  }
}

void RateController::OnTcpSample(const LinkSample& sample) {
  // Sender side: acknowledgements while data waited all through an interval arrive at the
  // bottleneck's rate. Over an interval of at least two round trips (acknowledgements come in
  // bursts) such a rate below the estimate lowers it at once, a frame earlier than the
  // client's receipt could; above it, it proves nothing (a token bucket's burst).
  constexpr std::uint64_t kBackloggedBytes = 8192;
  in_flight_ = sample.in_flight_bytes;
  if (sample.in_flight_bytes < kBackloggedBytes) {
    backlog_start_.reset();
    return;
  }
  if (!backlog_start_ || sample.bytes_acked < backlog_start_->bytes_acked ||
      sample.time_us <= backlog_start_->time_us) {
    backlog_start_ = sample;
    return;
  }
  const double dt = static_cast<double>(sample.time_us - backlog_start_->time_us) * 1e-6;
  const double window_s = std::max({0.025, 2e-6 * sample.rtt_us, 2e-6 * backlog_start_->rtt_us});
  if (dt < window_s) return;
  const double acked = static_cast<double>(sample.bytes_acked - backlog_start_->bytes_acked);
  // At most a halving per interval: acknowledgements can stall for reasons other than the
  // link's rate (a retransmission timeout, a delayed ACK path); receipts confirm the rest.
  if (acked / dt < rate_) Sample(std::max(acked / dt, 0.5 * rate_), /*exact=*/false);
  backlog_start_ = sample;
}

void RateController::AddPacedSample(const PacedSample& p) {
  // A sample far below the window's starts a new one: the link got slower. (Samples far
  // above are a token bucket's bursts as often as a faster link: the median outvotes them.)
  if (!paced_.empty()) {
    std::vector<double> uppers;
    for (const auto& q : paced_) uppers.push_back(q.upper);
    std::nth_element(uppers.begin(), uppers.begin() + uppers.size() / 2, uppers.end());
    if (p.upper < 0.7 * uppers[uppers.size() / 2]) paced_.clear();
  }
  paced_.push_back(p);
  while (paced_.size() > kPacedWindow) paced_.pop_front();
}

double RateController::PacedEstimate() const {
  // The link as a token bucket of rate C and depth b (b = 0: a plain serializer). A paced
  // frame whose predecessor was paced found the bucket refilled for its gap g only:
  //     B = C·d + min(b, C·g).
  // Least squares over the window for (C, b): for each candidate C the best b is a 1-D
  // piecewise-quadratic minimum; C is searched between the samples' bounds.
  std::vector<const PacedSample*> fit;
  double c_lo = std::numeric_limits<double>::infinity(), c_hi = 0.0;
  for (const auto& p : paced_) {
    c_hi = std::max(c_hi, p.upper);
    if (!p.gap_known) continue;
    fit.push_back(&p);
    c_lo = std::min(c_lo, p.bytes / (p.dispersion_s + p.gap_s));
  }
  if (fit.size() < 3) {
    std::vector<double> uppers;
    for (const auto& p : paced_) uppers.push_back(p.upper);
    std::sort(uppers.begin(), uppers.end());
    return uppers[uppers.size() / 2];
  }
  auto sse = [&](double c) {
    // r_k = B_k − C·d_k must equal min(b, C·g_k).
    std::vector<std::pair<double, double>> rc;  // (cap C·g, residual r)
    for (const auto* p : fit) rc.emplace_back(c * p->gap_s, p->bytes - c * p->dispersion_s);
    std::sort(rc.begin(), rc.end());
    double best = std::numeric_limits<double>::infinity();
    // b in [cap_{i-1}, cap_i]: samples i.. are capped by b, the others by their own cap.
    double fixed = 0.0;
    for (std::size_t i = 0; i <= rc.size(); ++i) {
      const double lo = i == 0 ? 0.0 : rc[i - 1].first;
      const double hi = i == rc.size() ? std::numeric_limits<double>::infinity() : rc[i].first;
      double sum = 0.0;
      for (std::size_t k = i; k < rc.size(); ++k) sum += rc[k].second;
      const std::size_t n = rc.size() - i;
      const double b = n > 0 ? std::clamp(sum / n, lo, hi) : lo;
      double e = fixed;
      for (std::size_t k = i; k < rc.size(); ++k) e += (rc[k].second - b) * (rc[k].second - b);
      best = std::min(best, e);
      if (i < rc.size()) fixed += (rc[i].second - rc[i].first) * (rc[i].second - rc[i].first);
    }
    return best;
  };
  // Golden-section search on [c_lo, c_hi] after a coarse scan (the SSE is not always unimodal).
  double best_c = c_hi, best_e = sse(c_hi);
  constexpr int kScan = 24;
  for (int i = 0; i <= kScan; ++i) {
    const double c = c_lo + (c_hi - c_lo) * i / kScan;
    const double e = sse(c);
    if (e < best_e) best_e = e, best_c = c;
  }
  double a = std::max(c_lo, best_c - (c_hi - c_lo) / kScan);
  double z = std::min(c_hi, best_c + (c_hi - c_lo) / kScan);
  for (int i = 0; i < 30; ++i) {
    const double m1 = z - 0.618 * (z - a), m2 = a + 0.618 * (z - a);
    if (sse(m1) < sse(m2)) {
      z = m2;
    } else {
      a = m1;
    }
  }
  return 0.5 * (a + z);
}

void RateController::Grow() {
  const double g = link_paced_seen_ ? options_.probe_growth : options_.startup_growth;
  rate_ = std::min(rate_ * (1.0 + g), options_.max_rate_bytes_per_s);
}

void RateController::Sample(double rate_bytes_per_s, bool exact) {
  link_paced_seen_ = true;
  ++link_paced_samples_;
  rate_ = std::clamp(exact ? rate_bytes_per_s : std::min(rate_, rate_bytes_per_s), 1000.0,
                     options_.max_rate_bytes_per_s);
}

double RateController::Budget() const { return rate_ * options_.utilisation * frame_interval_s_; }

double RateController::BudgetBytes(double frame_interval_s, double transfer_limit_s,
                                   std::size_t queued_bytes, double lead_time_s) {
  if (frame_interval_s > 0.0) frame_interval_s_ = frame_interval_s;
  const double window_s =
      std::min(options_.utilisation * frame_interval_s_, std::max(transfer_limit_s, 0.0));
  const double sustainable = rate_ * window_s;
  // What is still ahead of this frame — the server's queue and the kernel's unacknowledged
  // bytes — is sent first and delays it, less what drains while this frame is encoded.
  const double ahead =
      std::max(0.0, static_cast<double>(queued_bytes) + static_cast<double>(in_flight_) -
                        rate_ * std::max(lead_time_s, 0.0));
  return std::max(
      {options_.min_budget_bytes, sustainable - ahead, options_.min_budget_share * sustainable});
}

double AdaptivePlanner::PredictBytes(const std::vector<foveation::RegionPlan>& regions,
                                     const foveation::QualityLadder& ladder, double q) const {
  double bytes = 0.0;
  for (const auto& r : regions) {
    const foveation::RegionAdjustment a = ladder.Adjust(r.region, q);
    const double voxel = r.region == 0
                             ? (a.voxel_scale > 1.0 ? r.base_voxel_m * a.voxel_scale : 0.0)
                             : r.base_voxel_m * a.voxel_scale;
    bytes += model_.PredictBytes(r.region, r.points_in, r.distance_m, voxel, a.keep_fraction);
  }
  return bytes;
}

double AdaptivePlanner::ChooseQuality(const std::vector<foveation::RegionPlan>& regions,
                                      const foveation::QualityLadder& ladder) {
  double target = 1.0;
  if (PredictBytes(regions, ladder, 1.0) > budget_) {
    // Predicted bytes fall monotonically with q: bisect for the largest q within the budget.
    double lo = 0.0, hi = 1.0;
    if (PredictBytes(regions, ladder, 0.0) > budget_) {
      hi = 0.0;
    } else {
      for (int i = 0; i < 30; ++i) {
        const double mid = 0.5 * (lo + hi);
        (PredictBytes(regions, ladder, mid) <= budget_ ? lo : hi) = mid;
      }
    }
    target = lo;
  }
  const double max_rise = max_rise_doublings_ / std::max(ladder.span(), 1e-6);
  quality_ = first_ ? target : std::min(target, quality_ + max_rise);
  first_ = false;
  return quality_;
}

void AdaptivePlanner::Observe(const std::vector<foveation::RegionObservation>& regions) {
  model_.Observe(regions);
}

}  // namespace fr
