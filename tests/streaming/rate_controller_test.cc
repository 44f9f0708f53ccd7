// The rate controller and the adaptive planner against a deterministic simulated link: a token
// bucket (rate schedule, bucket size) feeding a FIFO, a fixed one-way delay, a sender with one
// frame in flight and one waiting, and an encoder whose bytes follow the quality ladder over a
// synthetic scene whose content changes with time. Counts and bounds, no wall-clock.
#include <algorithm>
#include <cmath>
#include <deque>
#include <functional>
#include <limits>
#include <numeric>
#include <vector>

#include <gtest/gtest.h>

#include "foveation/quality_ladder.h"
#include "foveation/region_byte_model.h"
#include "remote_server/streaming/rate_controller.h"

namespace fr {
namespace {

constexpr double kFrameS = 1.0 / 30.0;
constexpr double kStepS = 0.0005;

struct SimOptions {
  std::function<double(double)> capacity_bits;  // bits/s at time t
  double bucket_bytes = 16 * 1024;
  double one_way_delay_s = 0.002;
  double duration_s = 20.0;
  double lowat_bytes = 16 * 1024;
  double processing_s = 0.015;  // encode before dispatch
};

struct FrameResult {
  double t_capture = 0, t_dispatch = 0, t_complete = 0;  // complete = last byte at the client
  double bytes = 0, budget = 0, quality = 1, rate_estimate = 0;
  bool fovea_touched = false;
  double fovea_bytes = 0;
  double latency() const { return t_complete - t_capture; }
};

// A banded F3-like frame: the fovea (region 0) and five peripheral regions; each region's input
// points vary slowly with "gaze", its true spacing and bytes per point are fixed.
struct SyntheticScene {
  std::vector<double> spacing_m = {0.003, 0.0035, 0.004, 0.005, 0.006, 0.008};
  std::vector<double> bytes_per_point = {4.5, 4.0, 3.6, 3.3, 3.0, 2.8};
  std::vector<double> base_voxel_m = {0.0006, 0.0045, 0.0068, 0.015, 0.024, 0.048};
  std::size_t PointsIn(int r, double t) const {
    static const double base[] = {5000, 14000, 50000, 70000, 90000, 60000};
    return static_cast<std::size_t>(base[r] * (1.0 + 0.3 * std::sin(0.9 * t + r)));
  }
  // True bytes and the observations the encoder would report, for quality q.
  double Encode(const foveation::QualityLadder& ladder, double q, double t,
                std::vector<foveation::RegionObservation>* obs, double* fovea_bytes,
                bool* fovea_touched) const {
    double total = 0;
    obs->clear();
    for (int r = 0; r < 6; ++r) {
      const auto a = ladder.Adjust(r, q);
      const double voxel = r == 0 ? (a.voxel_scale > 1.0 ? base_voxel_m[0] * a.voxel_scale : 0.0)
                                  : base_voxel_m[r] * a.voxel_scale;
      const std::size_t n_in = PointsIn(r, t);
      double n = static_cast<double>(n_in);
      if (voxel > 0) n *= std::min(1.0, std::pow(spacing_m[r] / voxel, 2));
      n *= a.keep_fraction;
      const double bytes = n * bytes_per_point[r];
      obs->push_back({r, n_in, static_cast<std::size_t>(n), voxel, a.keep_fraction,
                      static_cast<std::size_t>(bytes)});
      total += bytes;
      if (r == 0) {
        *fovea_bytes = bytes;
        *fovea_touched = a.voxel_scale > 1.0;
      }
    }
    return total;
  }
  std::vector<foveation::RegionPlan> Plans(double t) const {
    std::vector<foveation::RegionPlan> p(6);
    for (int r = 0; r < 6; ++r) p[r] = {r, PointsIn(r, t), base_voxel_m[r], 2.0};
    return p;
  }
};

// The simulated link and sender. Time advances in 0.5 ms steps; bytes are a fluid.
class LinkSimulation {
 public:
  LinkSimulation(const SimOptions& o, const RateControllerOptions& rc)
      : o_(o), rate_(rc), planner_(1.0, 1.0 / 525.0), ladder_(6, std::log2(0.048 / 0.0006)) {}

  std::vector<FrameResult> Run() {
    tokens_ = o_.bucket_bytes;
    for (t_ = 0; t_ < o_.duration_s; t_ += kStepS) {
      DeliverReceipts();
      SampleTcp();
      Capture();
      DispatchEncoded();
      Drain();
    }
    std::vector<FrameResult> sent;
    for (const auto& f : frames_) {
      if (f.t_complete > 0) sent.push_back(f);
    }
    return sent;
  }
  std::size_t replaced() const { return replaced_; }
  const foveation::QualityLadder& ladder() const { return ladder_; }

 private:
  struct InLink {
    std::size_t index;
    double remaining;
    double first_departure = -1;
  };

  void DeliverReceipts() {
    while (!receipts_.empty() && receipts_.front().first <= t_) {
      rate_.OnReceipt(receipts_.front().second);
      receipts_.pop_front();
    }
  }
  void SampleTcp() {
    if (t_ < next_tcp_) return;
    next_tcp_ = t_ + 0.005;
    // Acknowledged: what departed one round trip ago.
    while (departed_log_.size() > 1 && departed_log_[1].first <= t_ - 2 * o_.one_way_delay_s) {
      departed_log_.pop_front();
    }
    const double acked =
        departed_log_.empty() || departed_log_.front().first > t_ - 2 * o_.one_way_delay_s
            ? 0.0
            : departed_log_.front().second;
    LinkSample s;
    s.time_us = static_cast<std::int64_t>(t_ * 1e6);
    s.bytes_acked = static_cast<std::uint64_t>(acked);
    s.in_flight_bytes = static_cast<std::uint64_t>(std::max(0.0, dispatched_ - acked));
    s.rtt_us = static_cast<std::uint32_t>(2e6 * o_.one_way_delay_s);
    rate_.OnTcpSample(s);
  }
  void Capture() {
    if (t_ < next_capture_) return;
    next_capture_ += kFrameS;
    FrameResult f;
    f.t_capture = t_;
    const double queued = link_.empty() ? 0.0 : link_.back().remaining;
    f.budget = rate_.BudgetBytes(kFrameS, 0.1 - o_.processing_s - 0.010,
                                 static_cast<std::size_t>(queued), o_.processing_s);
    planner_.set_budget_bytes(f.budget);
    f.quality = planner_.ChooseQuality(scene_.Plans(t_), ladder_);
    std::vector<foveation::RegionObservation> obs;
    f.bytes = scene_.Encode(ladder_, f.quality, t_, &obs, &f.fovea_bytes, &f.fovea_touched);
    planner_.Observe(obs);
    f.rate_estimate = rate_.rate_bytes_per_s();
    frames_.push_back(f);
    encoding_.emplace_back(t_ + o_.processing_s, frames_.size() - 1);
  }
  void Dispatch(std::size_t k) {
    inflight_ = k;
    frames_[k].t_dispatch = t_;
    link_.push_back({k, frames_[k].bytes});
    dispatched_ += frames_[k].bytes;
    rate_.OnFrameSent(k + 1, static_cast<std::size_t>(frames_[k].bytes),
                      static_cast<std::int64_t>(t_ * 1e6), static_cast<std::int64_t>(t_ * 1e6));
  }
  void DispatchEncoded() {
    // One frame in flight, one waiting: a newer one replaces the waiting one.
    while (!encoding_.empty() && encoding_.front().first <= t_) {
      const std::size_t k = encoding_.front().second;
      encoding_.pop_front();
      if (!inflight_) {
        Dispatch(k);
      } else {
        if (pending_) ++replaced_;
        pending_ = k;
      }
    }
  }
  void Drain() {
    tokens_ = std::min(o_.bucket_bytes, tokens_ + o_.capacity_bits(t_) / 8.0 * kStepS);
    while (!link_.empty() && tokens_ > 1e-9) {
      InLink& l = link_.front();
      if (l.first_departure < 0) l.first_departure = t_;
      const double n = std::min(tokens_, l.remaining);
      tokens_ -= n;
      l.remaining -= n;
      departed_ += n;
      if (l.remaining > 1e-9) break;
      Complete(l);
      link_.pop_front();
    }
    // The kernel took the in-flight frame once at most `lowat` of it waits: the next may go.
    if (inflight_ && pending_) {
      bool written = true;
      for (const auto& l : link_) {
        if (l.index == *inflight_) written = l.remaining <= o_.lowat_bytes;
      }
      if (written) {
        const std::size_t p = *pending_;
        pending_.reset();
        Dispatch(p);
      }
    } else if (inflight_) {
      bool in_link = false;
      for (const auto& l : link_) in_link |= l.index == *inflight_;
      if (!in_link) inflight_.reset();
    }
    departed_log_.emplace_back(t_, departed_);
  }
  void Complete(const InLink& l) {
    FrameResult& f = frames_[l.index];
    f.t_complete = t_ + o_.one_way_delay_s;
    proto::FrameReceipt r;
    r.frame_id = l.index + 1;
    r.bytes = static_cast<std::uint32_t>(f.bytes);
    r.chunks_received = r.chunk_count = 6;
    r.first_rx_server_us =
        static_cast<std::int64_t>((l.first_departure + o_.one_way_delay_s) * 1e6);
    r.complete_server_us = static_cast<std::int64_t>(f.t_complete * 1e6);
    r.client_processing_ms = 10.0f;
    receipts_.emplace_back(f.t_complete + o_.one_way_delay_s, r);
  }

  SimOptions o_;
  RateController rate_;
  AdaptivePlanner planner_;
  SyntheticScene scene_;
  foveation::QualityLadder ladder_;
  double t_ = 0, tokens_ = 0, departed_ = 0, dispatched_ = 0;
  double next_capture_ = 0, next_tcp_ = 0;
  std::vector<FrameResult> frames_;
  std::deque<InLink> link_;
  std::deque<std::pair<double, std::size_t>> encoding_;
  std::deque<std::pair<double, proto::FrameReceipt>> receipts_;
  std::deque<std::pair<double, double>> departed_log_;
  std::optional<std::size_t> inflight_, pending_;
  std::size_t replaced_ = 0;
};

std::vector<FrameResult> Between(const std::vector<FrameResult>& frames, double from, double to) {
  std::vector<FrameResult> out;
  for (const auto& f : frames) {
    if (f.t_capture >= from && f.t_capture < to) out.push_back(f);
  }
  return out;
}

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * (v.size() - 1))];
}

double DeliveredBitsPerS(const std::vector<FrameResult>& frames) {
  if (frames.size() < 2) return 0;
  double bytes = 0;
  for (const auto& f : frames) bytes += f.bytes;
  return bytes * 8.0 / (frames.back().t_capture - frames.front().t_capture + kFrameS);
}

std::vector<double> Latencies(const std::vector<FrameResult>& frames) {
  std::vector<double> v;
  for (const auto& f : frames) v.push_back(f.latency());
  return v;
}

SimOptions Constant(double mbit, double bucket_bytes = 16 * 1024) {
  SimOptions o;
  o.capacity_bits = [mbit](double) { return mbit * 1e6; };
  o.bucket_bytes = bucket_bytes;
  return o;
}

TEST(RateControllerTest, ConvergesToTheCapacityWithoutQueueGrowth) {
  for (double mbit : {5.0, 10.0, 20.0}) {
    LinkSimulation sim(Constant(mbit), {});
    const auto frames = sim.Run();
    const auto steady = Between(frames, 5.0, 20.0);
    ASSERT_GT(steady.size(), 300u) << mbit;
    std::vector<double> estimates;
    for (const auto& f : steady) estimates.push_back(f.rate_estimate * 8.0);
    const double median_estimate = Quantile(estimates, 0.5);
    EXPECT_NEAR(median_estimate, mbit * 1e6, 0.15 * mbit * 1e6) << mbit << " Mbit/s";
    // What the link carried: most of its capacity, not more.
    const double delivered = DeliveredBitsPerS(steady);
    EXPECT_GT(delivered, 0.65 * mbit * 1e6) << mbit;
    EXPECT_LE(delivered, 1.0 * mbit * 1e6) << mbit;
    // No queue grows: every frame after start-up arrives within two frame intervals of its
    // dispatch, and the last seconds are no slower than the first steady ones.
    const auto lat = Latencies(steady);
    EXPECT_LT(Quantile(lat, 0.95), 0.015 + 3 * kFrameS) << mbit;
    EXPECT_LT(Quantile(Latencies(Between(frames, 17, 20)), 0.5),
              Quantile(Latencies(Between(frames, 5, 8)), 0.5) + kFrameS)
        << mbit;
  }
}

TEST(RateControllerTest, BacksOffWithinAFewFramesAfterACapacityDrop) {
  SimOptions o;
  o.capacity_bits = [](double t) { return t < 8.0 ? 40e6 : 8e6; };
  LinkSimulation sim(o, {});
  const auto frames = sim.Run();
  // The budget falls to the new capacity within six frames of the drop...
  int frames_until_backoff = -1;
  const auto after = Between(frames, 8.0, 20.0);
  for (std::size_t i = 0; i < after.size(); ++i) {
    if (after[i].budget <= 1.15 * 8e6 / 8.0 * kFrameS) {
      frames_until_backoff = static_cast<int>(i);
      break;
    }
  }
  EXPECT_GE(frames_until_backoff, 0) << "never backed off";
  EXPECT_LE(frames_until_backoff, 6);
  // ...and frame latency is back to a frame interval or so within a second.
  EXPECT_LT(Quantile(Latencies(Between(frames, 9.0, 20.0)), 0.95), 0.015 + 3 * kFrameS);
}

TEST(RateControllerTest, ProbesBackUpAfterTheCapacityReturns) {
  SimOptions o;
  o.capacity_bits = [](double t) { return t < 6.0 || t >= 10.0 ? 40e6 : 8e6; };
  LinkSimulation sim(o, {});
  const auto frames = sim.Run();
  const auto low = Between(frames, 8.0, 10.0);
  const auto back = Between(frames, 14.0, 20.0);
  ASSERT_FALSE(low.empty());
  ASSERT_FALSE(back.empty());
  EXPECT_LT(DeliveredBitsPerS(low), 8e6);
  EXPECT_GT(DeliveredBitsPerS(back), 0.6 * 40e6) << "did not probe back up";
  EXPECT_GT(Quantile(
                [&] {
                  std::vector<double> q;
                  for (const auto& f : back) q.push_back(f.quality);
                  return q;
                }(),
                0.5),
            Quantile(
                [&] {
                  std::vector<double> q;
                  for (const auto& f : low) q.push_back(f.quality);
                  return q;
                }(),
                0.5));
}

TEST(RateControllerTest, NeverTouchesTheFoveaWhileThePeripheryCanGive) {
  // 12 Mbit/s: about 42 kB a frame, of which the untouched fovea takes 16-29 kB.
  LinkSimulation sim(Constant(12.0), {});
  const auto frames = sim.Run();
  int checked = 0;
  for (const auto& f : Between(frames, 2.0, 20.0)) {
    // Whenever the budget holds the untouched fovea with room to spare, it stays untouched.
    if (f.budget > 1.3 * f.fovea_bytes && f.fovea_bytes > 0) {
      ++checked;
      EXPECT_FALSE(f.fovea_touched) << "t = " << f.t_capture << " budget " << f.budget;
    }
  }
  EXPECT_GT(checked, 100);
  // And far below that, the fovea does give (F0-like content, not a stalled stream).
  LinkSimulation starved(Constant(1.0), {});
  const auto starved_frames = Between(starved.Run(), 4.0, 20.0);
  ASSERT_FALSE(starved_frames.empty());
  EXPECT_TRUE(std::any_of(starved_frames.begin(), starved_frames.end(),
                          [](const FrameResult& f) { return f.fovea_touched; }));
  EXPECT_LT(Quantile(Latencies(starved_frames), 0.5), 0.015 + 3 * kFrameS);
}

TEST(RateControllerTest, ATokenBucketsBurstDoesNotLetTheQueueRunAway) {
  // A 256 kB bucket hides the rate for a while after every idle spell: the estimate probes
  // above the capacity until the bucket empties, then falls back. Latency stays bounded.
  LinkSimulation sim(Constant(20.0, 256 * 1024), {});
  const auto frames = sim.Run();
  const auto steady = Between(frames, 4.0, 20.0);
  EXPECT_LT(Quantile(Latencies(steady), 0.95), 0.015 + 4 * kFrameS);
  EXPECT_GT(DeliveredBitsPerS(steady), 0.6 * 20e6);
}

TEST(RateControllerTest, IgnoresReceiptsOfFramesItNeverSent) {
  RateController rate;
  const double before = rate.rate_bytes_per_s();
  proto::FrameReceipt forged{999, 1'000'000, 1, 1, 0, 1, 0.0f};
  rate.OnReceipt(forged);  // never sent: no effect
  EXPECT_EQ(rate.rate_bytes_per_s(), before);
  rate.OnFrameSent(1, 50'000, 0, 0);
  rate.OnReceipt(proto::FrameReceipt{1, 50'000, 1, 1, 1000, 1000 + 100'000, 0.0f});  // 100 ms
  EXPECT_NEAR(rate.rate_bytes_per_s(), 500'000.0, 1.0);              // paced at 0.5 MB/s
  rate.OnReceipt(proto::FrameReceipt{1, 50'000, 1, 1, 0, 1, 0.0f});  // a replay
  EXPECT_NEAR(rate.rate_bytes_per_s(), 500'000.0, 1.0);
}

// Issue 37 L4: a receipt's times are the client's word; extreme ones overflowed int64 (UB, a
// finding under UBSan) and could turn into any rate. Now they saturate and the rate stays in
// its bounds.
TEST(RateControllerTest, ExtremeReceiptTimesNeitherOverflowNorEscapeTheRateBounds) {
  constexpr std::int64_t kMin = std::numeric_limits<std::int64_t>::min();
  constexpr std::int64_t kMax = std::numeric_limits<std::int64_t>::max();
  RateController rate;
  const std::int64_t times[][2] = {{kMin, kMin}, {kMin, kMax}, {kMin, 1},
                                   {0, kMax},    {kMax, kMax}, {kMin + 1, kMin + 2}};
  std::uint64_t id = 1;
  for (const auto& t : times) {
    rate.OnFrameSent(id, 50'000, 0, 0);
    rate.OnReceipt(proto::FrameReceipt{id, 50'000, 1, 1, t[0], t[1], 1e30f});
    ++id;
    const double r = rate.rate_bytes_per_s();
    EXPECT_TRUE(std::isfinite(r)) << t[0] << " " << t[1];
    EXPECT_GT(r, 0.0);
    EXPECT_LE(r, RateControllerOptions{}.max_rate_bytes_per_s);
    const double budget = rate.BudgetBytes(1.0 / 30, 0.1, 0, 0.0);
    EXPECT_TRUE(std::isfinite(budget));
    EXPECT_GE(budget, 0.0);
  }
}

TEST(RateControllerTest, OptionsValidate) {
  EXPECT_TRUE(RateControllerOptions{}.Validate().ok());
  RateControllerOptions bad;
  bad.utilisation = 1.5;
  EXPECT_FALSE(bad.Validate().ok());
}

TEST(QualityLadderTest, CoarsensOutsideInThenDropsThenTouchesTheFovea) {
  const foveation::QualityLadder ladder(6, 6.0);
  // q = 1: the base condition.
  for (int r = 0; r < 6; ++r) EXPECT_EQ(ladder.Adjust(r, 1.0).voxel_scale, 1.0);
  EXPECT_EQ(ladder.Stage(1.0), foveation::QualityStage::kBase);
  // Slightly down: only the outermost region coarsens.
  const double q = 1.0 - 0.25 / ladder.span();
  EXPECT_GT(ladder.Adjust(5, q).voxel_scale, 1.0);
  for (int r = 0; r < 5; ++r) EXPECT_EQ(ladder.Adjust(r, q).voxel_scale, 1.0) << r;
  // Monotone in q for every region; the fovea only at the bottom stage.
  double previous[6] = {1, 1, 1, 1, 1, 1};
  for (double x = 1.0; x >= 0.0; x -= 0.01) {
    for (int r = 0; r < 6; ++r) {
      const auto a = ladder.Adjust(r, x);
      EXPECT_GE(a.voxel_scale, previous[r] - 1e-12);
      previous[r] = a.voxel_scale;
      if (r == 0 && a.voxel_scale > 1.0) {
        EXPECT_EQ(ladder.Stage(x), foveation::QualityStage::kFovea);
        EXPECT_EQ(ladder.Adjust(5, x).keep_fraction, 0.0) << "the far periphery goes first";
      }
    }
  }
  EXPECT_EQ(ladder.Adjust(5, 0.0).keep_fraction, 0.0);
  EXPECT_NEAR(ladder.Adjust(0, 0.0).voxel_scale, std::exp2(6.0), 1e-9);
}

TEST(RegionByteModelTest, LearnsSpacingAndBytesPerPoint) {
  foveation::RegionByteModel model(1.0, 1.0 / 500.0);
  // Prior: spacing d/500 = 4 mm at 2 m; at an 8 mm voxel a quarter of the points stay.
  EXPECT_NEAR(model.PredictBytes(1, 10000, 2.0, 0.008, 1.0), 10000 * 0.25 * 6.0, 1e-6);
  // Observed: 10,000 points at a 10 mm voxel kept 900 -> spacing 3 mm; 4 bytes a point.
  model.Observe({{1, 10000, 900, 0.010, 1.0, 3600}});
  EXPECT_NEAR(model.PredictBytes(1, 10000, 2.0, 0.010, 1.0), 3600, 1.0);
  EXPECT_NEAR(model.PredictBytes(1, 10000, 2.0, 0.020, 1.0), 900.0, 1.0);
  EXPECT_NEAR(model.PredictBytes(1, 10000, 2.0, 0.020, 0.5), 450.0, 1.0);
  // An untouched region keeps every point; an unseen one borrows its neighbour's numbers.
  EXPECT_NEAR(model.PredictBytes(1, 100, 2.0, 0.0, 1.0), 400.0, 1e-6);
  EXPECT_NEAR(model.PredictBytes(2, 10000, 2.0, 0.010, 1.0), 3600, 1.0);
}

}  // namespace
}  // namespace fr
