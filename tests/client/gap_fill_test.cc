// GapFiller closes gaps of a few pixels between nearer surfaces and nothing else: not a wide gap
// (a real silhouette's background), not the background beside an edge, and it fills a crack
// through which a farther surface shows.
#include "user_client/render/gap_fill.h"

#include <cmath>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

namespace fr::gl {
namespace {

constexpr float kNone = std::numeric_limits<float>::infinity();
constexpr std::uint32_t kBackground = 0xFF100808u, kGrey = 0xFF808080u, kFar = 0xFF0000FFu;

struct Image {
  int w, h;
  std::vector<std::uint32_t> rgba;
  std::vector<float> depth;
  Image(int width, int height)
      : w(width), h(height), rgba(width * height, kBackground), depth(width * height, kNone) {}
  void Set(int x, int y, std::uint32_t c, float z) { rgba[y * w + x] = c, depth[y * w + x] = z; }
  bool Drawn(int x, int y) const { return std::isfinite(depth[y * w + x]); }
  std::size_t Fill(int max_gap_px = 3, GapFiller* filler = nullptr) {
    GapFiller local;
    GapFillOptions o;
    o.max_gap_px = max_gap_px;
    return (filler ? *filler : local).Fill(o, w, h, {{0, 0, w, h}}, rgba.data(), depth.data());
  }
};

// A grey wall at 2 m with a vertical gap of `gap` columns from column 20.
Image WallWithGap(int gap) {
  Image im(64, 32);
  for (int y = 0; y < im.h; ++y)
    for (int x = 0; x < im.w; ++x)
      if (x < 20 || x >= 20 + gap) im.Set(x, y, kGrey, 2.0f);
  return im;
}

TEST(GapFillTest, AGapOfTwoPixelsIsFilledFromItsSides) {
  Image im = WallWithGap(2);
  EXPECT_EQ(im.Fill(), 2u * 32u);
  for (int y = 0; y < im.h; ++y) {
    for (int x = 20; x < 22; ++x) {
      ASSERT_TRUE(im.Drawn(x, y)) << x << ", " << y;
      EXPECT_EQ(im.rgba[y * im.w + x], kGrey);
      EXPECT_NEAR(im.depth[y * im.w + x], 2.0f, 1e-5f);
    }
  }
}

TEST(GapFillTest, AGapOfTenPixelsIsASilhouetteAndStaysOpen) {
  Image im = WallWithGap(10);
  EXPECT_EQ(im.Fill(), 0u);
  for (int y = 0; y < im.h; ++y)
    for (int x = 20; x < 30; ++x) EXPECT_FALSE(im.Drawn(x, y)) << x << ", " << y;
}

TEST(GapFillTest, TheBackgroundBesideAnEdgeIsNotFilled) {
  Image im(64, 32);
  for (int y = 8; y < 24; ++y)
    for (int x = 8; x < 40; ++x) im.Set(x, y, kGrey, 1.5f);
  const std::vector<float> before = im.depth;
  EXPECT_EQ(im.Fill(), 0u);
  EXPECT_EQ(im.depth, before);
}

TEST(GapFillTest, ACrackShowingAFartherSurfaceIsFilledFromTheNearerOne) {
  Image im = WallWithGap(2);
  for (int y = 0; y < im.h; ++y) {
    im.Set(20, y, kFar, 4.0f), im.Set(21, y, kFar, 4.0f);  // the floor 2 m behind the crack
  }
  EXPECT_EQ(im.Fill(), 2u * 32u);
  for (int y = 0; y < im.h; ++y) {
    EXPECT_EQ(im.rgba[y * im.w + 20], kGrey);
    EXPECT_NEAR(im.depth[y * im.w + 21], 2.0f, 1e-5f);
  }
}

TEST(GapFillTest, ASurfaceSlightlyBehindItsNeighboursIsNoCrack) {
  // A slanted wall: each column 5 mm farther than the last (well inside the depth tolerance).
  Image im(64, 32);
  for (int y = 0; y < im.h; ++y)
    for (int x = 0; x < im.w; ++x) im.Set(x, y, kGrey, 2.0f + 0.005f * x);
  im.Set(30, 10, kFar, 2.0f + 0.005f * 30 + 0.01f);  // 1 cm behind its row: still the wall
  EXPECT_EQ(im.Fill(), 0u);
}

TEST(GapFillTest, NoFillWhenOffAndGapsAreFilledPerViewport) {
  Image off = WallWithGap(2);
  EXPECT_EQ(off.Fill(0), 0u);
  // Two eyes side by side: a gap at their shared edge has the nearer surface on one side within
  // each viewport only.
  Image im(64, 32);
  for (int y = 0; y < im.h; ++y)
    for (int x = 0; x < im.w; ++x)
      if (x != 31 && x != 32) im.Set(x, y, kGrey, 2.0f);
  GapFiller filler;
  GapFillOptions o;
  EXPECT_EQ(filler.Fill(o, im.w, im.h, {{0, 0, 32, 32}, {32, 0, 32, 32}}, im.rgba.data(),
                        im.depth.data()),
            0u);
  EXPECT_EQ(im.Fill(), 2u * 32u);  // one viewport over both: an ordinary gap
}

}  // namespace
}  // namespace fr::gl
