// PointRenderer: draws decoded regions as discs facing the eye, each as large as the surface its
// point stands for (its footprint): a raw sample the capture's pixel at its depth (CaptureSpacing),
// a voxel sample its voxel, a surfel its radius — so that the surface reads closed from any
// viewpoint and resolution, the fovea included (docs/rendering.md). The radius on screen is
// radius_m · px_per_unit / depth. Then the gaps of a few pixels that are left between nearer
// surfaces are filled (gap_fill.h). Viewed from the head pose with an HMD-like field of view;
// optional side-by-side stereo. Conversion (Upload) and drawing (Draw) are separate so the client
// can time them as the thesis' "conversion" and "rendering" stages. Upload keeps only the points
// the head can see (ViewCuller); Draw hands them to GL or, where GL is a software rasteriser, to
// CpuSplatter (view.rasteriser), which also blends the colours of overlapping discs.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "core/camera_intrinsics.h"
#include "core/parallel_executor.h"
#include "core/point_cloud.h"
#include "core/sample_spacing.h"
#include "core/status.h"
#include "user_client/render/gaze_overlay.h"
#include "user_client/render/render_context.h"

namespace fr::gl {

struct RenderRegion {
  const PointCloud* cloud = nullptr;  // world frame
  float voxel_size_m = 0.0f;          // the region's voxel size (0 = untouched)
  CaptureSpacing capture_spacing;     // how far apart its points were captured (or none)
};

// Who turns the points into pixels: GL itself, or CpuSplatter with GL showing its image (the
// same pixels, faster where GL is a software rasteriser); kAuto picks the CPU for llvmpipe,
// softpipe and swrast and GL for anything else (a GPU).
enum class Rasteriser { kAuto, kGl, kCpu };
StatusOr<Rasteriser> RasteriserFromString(const std::string& name);  // auto | gl | cpu
std::string RasteriserToString(Rasteriser r);
// The GL_RENDERER strings of Mesa's software rasterisers.
bool IsSoftwareRenderer(const std::string& gl_renderer);

struct RenderViewOptions {
  // HTC Vive Pro Eye, as in the thesis: 1440 x 1600 per eye, ~110° field of view (vertical here).
  float vertical_fov_deg = 110.0f;
  bool stereo = false;  // side-by-side, each eye half the width
  float ipd_m = 0.064f;
  // A disc's radius over the spacing of the samples its point stands for: a raw sample's capture
  // spacing, a voxel sample's voxel (SplatRadiusM). docs/rendering.md gives the measurements
  // they were chosen on.
  float splat_scale = 1.0f;
  float voxel_splat_scale = 0.75f;
  // CpuSplatter: the discs covering a pixel within a depth tolerance of the nearest are averaged
  // (weights falling to the rim), not the nearest alone.
  bool splat_blend = true;
  // Gaps up to this many pixels wide between nearer surfaces are filled after drawing
  // (gap_fill.h; 0 = off).
  int gap_fill_px = 3;
  float near_m = 0.05f, far_m = 100.0f;
  std::array<float, 3> background{0.08f, 0.08f, 0.1f};
  Rasteriser rasteriser = Rasteriser::kAuto;
  Status Validate() const;
};

// One point as the renderer holds it: world position, colour, disc radius in metres (0 = the
// smallest disc).
struct SplatVertex {
  float x, y, z;
  std::uint8_t r, g, b, pad;
  float radius_m;
};

// The largest disc drawn is kMaxSplatPx across (the vertex shader's clamp; ViewCuller's margin);
// the smallest has radius kMinSplatRadiusPx, which always covers the centre of the pixel that
// holds the disc's centre (no point is lost between pixel centres).
inline constexpr float kMaxSplatPx = 48.0f;
inline constexpr float kMinSplatRadiusPx = 0.7072f;

// The radius of the disc of a point at `p` (world frame) of `region`, point index `i`, under
// `view`: the largest of the surfel's own radius, splat_scale × the capture spacing at p and
// voxel_splat_scale × the region's voxel; 0 when none is known.
float SplatRadiusM(const RenderRegion& region, std::size_t i, const RenderViewOptions& view);

// One eye of a view: its viewport on the target, its pose and its OpenGL view and projection
// matrices. Side-by-side stereo puts the left eye (−ipd/2 along the head's x) on the left half.
struct EyeView {
  int x = 0, width = 0, height = 0;
  Eigen::Matrix4f view, proj;
  Eigen::Isometry3f T_world_eye = Eigen::Isometry3f::Identity();
  // The same projection as a pinhole on the eye's viewport (pixel centres at integers, rows top
  // first): u = fx·x/z + cx. A point at pixel (u, v) of the viewport is drawn at image column
  // x + u.
  CameraIntrinsics Pinhole() const;
};
std::vector<EyeView> EyeViews(const Eigen::Isometry3f& T_world_head, const RenderViewOptions& o,
                              int width, int height);
// Pixels per metre at one metre's depth on a target `height` pixels tall: a splat of s metres at
// depth d is s · PxPerUnit / d pixels.
float PxPerUnit(int height, const RenderViewOptions& o);

class CpuSplatter;
class GapFiller;

// A GL window depth (0..1, ProjectionGl's) as the depth along the eye's axis; +inf for 1 (the
// cleared buffer).
float EyeDepthFromWindow(float window_depth, const RenderViewOptions& o);

class PointRenderer {
 public:
  // `context` (not owned) must outlive the renderer and stay current on this thread.
  static StatusOr<std::unique_ptr<PointRenderer>> Create(RenderContext* context);
  ~PointRenderer();

  // Interleaves positions, colours and disc radii (SplatRadiusM) of the points that may be seen
  // from `T_world_head` (ViewCuller) and uploads them to one vertex buffer. Draw from the same
  // pose.
  void Upload(const std::vector<RenderRegion>& regions, const RenderViewOptions& view,
              const Eigen::Isometry3f& T_world_head);
  // Draws the uploaded points from `T_world_head` (camera convention: x right, y down, z fwd).
  void Draw(const Eigen::Isometry3f& T_world_head, const RenderViewOptions& options);
  // Draws `points` over the frame Draw left (no clear, no depth test), `size_px` across each.
  void DrawOverlay(const std::vector<OverlayPoint>& points, const Eigen::Isometry3f& T_world_head,
                   const RenderViewOptions& options, float size_px = 3.0f);
  // The depth of the last Draw along each eye's axis, metres, CV_32FC1 top row first; 0 where
  // nothing was drawn (the measurement against the truth, bench/render_quality.h).
  void ReadEyeDepth(const RenderViewOptions& options, cv::Mat* depth_m);
  // Points the last Upload was given, and those it kept (the others cannot be seen).
  std::size_t offered_points() const { return offered_; }
  std::size_t uploaded_points() const { return count_; }
  // kGl or kCpu: what Draw does with `view.rasteriser` on this context.
  Rasteriser Resolve(Rasteriser wanted) const {
    if (wanted != Rasteriser::kAuto) return wanted;
    return software_gl_ ? Rasteriser::kCpu : Rasteriser::kGl;
  }

 private:
  explicit PointRenderer(RenderContext* context);
  Status Init();

  RenderContext* context_;
  GLuint program_ = 0, buffer_ = 0, overlay_buffer_ = 0;
  GLint u_view_ = -1, u_proj_ = -1, u_px_ = -1, u_min_radius_px_ = -1, u_max_radius_px_ = -1;
  std::size_t count_ = 0, offered_ = 0;
  using Vertex = SplatVertex;
  std::vector<Vertex> staging_, overlay_staging_;
  bool software_gl_ = false;
  std::unique_ptr<CpuSplatter> splatter_;  // made by the first kCpu draw
  // The GL path's frame read back for the gap fill (bottom row first; depth along the eye axis).
  std::vector<std::uint32_t> gl_rgba_;
  std::vector<float> gl_depth_;
  std::unique_ptr<ParallelExecutor> gl_pool_;
  std::unique_ptr<GapFiller> gl_filler_;
  bool last_draw_cpu_ = false;
  // Binds the vertex layout and the view of every eye, then draws `count` points of `buffer`.
  void DrawEyes(GLuint buffer, const Eigen::Isometry3f& T_world_head, const RenderViewOptions& o,
                float min_radius_px, std::size_t count);
  // The GL path's gap fill: reads the frame back, fills it and shows the result.
  void FillGlFrame(const Eigen::Isometry3f& T_world_head, const RenderViewOptions& o);
};

// View and projection for one eye (OpenGL conventions; tests/client/point_renderer_math_test.cc).
Eigen::Matrix4f ViewMatrixGl(const Eigen::Isometry3f& T_world_eye);
Eigen::Matrix4f ProjectionGl(float vertical_fov_deg, float aspect, float near_m, float far_m);

}  // namespace fr::gl
