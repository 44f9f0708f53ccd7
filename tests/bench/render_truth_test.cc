// The truth renders are consistent with each other and with what the camera saw, and the
// comparison against them counts what it says it counts.
#include "bench/render_truth.h"
#include "bench/render_quality.h"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "remote_server/sources/source_factory.h"
#include "remote_server/sources/synthetic_source.h"

namespace fr::bench {
namespace {

struct SyntheticFrame {
  std::unique_ptr<RgbdSource> source;
  const SyntheticSource* synthetic = nullptr;
  RgbdFrame frame;
};

SyntheticFrame Frame(std::int64_t index) {
  SyntheticFrame f;
  auto source = OpenSource("synthetic");
  EXPECT_TRUE(source.ok());
  f.source = std::move(source).value();
  f.synthetic = dynamic_cast<const SyntheticSource*>(f.source.get());
  auto frame = f.source->ReadFrame(index);
  EXPECT_TRUE(frame.ok());
  f.frame = std::move(frame).value();
  return f;
}

// A head `back_m` behind and `right_m` beside the frame's camera, looking as it does.
Eigen::Isometry3f Beside(const RgbdFrame& frame, float right_m, float back_m) {
  Eigen::Isometry3f head = frame.T_world_camera->cast<float>();
  head.translation() += head.linear() * Eigen::Vector3f(right_m, 0.0f, -back_m);
  return head;
}

TEST(RenderTruthTest, TheDepthMeshAndTheRayCastAgreeOnTheSyntheticRoom) {
  const SyntheticFrame f = Frame(30);
  gl::RenderViewOptions view;
  const int w = 360, h = 400;
  const auto eyes = gl::EyeViews(Beside(f.frame, 0.2f, 0.3f), view, w, h);
  const TruthImage cast =
      RayCastTruth(f.synthetic->scene(), f.synthetic->SceneTimeS(30), eyes, w, h);
  const TruthImage mesh = DepthMeshTruth(f.frame, eyes, w, h);
  int both = 0, mesh_only = 0, far_apart = 0;
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      const float zc = cast.depth_m.at<float>(v, u), zm = mesh.depth_m.at<float>(v, u);
      if (zm > 0 && zc > 0) {
        ++both;
        far_apart += std::abs(zm - zc) > 0.01f * zc;
      } else if (zm > 0) {
        ++mesh_only;
      }
    }
  ASSERT_GT(both, 10000);
  EXPECT_LT(far_apart, 0.01 * both);   // the mesh lies on the surfaces
  EXPECT_LT(mesh_only, 0.002 * both);  // and nowhere the ray cast sees nothing
}

TEST(RenderTruthTest, TheCaptureVisibilityMasksOnlyWhatTheCameraDidNotSee) {
  const SyntheticFrame f = Frame(30);
  gl::RenderViewOptions view;
  const int w = 360, h = 400;
  CaptureVisibility capture;
  capture.T_world_camera = f.frame.T_world_camera->cast<float>();
  capture.intrinsics = f.frame.intrinsics;
  capture.exact_depth_m = f.frame.depth_m;
  const double t_s = f.synthetic->SceneTimeS(30);
  for (const float back : {0.0f, 1.0f}) {
    const auto eyes = gl::EyeViews(Beside(f.frame, back, back), view, w, h);
    TruthImage truth = RayCastTruth(f.synthetic->scene(), t_s, eyes, w, h);
    const std::size_t all = truth.covered_px();
    MaskByCaptureVisibility(eyes, capture, &truth);
    const std::size_t seen = truth.covered_px();
    const TruthImage mesh = DepthMeshTruth(f.frame, eyes, w, h);
    if (back == 0.0f) {
      // From the camera itself (a wider lens): all it saw, and what it saw is what the mesh is.
      EXPECT_NEAR(static_cast<double>(seen), static_cast<double>(mesh.covered_px()), 0.01 * seen);
    } else {
      // A metre back and aside: the room the camera never saw is masked out.
      EXPECT_LT(seen, 0.8 * all);
      EXPECT_GT(seen, 0.05 * all);
    }
  }
}

TEST(RenderQualityTest, CracksSpillPsnrAndSsimCountWhatTheySay) {
  const int w = 64, h = 48;
  TruthImage truth;
  truth.rgb = cv::Mat(h, w, CV_8UC3, cv::Scalar(120, 80, 40));
  truth.depth_m = cv::Mat(h, w, CV_32FC1, cv::Scalar(2.0f));
  truth.depth_m(cv::Rect(0, 0, 8, h)) = 0.0f;              // nothing there to show
  cv::Mat eccentricity(h, w, CV_32FC1, cv::Scalar(2.0f));  // all in the fovea
  const std::vector<FieldBand> bands = {{"fovea", 0, 5}, {"view", 0, 180}};
  RenderedView same{truth.rgb.clone(), truth.depth_m.clone()};
  auto q = CompareWithTruth(truth, same, eccentricity, bands);
  ASSERT_EQ(q.size(), 2u);
  EXPECT_EQ(q[0].truth_px, static_cast<std::size_t>((w - 8) * h));
  EXPECT_EQ(q[0].crack_px, 0u);
  EXPECT_EQ(q[0].spill_px, 0u);
  EXPECT_TRUE(std::isinf(q[0].psnr_db));
  EXPECT_NEAR(q[0].ssim, 1.0, 1e-6);

  RenderedView cracked{truth.rgb.clone(), truth.depth_m.clone()};
  cracked.rgb(cv::Rect(20, 10, 10, 10)).setTo(cv::Scalar(20, 20, 26));
  cracked.depth_m(cv::Rect(20, 10, 10, 10)) = 0.0f;  // background: 100 cracks
  cracked.depth_m(cv::Rect(40, 10, 5, 4)) = 3.0f;    // a farther surface: 20 more
  cracked.depth_m(cv::Rect(40, 30, 3, 3)) = 1.0f;    // something in front: 9 spill
  cracked.rgb(cv::Rect(2, 2, 3, 3)).setTo(cv::Scalar(1, 2, 3));
  cracked.depth_m(cv::Rect(2, 2, 3, 3)) = 1.0f;  // beyond the truth: 9 spill
  q = CompareWithTruth(truth, cracked, eccentricity, bands);
  EXPECT_EQ(q[0].crack_px, 120u);
  EXPECT_EQ(q[0].spill_px, 18u);
  EXPECT_NEAR(q[0].crack_fraction, 120.0 / ((w - 8) * h), 1e-12);
  EXPECT_LT(q[0].psnr_db, 30.0);
  EXPECT_LT(q[0].ssim, 0.99);
  EXPECT_EQ(q[1].crack_px, q[0].crack_px);  // the view holds the fovea
}

}  // namespace
}  // namespace fr::bench
