// GapFiller: closes the gaps a point render leaves, and only those — a screen-space pass after
// the splats (Grossman & Dally 1998; Marroquim et al. 2007 "Efficient image reconstruction for
// point-based and line-based rendering").
//
// A pixel is a gap when, along its row or its column, there is a nearer surface within
// `max_gap_px` pixels on both sides: nothing was drawn there between them, or only a surface
// farther than both by more than the depth tolerance (a crack through which the background
// shows). A silhouette has the nearer surface on one side only, so it stays sharp; a gap wider
// than 2·max_gap_px is never filled. Each gap pixel then takes the mean colour and depth of the
// nearest surface's pixels around it — of the smallest window (3×3, 5×5, … up to the gap limit)
// that holds any, weighted by 1/distance² — the push step of pull–push, done per gap pixel
// rather than per pyramid level because gaps are a few percent of the pixels.
//
// Per viewport: a gap never spans two eyes. No GL.
#pragma once

#include <cstdint>
#include <vector>

#include "core/parallel_executor.h"

namespace fr::gl {

struct GapFillOptions {
  int max_gap_px = 3;  // 0 = nothing is filled
  // A neighbour is nearer than the pixel when its depth is below (z − abs) / (1 + rel).
  float relative_tolerance = 0.02f;
  float absolute_tolerance_m = 0.01f;
};

// The part of the image a fill looks at: columns [x, x + width), rows [y, y + height) (an eye's
// viewport, or the part of it where anything was drawn).
struct Viewport {
  int x = 0, y = 0, width = 0, height = 0;
};

class GapFiller {
 public:
  // `pool` (not owned, may be null) splits the rows among its workers.
  explicit GapFiller(ParallelExecutor* pool = nullptr) : pool_(pool) {}

  // Fills the gaps of `rgba` (packed R | G << 8 | B << 16 | A << 24) and `depth_m` (depth along
  // the eye's axis; +inf where nothing was drawn), both `width` x `height`, in place, within
  // each of `viewports`. Returns the number of pixels filled. Rows may be in either order.
  std::size_t Fill(const GapFillOptions& options, int width, int height,
                   const std::vector<Viewport>& viewports, std::uint32_t* rgba, float* depth_m);

 private:
  ParallelExecutor* pool_;
  std::vector<std::uint8_t> gap_;  // 1 = a gap pixel
};

}  // namespace fr::gl
