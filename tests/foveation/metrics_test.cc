#include "foveation/metrics.h"

#include <cmath>

#include <gtest/gtest.h>

namespace fr::foveation {
namespace {

// A square grid on z = 0 with `n` x `n` points and spacing `s`.
PointCloud Grid(int n, float s, const Eigen::Vector3f& offset = Eigen::Vector3f::Zero()) {
  PointCloud c;
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      c.positions.push_back(Eigen::Vector3f(i * s, j * s, 0.0f) + offset);
      c.colours_rgb.push_back(
          {static_cast<std::uint8_t>(i * 3), static_cast<std::uint8_t>(j * 3), 9});
    }
  }
  return c;
}

TEST(MetricsTest, IdenticalCloudsGiveTheDefinedMaximum) {
  const PointCloud g = Grid(30, 0.01f);
  EXPECT_DOUBLE_EQ(PointToPointPsnrDb(g, g), kMaxPsnrDb);
  EXPECT_DOUBLE_EQ(VolumetricDensityPsnrDb(g, g, 0.015), kMaxPsnrDb);
  const MpegPsnr m = ComputeMpegPsnr(g, g);
  EXPECT_DOUBLE_EQ(m.d1_db, kMaxPsnrDb);
  EXPECT_DOUBLE_EQ(m.d2_db, kMaxPsnrDb);
  EXPECT_DOUBLE_EQ(m.luma_db, kMaxPsnrDb);
}

TEST(MetricsTest, KnownOffsetGivesKnownPsnr) {
  const float s = 0.01f, delta = 0.002f;
  const PointCloud ref = Grid(20, s);
  const PointCloud shifted = Grid(20, s, Eigen::Vector3f(0, 0, delta));  // along the normal
  // Point-to-point (Eq. 3.29): peak = bbox diagonal of the reference.
  const double diag = std::sqrt(2.0) * 19 * s;
  EXPECT_NEAR(PointToPointPsnrDb(ref, shifted), 10 * std::log10(diag * diag / (delta * delta)),
              1e-3);
  // MPEG D1 = D2 = delta² along the normal; peak = NN distance within the reference = s.
  const MpegPsnr m = ComputeMpegPsnr(ref, shifted);
  EXPECT_NEAR(m.peak_m, s, 1e-6);
  EXPECT_NEAR(m.d1_mse, delta * delta, 1e-9);
  EXPECT_NEAR(m.d2_mse, m.d1_mse, 1e-9);
  EXPECT_NEAR(m.d1_db, 10 * std::log10(3.0 * s * s / (delta * delta)), 1e-3);
  MpegPsnrOptions fixed_peak;
  fixed_peak.peak_m = 1.0;
  EXPECT_NEAR(ComputeMpegPsnr(ref, shifted, fixed_peak).d1_db,
              10 * std::log10(3.0 / (delta * delta)), 1e-3);
}

TEST(MetricsTest, PlaneShiftedWithinItselfHasNoPointToPlaneError) {
  const float s = 0.01f;
  const PointCloud ref = Grid(20, s);
  const PointCloud slid = Grid(20, s, Eigen::Vector3f(0.3f * s, 0.2f * s, 0.0f));
  const MpegPsnr m = ComputeMpegPsnr(ref, slid);
  EXPECT_GT(m.d1_mse, 1e-6);
  EXPECT_LT(m.d2_mse, 1e-12);
  EXPECT_GT(m.d2_db, m.d1_db + 50.0);
}

TEST(MetricsTest, VolumetricDensityCountsNeighbours) {
  const float s = 0.01f;
  const PointCloud g = Grid(11, s);
  const double r = 0.0105;  // the point itself and its 4 axis neighbours
  const auto vd = VolumetricDensity(g, r);
  const double volume = 4.0 / 3.0 * M_PI * r * r * r;
  EXPECT_NEAR(vd[5 * 11 + 5], 5.0 / volume, 1e-6);  // interior
  EXPECT_NEAR(vd[0], 3.0 / volume, 1e-6);           // corner
  // Halving the density (every other column) halves VD-PSNR's agreement: finite, below max.
  PointCloud half;
  for (std::size_t i = 0; i < g.size(); i += 2) {
    half.positions.push_back(g.positions[i]);
    half.colours_rgb.push_back(g.colours_rgb[i]);
  }
  const double vd_psnr = VolumetricDensityPsnrDb(g, half, r);
  EXPECT_GT(vd_psnr, 0.0);
  EXPECT_LT(vd_psnr, 30.0);
  EXPECT_GT(MeanVolumetricDensity(g, r), MeanVolumetricDensity(half, r));
}

TEST(MetricsTest, LumaPsnrOfAKnownColourShift) {
  PointCloud a = Grid(10, 0.01f), b = a;
  for (auto& c : b.colours_rgb) c = {static_cast<std::uint8_t>(c[0] + 10), c[1], c[2]};
  const MpegPsnr m = ComputeMpegPsnr(a, b);
  const double dy = 0.2126 * 10;
  EXPECT_NEAR(m.luma_mse, dy * dy, 1e-9);
  EXPECT_NEAR(m.luma_db, 10 * std::log10(255.0 * 255.0 / (dy * dy)), 1e-6);
}

TEST(MetricsTest, FovealAndWeightedVariants) {
  // Reference: a wall at 1 m; test: the same wall with errors only outside the fovea.
  PointCloud ref, test;
  for (int j = -100; j <= 100; ++j) {
    for (int i = -100; i <= 100; ++i) {
      const Eigen::Vector3f p(i * 0.005f, j * 0.005f, 1.0f);
      ref.positions.push_back(p);
      ref.colours_rgb.push_back({100, 100, 100});
      const bool fovea = std::atan(p.head<2>().norm()) * 180 / M_PI <= 5.0;
      test.positions.push_back(fovea ? p : Eigen::Vector3f(p + Eigen::Vector3f(0, 0, 0.002f)));
      test.colours_rgb.push_back({100, 100, 100});
    }
  }
  Gaze g;
  QualityOptions o;
  o.density_radius_m = 0.006;
  const QualityReport r = CompareClouds(ref, test, g, o);
  ASSERT_TRUE(r.foveal_mpeg.has_value());
  EXPECT_GT(r.foveal_mpeg->d1_db, r.mpeg.d1_db + 20.0);  // the loss is invisible where one looks
  EXPECT_GT(r.weighted_d1_db, r.mpeg.d1_db);             // and weighs less by acuity
  EXPECT_LT(r.mpeg.d1_db, kMaxPsnrDb);
  EXPECT_EQ(PointsInCone(ref, g, 5.0).size() > 0, true);
}

}  // namespace
}  // namespace fr::foveation
