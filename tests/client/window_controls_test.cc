// The window client's keys, title line and gaze overlay geometry, without a window.
#include "user_client/window_controls.h"

#include <cmath>

#include <gtest/gtest.h>

#include "user_client/render/gaze_overlay.h"

namespace fr {
namespace {

TEST(WindowControlsTest, KeysCycleConditionsAndFiltersAndToggleTheOverlay) {
  WindowControls c({"F0", "F1", "F2", "FREF"}, "F2", "");
  EXPECT_EQ(c.condition(), "F2");
  EXPECT_EQ(*c.OnKey('C', false).condition, "FREF");
  EXPECT_EQ(*c.OnKey('C', false).condition, "F0");   // wraps
  EXPECT_EQ(*c.OnKey('C', true).condition, "FREF");  // shift: back
  EXPECT_EQ(*c.OnKey('O', false).object_filter, "drop:background");
  EXPECT_EQ(*c.OnKey('O', false).object_filter, "background-only");
  EXPECT_EQ(*c.OnKey('O', false).object_filter, "");  // all objects again
  EXPECT_TRUE(c.overlay());
  EXPECT_FALSE(c.OnKey('G', false).condition.has_value());
  EXPECT_FALSE(c.overlay());
  const WindowAction help = c.OnKey('H', false);
  ASSERT_TRUE(help.print.has_value());
  EXPECT_NE(help.print->find("condition"), std::string::npos);
  const WindowAction none = c.OnKey('Z', false);
  EXPECT_FALSE(none.condition || none.object_filter || none.print);
}

TEST(WindowControlsTest, AConditionOrFilterOutsideTheTableJoinsTheCycle) {
  WindowControls c({"F1", "F2"}, "5,8,18", "only:chair");
  EXPECT_EQ(c.condition(), "5,8,18");
  EXPECT_EQ(*c.OnKey('C', false).condition, "F1");
  EXPECT_EQ(c.object_filter(), "only:chair");
  EXPECT_EQ(*c.OnKey('O', false).object_filter, "");  // after the custom one: wraps to all
}

TEST(WindowControlsTest, TheTitleNamesConditionRateLatencyAndBandwidth) {
  const std::string t = WindowTitle("F2", "", 29.84, 23.4, 4.12);
  EXPECT_NE(t.find("F2"), std::string::npos);
  EXPECT_NE(t.find("29.8 fps"), std::string::npos);
  EXPECT_NE(t.find("e2e 23 ms"), std::string::npos);
  EXPECT_NE(t.find("4.1 MB/s"), std::string::npos);
  EXPECT_NE(t.find("filter all"), std::string::npos);
}

TEST(GazeOverlayTest, EveryRingDotLiesAtItsBoundsEccentricity) {
  const Eigen::Vector3f eye(0.5f, -0.2f, 1.0f);
  const Eigen::Vector3f dir = Eigen::Vector3f(0.3f, 0.1f, 1.0f).normalized();
  const std::vector<float> bounds = {5, 8, 18};
  const auto points = gl::GazeOverlayPoints(eye, dir, bounds, 1.0f, 90);
  ASSERT_EQ(points.size(), 3u * 90 + 26);
  for (std::size_t b = 0; b < bounds.size(); ++b) {
    for (int i = 0; i < 90; ++i) {
      const Eigen::Vector3f ray = (points[b * 90 + i].position - eye).normalized();
      const double e = std::acos(std::clamp(ray.dot(dir), -1.0f, 1.0f)) * 180 / M_PI;
      EXPECT_NEAR(e, bounds[b], 1e-2) << b << "/" << i;
    }
  }
  // The cross is at the gaze point, within its 0.6° arms.
  for (std::size_t i = 3 * 90; i < points.size(); ++i) {
    const Eigen::Vector3f ray = (points[i].position - eye).normalized();
    EXPECT_LT(std::acos(std::clamp(ray.dot(dir), -1.0f, 1.0f)) * 180 / M_PI, 0.61);
  }
}

}  // namespace
}  // namespace fr
