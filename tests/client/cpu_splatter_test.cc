// CpuSplatter against llvmpipe: the same discs through PointRenderer with view.rasteriser gl and
// cpu (the visibility pass alone: the GL path neither blends nor, here, fills), compared pixel by
// pixel (off-screen; both need OSMesa, which every build has).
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

cv::Mat RenderWith(Rasteriser rasteriser, const PointCloud& cloud, float voxel_m,
                   const Eigen::Isometry3f& head, RenderViewOptions view, int w, int h) {
  auto context = CreateOffscreenContext(w, h);
  EXPECT_TRUE(context.ok()) << context.status().ToString();
  auto renderer = PointRenderer::Create(context->get());
  EXPECT_TRUE(renderer.ok()) << renderer.status().ToString();
  view.rasteriser = rasteriser;
  view.splat_blend = false;
  view.gap_fill_px = 0;
  (*renderer)->Upload({{&cloud, voxel_m, {}}}, view, head);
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

TEST(CpuSplatterTest, EveryDiscRadiusAndSubpixelPositionCoversGlsPixels) {
  const int w = 320, h = 240;
  RenderViewOptions view;
  view.vertical_fov_deg = 60.0f;
  view.voxel_splat_scale = 1.0f;
  const float px_per_unit = PxPerUnit(h, view);
  // Diameters 0.5 .. 8 px in quarter pixels (under 1.41 px: the smallest disc), each at sixteen
  // sub-pixel offsets; one size per render, the points 12 px apart so that none overlap.
  int compared = 0, differing = 0, covered = 0;
  for (float size_px = 0.5f; size_px <= 8.0f; size_px += 0.25f) {
    PointCloud cloud;
    for (int k = 0; k < 16; ++k) {
      const double xw = 20 + 16 * k + 0.0625 * k + 0.03,
                   yw = 20 + 15 * (k % 4) + 0.25 * (k / 4) + 0.07;
      cloud.positions.push_back(AtWindow(xw, yw, w, h, view));
      cloud.colours_rgb.push_back({200, static_cast<std::uint8_t>(10 * k), 40});
    }
    const float radius_m = 0.5f * size_px / px_per_unit;  // at 1 m
    const cv::Mat gl =
        RenderWith(Rasteriser::kGl, cloud, radius_m, Eigen::Isometry3f::Identity(), view, w, h);
    const cv::Mat cpu =
        RenderWith(Rasteriser::kCpu, cloud, radius_m, Eigen::Isometry3f::Identity(), view, w, h);
    const int d = Differing(gl, cpu), c = cv::countNonZero(CoveredMask(cpu, view.background));
    // A pixel centre at the rim's distance may fall either way (llvmpipe snaps to 1/256 px).
    EXPECT_LE(d, 2) << "disc of " << size_px << " px";
    EXPECT_GE(c, 16) << "every disc covers at least the pixel that holds its centre";
    differing += d, covered += c;
    ++compared;
  }
  EXPECT_EQ(compared, 31);
  EXPECT_LE(differing, 0.002 * covered);
}

// Overlapping discs of every size at random depths, seen from an arbitrary head, in one view and
// side by side: the depth test (nearest wins) and the eyes' halves as in GL.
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
    // Radii give each point its own disc: here 0.3 to 6.5 px across at 360 px height.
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
    // The same pixels but for rim pixels and float rounding of the depth (GL's is 24-bit).
    EXPECT_LE(Differing(gl, cpu), 0.002 * w * h) << "stereo " << stereo;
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

// A broken payload's points (NaN, infinite, a NaN radius) draw nothing and break nothing.
TEST(CpuSplatterTest, NonFinitePointsAreSkipped) {
  const float inf = std::numeric_limits<float>::infinity(), nan = std::nanf("");
  std::vector<SplatVertex> points = {{nan, 0, 1, 255, 0, 0, 255, 0.01f},
                                     {inf, 0, 1, 255, 0, 0, 255, 0.01f},
                                     {0, 0, -inf, 255, 0, 0, 255, 0.01f},
                                     {0, 0, 1, 0, 255, 0, 255, nan},
                                     {0, 0, 1, 0, 0, 255, 255, inf}};
  RenderViewOptions view;
  CpuSplatter splatter(2);
  SplatStyle nearest;  // each pixel the colour of one disc
  nearest.blend = false;
  splatter.Draw(points, points.size(), EyeViews(Eigen::Isometry3f::Identity(), view, 64, 48), 64,
                48, PxPerUnit(48, view), nearest, view.background);
  int green = 0, blue = 0;
  for (const std::uint32_t p : splatter.rgba()) green += p == 0xFF00FF00u, blue += p == 0xFFFF0000u;
  EXPECT_GT(green, 0);  // the NaN radius drew the smallest disc
  EXPECT_GT(blue, 0);   // the infinite one the largest
  EXPECT_LE(green, 4);
}

}  // namespace
}  // namespace fr::gl

namespace fr::gl {
namespace {

// Renders `cloud` (its points captured by `spacing`) from `head` with the default style on the
// CPU rasteriser; returns the image and the depth along the eye's axis.
void RenderFootprints(const PointCloud& cloud, const CaptureSpacing& spacing,
                      const Eigen::Isometry3f& head, const RenderViewOptions& view, int w, int h,
                      cv::Mat* rgb, cv::Mat* depth) {
  auto context = CreateOffscreenContext(w, h);
  ASSERT_TRUE(context.ok()) << context.status().ToString();
  auto renderer = PointRenderer::Create(context->get());
  ASSERT_TRUE(renderer.ok()) << renderer.status().ToString();
  RenderViewOptions v = view;
  v.rasteriser = Rasteriser::kCpu;
  (*renderer)->Upload({{&cloud, 0.0f, spacing}}, v, head);
  (*renderer)->Draw(head, v);
  (*context)->ReadRgb(rgb);
  (*renderer)->ReadEyeDepth(v, depth);
}

TEST(FootprintTest, ARawSamplesDiscDoublesWhenTheViewerHalvesItsDistance) {
  // One sample 2 m ahead of a coarse camera (52.5 px focal length: 3.8 cm between samples).
  PointCloud cloud;
  cloud.positions.push_back({0.0f, 0.0f, 2.0f});
  cloud.colours_rgb.push_back({250, 250, 250});
  const CaptureSpacing spacing = CaptureSpacing::Of(Eigen::Isometry3f::Identity(), 52.5f);
  RenderViewOptions view;
  view.splat_blend = false;
  view.gap_fill_px = 0;
  const int w = 1000, h = 1000;
  double area[2];
  for (int i = 0; i < 2; ++i) {
    Eigen::Isometry3f head = Eigen::Isometry3f::Identity();
    head.translation().z() = i == 0 ? 0.0f : 1.0f;  // 2 m, then 1 m from the sample
    cv::Mat rgb, depth;
    RenderFootprints(cloud, spacing, head, view, w, h, &rgb, &depth);
    area[i] = cv::countNonZero(depth);
    // The disc: radius = spacing · px per metre at 1 m / distance, in pixels.
    const double r = (2.0 / 52.5) * PxPerUnit(h, view) / (i == 0 ? 2.0 : 1.0);
    EXPECT_NEAR(area[i], kPi * r * r, 0.08 * kPi * r * r) << "distance " << 2 - i;
  }
  EXPECT_NEAR(std::sqrt(area[1] / area[0]), 2.0, 0.05);
}

// A plane a 640 x 480 camera (525 px) sees at 70° incidence, sampled on the camera's pixel grid,
// seen from the camera and from the benchmark's off-axis pose (turned 30° about the plane's
// centre toward its normal: 40° incidence, where the samples lie 2.2 times farther apart on
// screen than from the camera): every pixel whose ray meets the plane where the camera sampled
// it (4 px inside its image) shows the plane, not the background nor what lies behind.
TEST(FootprintTest, DiscsOfAPlaneCapturedAt70DegreesLeaveNoCrackFromTheCameraOrOffAxis) {
  const float tilt = static_cast<float>(DegToRad(70.0));
  const Eigen::Vector3f centre(0.0f, 0.0f, 2.0f);
  const Eigen::Vector3f normal(std::sin(tilt), 0.0f, -std::cos(tilt));  // facing the camera
  const CameraIntrinsics k;
  PointCloud cloud;
  for (int v = 0; v < k.height; ++v)
    for (int u = 0; u < k.width; ++u) {
      const Eigen::Vector3f ray((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0f);
      const float t = normal.dot(centre) / normal.dot(ray);
      if (!(t > 0.5f && t < 6.0f)) continue;
      const Eigen::Vector3f p = t * ray;
      cloud.positions.push_back(p);
      const bool check = (static_cast<int>(std::floor(p.y() * 20)) +
                          static_cast<int>(std::floor((p - centre).norm() * 20))) &
                         1;
      cloud.colours_rgb.push_back(check ? Rgb8{220, 200, 60} : Rgb8{60, 80, 200});
    }
  ASSERT_GT(cloud.size(), 100'000u);
  const CaptureSpacing spacing = CaptureSpacing::Of(Eigen::Isometry3f::Identity(), 525.0f);
  // Where the camera sampled the plane, 4 px inside its image.
  auto sampled = [&](const Eigen::Vector3f& p) {
    if (p.z() <= 0.0f) return false;
    const float u = k.fx * p.x() / p.z() + k.cx, v = k.fy * p.y() / p.z() + k.cy;
    const float t = p.norm() / Eigen::Vector3f(p / p.z()).norm();  // p's depth along its ray
    return u > 4 && v > 4 && u < k.width - 5 && v < k.height - 5 && t > 0.6f && t < 5.5f;
  };
  RenderViewOptions view;
  const int w = 720, h = 800;
  Eigen::Isometry3f turned = Eigen::Isometry3f::Identity();
  const Eigen::Matrix3f turn =
      Eigen::AngleAxisf(static_cast<float>(DegToRad(-30.0)), Eigen::Vector3f::UnitY())
          .toRotationMatrix();
  turned.linear() = turn;
  turned.translation() = centre + turn * (-centre);
  // The fixed-size splats of before (each the pixel that holds it, no fill) crack off axis: the
  // test can tell.
  RenderViewOptions fixed = view;
  fixed.splat_scale = 0.0f;
  fixed.gap_fill_px = 0;
  struct Case {
    Eigen::Isometry3f head;
    RenderViewOptions view;
    bool crack_free;
  };
  for (const Case& c : {Case{Eigen::Isometry3f::Identity(), view, true}, Case{turned, view, true},
                        Case{turned, fixed, false}}) {
    const Eigen::Isometry3f& head = c.head;
    cv::Mat rgb, depth;
    RenderFootprints(cloud, spacing, head, c.view, w, h, &rgb, &depth);
    const CameraIntrinsics eye = EyeViews(head, view, w, h)[0].Pinhole();
    int plane_px = 0, cracks = 0;
    for (int v = 0; v < h; ++v)
      for (int u = 0; u < w; ++u) {
        const Eigen::Vector3f ray_eye((u - eye.cx) / eye.fx, (v - eye.cy) / eye.fy, 1.0f);
        const Eigen::Vector3f o = head.translation(), d = head.linear() * ray_eye;
        const float t = normal.dot(centre - o) / normal.dot(d);  // depth along the eye's axis
        if (!(t > 0.0f) || !sampled(o + t * d)) continue;
        ++plane_px;
        const float z = depth.at<float>(v, u);
        cracks += !(z > 0.0f) || z > t * 1.03f + 0.01f;
      }
    const char* from = head.translation().norm() > 0 ? "off axis" : "the camera";
    ASSERT_GT(plane_px, 20'000) << from;
    if (c.crack_free) {
      EXPECT_LE(cracks, 0.0005 * plane_px) << from << ": " << cracks << " of " << plane_px;
    } else {
      EXPECT_GT(cracks, 0.05 * plane_px) << from << ", fixed-size splats";
    }
  }
}

}  // namespace
}  // namespace fr::gl
