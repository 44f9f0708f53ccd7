// What the user sees, measured off-screen: a source frame foveated for a fixed gaze and drawn by
// the client's renderer (OSMesa), per condition — the holes (pixels the full-resolution FREF
// render covers and the condition's render leaves as background), and the time to draw; and a
// seam profile across the band boundaries on a flat wall. No network and no codec: the same
// points the client would decode (Draco's quantisation moves them by under a millimetre).
// fr_render_eval (render_eval_main.cc) prints and writes them; docs/rendering.md.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "core/point_cloud.h"
#include "core/statistics.h"
#include "core/status.h"
#include "user_client/render/point_renderer.h"

namespace fr::bench {

struct RenderEvalOptions {
  std::string source = "synthetic";
  std::int64_t frame = 0;
  int width = 720, height = 800;
  gl::RenderViewOptions view;
  std::vector<std::string> conditions = {"F1", "F2", "F3", "continuous"};
  int timing_repeats = 10;
  std::string save_dir;  // when set: every render as PNG
  Status Validate() const;
};

struct RenderEvalRow {
  std::string condition;
  std::size_t points = 0;
  std::size_t covered_px = 0, hole_px = 0;
  double hole_fraction = 0;  // hole_px / the FREF render's covered pixels
  Summary draw_ms;           // Draw + the finished frame, over the repeats
};

struct RenderEvalResult {
  std::size_t reference_points = 0, reference_covered_px = 0;
  Summary reference_draw_ms;
  std::vector<RenderEvalRow> rows;
};

StatusOr<RenderEvalResult> EvaluateRendering(const RenderEvalOptions& options);

// Pixels of `image` that are not the background colour.
cv::Mat CoveredMask(const cv::Mat& rgb, const std::array<float, 3>& background);

// The seam test: a flat, uniformly coloured wall 2 m in front of the eye, foveated for a gaze
// at its centre and drawn; for each band boundary of `condition`, the mean brightness of the
// pixels within `ring_deg` inside and outside it. A hole-free, seamless render has equal means
// (jump ≈ 0); cracks darken the coarser side.
struct SeamRow {
  double bound_deg = 0;
  double inside = 0, outside = 0;  // mean luminance, 0..255
  double jump = 0;                 // (outside − inside) / inside
};
StatusOr<std::vector<SeamRow>> MeasureSeams(const std::string& condition, int width, int height,
                                            const gl::RenderViewOptions& view,
                                            double ring_deg = 1.0);

}  // namespace fr::bench
