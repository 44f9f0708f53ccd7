#include "foveation/foveated_sampler.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <random>
#include <tuple>

#include <gtest/gtest.h>

#include "foveation/gaze_cone_partitioner.h"
#include "foveation/internal/voxel_accumulator.h"
#include "remote_server/sources/back_projection.h"
#include "remote_server/sources/source_factory.h"
#include "tests/support/test_support.h"

namespace fr::foveation {
namespace {

// A wall of points on z = dist, spacing `step`, covering |x|,|y| <= half.
PointCloud Wall(float dist, float half, float step) {
  PointCloud c;
  for (float y = -half; y <= half; y += step) {
    for (float x = -half; x <= half; x += step) {
      c.positions.emplace_back(x, y, dist);
      c.colours_rgb.push_back({static_cast<std::uint8_t>(100 + 50 * std::sin(x * 40)),
                               static_cast<std::uint8_t>(100 + 50 * std::cos(y * 30)), 77});
    }
  }
  return c;
}

TEST(VoxelAccumulatorTest, CentroidsAndMeanColoursOnHandBuiltVoxels) {
  PointCloud c;
  // Voxel (0,0,0) of size 1: three points; voxel (1,0,0): one point.
  c.positions = {{0.1f, 0.2f, 0.3f}, {0.5f, 0.4f, 0.9f}, {0.9f, 0.0f, 0.0f}, {1.5f, 0.5f, 0.5f}};
  c.colours_rgb = {{10, 20, 30}, {20, 40, 60}, {31, 0, 1}, {200, 100, 50}};
  c.normals = {{0, 0, 1}, {0, 1, 0}, {0, 0, 1}, {1, 0, 0}};
  internal::VoxelAccumulator acc;
  acc.Reset(1.0, Eigen::Vector3f::Zero(), 4, true, false);
  for (std::uint32_t i = 0; i < 4; ++i) acc.Add(c, i);
  PointCloud out;
  acc.Emit(&out);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_NEAR((out.positions[0] - Eigen::Vector3f(0.5f, 0.2f, 0.4f)).norm(), 0.0f, 1e-6f);
  EXPECT_EQ(out.colours_rgb[0], (Rgb8{20, 20, 30}));  // (10+20+31)/3 = 20.3, 60/3, 91/3 = 30.3
  EXPECT_NEAR((out.normals[0] - Eigen::Vector3f(0, 1, 2).normalized()).norm(), 0.0f, 1e-6f);
  EXPECT_EQ(out.positions[1], c.positions[3]);
  EXPECT_EQ(out.colours_rgb[1], c.colours_rgb[3]);
}

// Brute-force oracle: std::map voxel grid over the same origin.
TEST(VoxelAccumulatorTest, MatchesMapOracleAndParallelMerge) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  PointCloud c;
  for (int i = 0; i < 20000; ++i) {
    c.positions.emplace_back(u(rng), u(rng), u(rng));
    c.colours_rgb.push_back({static_cast<std::uint8_t>(i % 256), 0, 0});
  }
  const double v = 0.07;
  const float inv = static_cast<float>(1.0 / v);
  auto key_of = [inv](const Eigen::Vector3f& p) {
    return std::make_tuple(static_cast<int>(std::floor(p.x() * inv)),
                           static_cast<int>(std::floor(p.y() * inv)),
                           static_cast<int>(std::floor(p.z() * inv)));
  };
  std::map<std::tuple<int, int, int>, std::pair<Eigen::Vector3d, int>> oracle;
  for (const auto& p : c.positions) {
    auto it = oracle.try_emplace(key_of(p), Eigen::Vector3d::Zero(), 0).first;
    it->second.first += p.cast<double>();
    ++it->second.second;
  }
  internal::VoxelAccumulator a, b;
  a.Reset(v, Eigen::Vector3f::Zero(), c.size(), false, false);
  b.Reset(v, Eigen::Vector3f::Zero(), c.size(), false, false);
  for (std::uint32_t i = 0; i < c.size(); ++i) (i < 9000 ? a : b).Add(c, i);
  a.Merge(b);
  PointCloud out;
  a.Emit(&out);
  ASSERT_EQ(out.size(), oracle.size());
  std::map<std::tuple<int, int, int>, Eigen::Vector3d> centroids;
  for (const auto& [k, e] : oracle) centroids[k] = e.first / e.second;
  for (const auto& p : out.positions) {
    // A centroid lies inside its own voxel.
    const auto key = key_of(p);
    ASSERT_TRUE(centroids.count(key));
    EXPECT_LT((centroids[key] - p.cast<double>()).norm(), 1e-5);
  }
}

Gaze LookAlongZ() {
  Gaze g;
  g.origin_m = Eigen::Vector3f::Zero();
  g.direction = Eigen::Vector3f::UnitZ();
  return g;
}

TEST(FoveatedSamplerTest, FoveaIsUntouchedAndVoxelSizesFollowMar) {
  const PointCloud wall = Wall(2.0f, 1.5f, 0.004f);
  FoveatedSampler sampler(FoveationOptions{});
  FoveatedFrame out;
  const Condition f3 = *ParseCondition("F3");
  sampler.Run(wall, LookAlongZ(), f3, &out);
  ASSERT_EQ(out.regions.size(), 6u);
  // The fovea: the same points, in the same order, with the same colours.
  PointCloud expected_fovea;
  for (std::size_t i = 0; i < wall.size(); ++i) {
    if (EccentricityDeg(LookAlongZ(), wall.positions[i]) <= 5.0) {
      expected_fovea.positions.push_back(wall.positions[i]);
      expected_fovea.colours_rgb.push_back(wall.colours_rgb[i]);
    }
  }
  EXPECT_EQ(out.regions[0].voxel_size_m, 0.0);
  EXPECT_EQ(out.regions[0].points_in, expected_fovea.size());
  EXPECT_EQ(out.regions[0].cloud.positions, expected_fovea.positions);
  EXPECT_EQ(out.regions[0].cloud.colours_rgb, expected_fovea.colours_rgb);
  // d0: the fovea's centroid lies on the axis, 2 m away.
  EXPECT_NEAR(out.d0_m, 2.0, 1e-3);
  EXPECT_FALSE(out.d0_is_fallback);
  // Voxel ratios equal MAR ratios along the chain of inner edges (rest = far periphery, 60°).
  const AcuityModel a;
  const double inner[] = {0, 5, 8, 18, 30, 60};
  for (int n = 2; n < 6; ++n) {
    EXPECT_NEAR(out.regions[n].voxel_size_m / out.regions[n - 1].voxel_size_m,
                a.MarDeg(inner[n]) / a.MarDeg(inner[n - 1]), 1e-9);
  }
  EXPECT_NEAR(out.regions[1].voxel_size_m, out.v0_m * a.MarDeg(5) / a.MarDeg(0), 1e-12);
  for (int n = 1; n < 6; ++n) EXPECT_LE(out.regions[n].cloud.size(), out.regions[n].points_in);
  EXPECT_LT(out.regions[3].cloud.size(), out.regions[3].points_in);
}

TEST(FoveatedSamplerTest, TheGazeUncertaintyWidensTheFoveaAndParafovea) {
  // Two points at 6° and one at 9.5° from the gaze: parafovea and perifovea when the gaze is
  // certain; with 2° of uncertainty the fovea reaches 7° and the parafovea 10°.
  PointCloud c;
  for (double e : {6.0, 6.0, 9.5}) {
    const double r = e * M_PI / 180;
    c.positions.emplace_back(static_cast<float>(2 * std::sin(r)), 0.0f,
                             static_cast<float>(2 * std::cos(r)));
    c.colours_rgb.push_back({1, 2, 3});
  }
  FoveatedSampler sampler(FoveationOptions{});
  const Condition f2 = *ParseCondition("F2");
  Gaze gaze = LookAlongZ();
  FoveatedFrame certain, widened;
  sampler.Run(c, gaze, f2, &certain);
  gaze.uncertainty_deg = 2.0;
  sampler.Run(c, gaze, f2, &widened);
  EXPECT_EQ(certain.regions[0].points_in, 0u);
  EXPECT_EQ(certain.regions[1].points_in, 2u);
  EXPECT_EQ(certain.regions[2].points_in, 1u);
  EXPECT_EQ(widened.regions[0].points_in, 2u);  // the points at 6° are foveal
  EXPECT_EQ(widened.regions[0].cloud.size(), 2u);
  EXPECT_EQ(widened.regions[1].points_in, 1u);  // 9.5° is parafoveal
  // The regions keep their acuity chain: only where they begin moves (d0 differs: the certain
  // fovea is empty and falls back).
  EXPECT_NEAR(widened.regions[2].voxel_size_m / widened.regions[1].voxel_size_m,
              certain.regions[2].voxel_size_m / certain.regions[1].voxel_size_m, 1e-9);
}

TEST(FoveatedSamplerTest, WidenedBoundsStayIncreasingAndInsideTheCone) {
  EXPECT_EQ(WidenedBoundsDeg({5, 8, 18, 30}, 0.0), (std::vector<double>{5, 8, 18, 30}));
  EXPECT_EQ(WidenedBoundsDeg({5, 8, 18, 30}, 2.0), (std::vector<double>{7, 10, 18, 30}));
  EXPECT_EQ(WidenedBoundsDeg({5, 8, 18, 30}, std::nan("")), (std::vector<double>{5, 8, 18, 30}));
  const auto big = WidenedBoundsDeg({5, 8, 18, 30}, 25.0);  // 30, 33 -> the later bounds move too
  EXPECT_EQ(big, (std::vector<double>{30, 33, 33.5, 34}));
  const auto edge = WidenedBoundsDeg({5, 8, 60, 88}, 85.0);
  for (std::size_t i = 0; i < edge.size(); ++i) {
    EXPECT_LE(edge[i], 89.0);
    if (i > 0) {
      EXPECT_GT(edge[i], edge[i - 1]);
    }
  }
}

TEST(FoveatedSamplerTest, EmptyFoveaFallsBackToTheNearestRayPoint) {
  PointCloud c = Wall(3.0f, 1.0f, 0.01f);
  // Remove everything within 10° so the fovea is empty.
  PointCloud ring;
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (EccentricityDeg(LookAlongZ(), c.positions[i]) > 10.0) {
      ring.positions.push_back(c.positions[i]);
      ring.colours_rgb.push_back(c.colours_rgb[i]);
    }
  }
  FoveatedSampler sampler(FoveationOptions{});
  FoveatedFrame out;
  sampler.Run(ring, LookAlongZ(), *ParseCondition("F2"), &out);
  EXPECT_TRUE(out.d0_is_fallback);
  EXPECT_EQ(out.regions[0].points_in, 0u);
  EXPECT_NEAR(out.d0_m, 3.0 / std::cos(10.0 * M_PI / 180.0), 0.02);
  sampler.Run(PointCloud{}, LookAlongZ(), *ParseCondition("F2"), &out);
  EXPECT_DOUBLE_EQ(out.d0_m, 1.0);
  EXPECT_EQ(out.points_out(), 0u);
}

// The object layer's d0 (Algorithm 2) over several clouds in place is the d0 of their
// concatenation: with points in the fovea cone (a near box in front of a wall, split unevenly
// across the clouds, one of them empty) and without (the fallback's nearest-in-angle point).
TEST(FoveatedSamplerTest, FoveaDistanceOverSeveralCloudsIsThatOfTheirUnion) {
  const PointCloud wall = Wall(3.0f, 1.5f, 0.01f), box = Wall(1.2f, 0.08f, 0.004f);
  std::vector<PointCloud> parts(4);
  PointCloud whole;
  const auto append = [](const PointCloud& from, std::size_t i, PointCloud* to) {
    to->positions.push_back(from.positions[i]);
    to->colours_rgb.push_back(from.colours_rgb[i]);
  };
  for (std::size_t i = 0; i < wall.size(); ++i) {
    append(wall, i, &parts[i % 3 == 0 ? 0 : 1]);
    append(wall, i, &whole);
  }
  for (std::size_t i = 0; i < box.size(); ++i) {
    append(box, i, &parts[i < box.size() / 3 ? 1 : 3]);  // parts[2] stays empty
    append(box, i, &whole);
  }
  ParallelExecutor pool(2);
  FoveatedSampler sampler(FoveationOptions{}, &pool);
  const std::vector<const PointCloud*> in_place = {&parts[0], &parts[1], &parts[2], &parts[3]};
  const double d0 = sampler.FoveaDistanceM(whole, LookAlongZ());
  EXPECT_GT(d0, 1.2) << "the box and the wall behind it share the cone";
  EXPECT_LT(d0, 3.0);
  EXPECT_NEAR(sampler.FoveaDistanceM(in_place, LookAlongZ()), d0, 1e-9 * d0);
  // Looking 40° aside, past every point's 5° cone: the nearest-in-angle point of the union.
  Gaze aside = LookAlongZ();
  aside.direction = Eigen::Vector3f(std::sin(0.7f), 0.0f, std::cos(0.7f));
  const double fallback = sampler.FoveaDistanceM(whole, aside);
  EXPECT_NEAR(fallback, 3.0 / std::cos(std::atan(1.5 / 3.0)), 0.02) << "the wall's edge";
  EXPECT_DOUBLE_EQ(sampler.FoveaDistanceM(in_place, aside), fallback);
  EXPECT_DOUBLE_EQ(sampler.FoveaDistanceM(std::vector<const PointCloud*>{}, aside),
                   FoveationOptions{}.fallback_distance_m);
}

TEST(FoveatedSamplerTest, PerRegionDistanceUsesEachRegionsCentroid) {
  // Fovea at 1 m, the rest of the cloud on a wall at 4 m.
  PointCloud c = Wall(1.0f, 0.05f, 0.002f);
  const PointCloud far = Wall(4.0f, 0.6f, 0.003f);
  for (std::size_t i = 0; i < far.size(); ++i) {
    if (EccentricityDeg(LookAlongZ(), far.positions[i]) > 5.0) {
      c.positions.push_back(far.positions[i]);
      c.colours_rgb.push_back(far.colours_rgb[i]);
    }
  }
  FoveationOptions o;
  o.voxel_distance = VoxelDistance::kPerRegionCentroid;
  FoveatedSampler thesis(FoveationOptions{}), per_region(o);
  FoveatedFrame a, b;
  const Condition f1 = *ParseCondition("F1");
  thesis.Run(c, LookAlongZ(), f1, &a);
  per_region.Run(c, LookAlongZ(), f1, &b);
  EXPECT_NEAR(a.d0_m, 1.0, 1e-3);
  // Parafovea points sit ~4 m away: its voxel grows by the distance ratio.
  EXPECT_NEAR(b.regions[1].voxel_size_m / a.regions[1].voxel_size_m, 4.0, 0.1);
  EXPECT_LT(b.regions[1].cloud.size(), a.regions[1].cloud.size());
}

// Every point as (x, y, z in 0.1 mm, r, g, b), sorted: centroids summed in another order may
// differ in the last bits, never by 0.1 mm.
std::vector<std::array<long, 6>> SortedPoints(const PointCloud& cloud) {
  std::vector<std::array<long, 6>> out(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const auto& p = cloud.positions[i];
    const auto& c = cloud.colours_rgb[i];
    out[i] = {std::lround(p.x() * 1e4f),
              std::lround(p.y() * 1e4f),
              std::lround(p.z() * 1e4f),
              c[0],
              c[1],
              c[2]};
  }
  std::sort(out.begin(), out.end());
  return out;
}

TEST(FoveatedSamplerTest, ParallelEqualsSerial) {
  const PointCloud wall = Wall(2.0f, 2.0f, 0.005f);
  ParallelExecutor pool(2);
  FoveatedSampler serial(FoveationOptions{}), parallel(FoveationOptions{}, &pool);
  for (const char* name : {"F0", "F1", "F2", "F3", "continuous"}) {
    FoveatedFrame a, b;
    serial.Run(wall, LookAlongZ(), *ParseCondition(name), &a);
    parallel.Run(wall, LookAlongZ(), *ParseCondition(name), &b);
    ASSERT_EQ(a.regions.size(), b.regions.size()) << name;
    std::size_t points = 0;
    for (std::size_t r = 0; r < a.regions.size(); ++r) {
      EXPECT_EQ(a.regions[r].voxel_size_m, b.regions[r].voxel_size_m) << name << " region " << r;
      // The same points and colours (the order may differ between workers).
      EXPECT_EQ(SortedPoints(a.regions[r].cloud), SortedPoints(b.regions[r].cloud))
          << name << " region " << r;
      points += a.regions[r].cloud.size();
    }
    EXPECT_GT(points, 1000u) << name;
  }
}

PointCloud RealOrSyntheticFrame(Gaze* gaze, bool* real) {
  std::string uri = "synthetic";
  const std::string dir = testing::DatasetPath("icl_nuim_livingroom1");
  *real = !dir.empty();
  if (*real) uri = "icl:" + dir;
  PointCloud cloud;
  auto source = OpenSource(uri);
  if (!source.ok()) {
    ADD_FAILURE() << source.status();
    return cloud;
  }
  auto frame = (*source)->ReadFrame(0);
  if (!frame.ok() || !frame->T_world_camera) {
    ADD_FAILURE() << uri << ": no frame 0 with a pose";
    return cloud;
  }
  BackProjector(frame->intrinsics).Project(*frame, {}, &cloud);
  gaze->origin_m = frame->T_world_camera->translation().cast<float>();
  gaze->direction = frame->T_world_camera->linear().col(2).cast<float>();
  return cloud;
}

TEST(FoveatedSamplerTest, PointCountsOrderedF0F1F2F3Fref) {
  Gaze gaze;
  bool real;
  const PointCloud cloud = RealOrSyntheticFrame(&gaze, &real);
  if (!real) std::printf("note: ICL-NUIM absent, using the synthetic scene\n");
  FoveatedSampler sampler(FoveationOptions{});
  std::vector<std::size_t> counts;
  for (const auto& c : ThesisConditions()) {
    FoveatedFrame out;
    sampler.Run(cloud, gaze, c, &out);
    EXPECT_EQ(out.points_in(), cloud.size()) << c.name;
    counts.push_back(out.points_out());
  }
  EXPECT_LT(counts[0], counts[1]);  // F0 < F1
  EXPECT_LE(counts[1], counts[2]);  // F1 <= F2
  EXPECT_LE(counts[2], counts[3]);  // F2 <= F3
  EXPECT_LT(counts[3], counts[4]);  // F3 < FREF
  EXPECT_EQ(counts[4], cloud.size());
}

// Density of output points per unit area along a strip sweeping outward from the gaze (a wall
// 1 m away), in 2° eccentricity bins from 8° to 34°. Returns the largest ratio between
// neighbouring bins.
double LargestDensityStep(const Condition& condition) {
  // Uniformly random points (a regular grid would alias against the voxel grids).
  PointCloud strip;
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> ux(0.0f, 0.72f), uy(-0.25f, 0.25f);
  for (int i = 0; i < 300000; ++i) {
    strip.positions.emplace_back(ux(rng), uy(rng), 1.0f);
    strip.colours_rgb.push_back({128, 128, 128});
  }
  FoveatedSampler sampler(FoveationOptions{});
  FoveatedFrame out;
  sampler.Run(strip, LookAlongZ(), condition, &out);
  constexpr int kFirst = 8, kLast = 34, kWidth = 2;
  std::vector<double> count(40, 0.0);
  for (const auto& r : out.regions) {
    for (const auto& p : r.cloud.positions) {
      if (std::abs(p.y()) > 0.23f) continue;  // away from the strip's side edges
      const double e = std::atan(p.x()) * 180.0 / M_PI;
      if (e >= kFirst && e < kLast) count[static_cast<int>(e - kFirst) / kWidth] += 1.0;
    }
  }
  auto density = [&](int bin) {
    const double lo = (kFirst + bin * kWidth) * M_PI / 180, hi = lo + kWidth * M_PI / 180;
    return count[bin] / (std::tan(hi) - std::tan(lo));
  };
  double worst = 1.0;
  for (int bin = 0; bin + 1 < (kLast - kFirst) / kWidth; ++bin) {
    const double da = density(bin), db = density(bin + 1);
    EXPECT_GT(db, 0.0);
    worst = std::max(worst, std::max(da / db, db / da));
  }
  return worst;
}

TEST(FoveatedSamplerTest, ContinuousModeHasNoDensityStepAtBandEdges) {
  const double banded = LargestDensityStep(*ParseCondition("F2"));
  const double continuous = LargestDensityStep(*ParseCondition("continuous"));
  std::printf("largest density step between 2-degree bins: F2 %.2fx, continuous %.2fx\n", banded,
              continuous);
  // F2 jumps ~4.6x in density at 18° ((MAR(18)/MAR(8))²) and ~10x at 30°.
  EXPECT_GT(banded, 3.5);
  // Continuous: 2° further out thins by at most (MAR(10)/MAR(8))² ≈ 1.5, plus sampling noise.
  EXPECT_LT(continuous, 2.0);
}

}  // namespace
}  // namespace fr::foveation
