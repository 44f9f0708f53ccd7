// fr_gaze_eval's evaluation on a trace whose saccades are known, its JSON, the recorded-latency
// reader, and the command line.
#include "bench/gaze_eval.h"

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "bench/gaze_masking.h"
#include "gaze/trace_io.h"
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

// A frame is visible unless it is displayed from a saccade's onset to the suppression window
// after its landing, or in a blink; the bound is computed over the same visible frames.
TEST(GazeEvalTest, FramesInSaccadicSuppressionAndBlinksAreNotVisible) {
  gaze::testing::TraceBuilder b(120.0, 0.1, 9);
  b.Fixate(0.5).Saccade(12, 0).Fixate(0.6).Blink(0.2).Fixate(0.5).Saccade(-8, 2).Fixate(0.6);
  const gaze::Trace trace = b.Build();
  GazeEvalOptions o;
  o.latency_s = 0.05;
  o.methods = {gaze::PredictionMethod::kNone};
  auto r = EvaluateGaze(trace, o);
  ASSERT_TRUE(r.ok()) << r.status();
  const auto saccades = r->events.saccades();
  ASSERT_EQ(saccades.size(), 2u);
  const double blink_start = 0.5 + gaze::testing::SaccadeDurationS(12) + 0.6;
  const auto& m = r->methods.front();
  std::size_t suppressed = 0, visible = 0;
  for (const auto& f : m.frames) {
    bool in_suppression = false;
    for (const auto& s : saccades)
      in_suppression |= f.display_s >= s.start_s && f.display_s <= s.end_s + 0.05;
    // Frames in the blink have no truth (not evaluated); those just around it are invalid.
    const bool at_blink = f.display_s > blink_start - 0.02 && f.display_s < blink_start + 0.22;
    if (in_suppression || at_blink) {
      EXPECT_FALSE(f.visible) << f.display_s;
      suppressed += in_suppression;
    } else {
      EXPECT_TRUE(f.visible) << f.display_s;
    }
    visible += f.visible;
  }
  EXPECT_GE(suppressed, 4u);  // 2 saccades x (40-60 ms + 50 ms) at 30 Hz
  EXPECT_EQ(m.visible_frames, visible);
  EXPECT_EQ(r->bound.visible_frames, visible);
  EXPECT_LE(r->bound.visible_misses, m.visible_misses);
  // A longer suppression window hides more frames; none hides none of the saccade's landing.
  o.suppression_after_landing_s = 0.2;
  auto wide = EvaluateGaze(trace, o);
  ASSERT_TRUE(wide.ok());
  EXPECT_LT(wide->methods.front().visible_frames, visible);
  const nlohmann::json j = GazeEvalToJson(*r);
  EXPECT_EQ(j["methods"]["none"]["visible_frames"].get<std::size_t>(), visible);
  EXPECT_EQ(j["suppression_after_landing_ms"].get<double>(), 50.0);
}

std::filesystem::path ViveDir() {
  return std::filesystem::path(fr::testing::DatasetsDir()).parent_path() / "gaze" /
         "htc_vive_pro_eye";
}

std::string ReadText(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// No causal predictor beats the bound: over the visible frames of every shared recording, at
// 50 and 100 ms, with and without a margin, no method has fewer visible misses than it.
TEST(GazeEvalTest, TheVisibleBoundIsNeverAboveAnyMethodOnTheSharedRecordings) {
  if (!std::filesystem::is_directory(ViveDir())) GTEST_SKIP() << ViveDir() << " not present";
  int runs = 0;
  for (const auto& entry : std::filesystem::directory_iterator(ViveDir())) {
    if (entry.path().extension() != ".csv") continue;
    auto trace = gaze::LoadViveGaze(entry.path().string());
    ASSERT_TRUE(trace.ok()) << trace.status();
    for (double latency : {0.05, 0.1}) {
      for (double margin : {0.0, 2.0}) {
        GazeEvalOptions o;
        o.latency_s = latency;
        o.predictor.fovea_margin_deg = margin;
        auto r = EvaluateGaze(gaze::WorldGazeTrace(*trace), o);
        ASSERT_TRUE(r.ok()) << r.status();
        for (const auto& m : r->methods) {
          EXPECT_LE(r->bound.visible_misses, m.visible_misses)
              << entry.path().filename() << " " << latency << " s, margin " << margin << ", "
              << gaze::PredictionMethodName(m.method);
          EXPECT_LE(r->bound.misses, m.misses);
          EXPECT_EQ(m.visible_frames, r->bound.visible_frames);
        }
        // A sample to detect the onset leaves more saccades unforeseen, never fewer.
        EXPECT_GE(r->detection_bound.visible_misses, r->bound.visible_misses);
        EXPECT_GE(r->detection_bound.misses, r->bound.misses);
        ++runs;
      }
    }
  }
  EXPECT_GT(runs, 0);
}

// One eye lost throughout and the other losing blinks (100-300 ms) and single samples, about a
// sixth of its rows: the default method's hit rate on every shared recording is at most 0.03
// below the binocular original's (docs/gaze.md has the table, and the dropouts of 100-800 ms
// that this does not yet hold for).
TEST(GazeEvalTest, OneEyeLostAndTheOthersBlinksAndFlickersKeepTheHitRate) {
  if (!std::filesystem::is_directory(ViveDir())) GTEST_SKIP() << ViveDir() << " not present";
  const std::string dir = fr::testing::MakeScratchDir("masked_gaze");
  int runs = 0;
  for (const auto& entry : std::filesystem::directory_iterator(ViveDir())) {
    if (entry.path().extension() != ".csv") continue;
    auto original = gaze::LoadViveGaze(entry.path().string());
    ASSERT_TRUE(original.ok()) << original.status();
    for (auto eye : {EyeMaskOptions::Eye::kRight, EyeMaskOptions::Eye::kLeft}) {
      EyeMaskOptions mask;
      mask.lost_throughout = eye;
      mask.dropouts_per_s = 0;
      auto masked = MaskViveLog(ReadText(entry.path()), mask, entry.path().string());
      ASSERT_TRUE(masked.ok()) << masked.status();
      EXPECT_GT(masked->lost_fraction, 0.1);
      const std::string file = dir + "/" + entry.path().filename().string();
      std::ofstream(file) << masked->text;
      auto one_eye = gaze::LoadViveGaze(file);
      ASSERT_TRUE(one_eye.ok()) << one_eye.status();
      ASSERT_TRUE(one_eye->eyes.has_value());
      EXPECT_EQ(one_eye->eyes->binocular, 0u);
      EXPECT_EQ(
          eye == EyeMaskOptions::Eye::kRight ? one_eye->eyes->right_only : one_eye->eyes->left_only,
          0u);
      for (double latency : {0.05, 0.1}) {
        GazeEvalOptions o;
        o.latency_s = latency;
        o.methods = {gaze::PredictionMethod::kSaccade};
        auto a = EvaluateGaze(gaze::WorldGazeTrace(*original), o);
        auto b = EvaluateGaze(gaze::WorldGazeTrace(*one_eye), o);
        ASSERT_TRUE(a.ok() && b.ok());
        EXPECT_GE(b->methods[0].foveal_hit_rate, a->methods[0].foveal_hit_rate - 0.03)
            << entry.path().filename() << " at " << latency << " s";
        ++runs;
      }
    }
  }
  EXPECT_GT(runs, 0);
}

TEST(GazeMaskingTest, TheMaskLosesOneEyeEverywhereAndAboutAThirdOfTheOther) {
  std::string log =
      "time(100ns);eye_valid_L;eye_valid_R;gaze_direct_L.x;gaze_direct_L.y;gaze_direct_L.z;"
      "gaze_direct_R.x;gaze_direct_R.y;gaze_direct_R.z\n";
  for (int i = 0; i < 1500; ++i)  // 12 s at 125 Hz
    log += std::to_string(i * 80000) + ";31;31;0.01;0;0.99;0.02;0;0.99\n";
  EyeMaskOptions o;
  o.seed = 4;
  auto m = MaskViveLog(log, o, "log.csv");
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_GT(m->lost_fraction, 0.2);
  EXPECT_LT(m->lost_fraction, 0.45);
  std::istringstream rows(m->text);
  std::string line;
  std::getline(rows, line);
  int lost_left = 0, n = 0;
  while (std::getline(rows, line)) {
    ++n;
    std::vector<std::string> c;
    std::istringstream cells(line);
    for (std::string x; std::getline(cells, x, ';');) c.push_back(x);
    ASSERT_EQ(c.size(), 9u);
    EXPECT_NE(c[2], "31") << "the right eye is lost in every row";
    lost_left += c[1] != "31";
  }
  EXPECT_EQ(n, 1500);
  EXPECT_NEAR(static_cast<double>(lost_left) / n, m->lost_fraction, 1e-9);
  auto bad = MaskViveLog("time;x\n1;2\n", o, "bad.csv");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("bad.csv"), std::string::npos);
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
