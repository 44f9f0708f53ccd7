#include "core/ply_io.h"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "tests/support/test_support.h"

namespace fr {
namespace {

TEST(PlyIoTest, RoundTripWithNormalsAndRadii) {
  PointCloud c;
  for (int i = 0; i < 100; ++i) {
    c.positions.emplace_back(i * 0.1f, -i * 0.2f, 1.0f + i);
    c.colours_rgb.push_back({static_cast<std::uint8_t>(i), 7, 200});
    c.normals.emplace_back(0.0f, 0.0f, 1.0f);
    c.radii_m.push_back(0.01f * i);
  }
  const std::string path = testing::MakeScratchDir("ply") + "/c.ply";
  ASSERT_TRUE(WritePly(path, c).ok());
  const auto r = ReadPly(path);
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_EQ(r->size(), c.size());
  EXPECT_EQ(r->positions, c.positions);
  EXPECT_EQ(r->colours_rgb, c.colours_rgb);
  EXPECT_EQ(r->normals, c.normals);
  EXPECT_EQ(r->radii_m, c.radii_m);
}

TEST(PlyIoTest, TruncatedFileIsAnError) {
  PointCloud c;
  c.positions.assign(10, Eigen::Vector3f(1, 2, 3));
  c.colours_rgb.assign(10, Rgb8{1, 2, 3});
  const std::string path = testing::MakeScratchDir("ply") + "/t.ply";
  ASSERT_TRUE(WritePly(path, c).ok());
  std::filesystem::resize_file(path, std::filesystem::file_size(path) - 20);
  const auto r = ReadPly(path);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("truncated"), std::string::npos);
}

}  // namespace
}  // namespace fr
