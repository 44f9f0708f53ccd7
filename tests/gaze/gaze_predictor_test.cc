// The predictors on synthetic eye movements whose future is known: main-sequence saccades (the
// landing point), fixations with tracker jitter (no drift), smooth pursuit; the head pose.
#include "gaze/gaze_predictor.h"

#include <gtest/gtest.h>

#include "gaze/angles.h"
#include "tests/gaze/synthetic_gaze.h"

namespace fr::gaze {
namespace {

using testing::Direction;
using testing::TraceBuilder;

// Feeds every sample with t <= until; returns the prediction for `target`.
GazePrediction FeedAndPredict(GazePredictor* p, const Trace& trace, std::size_t* next, double until,
                              double target) {
  while (*next < trace.samples.size() && trace.samples[*next].t_s <= until) {
    const auto& s = trace.samples[*next];
    p->Observe(s.t_s, s.direction, s.valid);
    ++*next;
  }
  return p->Predict(target);
}

// The predictor learns this viewer's main sequence from completed saccades: `warmup` saccades
// of mixed amplitudes come first, then the one whose landing is predicted.
void ExpectLandingPredicted(int warmup, double bound_share) {
  for (double amplitude : {6.0, 10.0, 15.0, 20.0}) {
    TraceBuilder b(120.0, 0.05, 3);
    b.Fixate(0.4);
    for (int i = 0; i < warmup; ++i) b.Saccade(i % 2 ? -(4.0 + 3 * i) : 4.0 + 3 * i, 0).Fixate(0.3);
    const double onset = b.time(), start_yaw = b.yaw();
    b.Saccade(amplitude, 0).Fixate(0.3);
    const Trace trace = b.Build();
    const double duration = testing::SaccadeDurationS(amplitude);
    const Eigen::Vector3f landing = Direction(start_yaw + amplitude, 0);
    GazePredictor saccade(PredictionMethod::kSaccade), none(PredictionMethod::kNone);
    std::size_t ns = 0, nn = 0;
    // Seen up to 60 % of the saccade, predicted for 20 ms after it ends.
    const double seen = onset + 0.6 * duration, target = onset + duration + 0.02;
    const GazePrediction ps = FeedAndPredict(&saccade, trace, &ns, seen, target);
    const GazePrediction pn = FeedAndPredict(&none, trace, &nn, seen, target);
    const double error = AngleDeg(ps.direction, landing),
                 baseline = AngleDeg(pn.direction, landing);
    SCOPED_TRACE(::testing::Message() << amplitude << "° after " << warmup << " saccades: error "
                                      << error << " vs " << baseline << " without prediction");
    EXPECT_TRUE(ps.in_saccade);
    EXPECT_LT(error, bound_share * amplitude);
    EXPECT_LT(error, 0.7 * baseline);
    // The widened fovea covers the landing point.
    EXPECT_GE(5.0 + ps.uncertainty_deg, error);
    EXPECT_EQ(pn.uncertainty_deg, 0.0);
    // After landing the uncertainty decays back to nothing.
    const GazePrediction later =
        FeedAndPredict(&saccade, trace, &ns, onset + duration + 0.25, onset + duration + 0.3);
    EXPECT_FALSE(later.in_saccade);
    EXPECT_LT(later.uncertainty_deg, 0.1);
    EXPECT_LT(AngleDeg(later.direction, landing), 0.5);
  }
}

TEST(GazePredictorTest, SaccadeLandingIsPredictedFromTheEarlyProfile) {
  ExpectLandingPredicted(/*warmup=*/0, /*bound_share=*/0.4);  // the literature's main sequence
}

TEST(GazePredictorTest, TheViewersOwnMainSequenceSharpensTheLanding) {
  ExpectLandingPredicted(/*warmup=*/5, /*bound_share=*/0.2);
}

TEST(GazePredictorTest, AFixationWithJitterDoesNotDrift) {
  const Trace trace = TraceBuilder(120.0, 0.3, 5).Fixate(2.0).Build();
  for (PredictionMethod m : {PredictionMethod::kVelocity, PredictionMethod::kSaccade}) {
    GazePredictor p(m), none(PredictionMethod::kNone);
    std::size_t np = 0, nn = 0;
    double error = 0, baseline = 0, widened = 0;
    int n = 0;
    for (double t = 0.2; t < 1.9; t += 0.01, ++n) {
      const GazePrediction a = FeedAndPredict(&p, trace, &np, t, t + 0.05);
      const GazePrediction b = FeedAndPredict(&none, trace, &nn, t, t + 0.05);
      error += AngleDeg(a.direction, Direction(0, 0));
      baseline += AngleDeg(b.direction, Direction(0, 0));
      widened += a.uncertainty_deg > 0;
    }
    EXPECT_LT(error / n, baseline / n + 0.1) << PredictionMethodName(m);
    EXPECT_LT(error / n, 0.5) << PredictionMethodName(m);
    EXPECT_LT(widened / n, 0.05) << PredictionMethodName(m) << ": widened in a fixation";
  }
}

TEST(GazePredictorTest, PursuitIsExtrapolated) {
  const Trace trace = TraceBuilder(120.0, 0.05, 9).Pursue(1.5, 25.0).Build();
  PredictorOptions extrapolating;
  extrapolating.extrapolate_outside_saccades = true;
  const auto truth = DirectionAt(trace, 1.05);
  ASSERT_TRUE(truth.has_value());
  GazePredictor none(PredictionMethod::kNone);
  std::size_t nn = 0;
  const GazePrediction b = FeedAndPredict(&none, trace, &nn, 1.0, 1.05);
  EXPECT_NEAR(AngleDeg(b.direction, *truth), 1.25, 0.3);  // 25 °/s × 50 ms behind
  for (auto [method, options] : {std::pair{PredictionMethod::kVelocity, PredictorOptions{}},
                                 std::pair{PredictionMethod::kSaccade, extrapolating}}) {
    GazePredictor p(method, options);
    std::size_t np = 0;
    const GazePrediction a = FeedAndPredict(&p, trace, &np, 1.0, 1.05);
    EXPECT_LT(AngleDeg(a.direction, *truth), 0.4) << PredictionMethodName(method);
  }
  // By default `saccade` holds between saccades (what measured best on real traces).
  GazePredictor held(PredictionMethod::kSaccade);
  std::size_t nh = 0;
  const GazePrediction h = FeedAndPredict(&held, trace, &nh, 1.0, 1.05);
  EXPECT_NEAR(AngleDeg(h.direction, b.direction), 0.0, 1e-3);
}

TEST(GazePredictorTest, ABlinkHoldsTheLastDirection) {
  TraceBuilder b(120.0);
  b.Fixate(0.3);
  b.Blink(0.15);
  const Trace trace = b.Build();
  GazePredictor p(PredictionMethod::kSaccade);
  std::size_t n = 0;
  const GazePrediction q = FeedAndPredict(&p, trace, &n, 0.4, 0.45);
  EXPECT_TRUE(q.valid);
  EXPECT_LT(AngleDeg(q.direction, Direction(0, 0)), 1e-3);
  EXPECT_FALSE(GazePredictor(PredictionMethod::kVelocity).Predict(1.0).valid);
}

// The fovea margin is a floor under every method's uncertainty (none's too), and a saccade's
// larger uncertainty still shows above it; before the first sample nothing is widened.
TEST(GazePredictorTest, TheFoveaMarginFloorsEveryMethodsUncertainty) {
  TraceBuilder b(120.0, 0.05, 5);
  b.Fixate(0.5).Saccade(15, 0).Fixate(0.3);
  const Trace trace = b.Build();
  PredictorOptions o;
  o.fovea_margin_deg = 2.5;
  for (auto m :
       {PredictionMethod::kNone, PredictionMethod::kVelocity, PredictionMethod::kSaccade}) {
    GazePredictor p(m, o);
    EXPECT_EQ(p.Predict(0.0).uncertainty_deg, 0.0);
    double most = 0.0;
    std::size_t n = 0;
    for (double t = 0.1; t < 0.9; t += 1.0 / 120.0) {
      const GazePrediction q = FeedAndPredict(&p, trace, &n, t, t + 0.05);
      ASSERT_TRUE(q.valid);
      EXPECT_GE(q.uncertainty_deg, 2.5) << PredictionMethodName(m) << " at " << t;
      EXPECT_LE(q.uncertainty_deg, o.max_uncertainty_deg);
      most = std::max(most, q.uncertainty_deg);
    }
    if (m == PredictionMethod::kSaccade) {
      EXPECT_GT(most, 5.0);
    } else {
      EXPECT_EQ(most, 2.5) << PredictionMethodName(m);
    }
  }
}

// The latency margin follows the horizon (the gaze-to-photon time the client measured) and stops
// at its cap; a larger fixed margin wins; every method's prediction carries it.
TEST(GazePredictorTest, TheLatencyMarginGrowsWithTheHorizonAndStopsAtItsCap) {
  PredictorOptions o;
  EXPECT_EQ(o.MarginDeg(0.2), 0.0) << "off by default";
  o.latency_margin = true;
  EXPECT_NEAR(o.MarginDeg(0.0), o.drift_base_deg, 1e-12);
  EXPECT_LT(o.MarginDeg(0.025), o.MarginDeg(0.05));
  EXPECT_LT(o.MarginDeg(0.05), o.MarginDeg(0.1));
  EXPECT_NEAR(o.MarginDeg(0.1), 0.53 + 1.07, 1e-9);
  EXPECT_EQ(o.MarginDeg(1.0), o.drift_margin_cap_deg);
  EXPECT_EQ(o.MarginDeg(10.0), o.drift_margin_cap_deg);
  o.fovea_margin_deg = 2.0;
  EXPECT_EQ(o.MarginDeg(0.025), 2.0);
  EXPECT_EQ(o.MarginDeg(1.0), o.drift_margin_cap_deg);
  o.fovea_margin_deg = 0.0;
  for (PredictionMethod m : {PredictionMethod::kNone, PredictionMethod::kSaccade}) {
    GazePredictor p(m, o);
    for (int i = 0; i < 20; ++i) p.Observe(i / 120.0, Direction(0, 0));
    const double newest = 19 / 120.0;
    EXPECT_NEAR(p.Predict(newest + 0.05).uncertainty_deg, o.MarginDeg(0.05), 1e-9);
    EXPECT_NEAR(p.Predict(newest + 0.2).uncertainty_deg, o.MarginDeg(0.2), 1e-9);
    EXPECT_NEAR(p.Predict(newest + 2.0).uncertainty_deg, o.drift_margin_cap_deg, 1e-9);
  }
}

TEST(GazePredictorTest, MethodNamesRoundTrip) {
  for (auto m : {PredictionMethod::kNone, PredictionMethod::kVelocity, PredictionMethod::kSaccade})
    EXPECT_EQ(*PredictionMethodFromString(PredictionMethodName(m)), m);
  auto bad = PredictionMethodFromString("kalman");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("kalman"), std::string::npos);
}

TEST(HeadPoseTest, ExtrapolatesATurnAndAStepAtConstantVelocity) {
  Eigen::Isometry3f a = Eigen::Isometry3f::Identity(), b = a;
  b.linear() = Eigen::AngleAxisf(0.02f, Eigen::Vector3f::UnitY()).toRotationMatrix();
  b.translation() = Eigen::Vector3f(0.01f, 0, 0);
  const Eigen::Isometry3f c = ExtrapolatePose(a, 0.0, b, 0.01, 0.03);  // two more steps
  EXPECT_NEAR(Eigen::AngleAxisf(c.linear()).angle(), 0.06f, 1e-4f);
  EXPECT_NEAR(c.translation().x(), 0.03f, 1e-5f);
  // No motion, or no later time: the newest pose.
  EXPECT_TRUE(ExtrapolatePose(b, 0.0, b, 0.01, 0.05).isApprox(b));
  EXPECT_TRUE(ExtrapolatePose(a, 0.0, b, 0.01, 0.01).isApprox(b));
}

}  // namespace
}  // namespace fr::gaze
