// CpuSplatter against llvmpipe: the same points through PointRenderer with view.rasteriser gl
// and cpu, compared pixel by pixel (off-screen; both need OSMesa, which every build has).
#include <cmath>
#include <limits>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "core/units.h"
#include "user_client/render/cpu_splatter.h"
#include "user_client/render/point_renderer.h"
#include "user_client/render/view_culler.h"

namespace fr::gl {
namespace {

cv::Mat RenderWith(Rasteriser rasteriser, const PointCloud& cloud, float splat_m,
                   const Eigen::Isometry3f& head, RenderViewOptions view, int w, int h) {
  auto context = CreateOffscreenContext(w, h);
  EXPECT_TRUE(context.ok()) << context.status().ToString();
  auto renderer = PointRenderer::Create(context->get());
  EXPECT_TRUE(renderer.ok()) << renderer.status().ToString();
  view.rasteriser = rasteriser;
  (*renderer)->Upload({{&cloud, splat_m}}, view, head);
  (*renderer)->Draw(head, view);
  cv::Mat rgb;
  (*context)->ReadRgb(&rgb);
  return rgb;
}

cv::Mat CoveredMask(const cv::Mat& rgb, const std::array<float, 3>& background) {
  const cv::Vec3b bg(static_cast<std::uint8_t>(std::lround(background[0] * 255)),
                     static_cast<std::uint8_t>(std::lround(background[1] * 255)),
                     static_cast<std::uint8_t>(std::lround(background[2] * 255)));
  cv::Mat mask(rgb.size(), CV_8U);
  for (int y = 0; y < rgb.rows; ++y)
    for (int x = 0; x < rgb.cols; ++x) mask.at<std::uint8_t>(y, x) = rgb.at<cv::Vec3b>(y, x) != bg;
  return mask;
}

// Pixels whose colour differs.
int Differing(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat diff, grey;
  cv::absdiff(a, b, diff);
  cv::cvtColor(diff, grey, cv::COLOR_RGB2GRAY);
  return cv::countNonZero(grey);
}

// A point at window position (xw, yw) (GL: origin bottom left) at 1 m, for the identity head.
Eigen::Vector3f AtWindow(double xw, double yw, int w, int h, const RenderViewOptions& view) {
  const Eigen::Matrix4f p =
      ProjectionGl(view.vertical_fov_deg, static_cast<float>(w) / h, view.near_m, view.far_m);
  const double x_ndc = 2.0 * xw / w - 1.0, y_ndc = 2.0 * yw / h - 1.0;
  return Eigen::Vector3f(static_cast<float>(x_ndc / p(0, 0)), static_cast<float>(-y_ndc / p(1, 1)),
                         1.0f);
}

TEST(CpuSplatterTest, EverySplatSizeAndSubpixelPositionCoversGlsPixels) {
  const int w = 320, h = 240;
  RenderViewOptions view;
  view.vertical_fov_deg = 60.0f;
  view.splat_scale = 1.0f;
  view.min_point_px = 0.5f;
  const float px_per_unit = PxPerUnit(h, view);
  // Sizes 0.5 .. 8 px in quarter pixels, each at sixteen sub-pixel offsets; one size per render,
  // the points 12 px apart so that none overlap.
  int compared = 0;
  for (float size_px = 0.5f; size_px <= 8.0f; size_px += 0.25f) {
    PointCloud cloud;
    for (int k = 0; k < 16; ++k) {
      const double xw = 20 + 16 * k + 0.0625 * k + 0.03,
                   yw = 20 + 15 * (k % 4) + 0.25 * (k / 4) + 0.07;
      cloud.positions.push_back(AtWindow(xw, yw, w, h, view));
      cloud.colours_rgb.push_back({200, static_cast<std::uint8_t>(10 * k), 40});
    }
    const float splat_m = size_px / px_per_unit;  // at 1 m
    const cv::Mat gl =
        RenderWith(Rasteriser::kGl, cloud, splat_m, Eigen::Isometry3f::Identity(), view, w, h);
    const cv::Mat cpu =
        RenderWith(Rasteriser::kCpu, cloud, splat_m, Eigen::Isometry3f::Identity(), view, w, h);
    EXPECT_EQ(Differing(gl, cpu), 0) << "splat of " << size_px << " px";
    ++compared;
  }
  EXPECT_EQ(compared, 31);
}

// Overlapping splats of every size at random depths, seen from an arbitrary head, in one view and
// side by side: the depth test (nearest wins, 24-bit) and the eyes' halves as in GL.
TEST(CpuSplatterTest, OverlappingSplatsAtRandomDepthsMatchGl) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f), depth(0.6f, 6.0f);
  std::uniform_int_distribution<int> c(0, 255);
  PointCloud cloud;
  for (int i = 0; i < 20000; ++i) {
    const float z = depth(rng);
    cloud.positions.emplace_back(2.5f * z * u(rng), 0.9f * z * u(rng), z);
    cloud.colours_rgb.push_back({static_cast<std::uint8_t>(c(rng)),
                                 static_cast<std::uint8_t>(c(rng)),
                                 static_cast<std::uint8_t>(c(rng))});
    // Radii give each point its own splat: 2 * radius, here 0.3 to 6.5 px at 360 px height.
    cloud.radii_m.push_back(0.5f * z * (0.002f + 0.05f * (0.5f + 0.5f * u(rng))));
  }
  Eigen::Isometry3f head = Eigen::Isometry3f::Identity();
  head.linear() =
      Eigen::AngleAxisf(0.2f, Eigen::Vector3f(0.3f, 1.0f, 0.1f).normalized()).toRotationMatrix();
  head.translation() = Eigen::Vector3f(0.1f, -0.05f, 0.2f);
  // Wider than the view: points whose centres are outside are dropped by GL however wide.
  for (auto& p : cloud.positions) p.x() *= 2.0f;
  for (const bool stereo : {false, true}) {
    RenderViewOptions view;
    view.stereo = stereo;
    const int w = stereo ? 640 : 480, h = 360;
    const cv::Mat gl = RenderWith(Rasteriser::kGl, cloud, 0.0f, head, view, w, h);
    const cv::Mat cpu = RenderWith(Rasteriser::kCpu, cloud, 0.0f, head, view, w, h);
    const double covered = cv::countNonZero(CoveredMask(gl, view.background));
    EXPECT_GT(covered, 0.3 * w * h) << "stereo " << stereo;
    // The same pixels but for float rounding (2 and 3 of 172 800 and 230 400 differ with Debian
    // bookworm's Mesa 22.3).
    EXPECT_LE(Differing(gl, cpu), 0.0002 * w * h) << "stereo " << stereo;
  }
}

}  // namespace
}  // namespace fr::gl

namespace fr::gl {
namespace {

TEST(RasteriserTest, NamesRoundTripAndSoftwareGlIsRecognised) {
  for (const Rasteriser r : {Rasteriser::kAuto, Rasteriser::kGl, Rasteriser::kCpu}) {
    auto parsed = RasteriserFromString(RasteriserToString(r));
    ASSERT_TRUE(parsed.ok());
    EXPECT_EQ(*parsed, r);
  }
  const auto bad = RasteriserFromString("gpu");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("--rasteriser"), std::string::npos);
  EXPECT_TRUE(IsSoftwareRenderer("llvmpipe (LLVM 15.0.6, 256 bits)"));
  EXPECT_TRUE(IsSoftwareRenderer("softpipe"));
  EXPECT_FALSE(IsSoftwareRenderer("NVIDIA GeForce RTX 3080/PCIe/SSE2"));
  EXPECT_FALSE(IsSoftwareRenderer("AMD Radeon RX 6800 (radeonsi, navi21, LLVM 15.0.6)"));
}

}  // namespace
}  // namespace fr::gl

namespace fr::gl {
namespace {

// A broken payload's points (NaN, infinite, a NaN size) draw nothing and break nothing.
TEST(CpuSplatterTest, NonFinitePointsAreSkipped) {
  const float inf = std::numeric_limits<float>::infinity(), nan = std::nanf("");
  std::vector<SplatVertex> points = {{nan, 0, 1, 255, 0, 0, 255, 0.01f},
                                     {inf, 0, 1, 255, 0, 0, 255, 0.01f},
                                     {0, 0, -inf, 255, 0, 0, 255, 0.01f},
                                     {0, 0, 1, 0, 255, 0, 255, nan},
                                     {0, 0, 1, 0, 0, 255, 255, inf}};
  RenderViewOptions view;
  CpuSplatter splatter(2);
  splatter.Draw(points, points.size(), EyeViews(Eigen::Isometry3f::Identity(), view, 64, 48), 64,
                48, PxPerUnit(48, view), view.min_point_px, view.background);
  int green = 0, blue = 0;
  for (const std::uint32_t p : splatter.rgba()) green += p == 0xFF00FF00u, blue += p == 0xFFFF0000u;
  EXPECT_GT(green, 0);  // the NaN size drew the smallest splat
  EXPECT_GT(blue, 0);   // the infinite one the largest
  EXPECT_LE(green, 4);
}

}  // namespace
}  // namespace fr::gl
