// The renderer leaves no cracks against the truth, from the camera's pose and from moved ones,
// and no band seams (off-screen, OSMesa); the measures see the cracks of fixed-size splats.
#include "bench/render_eval.h"

#include <cmath>
#include <string>

#include <gtest/gtest.h>

namespace fr::bench {
namespace {

RenderEvalOptions Small() {
  RenderEvalOptions o;
  o.source = "synthetic";
  o.frame = 30;
  o.width = 540;
  o.height = 600;
  o.timing_repeats = 1;
  o.conditions = {"F1", "F2", "F3", "continuous"};
  return o;
}

// The same points drawn as the renderer drew them before footprints: every disc its smallest
// (the pixel that holds its centre), voxel samples at their voxel, no fill.
gl::RenderViewOptions FixedSizeSplats() {
  gl::RenderViewOptions view;
  view.splat_scale = 0.0f;
  view.voxel_splat_scale = 0.875f;
  view.gap_fill_px = 0;
  return view;
}

TEST(RenderEvalTest, EveryConditionIsCrackFreeAgainstTheTruthFromMovedViewpoints) {
  RenderEvalOptions o = Small();
  o.poses = {"camera", "nearer:0.5", "offaxis:30", "first"};
  auto r = EvaluateRendering(o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->rows.size(), 4u * 5u);  // FREF and the four conditions from each pose
  for (const auto& row : r->rows) {
    const BandQuality& fovea = row.band("fovea");
    const BandQuality& view = row.band("view");
    ASSERT_GT(view.truth_px, 20'000u) << row.pose;
    EXPECT_GT(row.points, 0u) << row.condition;
    EXPECT_LE(fovea.crack_fraction, 0.005) << row.pose << " " << row.condition;
    EXPECT_LE(view.crack_fraction, 0.01) << row.pose << " " << row.condition;
    EXPECT_GT(fovea.ssim, 0.95) << row.pose << " " << row.condition;
  }
}

TEST(RenderEvalTest, HalfAMetreNearerTheFoveaOfFixedSizeSplatsCracksAndFootprintsDoNot) {
  // At headset resolution the capture's pixels are more than a pixel apart on screen once the
  // viewer is half a metre nearer than the camera was.
  RenderEvalOptions o = Small();
  o.width = 1440;
  o.height = 1600;
  o.poses = {"nearer:0.5"};
  o.conditions = {"F2"};
  auto now = EvaluateRendering(o);
  ASSERT_TRUE(now.ok()) << now.status().ToString();
  o.view = FixedSizeSplats();
  auto before = EvaluateRendering(o);
  ASSERT_TRUE(before.ok()) << before.status().ToString();
  ASSERT_EQ(now->rows.size(), 2u);
  for (std::size_t i = 0; i < now->rows.size(); ++i) {
    const auto& row = now->rows[i];
    ASSERT_GT(row.band("fovea").truth_px, 5'000u) << row.condition;
    EXPECT_LE(row.band("fovea").crack_fraction, 0.005) << row.condition;
    EXPECT_GT(before->rows[i].band("fovea").crack_fraction, 0.05) << row.condition;  // seen
    EXPECT_GT(row.band("fovea").ssim, before->rows[i].band("fovea").ssim + 0.05) << row.condition;
  }
  // F2's fovea is FREF's: the same samples, drawn alike.
  EXPECT_NEAR(now->rows[1].band("fovea").ssim, now->rows[0].band("fovea").ssim, 0.01);
}

TEST(RenderEvalTest, TheOldHoleMeasureAgainstFrefStillRuns) {
  RenderEvalOptions o = Small();
  o.reference = "fref";
  auto r = EvaluateRendering(o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_GT(r->reference_covered_px, 10'000u);
  ASSERT_EQ(r->rows.size(), 4u);  // no FREF row against itself
  for (const auto& row : r->rows) {
    EXPECT_LT(row.points, r->reference_points) << row.condition;
    EXPECT_LE(row.hole_fraction, 0.01) << row.condition;
  }
}

TEST(RenderEvalTest, ViewerPosesParseAndBadOnesAreNamed) {
  const Eigen::Isometry3f capture = Eigen::Isometry3f::Identity();
  Eigen::Isometry3f first = Eigen::Isometry3f::Identity();
  first.translation() = Eigen::Vector3f(1, 0, 0);
  auto nearer = ParseViewerPose("nearer:0.5", capture, first, 2.0f);
  ASSERT_TRUE(nearer.ok());
  EXPECT_NEAR(nearer->T_world_head.translation().z(), 0.5f, 1e-6f);
  auto offaxis = ParseViewerPose("offaxis:30", capture, first, 2.0f);
  ASSERT_TRUE(offaxis.ok());
  // Turned about the point 2 m ahead, still looking at it.
  const Eigen::Vector3f target(0, 0, 2);
  const Eigen::Vector3f to_target = (target - offaxis->T_world_head.translation()).normalized();
  EXPECT_NEAR(to_target.dot(offaxis->gaze_direction), 1.0f, 1e-5f);
  EXPECT_NEAR((offaxis->T_world_head.translation() - target).norm(), 2.0f, 1e-5f);
  EXPECT_NEAR(std::acos(offaxis->gaze_direction.z()), 30.0 * 3.14159265 / 180.0, 1e-4);
  auto scan = ParseViewerPose("scanpath:7@2.5", capture, first, 2.0f);
  ASSERT_TRUE(scan.ok());
  EXPECT_EQ(scan->T_world_head.translation(), first.translation());
  for (const char* bad : {"nearer", "nearer:x", "offaxis:120", "sideways", "scanpath:a@b"}) {
    auto p = ParseViewerPose(bad, capture, first, 2.0f);
    ASSERT_FALSE(p.ok()) << bad;
    EXPECT_NE(p.status().message().find("--poses"), std::string::npos) << bad;
  }
}

TEST(RenderEvalTest, ObjectConditionsAreCountedAgainstTheirObjectsUntouched) {
  // Geometric segments only (no detector): GEOM and MERG select the synthetic room's segments.
  RenderEvalOptions o = Small();
  o.reference = "fref";
  o.conditions = {"FOV", "GEOM_FOV", "MERG_FOV", "GEOM"};
  auto r = EvaluateRendering(o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->rows.size(), 4u);
  EXPECT_EQ(r->rows[0].reference, "REF");
  EXPECT_EQ(r->rows[1].reference, "GEOM");
  EXPECT_EQ(r->rows[2].reference, "MERG");
  EXPECT_EQ(r->rows[3].reference, "FREF");
  for (int i = 0; i < 3; ++i) {
    const auto& row = r->rows[i];
    ASSERT_GT(row.reference_covered_px, 5'000u) << row.condition;
    EXPECT_GT(row.points, 0u) << row.condition;
    EXPECT_LT(row.points, r->reference_points) << row.condition;
    EXPECT_LE(row.hole_fraction, 0.01) << row.condition;
  }
  // GEOM leaves out what is in no kept segment: fewer pixels than FREF (the metric's reference
  // for it), which is why the _FOV rows are counted against their untouched selection. (What it
  // leaves out are mostly bands a few pixels wide along depth edges, which the gap fill closes.)
  EXPECT_LT(r->rows[3].covered_px, r->reference_covered_px);
  EXPECT_GT(r->rows[3].hole_px, 0u);
}

TEST(RenderEvalTest, ReferenceConditions) {
  auto reference = [](const std::string& c) {
    auto r = ReferenceCondition(c);
    return r.ok() ? *r : "error: " + r.status().ToString();
  };
  EXPECT_EQ(reference("F2"), "FREF");
  EXPECT_EQ(reference("continuous"), "FREF");
  EXPECT_EQ(reference("SEMA"), "FREF");
  EXPECT_EQ(reference("FOV"), "REF");
  EXPECT_EQ(reference("sema_fov"), "SEMA");
  EXPECT_EQ(reference("MERG_FOV"), "MERG");
  EXPECT_FALSE(ReferenceCondition("F9").ok());
}

TEST(RenderEvalTest, NoSeamAtTheBandEdges) {
  // 720 × 800 at 110°: a pixel is 0.14°, so the coarse bands' voxels span a few pixels.
  gl::RenderViewOptions view;
  auto seams = MeasureSeams("F2", 720, 800, view);
  ASSERT_TRUE(seams.ok()) << seams.status().ToString();
  ASSERT_GE(seams->size(), 3u);  // 5°, 8°, 18° (and 30°) cross the wall
  for (const auto& s : *seams) {
    EXPECT_GT(s.inside, 100.0) << s.bound_deg;  // the wall, not the background
    EXPECT_LT(std::abs(s.jump), 0.01) << s.bound_deg << "°: " << s.inside << " -> " << s.outside;
  }
  // Splats the size of their voxel without the fill do show a step at some boundary: the test
  // can see one.
  view.voxel_splat_scale = 0.5f;
  view.gap_fill_px = 0;
  auto old = MeasureSeams("F2", 720, 800, view);
  ASSERT_TRUE(old.ok());
  double worst = 0;
  for (const auto& s : *old) worst = std::max(worst, std::abs(s.jump));
  EXPECT_GE(worst, 0.01);
}

}  // namespace
}  // namespace fr::bench
