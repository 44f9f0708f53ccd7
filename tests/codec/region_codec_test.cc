#include "codec/region_codec.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "foveation/metrics.h"

namespace fr::codec {
namespace {

PointCloud RandomCloud(int n, std::uint32_t seed, float extent = 2.0f) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-extent / 2, extent / 2);
  std::uniform_int_distribution<int> c(0, 255);
  PointCloud cloud;
  for (int i = 0; i < n; ++i) {
    cloud.positions.emplace_back(u(rng), u(rng), 1.0f + u(rng));
    cloud.colours_rgb.push_back({static_cast<std::uint8_t>(c(rng)),
                                 static_cast<std::uint8_t>(c(rng)),
                                 static_cast<std::uint8_t>(c(rng))});
  }
  return cloud;
}

TEST(CodecOptionsTest, DefaultOptionsAreValid) {
  EXPECT_TRUE(CodecOptions{}.Validate().ok());
  CodecOptions bad;
  bad.draco_speed = 11;
  EXPECT_FALSE(bad.Validate().ok());
  EXPECT_EQ(*CodecIdFromString("draco"), CodecId::kDraco);
  EXPECT_FALSE(CodecIdFromString("zip").ok());
}

TEST(CodecOptionsTest, FoveatedQuantisationFollowsTheVoxel) {
  CodecOptions o;  // step <= 0.5 * voxel
  const Quantisation fine = ChoosePositionBits(4.0, 0.001, o);
  const Quantisation coarse = ChoosePositionBits(4.0, 0.05, o);
  EXPECT_GT(fine.position_bits, coarse.position_bits);
  EXPECT_LE(fine.step_m, 0.5 * 0.001);
  EXPECT_LE(coarse.step_m, 0.5 * 0.05);
  EXPECT_GT(coarse.step_m, 0.25 * 0.05);  // not finer than needed (one bit less would fail)
  EXPECT_EQ(ChoosePositionBits(4.0, 0.0, o).position_bits, o.position_bits);
  o.foveated_quantisation = false;
  EXPECT_EQ(ChoosePositionBits(4.0, 0.001, o).position_bits, o.position_bits);
}

// Every decoded point lies within half a quantisation step (per axis) of an input point with
// the same colour; the counts match.
void ExpectRoundTrip(CodecId id, const PointCloud& cloud, double voxel_m, bool exact_colours) {
  auto codec = MakeCodec(id);
  ASSERT_TRUE(codec.ok()) << codec.status();
  std::vector<std::uint8_t> bytes;
  Quantisation q;
  ASSERT_TRUE((*codec)->Encode(cloud, voxel_m, &bytes, &q).ok());
  PointCloud out;
  const Status s = (*codec)->Decode(bytes.data(), bytes.size(), DecodeLimits{}, &out);
  ASSERT_TRUE(s.ok()) << s;
  ASSERT_EQ(out.size(), cloud.size()) << CodecIdToString(id);
  if (cloud.empty()) return;
  const foveation::PointKdTree tree(cloud.positions);
  double worst_axis = 0.0;
  for (std::size_t i = 0; i < out.size(); ++i) {
    std::uint32_t j;
    float d2;
    ASSERT_TRUE(tree.Nearest(out.positions[i], &j, &d2));
    worst_axis = std::max(
        worst_axis,
        static_cast<double>((out.positions[i] - cloud.positions[j]).cwiseAbs().maxCoeff()));
    if (exact_colours) {
      EXPECT_EQ(out.colours_rgb[i], cloud.colours_rgb[j]) << "point " << i;
    }
  }
  // Half a step, plus float rounding of Draco's dequantisation (~1e-7 of the 2 m extent).
  if (id == CodecId::kDraco) {
    EXPECT_LE(worst_axis, 0.5 * q.step_m + 1e-6);
  }
  if (id == CodecId::kRaw) {
    EXPECT_EQ(worst_axis, 0.0);
  }
}

TEST(RegionCodecTest, DracoRoundTripWithinHalfAStep) {
  ExpectRoundTrip(CodecId::kDraco, RandomCloud(5000, 1), 0.01, true);
  ExpectRoundTrip(CodecId::kDraco, RandomCloud(5000, 2), 0.0005, true);
  ExpectRoundTrip(CodecId::kDraco, RandomCloud(1, 3), 0.01, true);
  ExpectRoundTrip(CodecId::kDraco, PointCloud{}, 0.01, true);
}

TEST(RegionCodecTest, RawRoundTripIsExactWithNormalsAndRadii) {
  PointCloud c = RandomCloud(1000, 4);
  c.normals.assign(c.size(), Eigen::Vector3f::UnitY());
  c.radii_m.assign(c.size(), 0.004f);
  auto codec = MakeCodec(CodecId::kRaw);
  std::vector<std::uint8_t> bytes;
  ASSERT_TRUE((*codec)->Encode(c, 0.0, &bytes).ok());
  PointCloud out;
  ASSERT_TRUE((*codec)->Decode(bytes.data(), bytes.size(), {}, &out).ok());
  EXPECT_EQ(out.positions, c.positions);
  EXPECT_EQ(out.colours_rgb, c.colours_rgb);
  EXPECT_EQ(out.normals, c.normals);
  EXPECT_EQ(out.radii_m, c.radii_m);
}

// Identical points code to almost nothing: a payload denser than any real cloud is a
// decompression bomb, refused before Draco allocates for it.
TEST(RegionCodecTest, ADracoDecompressionBombIsRefusedBeforeDecoding) {
  auto codec = MakeCodec(CodecId::kDraco);
  ASSERT_TRUE(codec.ok());
  PointCloud bomb;
  bomb.positions.assign(200'000, Eigen::Vector3f(0.5f, 0.5f, 1.0f));
  bomb.colours_rgb.assign(200'000, Rgb8{9, 9, 9});
  std::vector<std::uint8_t> payload;
  ASSERT_TRUE((*codec)->Encode(bomb, 0.01, &payload).ok());
  ASSERT_LT(payload.size(), 200'000u / 64);  // a few bytes for 200 000 points
  PointCloud out;
  DecodeLimits limits;
  limits.declared_points = 200'000;
  const Status s = (*codec)->Decode(payload.data(), payload.size(), limits, &out);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.code(), StatusCode::kResourceExhausted);
  EXPECT_NE(s.message().find("decompression bomb"), std::string::npos) << s;
  EXPECT_TRUE(out.empty());
  // The payload itself is valid: without the bound it decodes.
  limits.max_points_per_byte = 0;
  EXPECT_TRUE((*codec)->Decode(payload.data(), payload.size(), limits, &out).ok());
  EXPECT_EQ(out.size(), 200'000u);
  // Distinct points are far below the bound: under one point a byte.
  PointCloud spread = RandomCloud(50'000, 3);
  ASSERT_TRUE((*codec)->Encode(spread, 0.002, &payload).ok());
  EXPECT_LT(spread.size(), payload.size());
}

TEST(RegionCodecTest, DracoCarriesRadii) {
  PointCloud c = RandomCloud(2000, 5);
  c.radii_m.assign(c.size(), 0.01f);
  auto codec = MakeCodec(CodecId::kDraco);
  std::vector<std::uint8_t> bytes;
  ASSERT_TRUE((*codec)->Encode(c, 0.01, &bytes).ok());
  PointCloud out;
  ASSERT_TRUE((*codec)->Decode(bytes.data(), bytes.size(), {}, &out).ok());
  ASSERT_TRUE(out.has_radii());
  for (float r : out.radii_m) EXPECT_NEAR(r, 0.01f, 1e-4f);
}

TEST(RegionCodecTest, OctreeRoundTrip) {
  auto codec = MakeCodec(CodecId::kPclOctree);
  if (!codec.ok()) GTEST_SKIP() << codec.status();
  const PointCloud c = RandomCloud(3000, 6, 0.5f);
  std::vector<std::uint8_t> bytes;
  ASSERT_TRUE((*codec)->Encode(c, 0.0, &bytes).ok());
  PointCloud out;
  ASSERT_TRUE((*codec)->Decode(bytes.data(), bytes.size(), {}, &out).ok());
  EXPECT_GT(out.size(), c.size() / 2);  // octree coding merges points that share a leaf
}

TEST(RegionCodecTest, CoarserQuantisationMeansFewerBytes) {
  const PointCloud c = RandomCloud(20000, 7);
  auto codec = MakeCodec(CodecId::kDraco);
  std::vector<std::uint8_t> fine, coarse;
  ASSERT_TRUE((*codec)->Encode(c, 0.0005, &fine).ok());
  ASSERT_TRUE((*codec)->Encode(c, 0.05, &coarse).ok());
  EXPECT_LT(coarse.size(), fine.size());
}

// Truncations and random byte flips of valid payloads: an error or a bounded decode, never a
// crash (run under ASan+UBSan in CI).
TEST(RegionCodecTest, CorruptPayloadsAreRejectedNotCrashing) {
  const PointCloud c = RandomCloud(3000, 8);
  std::mt19937 rng(9);
  for (CodecId id : {CodecId::kRaw, CodecId::kDraco, CodecId::kPclOctree}) {
    auto codec = MakeCodec(id);
    if (!codec.ok()) continue;
    std::vector<std::uint8_t> bytes;
    ASSERT_TRUE((*codec)->Encode(c, 0.01, &bytes).ok());
    PointCloud out;
    int rejected = 0;
    for (std::size_t cut : {std::size_t{0}, std::size_t{3}, bytes.size() / 2, bytes.size() - 1}) {
      const Status s = (*codec)->Decode(bytes.data(), cut, {}, &out);
      if (cut == 0 && id == CodecId::kDraco) {
        EXPECT_TRUE(s.ok());  // the empty region
        continue;
      }
      EXPECT_FALSE(s.ok()) << CodecIdToString(id) << " accepted a payload cut to " << cut;
      rejected += !s.ok();
    }
    for (int trial = 0; trial < 200; ++trial) {
      std::vector<std::uint8_t> bad = bytes;
      const int flips = 1 + trial % 8;
      for (int f = 0; f < flips; ++f) {
        bad[std::uniform_int_distribution<std::size_t>(0, bad.size() - 1)(rng)] ^=
            static_cast<std::uint8_t>(1 + rng() % 255);
      }
      DecodeLimits limits;
      limits.max_points = 10000;
      const Status s = (*codec)->Decode(bad.data(), bad.size(), limits, &out);
      if (s.ok()) {
        EXPECT_LE(out.size(), limits.max_points);
      }
    }
    EXPECT_GT(rejected, 0);
  }
  DecodeLimits tiny;
  tiny.max_points = 10;
  auto raw = MakeCodec(CodecId::kRaw);
  std::vector<std::uint8_t> bytes;
  ASSERT_TRUE((*raw)->Encode(c, 0.0, &bytes).ok());
  PointCloud out;
  EXPECT_EQ((*raw)->Decode(bytes.data(), bytes.size(), tiny, &out).code(),
            StatusCode::kResourceExhausted);
}

}  // namespace
}  // namespace fr::codec
