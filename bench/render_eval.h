// What the user sees, measured off-screen against the truth: a source frame foveated for a
// viewer's gaze and drawn by the client's renderer (OSMesa), per condition and per viewer pose —
// the crack and spill pixels, PSNR and SSIM of each band of the visual field against what that
// eye would see of the surface the points came from (render_truth.h, render_quality.h), and the
// time to draw. The points are the server's (FrameEncoder: the plain conditions' sampler, the
// object conditions' per-object path) decoded by the client's decoder; no network, and the raw
// codec (Draco's quantisation moves points by under a millimetre).
//
// An object condition that selects objects (SEMA, GEOM, MERG and their _FOV forms) is measured
// against the truth where its selection lies: the pixels the selection drawn untouched covers.
//
// The older measure is kept (`reference = "fref"`): holes, pixels the condition's reference
// render covers and the condition's render leaves as background. The reference of a plain
// condition is FREF; that of an object condition with foveation (X_FOV) is the same objects
// untouched (X; FOV's is REF), so that the objects a condition leaves out on purpose are not
// counted as holes. FREF has the cracks of its own splats, so this measure cannot see them.
// fr_render_eval (render_eval_main.cc) prints and writes them; docs/rendering.md.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "bench/render_quality.h"
#include "bench/render_truth.h"
#include "core/point_cloud.h"
#include "core/statistics.h"
#include "core/status.h"
#include "user_client/render/point_renderer.h"

namespace fr::bench {

// Where the viewer's head is and where the eye looks, relative to the frame:
//   camera           the head at the capture pose, the gaze along its axis
//   nearer:<m>       the head moved <m> metres forward along the capture axis
//   offaxis:<deg>    the head turned <deg> about the vertical through the surface point on the
//                    capture axis, still looking at it
//   first            the head at the source's first pose (a client's default view while the
//                    camera moves on), the gaze along its axis
//   scanpath:<seed>@<s>  the head at the first pose, the gaze of `scanpath:<seed>` at <s> seconds
struct ViewerPose {
  std::string name;
  Eigen::Isometry3f T_world_head = Eigen::Isometry3f::Identity();
  Eigen::Vector3f gaze_direction = Eigen::Vector3f::UnitZ();  // world frame, unit
};
// `capture` the frame's camera pose, `first` the source's first, `axis_depth_m` the distance of
// the surface on the capture axis.
StatusOr<ViewerPose> ParseViewerPose(const std::string& spec, const Eigen::Isometry3f& capture,
                                     const Eigen::Isometry3f& first, float axis_depth_m);

struct RenderEvalOptions {
  std::string source = "synthetic";
  std::int64_t frame = 0;
  int width = 720, height = 800;  // the whole target (stereo: both eyes side by side)
  gl::RenderViewOptions view;
  std::vector<std::string> conditions = {"F1", "F2", "F3", "continuous"};
  std::vector<std::string> poses = {"camera"};
  // "truth": every condition (FREF too) against the truth; "fref": the hole measure against each
  // condition's reference render.
  std::string reference = "truth";
  DepthMeshOptions mesh;  // the recorded sources' truth
  TruthComparisonOptions comparison;
  // Object conditions: the COCO detector (Darknet directory or .onnx); empty = geometric
  // segments only (SEMA and SEMA_FOV are then empty).
  std::string detector_model;
  int timing_repeats = 10;
  std::string save_dir;  // when set: every render (and each pose's truth) as PNG
  Status Validate() const;
};

struct RenderEvalRow {
  std::string pose;
  std::string condition;
  std::string reference;  // the condition its holes are counted against (ReferenceCondition)
  std::size_t points = 0;
  std::size_t covered_px = 0, hole_px = 0;
  std::size_t reference_covered_px = 0;  // 0: the reference shows nothing (no holes to count)
  double hole_fraction = 0;              // hole_px / reference_covered_px
  std::vector<BandQuality> quality;      // against the truth, per FieldBands() band
  Summary draw_ms;                       // Draw + the finished frame, over the repeats
  const BandQuality& band(const std::string& name) const;
};

struct RenderEvalResult {
  std::size_t reference_points = 0, reference_covered_px = 0;  // FREF from the first pose
  std::vector<std::size_t> truth_covered_px;                   // per pose
  Summary reference_draw_ms;
  std::vector<RenderEvalRow> rows;  // pose-major, in the options' order
};

StatusOr<RenderEvalResult> EvaluateRendering(const RenderEvalOptions& options);

// The condition whose render `condition`'s holes are counted against: FREF for the plain
// conditions and for REF, SEMA, GEOM and MERG (what they leave out is their selection, not a
// hole, and is reported as coverage); X for X_FOV, REF for FOV.
StatusOr<std::string> ReferenceCondition(const std::string& condition);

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
