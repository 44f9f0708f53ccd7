// CpuSplatter: the point splats of PointRenderer drawn on the CPU, for software GL.
//
// llvmpipe sets up and bins every point on the calling thread, about 0.06 µs a point whatever
// its size (fr_render_eval at 1440x1600, synthetic frame 0: 307 k one-pixel points 25 ms, the
// 138 k of F2 15.6 ms, of which 3.4 ms are the clear and read-back of an empty frame;
// docs/rendering.md), so a client that holds 150 k points spends most of a frame there. A square
// splat with a depth test is a small kernel: project, round to GL's pixel square, fill. This one
// projects on all workers, then rasterises horizontal strips in parallel, each strip walking the
// points in order, so the nearest point wins and ties go to the first drawn, as in GL. The
// image is handed to GL whole (PointRenderer draws it with glDrawPixels), so the overlay,
// read-back and presenting do not change. Same sizes as the vertex shader (size_px =
// voxel · px_per_unit / depth, clamped to [min_px, kMaxSplatPx]) and GL's legacy point
// rasterisation (size rounded to an integer, odd squares centred on the pixel, even ones on the
// pixel corner); tests/client/cpu_splatter_test.cc compares it with llvmpipe pixel by pixel.
// No GL.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "core/parallel_executor.h"
#include "user_client/render/point_renderer.h"

namespace fr::gl {

class CpuSplatter {
 public:
  // `workers` threads including the caller (0 = the machine's cores).
  explicit CpuSplatter(std::size_t workers = 0) : pool_(workers) {}

  // Clears a `width` x `height` RGBA image to `background` and splats `points` into every eye.
  // `px_per_unit` is the height over 2·tan(fov/2), as in PointRenderer.
  void Draw(const std::vector<SplatVertex>& points, std::size_t count,
            const std::vector<EyeView>& eyes, int width, int height, float px_per_unit,
            float min_px, const std::array<float, 3>& background);

  // The last image: RGBA, `width` x `height`, bottom row first (glDrawPixels' order).
  const std::vector<std::uint32_t>& rgba() const { return rgba_; }
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  struct Footprint {
    std::int16_t x0, x1, y0, y1;  // inclusive pixel rectangle, clipped to the eye; x0 > x1: none
    std::uint32_t depth;          // 24-bit window z, smaller is nearer
    std::uint32_t rgba;
  };
  ParallelExecutor pool_;
  std::vector<Footprint> footprints_;
  std::vector<std::uint32_t> rgba_;
  std::vector<std::uint32_t> depth_;
  int width_ = 0, height_ = 0;
};

}  // namespace fr::gl
