// A short fr_bench experiment on the synthetic scene, over the real server, client and codec:
// its report must hold every table and condition with finite numbers, and what it measured must
// agree with what the source and the wire carried.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <set>

#include <gtest/gtest.h>

#include "bench/experiment.h"
#include "bench/report.h"
#include "remote_server/sources/source_factory.h"
#include "tests/support/test_support.h"

namespace fr::bench {
namespace {

// Quarter resolution keeps the quality metrics (kd-trees over every FREF point) short.
constexpr const char* kSource = "synthetic:room?width=320&height=240";

// The report writes a non-finite value as null (JSON has neither NaN nor infinity): both fail.
void ExpectAllFinite(const nlohmann::json& j, const std::string& path) {
  EXPECT_FALSE(j.is_null()) << path << ": null (a non-finite value)";
  if (j.is_number()) {
    EXPECT_TRUE(std::isfinite(j.get<double>())) << path;
  } else if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it)
      ExpectAllFinite(it.value(), path + "/" + it.key());
  } else if (j.is_array()) {
    for (std::size_t i = 0; i < j.size(); ++i)
      ExpectAllFinite(j[i], path + "[" + std::to_string(i) + "]");
  }
}

class FrBenchQuickRun : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    ExperimentOptions o;
    o.source = kSource;
    o.positions = 1;
    o.frames = 10;
    o.quality_samples = 1;
    o.width = 160;
    o.height = 120;
    o.progress = false;
    auto r = RunExperiment(o);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    result_ = new ExperimentResult(std::move(*r));
    report_ = new Report(BuildReport(*result_));
  }
  static void TearDownTestSuite() {
    delete report_;
    delete result_;
    report_ = nullptr;
    result_ = nullptr;
  }
  static ExperimentResult* result_;
  static Report* report_;
};
ExperimentResult* FrBenchQuickRun::result_ = nullptr;
Report* FrBenchQuickRun::report_ = nullptr;

TEST_F(FrBenchQuickRun, ReportHasEveryTableAndConditionWithFiniteValues) {
  ASSERT_NE(report_, nullptr);
  const nlohmann::json& j = report_->json;
  for (const char* c : {"F0", "F1", "F2", "F3", "FREF"}) {
    ASSERT_TRUE(j["conditions"].contains(c)) << c;
    const auto& cj = j["conditions"][c];
    for (const char* key : {"bandwidth_mb_s", "e2e_ms", "points_per_frame", "bytes_per_frame",
                            "stage_ms", "quality_db", "density", "reduction_vs_fref_percent"}) {
      EXPECT_TRUE(cj.contains(key)) << c << "/" << key;
    }
    EXPECT_GT(cj["frames_rendered"].get<int>(), 0) << c;
    for (const auto& stage : StageNames())
      EXPECT_TRUE(cj["stage_ms"].contains(stage)) << c << "/" << stage;
  }
  for (const char* table :
       {"bandwidth_latency", "stage_latency", "points_density", "quality", "t_tests"}) {
    ASSERT_TRUE(j["tables"].contains(table)) << table;
    EXPECT_FALSE(j["tables"][table]["rows"].empty()) << table;
  }
  ExpectAllFinite(j, "");
  EXPECT_NE(report_->markdown.find("Welch"), std::string::npos);
}

TEST_F(FrBenchQuickRun, FullReferenceCarriesEveryValidDepthPixel) {
  ASSERT_NE(result_, nullptr);
  // The valid depth pixels of each source frame: FREF must deliver exactly one of these counts.
  auto source = OpenSource(kSource);
  ASSERT_TRUE(source.ok());
  std::set<std::size_t> valid_counts;
  for (int i = 0; i < result_->options.frames; ++i) {
    auto frame = (*source)->ReadFrame(i);
    ASSERT_TRUE(frame.ok());
    valid_counts.insert(static_cast<std::size_t>(cv::countNonZero(frame->depth_m > 0.0f)));
  }
  int checked = 0;
  for (const auto& run : result_->runs) {
    if (run.condition != "FREF") continue;
    for (const auto& f : run.frames) {
      if (!f.complete) continue;
      EXPECT_TRUE(valid_counts.count(f.points)) << "FREF frame " << f.frame_id << ": " << f.points;
      ++checked;
    }
  }
  EXPECT_GT(checked, 0);
}

TEST_F(FrBenchQuickRun, PointCountsFollowTheConditions) {
  ASSERT_NE(result_, nullptr);
  // Same frame, same gaze: the quality samples order strictly by how much each condition keeps.
  std::map<std::string, std::size_t> points;
  for (const auto& q : result_->quality) points[q.condition] = q.points;
  EXPECT_LT(points["F0"], points["F1"]);
  EXPECT_LE(points["F1"], points["F2"]);
  EXPECT_LE(points["F2"], points["F3"]);
  EXPECT_LT(points["F3"], points["FREF"]);
  // The streamed means keep the same order (F2/F3 differ by little; their frames may differ).
  const auto& c = report_->json["conditions"];
  const auto mean = [&](const char* k) { return c[k]["points_per_frame"]["mean"].get<double>(); };
  EXPECT_LT(mean("F0"), mean("F1"));
  EXPECT_LT(mean("F1"), mean("F2") * 1.05);
  EXPECT_LT(mean("F3"), mean("FREF"));
}

TEST_F(FrBenchQuickRun, BandwidthIsWhatTheWireCarriedOverTheRunTime) {
  ASSERT_NE(result_, nullptr);
  for (const auto& run : result_->runs) {
    ASSERT_GT(run.summary.wall_s, 0.0);
    // Every rendered frame's payload arrived on the wire, plus framing.
    std::uint64_t payload = 0;
    for (const auto& f : run.frames) payload += f.payload_bytes;
    EXPECT_GE(run.summary.rx_bytes, payload) << run.condition;
    EXPECT_NEAR(run.summary.rx_bytes_per_s, run.summary.rx_bytes / run.summary.wall_s,
                1e-6 * run.summary.rx_bytes_per_s)
        << run.condition;
  }
  const auto& c = report_->json["conditions"];
  EXPECT_NEAR(
      c["F2"]["bandwidth_mb_s"]["mean"].get<double>(),
      [&] {
        for (const auto& run : result_->runs)
          if (run.condition == "F2") return run.summary.rx_bytes_per_s / 1e6;
        return -1.0;
      }(),
      1e-9);
  // Per frame, F2 carries less than FREF. (Per second it need not: on a loaded machine FREF's
  // encoder falls behind, latest-frame-wins drops its frames and its wire rate falls.)
  EXPECT_LT(c["F2"]["bytes_per_frame"]["mean"].get<double>(),
            c["FREF"]["bytes_per_frame"]["mean"].get<double>());
}

TEST_F(FrBenchQuickRun, WritesTablesAndJsonFiles) {
  ASSERT_NE(result_, nullptr);
  const std::string dir = fr::testing::MakeScratchDir("fr_bench");
  const Status s = WriteReport(*result_, *report_, dir, /*plots=*/true);
  ASSERT_TRUE(s.ok()) << s.ToString();
  for (const char* f : {"report.md", "report.json", "bandwidth_latency.csv", "stage_latency.csv",
                        "points_density.csv", "quality.csv", "t_tests.csv", "bandwidth.gp",
                        "latency.gp", "stages.gp", "rate_quality.gp"}) {
    EXPECT_TRUE(std::filesystem::exists(std::filesystem::path(dir) / f)) << f;
  }
  if (std::system("command -v gnuplot >/dev/null 2>&1") == 0) {
    for (const char* f : {"bandwidth.png", "latency.png", "stages.png", "rate_quality.png"}) {
      EXPECT_TRUE(std::filesystem::exists(std::filesystem::path(dir) / f)) << f;
    }
  } else {
    std::printf("gnuplot not installed: PNG plots not checked\n");
  }
}

TEST(FrBenchOptions, RejectsBadOptionsWithTheirName) {
  ExperimentOptions o;
  o.conditions = {"F9"};
  auto r = RunExperiment(o);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().ToString().find("F9"), std::string::npos) << r.status().ToString();
  EXPECT_FALSE(SceneModeFromString("hologram").ok());  // fr_bench --mode's parser
  o = ExperimentOptions();
  o.source = "icl:/nonexistent/dir";
  r = RunExperiment(o);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().ToString().find("/nonexistent/dir"), std::string::npos)
      << r.status().ToString();
}

}  // namespace
}  // namespace fr::bench
