#include "foveation/gaze_cone_partitioner.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace fr::foveation {
namespace {

// A point at `ecc_deg` from the gaze ray (gaze along +z from the origin), `dist` metres away,
// rotated by `phi` around the ray.
Eigen::Vector3f PointAt(double ecc_deg, double dist = 2.0, double phi = 0.3) {
  const double e = ecc_deg * M_PI / 180.0;
  return Eigen::Vector3f(static_cast<float>(dist * std::sin(e) * std::cos(phi)),
                         static_cast<float>(dist * std::sin(e) * std::sin(phi)),
                         static_cast<float>(dist * std::cos(e)));
}

PointCloud CloudOf(const std::vector<Eigen::Vector3f>& pts) {
  PointCloud c;
  c.positions = pts;
  c.colours_rgb.assign(pts.size(), Rgb8{1, 2, 3});
  return c;
}

const std::vector<double> kF3 = {5, 8, 18, 30, 60};

TEST(GazeConePartitionerTest, ExactRegionBoundaries) {
  std::vector<Eigen::Vector3f> pts;
  for (double b : kF3) {
    pts.push_back(PointAt(b - 0.01));
    pts.push_back(PointAt(b + 0.01));
  }
  std::vector<std::uint8_t> labels;
  GazeConePartitioner().Partition(CloudOf(pts), Gaze{}, kF3, {}, &labels);
  for (std::size_t i = 0; i < kF3.size(); ++i) {
    EXPECT_EQ(labels[2 * i], i) << "just inside " << kF3[i] << " deg";
    EXPECT_EQ(labels[2 * i + 1], i + 1) << "just outside " << kF3[i] << " deg";
  }
}

TEST(GazeConePartitionerTest, SixDegreesIsParafovea) {
  std::vector<std::uint8_t> labels;
  GazeConePartitioner().Partition(CloudOf({PointAt(6.0, 0.7, 2.0)}), Gaze{}, kF3, {}, &labels);
  EXPECT_EQ(labels[0], 1);
}

TEST(GazeConePartitionerTest, BehindTheEyeAndBeyondTheLastBound) {
  const PointCloud c = CloudOf({PointAt(120.0), Eigen::Vector3f(0, 0, -1), Eigen::Vector3f::Zero(),
                                PointAt(70.0), PointAt(1.0)});
  std::vector<std::uint8_t> labels;
  std::vector<std::size_t> counts;
  GazeConePartitioner p;
  p.Partition(c, Gaze{}, kF3, {}, &labels, &counts);
  EXPECT_EQ(labels, (std::vector<std::uint8_t>{5, 5, 5, 5, 0}));  // default: the rest region
  EXPECT_EQ(counts, (std::vector<std::size_t>{1, 0, 0, 0, 0, 4}));
  PartitionOptions cull;
  cull.behind_eye = OutsidePolicy::kCull;
  p.Partition(c, Gaze{}, kF3, cull, &labels);
  EXPECT_EQ(labels, (std::vector<std::uint8_t>{kCulled, kCulled, kCulled, 5, 0}));
  cull.cull_beyond_last_bound = true;
  p.Partition(c, Gaze{}, kF3, cull, &labels);
  EXPECT_EQ(labels[3], kCulled);
}

TEST(GazeConePartitionerTest, MatchesAngleOracleOnRandomPointsInParallel) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-3.0f, 3.0f);
  PointCloud c;
  for (int i = 0; i < 50000; ++i) c.positions.emplace_back(u(rng), u(rng), u(rng));
  c.colours_rgb.assign(c.size(), Rgb8{0, 0, 0});
  Gaze g;
  g.origin_m = Eigen::Vector3f(0.1f, -0.2f, 0.3f);
  g.direction = Eigen::Vector3f(0.3f, 0.2f, 1.0f).normalized();
  ParallelExecutor pool(2);
  std::vector<std::uint8_t> serial, parallel;
  GazeConePartitioner().Partition(c, g, kF3, {}, &serial);
  GazeConePartitioner(&pool).Partition(c, g, kF3, {}, &parallel);
  EXPECT_EQ(serial, parallel);
  int checked = 0;
  for (std::size_t i = 0; i < c.size(); ++i) {
    const double e = EccentricityDeg(g, c.positions[i]);
    bool near_bound = false;
    for (double b : kF3) near_bound |= std::abs(e - b) < 1e-3;
    if (near_bound) continue;
    int expected = 5;
    for (int r = 0; r < 5; ++r) {
      if (e <= kF3[r]) {
        expected = r;
        break;
      }
    }
    ASSERT_EQ(serial[i], expected) << "point " << i << " at " << e << " deg";
    ++checked;
  }
  EXPECT_GT(checked, 49000);
}

}  // namespace
}  // namespace fr::foveation
