// The renderer leaves no holes and no band seams (off-screen, OSMesa), and the hole metric sees
// the holes that splats the size of their voxel leave.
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

TEST(RenderEvalTest, TheDefaultSplatsLeaveNoHoles) {
  auto r = EvaluateRendering(Small());
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_GT(r->reference_covered_px, 10'000u);
  ASSERT_EQ(r->rows.size(), 4u);
  for (const auto& row : r->rows) {
    EXPECT_GT(row.points, 0u) << row.condition;
    EXPECT_LT(row.points, r->reference_points) << row.condition;
    EXPECT_LE(row.hole_fraction, 0.01) << row.condition;
  }
}

TEST(RenderEvalTest, SplatsTheSizeOfTheirVoxelCrackTheSurface) {
  RenderEvalOptions o = Small();
  o.view.splat_scale = 1.0f;
  auto r = EvaluateRendering(o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  double worst = 0;
  for (const auto& row : r->rows) worst = std::max(worst, row.hole_fraction);
  EXPECT_GT(worst, 0.01);  // the metric sees the cracks the old splats left
}

TEST(RenderEvalTest, ObjectConditionsAreCountedAgainstTheirObjectsUntouched) {
  // Geometric segments only (no detector): GEOM and MERG select the synthetic room's segments.
  RenderEvalOptions o = Small();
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
  // for it), which is why the _FOV rows are counted against their untouched selection.
  EXPECT_LT(r->rows[3].covered_px, r->reference_covered_px);
  EXPECT_GT(r->rows[3].hole_fraction, 0.01);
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
  // Splats the size of their voxel do show a step at some boundary: the test can see one.
  view.splat_scale = 1.0f;
  auto old = MeasureSeams("F2", 720, 800, view);
  ASSERT_TRUE(old.ok());
  double worst = 0;
  for (const auto& s : *old) worst = std::max(worst, std::abs(s.jump));
  EXPECT_GE(worst, 0.01);
}

}  // namespace
}  // namespace fr::bench
