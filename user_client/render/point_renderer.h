// PointRenderer: draws decoded regions as square point splats whose screen size follows each
// region's voxel size (size_px = splat_scale · voxel_m · px_per_unit / depth, at least
// min_point_px), so the thinned periphery still reads as closed surfaces. Viewed from the head pose
// with an HMD-like field of view; optional side-by-side stereo. Conversion (Upload) and drawing
// (Draw) are separate so the client can time them as the thesis' "conversion" and "rendering"
// stages. Upload keeps only the points the head can see (ViewCuller); Draw hands them to GL or,
// where GL is a software rasteriser, to CpuSplatter (the same pixels; view.rasteriser).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "core/point_cloud.h"
#include "core/status.h"
#include "user_client/render/gaze_overlay.h"
#include "user_client/render/render_context.h"

namespace fr::gl {

struct RenderRegion {
  const PointCloud* cloud = nullptr;  // world frame
  float splat_size_m = 0.0f;          // the region's voxel size (0 = untouched)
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
  float min_point_px = 1.5f;
  // A thinned region's splat is this many times its voxel's projected size. A voxel's
  // centroid lies anywhere in its cell, so neighbouring centroids are up to two voxels apart;
  // 1.75 leaves no hole (≤ 0.03 % of the FREF-covered pixels on ICL-NUIM, 7-Scenes and the
  // synthetic room at 720×800 and 1440×1600) and no seam at the band edges, where 1.0 left
  // 2–6 % holes (fr_render_eval; docs/rendering.md). Surfels (map mode) keep their diameter.
  float splat_scale = 1.75f;
  float near_m = 0.05f, far_m = 100.0f;
  std::array<float, 3> background{0.08f, 0.08f, 0.1f};
  Rasteriser rasteriser = Rasteriser::kAuto;
  Status Validate() const;
};

// One point as the renderer holds it: world position, colour, splat size in metres (0 = the
// smallest splat).
struct SplatVertex {
  float x, y, z;
  std::uint8_t r, g, b, pad;
  float size;
};

// The largest splat drawn, in pixels (the vertex shader's clamp; ViewCuller's margin).
inline constexpr float kMaxSplatPx = 48.0f;

// One eye of a view: its viewport on the target and its OpenGL view and projection matrices.
// Side-by-side stereo puts the left eye (−ipd/2 along the head's x) on the left half.
struct EyeView {
  int x = 0, width = 0, height = 0;
  Eigen::Matrix4f view, proj;
};
std::vector<EyeView> EyeViews(const Eigen::Isometry3f& T_world_head, const RenderViewOptions& o,
                              int width, int height);
// Pixels per metre at one metre's depth on a target `height` pixels tall: a splat of s metres at
// depth d is s · PxPerUnit / d pixels.
float PxPerUnit(int height, const RenderViewOptions& o);

class CpuSplatter;

class PointRenderer {
 public:
  // `context` (not owned) must outlive the renderer and stay current on this thread.
  static StatusOr<std::unique_ptr<PointRenderer>> Create(RenderContext* context);
  ~PointRenderer();

  // Interleaves positions, colours and splat sizes (the region's voxel × view.splat_scale, or
  // a surfel's diameter) of the points that may be seen from `T_world_head` (ViewCuller) and
  // uploads them to one vertex buffer. Draw from the same pose.
  void Upload(const std::vector<RenderRegion>& regions, const RenderViewOptions& view,
              const Eigen::Isometry3f& T_world_head);
  // Draws the uploaded points from `T_world_head` (camera convention: x right, y down, z fwd).
  void Draw(const Eigen::Isometry3f& T_world_head, const RenderViewOptions& options);
  // Draws `points` over the frame Draw left (no clear, no depth test), `size_px` each.
  void DrawOverlay(const std::vector<OverlayPoint>& points, const Eigen::Isometry3f& T_world_head,
                   const RenderViewOptions& options, float size_px = 3.0f);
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
  GLint u_view_ = -1, u_proj_ = -1, u_px_ = -1, u_min_px_ = -1, u_max_px_ = -1;
  std::size_t count_ = 0, offered_ = 0;
  using Vertex = SplatVertex;
  std::vector<Vertex> staging_, overlay_staging_;
  bool software_gl_ = false;
  std::unique_ptr<CpuSplatter> splatter_;  // made by the first kCpu draw
  // Binds the vertex layout and the view of every eye, then calls draw(eye index).
  void DrawEyes(GLuint buffer, const Eigen::Isometry3f& T_world_head, const RenderViewOptions& o,
                float min_px, std::size_t count);
};

// View and projection for one eye (OpenGL conventions; tests/client/point_renderer_math_test.cc).
Eigen::Matrix4f ViewMatrixGl(const Eigen::Isometry3f& T_world_eye);
Eigen::Matrix4f ProjectionGl(float vertical_fov_deg, float aspect, float near_m, float far_m);

}  // namespace fr::gl
