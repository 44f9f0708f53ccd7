// PointRenderer: draws decoded regions as square point splats whose screen size follows each
// region's voxel size (size_px = splat_scale · voxel_m · px_per_unit / depth, at least
// min_point_px), so the thinned periphery still reads as closed surfaces. Viewed from the head pose
// with an HMD-like field of view; optional side-by-side stereo. Conversion (Upload) and drawing
// (Draw) are separate so the client can time them as the thesis' "conversion" and "rendering"
// stages.
#pragma once

#include <cstdint>
#include <memory>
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
  Status Validate() const;
};

class PointRenderer {
 public:
  // `context` (not owned) must outlive the renderer and stay current on this thread.
  static StatusOr<std::unique_ptr<PointRenderer>> Create(RenderContext* context);
  ~PointRenderer();

  // Interleaves positions, colours and splat sizes (the region's voxel × view.splat_scale, or
  // a surfel's diameter) and uploads them to one vertex buffer.
  void Upload(const std::vector<RenderRegion>& regions, const RenderViewOptions& view);
  // Draws the uploaded points from `T_world_head` (camera convention: x right, y down, z fwd).
  void Draw(const Eigen::Isometry3f& T_world_head, const RenderViewOptions& options);
  // Draws `points` over the frame Draw left (no clear, no depth test), `size_px` each.
  void DrawOverlay(const std::vector<OverlayPoint>& points, const Eigen::Isometry3f& T_world_head,
                   const RenderViewOptions& options, float size_px = 3.0f);
  std::size_t uploaded_points() const { return count_; }

 private:
  explicit PointRenderer(RenderContext* context) : context_(context) {}
  Status Init();

  RenderContext* context_;
  GLuint program_ = 0, buffer_ = 0, overlay_buffer_ = 0;
  GLint u_view_ = -1, u_proj_ = -1, u_px_ = -1, u_min_px_ = -1;
  std::size_t count_ = 0;
  struct Vertex {
    float x, y, z;
    std::uint8_t r, g, b, pad;
    float size;
  };
  std::vector<Vertex> staging_, overlay_staging_;
  // Binds the vertex layout and the view of every eye, then calls draw(eye index).
  void DrawEyes(GLuint buffer, const Eigen::Isometry3f& T_world_head, const RenderViewOptions& o,
                float min_px, std::size_t count);
};

// View and projection for one eye (OpenGL conventions; tests/client/point_renderer_math_test.cc).
Eigen::Matrix4f ViewMatrixGl(const Eigen::Isometry3f& T_world_eye);
Eigen::Matrix4f ProjectionGl(float vertical_fov_deg, float aspect, float near_m, float far_m);

}  // namespace fr::gl
