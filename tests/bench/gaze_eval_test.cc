// fr_gaze_eval's evaluation on a trace whose saccades are known, its JSON, the recorded-latency
// reader, and the command line.
#include "bench/gaze_eval.h"

#include <cmath>
#include <cstdlib>
#include <fstream>

#include <gtest/gtest.h>

#include "tests/gaze/synthetic_gaze.h"
#include "tests/support/test_support.h"

namespace fr::bench {
namespace {

// Ten seconds of 300 ms fixations joined by 12° saccades that alternate in direction.
gaze::Trace SaccadicTrace() {
  gaze::testing::TraceBuilder b(120.0, 0.1, 21);
  for (int i = 0; i < 28; ++i) b.Fixate(0.3).Saccade(i % 2 ? -12 : 12, i % 4 < 2 ? 3 : -3);
  return b.Fixate(0.3).Build();
}

const MethodGazeEval& Method(const GazeEvalResult& r, gaze::PredictionMethod m) {
  for (const auto& x : r.methods)
    if (x.method == m) return x;
  ADD_FAILURE() << "no method " << gaze::PredictionMethodName(m);
  return r.methods.front();
}

double SolidAngleRatio(double a_deg, double b_deg) {
  const double r = M_PI / 180.0;
  return (1.0 - std::cos(b_deg * r)) / (1.0 - std::cos(a_deg * r));
}

TEST(GazeEvalTest, SaccadesCauseMissesThatPredictionAndWideningRemove) {
  GazeEvalOptions o;
  o.latency_s = 0.05;
  auto r = EvaluateGaze(SaccadicTrace(), o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->trace.saccades, 28u);
  EXPECT_NEAR(r->trace.median_amplitude_deg, 12.4, 1.0);
  const auto& none = Method(*r, gaze::PredictionMethod::kNone);
  const auto& saccade = Method(*r, gaze::PredictionMethod::kSaccade);
  ASSERT_GT(none.frames.size(), 250u);
  EXPECT_EQ(none.frames.size(), saccade.frames.size());
  // In a fixation the stale gaze is right; after a 12° saccade it is wrong for a while.
  EXPECT_LT(none.fixation_error.mean, 1.0);
  EXPECT_GT(none.post_saccade_error.mean, 4.0);
  EXPECT_GT(none.misses, 28u);
  EXPECT_EQ(none.foveal_hit_rate, none.foveal_hit_rate_unwidened);
  EXPECT_LT(saccade.misses, none.misses);
  EXPECT_LT(saccade.post_saccade_error.mean, none.post_saccade_error.mean);
  EXPECT_GT(saccade.fovea_area_factor_mean, 1.0);
  // Misses whose saccade began after the message was sent cannot be predicted by anything.
  EXPECT_LE(saccade.unforeseeable_misses, saccade.misses);
  EXPECT_GT(none.unforeseeable_misses, 0u);
  for (const auto& f : none.frames) {
    EXPECT_EQ(f.hit, f.error_deg <= 5.0);
    EXPECT_GE(f.seen_voxel_ratio, 1.0);
    if (f.hit) {
      EXPECT_EQ(f.seen_voxel_ratio, 1.0);
    }
  }
  const nlohmann::json j = GazeEvalToJson(*r);
  for (const char* m : {"none", "velocity", "saccade"}) {
    ASSERT_TRUE(j["methods"].contains(m)) << m;
    for (const char* k : {"foveal_hit_rate", "error_deg", "post_saccade_error_deg"})
      EXPECT_TRUE(j["methods"][m].contains(k)) << m << "/" << k;
    EXPECT_TRUE(j["methods"][m]["error_deg"].contains("p95"));
  }
  EXPECT_NE(GazeEvalTable(*r).find("| saccade |"), std::string::npos);
}

// The foresight bound counts only misses nothing causal could avoid: never more than any
// method's unforeseeable misses with the same margin, and a margin widens every method's fovea.
TEST(GazeEvalTest, TheForesightBoundAndTheFoveaMarginAreConsistent) {
  GazeEvalOptions o;
  o.latency_s = 0.1;
  auto plain = EvaluateGaze(SaccadicTrace(), o);
  ASSERT_TRUE(plain.ok()) << plain.status().ToString();
  o.predictor.fovea_margin_deg = 3.0;
  auto margin = EvaluateGaze(SaccadicTrace(), o);
  ASSERT_TRUE(margin.ok()) << margin.status().ToString();
  for (const auto* r : {&*plain, &*margin}) {
    const auto& none = Method(*r, gaze::PredictionMethod::kNone);
    EXPECT_EQ(r->bound.frames, none.frames.size());
    EXPECT_GT(r->bound.misses, 0u);  // at 100 ms, saccades begin between send and display
    for (const auto& m : r->methods) EXPECT_LE(r->bound.misses, m.misses);
    // Holding is what `none` does: its unforeseeable misses are exactly the bound's.
    EXPECT_EQ(r->bound.misses, none.unforeseeable_misses);
  }
  EXPECT_LT(margin->bound.misses, plain->bound.misses);
  for (gaze::PredictionMethod m :
       {gaze::PredictionMethod::kNone, gaze::PredictionMethod::kSaccade}) {
    const auto& a = Method(*plain, m);
    const auto& b = Method(*margin, m);
    EXPECT_LT(b.misses, a.misses) << gaze::PredictionMethodName(m);
    for (const auto& f : b.frames) EXPECT_GE(f.uncertainty_deg, 3.0);
    EXPECT_GT(b.fovea_area_factor_mean, SolidAngleRatio(5.0, 8.0) - 1e-9);
  }
  const nlohmann::json j = GazeEvalToJson(*margin);
  EXPECT_EQ(j["fovea_margin_deg"].get<double>(), 3.0);
  EXPECT_EQ(j["foresight_bound"]["misses"].get<std::size_t>(), margin->bound.misses);
  EXPECT_NE(GazeEvalTable(*margin).find("| foresight bound |"), std::string::npos);
}

TEST(GazeEvalTest, RecordedLatenciesAreReadAndBadOnesNamed) {
  nlohmann::json stats = {{"frames",
                           {{{"rendered_at_s", 1.0}, {"gaze_to_photon_ms", 40.0}},
                            {{"rendered_at_s", 1.033}, {"gaze_to_photon_ms", -1.0}},
                            {{"rendered_at_s", 1.066}, {"gaze_to_photon_ms", 60.0}}}}};
  auto f = FrameLatenciesFromStats(stats, "run.json");
  ASSERT_TRUE(f.ok()) << f.status().ToString();
  ASSERT_EQ(f->size(), 2u);  // the frame foveated before any gaze is skipped
  EXPECT_DOUBLE_EQ((*f)[1].latency_s, 0.06);
  GazeEvalOptions o;
  o.frames = *f;
  auto r = EvaluateGaze(SaccadicTrace(), o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_NEAR(r->horizon_s, 0.05, 1e-9);  // the median of the recorded latencies
  // Two frames per 100 ms (the recorded span plus one frame interval), repeated over the trace.
  EXPECT_GT(r->methods.front().frames.size(), 180u);

  stats["frames"][1]["rendered_at_s"] = "soon";
  auto bad = FrameLatenciesFromStats(stats, "run.json");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("run.json: frames[1]"), std::string::npos) << bad.status();
  EXPECT_FALSE(FrameLatenciesFromStats(nlohmann::json::object(), "x.json").ok());
}

TEST(GazeEvalTest, TheCommandLineWritesTheJsonScriptsRead) {
  const std::string dir = fr::testing::MakeScratchDir("gaze_eval");
  const std::string cmd = std::string("'") + FR_GAZE_EVAL_BINARY +
                          "' --gaze scanpath:3 --duration 8 --latency-ms 100 --json '" + dir +
                          "/out.json' --out '" + dir + "/plot' > /dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  std::ifstream in(dir + "/out.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_DOUBLE_EQ(j["latency_ms"].get<double>(), 100.0);
  for (const char* m : {"none", "velocity", "saccade"}) {
    const double hit = j["methods"][m]["foveal_hit_rate"].get<double>();
    EXPECT_GT(hit, 0.0) << m;
    EXPECT_LE(hit, 1.0) << m;
  }
  std::ifstream frames(dir + "/plot/gaze_frames.csv");
  EXPECT_TRUE(frames.good());
  // A bad option is an error that names it.
  EXPECT_NE(std::system((std::string("'") + FR_GAZE_EVAL_BINARY +
                         "' --gaze vive:/nonexistent.csv > /dev/null 2>&1")
                            .c_str()),
            0);
}

}  // namespace
}  // namespace fr::bench
