// Lost eyes and lost samples handled one way (docs/gaze.md §1): one eye standing for the pair,
// short losses bridged by the truth, the detector and — causally — the predictor, blinks kept.
#include <random>

#include <gtest/gtest.h>

#include "gaze/angles.h"
#include "gaze/event_detector.h"
#include "gaze/eye_pair.h"
#include "gaze/gaze_predictor.h"
#include "gaze/gaze_source.h"
#include "gaze/trace.h"
#include "tests/gaze/synthetic_gaze.h"

namespace fr::gaze {
namespace {

using testing::Direction;
using testing::TraceBuilder;

TEST(CyclopeanGazeTest, LosingAnEyeDoesNotMoveTheGazeByHalfTheVergence) {
  CyclopeanGaze pair;
  // Converged on a point 0.5 m ahead: each eye turned ~3.7° inwards.
  const Eigen::Vector3f left = Direction(3.7, 0), right = Direction(-3.7, 0);
  const Eigen::Vector3f left_origin(-0.032f, 0, 0), right_origin(0.032f, 0, 0);
  const auto both = pair.Combine(left, right, left_origin, right_origin);
  ASSERT_TRUE(both.has_value());
  EXPECT_LT(AngleDeg(both->direction, Direction(0, 0)), 1e-3);
  EXPECT_LT(both->origin.norm(), 1e-6f);
  // The right eye lost: the left eye's direction, turned as it was onto the pair's.
  const auto left_only = pair.Combine(left, std::nullopt, left_origin, std::nullopt);
  ASSERT_TRUE(left_only.has_value());
  EXPECT_LT(AngleDeg(left_only->direction, Direction(0, 0)), 1e-3);
  EXPECT_LT(left_only->origin.norm(), 1e-6f);
  // ... and it follows the left eye when that moves.
  const auto moved = pair.Combine(Direction(13.7, 0), std::nullopt, left_origin, std::nullopt);
  EXPECT_NEAR(AngleDeg(moved->direction, Direction(10, 0)), 0.0, 1e-2);
  EXPECT_FALSE(pair.Combine(std::nullopt, std::nullopt, std::nullopt, std::nullopt).has_value());
  // An eye lost from the start: the other stands for the pair as it is.
  CyclopeanGaze monocular;
  const auto alone = monocular.Combine(std::nullopt, right, std::nullopt, right_origin);
  ASSERT_TRUE(alone.has_value());
  EXPECT_LT(AngleDeg(alone->direction, right), 1e-3);
  EXPECT_LT((alone->origin - right_origin).norm(), 1e-6f);
}

// Invalid samples at `indices`, the rest as built.
Trace WithLostSamples(Trace t, const std::vector<std::size_t>& indices) {
  for (std::size_t i : indices) t.samples[i].valid = false;
  return t;
}

TEST(ShortLossTest, DropoutsOfAFewSamplesAreBridgedBlinksAreKept) {
  TraceBuilder b(120.0);
  b.Fixate(0.5).Blink(0.15).Fixate(0.5);
  // Lost: sample 10 alone, 20-23 (4 samples: 41 ms between their valid neighbours), 30-35
  // (6 samples: 58 ms, beyond the 50 ms bridge), and the built 150 ms blink.
  std::size_t built_blink = 0;
  for (const auto& x : b.Build().samples) built_blink += !x.valid;
  ASSERT_GE(built_blink, 17u);
  const Trace t = WithLostSamples(b.Build(), {10, 20, 21, 22, 23, 30, 31, 32, 33, 34, 35});
  const std::vector<std::size_t> kept = SamplesWithoutShortLosses(t);
  auto has = [&](std::size_t i) { return std::find(kept.begin(), kept.end(), i) != kept.end(); };
  EXPECT_FALSE(has(10));
  for (std::size_t i : {20, 21, 22, 23}) EXPECT_FALSE(has(i)) << i;
  for (std::size_t i : {30, 31, 32, 33, 34, 35}) EXPECT_TRUE(has(i)) << i;
  std::size_t blink = 0;
  for (std::size_t i = 0; i < t.samples.size(); ++i) blink += !t.samples[i].valid && has(i);
  EXPECT_EQ(blink, 6u + built_blink);  // the 58 ms loss and the blink
  EXPECT_TRUE(DirectionAt(t, t.samples[21].t_s).has_value()) << "the truth bridges it too";
  EXPECT_FALSE(DirectionAt(t, t.samples[32].t_s).has_value());
}

TEST(ShortLossTest, SaccadesAreFoundThroughFlickersAsWithout) {
  TraceBuilder b(120.0, 0.1, 5);
  for (int i = 0; i < 12; ++i) b.Fixate(0.3).Saccade(i % 2 ? -10 : 10, i % 3 - 1.0);
  const Trace clean = b.Fixate(0.3).Build();
  std::mt19937 rng(3);
  std::vector<std::size_t> flickers;
  for (std::size_t i = 1; i + 1 < clean.samples.size(); ++i)
    if (rng() % 10 == 0) flickers.push_back(i);  // a tenth of the samples, one at a time
  const Trace flickering = WithLostSamples(clean, flickers);
  const auto a = ClassifyEyeMovements(clean).saccades();
  const auto c = ClassifyEyeMovements(flickering);
  const auto f = c.saccades();
  ASSERT_EQ(a.size(), 12u);
  ASSERT_EQ(f.size(), a.size());
  // A lost sample at an onset moves the fitted speed's window: the onset by up to two samples.
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_NEAR(f[i].start_s, b.saccade_onsets()[i], 2.5 / 120) << i;
    EXPECT_NEAR(f[i].amplitude_deg, a[i].amplitude_deg, 1.0) << i;
  }
  ASSERT_EQ(c.labels.size(), flickering.samples.size());
  for (EyeEvent e : c.labels) EXPECT_NE(e, EyeEvent::kInvalid) << "no flicker is a blink";
}

TEST(ShortLossTest, ThePredictorWidensForABlinkNotForAFlicker) {
  GazePredictor p(PredictionMethod::kSaccade);
  const double dt = 1.0 / 120;
  double t = 0;
  for (; t < 0.5; t += dt) p.Observe(t, Direction(0, 0), true);
  // Lost for 40 ms: a dropout until it has lasted 50 ms; the newest sample holds, unwidened.
  for (double u = t; u < t + 0.04; u += dt) {
    p.Observe(u, Eigen::Vector3f::UnitZ(), false);
    const GazePrediction q = p.Predict(u + 0.05);
    EXPECT_TRUE(q.valid);
    EXPECT_EQ(q.uncertainty_deg, 0.0) << u - t;
  }
  p.Observe(t + 0.045, Direction(0, 0), true);
  EXPECT_EQ(p.Predict(t + 0.1).uncertainty_deg, 0.0) << "the eye came back: still a fixation";
  // Lost for 100 ms: a blink once 50 ms have passed; the blink's uncertainty.
  t += 0.05;
  double widened_after = -1;
  for (double u = t; u < t + 0.1; u += dt) {
    p.Observe(u, Eigen::Vector3f::UnitZ(), false);
    if (widened_after < 0 && p.Predict(u + 0.05).uncertainty_deg > 0) widened_after = u - t;
  }
  EXPECT_GT(widened_after, 0.04);
  EXPECT_LT(widened_after, 0.07);
  EXPECT_NEAR(p.Predict(t + 0.15).uncertainty_deg, PredictorOptions{}.blink_uncertainty_deg, 1e-9);
}

// The client's replayed sources tell the frames the eye saw, by the rule fr_gaze_eval uses.
TEST(SeenAtTest, RecordedAndScanpathSourcesKnowWhenTheEyeSees) {
  TraceBuilder b(120.0);
  b.Fixate(0.5).Saccade(12, 0).Fixate(0.5).Blink(0.2).Fixate(0.5);
  const Trace trace = b.Build();
  const RecordedGazeSource source(trace, Eigen::Isometry3f::Identity());
  const double onset = b.saccade_onsets()[0], landing = onset + testing::SaccadeDurationS(12);
  EXPECT_EQ(source.SeenAt(0.3), std::optional<bool>(true));
  EXPECT_EQ(source.SeenAt(onset + 0.01), std::optional<bool>(false)) << "in flight";
  EXPECT_EQ(source.SeenAt(landing + 0.03), std::optional<bool>(false)) << "suppressed";
  EXPECT_EQ(source.SeenAt(landing + 0.1), std::optional<bool>(true));
  EXPECT_EQ(source.SeenAt(landing + 0.5 + 0.1), std::optional<bool>(false)) << "in the blink";
  const EventClassification events = ClassifyEyeMovements(trace);
  EXPECT_FALSE(SeenAt(trace, events, landing + 0.03, 0.05));
  EXPECT_TRUE(SeenAt(trace, events, landing + 0.03, 0.0)) << "no suppression window";

  ScanpathOptions o;
  o.duration_s = 10;
  const ScanpathGazeSource scanpath(Eigen::Isometry3f::Identity(), o);
  const auto& segment = scanpath.segments().at(2);
  EXPECT_EQ(scanpath.SeenAt(segment.start_s + 0.001), std::optional<bool>(false));
  EXPECT_EQ(scanpath.SeenAt(segment.saccade_end_s + 0.049), std::optional<bool>(false));
  EXPECT_EQ(scanpath.SeenAt(segment.end_s - 0.001), std::optional<bool>(true));
  MouseGazeSource mouse(Eigen::Isometry3f::Identity(), 60.0f, 1.0f);
  EXPECT_FALSE(mouse.SeenAt(1.0).has_value());
}

}  // namespace
}  // namespace fr::gaze
