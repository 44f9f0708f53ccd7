#include "user_client/render/cpu_splatter.h"

#include "user_client/render/view_culler.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace fr::gl {
namespace {

// GL's legacy (non-sprite, non-antialiased) point: the size rounded to an integer n >= 1; an odd
// square is centred on the pixel that holds the point, an even one on the nearest pixel corner.
// Returns the first pixel index of the n covered along one axis.
inline int FirstPixel(float window_coord, int n) {
  return (n & 1) ? static_cast<int>(std::floor(window_coord)) - (n - 1) / 2
                 : static_cast<int>(std::floor(window_coord + 0.5f)) - n / 2;
}

// Window coordinates and sizes on llvmpipe's sub-pixel grid (8 fractional bits).
inline float Snap(float v) { return std::nearbyint(v * 256.0f) * (1.0f / 256.0f); }

}  // namespace

void CpuSplatter::Draw(const std::vector<SplatVertex>& points, std::size_t count,
                       const std::vector<EyeView>& eyes, int width, int height, float px_per_unit,
                       float min_px, const std::array<float, 3>& background) {
  width_ = width, height_ = height;
  const std::size_t pixels = static_cast<std::size_t>(width) * height;
  rgba_.resize(pixels);
  depth_.resize(pixels);
  auto byte = [](float c) { return static_cast<std::uint32_t>(std::lround(c * 255.0f)); };
  const std::uint32_t clear =
      byte(background[0]) | byte(background[1]) << 8 | byte(background[2]) << 16 | 0xFF000000u;
  count = std::min(count, points.size());
  // Strips of rows, more than workers so that the strip with the scene's dense part does not
  // leave the others idle; the split depends on the height only.
  const std::size_t strips = std::min<std::size_t>(16, static_cast<std::size_t>(height));
  pool_.RunChunks(static_cast<std::size_t>(height), strips,
                  [&](std::size_t, std::size_t begin, std::size_t end) {
                    std::fill(rgba_.begin() + begin * width, rgba_.begin() + end * width, clear);
                    std::fill(depth_.begin() + begin * width, depth_.begin() + end * width,
                              std::numeric_limits<std::uint32_t>::max());
                  });
  footprints_.resize(count);
  for (const EyeView& eye : eyes) {
    const Eigen::Matrix4f clip_from_world = eye.proj * eye.view;
    const float half_w = 0.5f * eye.width, half_h = 0.5f * eye.height;
    // 1. Each point's pixel square, depth and colour (in parallel over points).
    pool_.RunChunks(count, 16, [&](std::size_t, std::size_t begin, std::size_t end) {
      for (std::size_t i = begin; i < end; ++i) {
        const SplatVertex& v = points[i];
        Footprint& f = footprints_[i];
        f.x0 = 1, f.x1 = 0;
        const Eigen::Vector3f p(v.x, v.y, v.z);
        const Eigen::Vector4f c = clip_from_world * p.homogeneous();
        // GL discards a point whose centre is outside; a non-finite one (a broken payload)
        // would make the integer conversions below undefined.
        if (!c.allFinite() || !InClipVolume(c)) continue;
        const float eye_depth = std::max(c.w(), 0.01f);  // -z_eye, as the vertex shader
        float size = v.size * px_per_unit / eye_depth;
        if (!(size >= min_px)) size = min_px;  // and a NaN size
        size = std::min(size, kMaxSplatPx);
        // llvmpipe snaps the size to its 1/256-pixel grid, then rounds halves down (1.5 px is
        // one pixel, 2.5 two; CpuSplatterTest).
        const int n = std::max(1, static_cast<int>(std::ceil(Snap(size) - 0.5f)));
        const float inv_w = 1.0f / c.w();
        const float xw = Snap(eye.x + (c.x() * inv_w + 1.0f) * half_w);
        const float yw = Snap((c.y() * inv_w + 1.0f) * half_h);
        const int x0 = std::max(eye.x, FirstPixel(xw, n));
        const int x1 = std::min(eye.x + eye.width - 1, FirstPixel(xw, n) + n - 1);
        const int y0 = std::max(0, FirstPixel(yw, n));
        const int y1 = std::min(eye.height - 1, FirstPixel(yw, n) + n - 1);
        if (x0 > x1 || y0 > y1) continue;
        f.x0 = static_cast<std::int16_t>(x0), f.x1 = static_cast<std::int16_t>(x1);
        f.y0 = static_cast<std::int16_t>(y0), f.y1 = static_cast<std::int16_t>(y1);
        // A 24-bit depth buffer, as GL's: points closer than its step compare equal there too.
        const float z_window = 0.5f * (c.z() * inv_w) + 0.5f;
        f.depth = static_cast<std::uint32_t>(std::lround(z_window * 16777215.0f));
        f.rgba = v.r | static_cast<std::uint32_t>(v.g) << 8 |
                 static_cast<std::uint32_t>(v.b) << 16 | 0xFF000000u;
      }
    });
    // 2. Strips of rows in parallel; in each, the points in order with a less-than depth test.
    pool_.RunChunks(static_cast<std::size_t>(height), strips,
                    [&](std::size_t, std::size_t begin, std::size_t end) {
                      const int row0 = static_cast<int>(begin), row1 = static_cast<int>(end) - 1;
                      for (std::size_t i = 0; i < count; ++i) {
                        const Footprint& f = footprints_[i];
                        if (f.x0 > f.x1 || f.y1 < row0 || f.y0 > row1) continue;
                        const int y0 = std::max<int>(f.y0, row0), y1 = std::min<int>(f.y1, row1);
                        for (int y = y0; y <= y1; ++y) {
                          const std::size_t row = static_cast<std::size_t>(y) * width;
                          std::uint32_t* depth = depth_.data() + row;
                          std::uint32_t* colour = rgba_.data() + row;
                          for (int x = f.x0; x <= f.x1; ++x) {
                            if (f.depth < depth[x]) depth[x] = f.depth, colour[x] = f.rgba;
                          }
                        }
                      }
                    });
  }
}

}  // namespace fr::gl
