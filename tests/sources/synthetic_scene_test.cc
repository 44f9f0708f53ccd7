#include "remote_server/sources/synthetic_scene.h"

#include <gtest/gtest.h>

#include "remote_server/sources/back_projection.h"
#include "remote_server/sources/synthetic_source.h"

namespace fr {
namespace {

std::unique_ptr<SyntheticSource> OpenRoom(std::uint32_t seed = 1) {
  SourceOptions o;
  o.seed = seed;
  auto s = SyntheticSource::Open("room", o, "synthetic");
  EXPECT_TRUE(s.ok()) << s.status();
  return std::move(s).value();
}

TEST(SyntheticSceneTest, DeterministicForASeed) {
  auto a = OpenRoom(3), b = OpenRoom(3), c = OpenRoom(4);
  auto fa = a->ReadFrame(17), fb = b->ReadFrame(17), fc = c->ReadFrame(17);
  ASSERT_TRUE(fa.ok() && fb.ok() && fc.ok());
  EXPECT_EQ(cv::norm(fa->depth_m, fb->depth_m, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(fa->rgb, fb->rgb, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(fa->rgb, fc->rgb, cv::NORM_L1), 0.0);
}

TEST(SyntheticSceneTest, RenderingBeneathThePipelineGivesTheSameFrame) {
  // remote_server ray casts at nice 10 (SourceOptions::synthetic_render_nice): other threads,
  // the same pixels.
  SourceOptions background;
  background.synthetic_render_nice = 10;
  auto low = SyntheticSource::Open("room", background, "synthetic");
  ASSERT_TRUE(low.ok()) << low.status();
  auto normal = OpenRoom();
  auto fl = (*low)->ReadFrame(40), fn = normal->ReadFrame(40);
  ASSERT_TRUE(fl.ok() && fn.ok());
  EXPECT_GT(cv::countNonZero(fn->depth_m), 1000);
  EXPECT_EQ(cv::norm(fl->depth_m, fn->depth_m, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(fl->rgb, fn->rgb, cv::NORM_INF), 0.0);
  background.synthetic_render_nice = 20;
  EXPECT_FALSE(SyntheticSource::Open("room", background, "synthetic").ok());
}

TEST(SyntheticSceneTest, TileCullingSeesEveryHitARayCastSees) {
  // The renderer tests only the boxes whose projection overlaps a pixel's tile; casting every
  // pixel's ray against every box must give the same depth and labels, frame after frame
  // (the camera circles the room, the ball moves, boxes leave and enter the view).
  SyntheticSceneOptions o;
  o.intrinsics.width = 160;
  o.intrinsics.height = 120;
  o.intrinsics.fx = o.intrinsics.fy = 131.25;
  o.intrinsics.cx = 79.5;
  o.intrinsics.cy = 59.5;
  const SyntheticScene scene(o);
  int box_pixels = 0, ball_pixels = 0;
  for (double t = 0.0; t < 40.0; t += 2.5) {
    const Eigen::Isometry3d T = scene.CameraPose(t);
    cv::Mat rgb, depth, labels;
    scene.Render(t, T, &rgb, &depth, &labels);
    for (int v = 0; v < o.intrinsics.height; ++v) {
      for (int u = 0; u < o.intrinsics.width; ++u) {
        const Eigen::Vector3d ray((u - o.intrinsics.cx) / o.intrinsics.fx,
                                  (v - o.intrinsics.cy) / o.intrinsics.fy, 1.0);
        const auto hit = scene.CastRay(T.translation(), T.linear() * ray.normalized(), t);
        ASSERT_EQ(labels.at<std::uint16_t>(v, u),
                  hit ? hit->object : static_cast<std::uint16_t>(SyntheticScene::kNoObject))
            << "t " << t << " pixel " << u << "," << v;
        if (hit) {
          ASSERT_NEAR(depth.at<float>(v, u), hit->distance / ray.norm(), 1e-4);
          box_pixels +=
              hit->object >= SyntheticScene::kTable && hit->object < SyntheticScene::kBall;
          ball_pixels += hit->object == SyntheticScene::kBall;
        }
      }
    }
  }
  EXPECT_GT(box_pixels, 1000);  // the culling had boxes to cull and keep
  EXPECT_GT(ball_pixels, 10);
}

TEST(SyntheticSceneTest, FloorPointsLieOnTheFloorPlane) {
  auto src = OpenRoom();
  cv::Mat labels;
  auto f = src->ReadFrameWithLabels(40, &labels);
  ASSERT_TRUE(f.ok());
  const BackProjector projector(f->intrinsics);
  const auto& k = f->intrinsics;
  const Eigen::Isometry3d& T = *f->T_world_camera;
  int floor_pixels = 0;
  double worst = 0.0;
  for (int v = 0; v < k.height; ++v) {
    for (int u = 0; u < k.width; ++u) {
      if (labels.at<std::uint16_t>(v, u) != SyntheticScene::kFloor) continue;
      const double d = f->depth_m.at<float>(v, u);
      const Eigen::Vector3d p_cam((u - k.cx) / k.fx * d, (v - k.cy) / k.fy * d, d);
      worst = std::max(worst, std::abs((T * p_cam).z()));
      ++floor_pixels;
    }
  }
  EXPECT_GT(floor_pixels, 10000);
  EXPECT_LT(worst, 1e-3);  // sub-millimetre (float depth)
  // The same through the library's back-projector, in world frame.
  PointCloud cloud;
  projector.Project(*f, {}, &cloud);
  EXPECT_EQ(cloud.size(), static_cast<std::size_t>(k.width * k.height));
}

// Points of frame A, placed in the world by A's ground-truth pose, must lie on the surfaces that
// frame B sees along the same rays (unless occluded from B): the two views overlap exactly.
TEST(SyntheticSceneTest, TwoFramesFusedWithGroundTruthPosesOverlap) {
  auto src = OpenRoom();
  cv::Mat labels_a;
  auto a = src->ReadFrameWithLabels(0, &labels_a);
  auto b = src->ReadFrame(20);
  ASSERT_TRUE(a.ok() && b.ok());
  const SyntheticScene& scene = src->scene();
  const Eigen::Vector3d eye_b = b->T_world_camera->translation();
  const auto& k = a->intrinsics;
  int checked = 0, visible = 0;
  double worst = 0.0;
  for (int v = 0; v < k.height; v += 4) {
    for (int u = 0; u < k.width; u += 4) {
      if (labels_a.at<std::uint16_t>(v, u) == SyntheticScene::kBall) continue;  // it moves
      const double d = a->depth_m.at<float>(v, u);
      const Eigen::Vector3d p_world =
          *a->T_world_camera * Eigen::Vector3d((u - k.cx) / k.fx * d, (v - k.cy) / k.fy * d, d);
      const Eigen::Vector3d p_b = b->T_world_camera->inverse() * p_world;
      if (p_b.z() <= 0.1) continue;
      const double pu = k.fx * p_b.x() / p_b.z() + k.cx, pv = k.fy * p_b.y() / p_b.z() + k.cy;
      if (pu < 0 || pv < 0 || pu > k.width - 1 || pv > k.height - 1) continue;
      ++checked;
      const double dist = (p_world - eye_b).norm();
      const auto hit = scene.CastRay(eye_b, (p_world - eye_b) / dist, 20 / 30.0);
      ASSERT_TRUE(hit.has_value());
      if (hit->distance < dist - 5e-3) continue;  // occluded from B
      ++visible;
      worst = std::max(worst, std::abs(hit->distance - dist));
    }
  }
  EXPECT_GT(checked, 5000);
  EXPECT_GT(visible, checked * 8 / 10);
  EXPECT_LT(worst, 1e-3);
}

TEST(SyntheticSceneTest, BallMovesAndCameraPoseIsRigid) {
  auto src = OpenRoom();
  const SyntheticScene& scene = src->scene();
  EXPECT_GT((scene.BallCentre(0.0) - scene.BallCentre(1.0)).norm(), 0.1);
  for (double t : {0.0, 3.3, 17.0}) {
    const Eigen::Matrix3d R = scene.CameraPose(t).linear();
    EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 1e-9);
    EXPECT_NEAR(R.determinant(), 1.0, 1e-9);
  }
  EXPECT_FALSE(SyntheticScene::OptionsForScene("garden").ok());
}

}  // namespace
}  // namespace fr
