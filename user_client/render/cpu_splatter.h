// CpuSplatter: PointRenderer's discs drawn on the CPU, for software GL (llvmpipe sets up and
// bins every point on the calling thread, about 0.06 µs a point whatever its size:
// docs/rendering.md).
//
// Each point is a disc facing the eye: the pixels whose centres lie within
// r = clamp(radius_m · px_per_unit / depth, kMinSplatRadiusPx, kMaxSplatPx / 2) of its centre,
// at the point's depth along the eye's axis. A visibility pass keeps the nearest disc of every
// pixel; with `blend`, a second pass averages the colours of every disc that covers the pixel
// within a depth tolerance of the nearest (2·radius_m + 1 % of the depth: neighbouring samples of
// one surface, not a surface behind), each weighted 1 − 0.9·(d / r)² — so the image changes
// smoothly between samples instead of in discs (Botsch et al. 2005, "High-quality surface
// splatting on today's GPUs", without the per-pixel depth of oriented splats). Then GapFiller
// closes what gaps are left. Points are projected on all workers and binned once into the strips
// of rows they touch; the strips are rasterised in parallel, each walking its discs in the points'
// order (a tie in the visibility pass goes to the first drawn, as in GL); the blend's and the
// fill's passes visit only the rectangle the discs touched. The same discs as the vertex and
// fragment shaders draw (size, centre, the circle test on pixel centres);
// tests/client/cpu_splatter_test.cc compares the two. No GL.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "core/parallel_executor.h"
#include "user_client/render/gap_fill.h"
#include "user_client/render/point_renderer.h"

namespace fr::gl {

struct SplatStyle {
  bool blend = true;
  GapFillOptions fill;  // max_gap_px 0: no fill
};

class CpuSplatter {
 public:
  // `workers` threads including the caller (0 = the machine's cores).
  explicit CpuSplatter(std::size_t workers = 0) : pool_(workers), filler_(&pool_) {}

  // Clears a `width` x `height` RGBA image to `background` and draws `points` into every eye.
  // `px_per_unit` is the height over 2·tan(fov/2), as in PointRenderer.
  void Draw(const std::vector<SplatVertex>& points, std::size_t count,
            const std::vector<EyeView>& eyes, int width, int height, float px_per_unit,
            const SplatStyle& style, const std::array<float, 3>& background);

  // The last image: RGBA, `width` x `height`, bottom row first (glDrawPixels' order).
  const std::vector<std::uint32_t>& rgba() const { return rgba_; }
  // Its depth along the eye's axis in metres, bottom row first; +inf where nothing was drawn.
  const std::vector<float>& depth() const { return depth_; }
  std::size_t filled_px() const { return filled_; }  // by the last Draw's gap fill
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  struct Disc {
    float cx, cy;       // centre in pixel coordinates (pixel i's centre at i)
    float r2, inv_r2;   // radius² in pixels², and its inverse
    float depth;        // along the eye's axis, metres
    float blend_floor;  // blend pass: the nearest depth a pixel may have for it to count
    std::uint32_t rgba;
    std::int16_t x0, x1, y0, y1;  // inclusive pixel rectangle, clipped to the eye; x0 > x1: none
  };
  struct Bounds {
    int x0, y0, x1, y1;  // inclusive; x1 < x0: empty
  };
  ParallelExecutor pool_;
  GapFiller filler_;
  std::vector<Disc> discs_;
  // Discs binned by strip of rows: strip s holds binned_[strip_begin_[s] .. strip_begin_[s+1]),
  // in the points' order; counted and placed per chunk of points.
  std::vector<std::uint32_t> binned_, strip_begin_, chunk_counts_, chunk_offsets_;
  std::vector<Bounds> chunk_bounds_;
  std::vector<std::uint32_t> rgba_;
  std::vector<float> depth_;
  std::vector<float> accum_;  // blend: planes of r, g, b and weight sums
  // What the last Draw drew (per eye) and cleared to: all the next one must clear.
  std::vector<Viewport> dirty_;
  std::uint32_t cleared_to_ = 0;
  std::size_t filled_ = 0;
  int width_ = 0, height_ = 0;
};

}  // namespace fr::gl
