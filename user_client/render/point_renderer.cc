#include "user_client/render/point_renderer.h"

#include <cmath>
#include <cstddef>
#include <limits>

#include "core/units.h"
#include "core/validate.h"
#include "user_client/render/cpu_splatter.h"
#include "user_client/render/gap_fill.h"
#include "user_client/render/view_culler.h"

namespace fr::gl {
namespace {

constexpr GLenum kVertexProgramPointSize = 0x8642, kScissorTest = 0x0C11, kPointSprite = 0x8861;
constexpr GLenum kArrayBuffer = 0x8892, kStreamDraw = 0x88E0;
constexpr GLenum kVertexShader = 0x8B31, kFragmentShader = 0x8B30;
constexpr GLenum kCompileStatus = 0x8B81, kLinkStatus = 0x8B82;
constexpr GLenum kDepthComponent = 0x1902, kFloat = 0x1406, kPackAlignment = 0x0D05;

// The disc of CpuSplatter: a point sprite 2r across whose fragments farther than r from its
// centre are discarded (gl_PointCoord spans the sprite, 0..1).
const char* kVertexSource = R"(#version 120
attribute vec3 a_position;
attribute vec3 a_colour;
attribute float a_radius;
uniform mat4 u_view;
uniform mat4 u_proj;
uniform float u_px_per_unit;
uniform float u_min_radius_px;
uniform float u_max_radius_px;
varying vec3 v_colour;
void main() {
  vec4 eye = u_view * vec4(a_position, 1.0);
  gl_Position = u_proj * eye;
  float depth = max(-eye.z, 0.01);
  gl_PointSize = 2.0 * clamp(a_radius * u_px_per_unit / depth, u_min_radius_px, u_max_radius_px);
  v_colour = a_colour;
}
)";

const char* kFragmentSource = R"(#version 120
varying vec3 v_colour;
void main() {
  vec2 d = gl_PointCoord - vec2(0.5);
  if (dot(d, d) > 0.25) discard;
  gl_FragColor = vec4(v_colour, 1.0);
}
)";

StatusOr<GLuint> Compile(const GlApi& gl, GLenum type, const char* source) {
  const GLuint s = gl.CreateShader(type);
  gl.ShaderSource(s, 1, &source, nullptr);
  gl.CompileShader(s);
  GLint ok = 0;
  gl.GetShaderiv(s, kCompileStatus, &ok);
  if (!ok) {
    char log[1024] = {0};
    gl.GetShaderInfoLog(s, sizeof(log), nullptr, log);
    gl.DeleteShader(s);
    return InternalError(std::string("shader compilation failed: ") + log);
  }
  return s;
}

}  // namespace

Eigen::Matrix4f ViewMatrixGl(const Eigen::Isometry3f& T_world_eye) {
  // Camera convention (x right, y down, z forward) to OpenGL eye space (x right, y up, z back).
  Eigen::Matrix4f cv_to_gl = Eigen::Matrix4f::Identity();
  cv_to_gl(1, 1) = -1.0f;
  cv_to_gl(2, 2) = -1.0f;
  return cv_to_gl * T_world_eye.inverse().matrix();
}

Eigen::Matrix4f ProjectionGl(float vertical_fov_deg, float aspect, float near_m, float far_m) {
  const float f = 1.0f / std::tan(DegToRad(vertical_fov_deg) / 2.0f);
  Eigen::Matrix4f p = Eigen::Matrix4f::Zero();
  p(0, 0) = f / aspect;
  p(1, 1) = f;
  p(2, 2) = (far_m + near_m) / (near_m - far_m);
  p(2, 3) = 2.0f * far_m * near_m / (near_m - far_m);
  p(3, 2) = -1.0f;
  return p;
}

float PxPerUnit(int height, const RenderViewOptions& o) {
  return static_cast<float>(height) / (2.0f * std::tan(DegToRad(o.vertical_fov_deg) / 2.0f));
}

std::vector<EyeView> EyeViews(const Eigen::Isometry3f& T_world_head, const RenderViewOptions& o,
                              int width, int height) {
  const int eyes = o.stereo ? 2 : 1;
  const int eye_w = width / eyes;
  const Eigen::Matrix4f proj =
      ProjectionGl(o.vertical_fov_deg, static_cast<float>(eye_w) / height, o.near_m, o.far_m);
  std::vector<EyeView> out;
  for (int e = 0; e < eyes; ++e) {
    Eigen::Isometry3f eye = T_world_head;
    if (o.stereo)
      eye = T_world_head * Eigen::Translation3f((e == 0 ? -0.5f : 0.5f) * o.ipd_m, 0, 0);
    out.push_back({e * eye_w, eye_w, height, ViewMatrixGl(eye), proj, eye});
  }
  return out;
}

CameraIntrinsics EyeView::Pinhole() const {
  // Window x of a pixel centre i is i + 0.5 = x + (x_ndc + 1)·width/2 with
  // x_ndc = proj(0,0)·X/Z (camera convention), and likewise for y with rows counted from the top.
  CameraIntrinsics k;
  k.width = width, k.height = height;
  k.fx = proj(0, 0) * width / 2.0, k.fy = proj(1, 1) * height / 2.0;
  k.cx = width / 2.0 - 0.5, k.cy = height / 2.0 - 0.5;
  return k;
}

StatusOr<Rasteriser> RasteriserFromString(const std::string& name) {
  if (name == "auto") return Rasteriser::kAuto;
  if (name == "gl") return Rasteriser::kGl;
  if (name == "cpu") return Rasteriser::kCpu;
  return InvalidArgumentError("--rasteriser must be auto, gl or cpu, got '" + name + "'");
}

std::string RasteriserToString(Rasteriser r) {
  switch (r) {
    case Rasteriser::kGl:
      return "gl";
    case Rasteriser::kCpu:
      return "cpu";
    default:
      return "auto";
  }
}

bool IsSoftwareRenderer(const std::string& gl_renderer) {
  for (const char* name : {"llvmpipe", "softpipe", "swrast", "Software Rasterizer"})
    if (gl_renderer.find(name) != std::string::npos) return true;
  return false;
}

PointRenderer::PointRenderer(RenderContext* context) : context_(context) {}

StatusOr<std::unique_ptr<PointRenderer>> PointRenderer::Create(RenderContext* context) {
  auto r = std::unique_ptr<PointRenderer>(new PointRenderer(context));
  FR_RETURN_IF_ERROR(r->Init());
  return r;
}

Status PointRenderer::Init() {
  const GlApi& gl = context_->api();
  const char* name = reinterpret_cast<const char*>(gl.GetString(GL_RENDERER));
  software_gl_ = IsSoftwareRenderer(name ? name : "");
  FR_ASSIGN_OR_RETURN(const GLuint vs, Compile(gl, kVertexShader, kVertexSource));
  FR_ASSIGN_OR_RETURN(const GLuint fs, Compile(gl, kFragmentShader, kFragmentSource));
  program_ = gl.CreateProgram();
  gl.AttachShader(program_, vs);
  gl.AttachShader(program_, fs);
  gl.BindAttribLocation(program_, 0, "a_position");
  gl.BindAttribLocation(program_, 1, "a_colour");
  gl.BindAttribLocation(program_, 2, "a_radius");
  gl.LinkProgram(program_);
  gl.DeleteShader(vs);
  gl.DeleteShader(fs);
  GLint ok = 0;
  gl.GetProgramiv(program_, kLinkStatus, &ok);
  if (!ok) {
    char log[1024] = {0};
    gl.GetProgramInfoLog(program_, sizeof(log), nullptr, log);
    return InternalError(std::string("shader link failed: ") + log);
  }
  u_view_ = gl.GetUniformLocation(program_, "u_view");
  u_proj_ = gl.GetUniformLocation(program_, "u_proj");
  u_px_ = gl.GetUniformLocation(program_, "u_px_per_unit");
  u_min_radius_px_ = gl.GetUniformLocation(program_, "u_min_radius_px");
  u_max_radius_px_ = gl.GetUniformLocation(program_, "u_max_radius_px");
  gl.GenBuffers(1, &buffer_);
  gl.GenBuffers(1, &overlay_buffer_);
  return Status::Ok();
}

PointRenderer::~PointRenderer() {
  const GlApi& gl = context_->api();
  if (buffer_ != 0) gl.DeleteBuffers(1, &buffer_);
  if (overlay_buffer_ != 0) gl.DeleteBuffers(1, &overlay_buffer_);
  if (program_ != 0) gl.DeleteProgram(program_);
}

float SplatRadiusM(const RenderRegion& region, std::size_t i, const RenderViewOptions& view) {
  const PointCloud& c = *region.cloud;
  float r = c.has_radii() ? c.radii_m[i] : 0.0f;
  if (region.capture_spacing.valid()) {
    r = std::max(r, view.splat_scale * region.capture_spacing.SpacingM(c.positions[i]));
  }
  return std::max(r, view.voxel_splat_scale * region.voxel_size_m);
}

void PointRenderer::Upload(const std::vector<RenderRegion>& regions, const RenderViewOptions& view,
                           const Eigen::Isometry3f& T_world_head) {
  const ViewCuller culler(T_world_head, view, context_->width(), context_->height());
  std::size_t n = 0;
  for (const auto& r : regions) n += r.cloud->size();
  staging_.resize(n);
  std::size_t k = 0;
  for (const auto& r : regions) {
    const PointCloud& c = *r.cloud;
    for (std::size_t i = 0; i < c.size(); ++i) {
      if (!culler.MayBeSeen(c.positions[i])) continue;
      Vertex& v = staging_[k++];
      v.x = c.positions[i].x(), v.y = c.positions[i].y(), v.z = c.positions[i].z();
      v.r = c.colours_rgb[i][0], v.g = c.colours_rgb[i][1], v.b = c.colours_rgb[i][2];
      v.pad = 255;
      v.radius_m = SplatRadiusM(r, i, view);
    }
  }
  count_ = k;
  offered_ = n;
  const GlApi& gl = context_->api();
  gl.BindBuffer(kArrayBuffer, buffer_);
  gl.BufferData(kArrayBuffer, static_cast<std::ptrdiff_t>(k * sizeof(Vertex)), staging_.data(),
                kStreamDraw);
}

void PointRenderer::Draw(const Eigen::Isometry3f& T_world_head, const RenderViewOptions& o) {
  const GlApi& gl = context_->api();
  last_draw_cpu_ = Resolve(o.rasteriser) == Rasteriser::kCpu;
  if (last_draw_cpu_) {
    if (!splatter_) splatter_ = std::make_unique<CpuSplatter>();
    const int w = context_->width(), h = context_->height();
    SplatStyle style;
    style.blend = o.splat_blend;
    style.fill.max_gap_px = o.gap_fill_px;
    splatter_->Draw(staging_, count_, EyeViews(T_world_head, o, w, h), w, h, PxPerUnit(h, o), style,
                    o.background);
    context_->ShowRgba(splatter_->rgba().data());
    return;
  }
  gl.ClearColor(o.background[0], o.background[1], o.background[2], 1.0f);
  gl.Clear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  gl.Enable(GL_DEPTH_TEST);
  DrawEyes(buffer_, T_world_head, o, kMinSplatRadiusPx, count_);
  if (o.gap_fill_px > 0) FillGlFrame(T_world_head, o);
}

void PointRenderer::FillGlFrame(const Eigen::Isometry3f& T_world_head, const RenderViewOptions& o) {
  const GlApi& gl = context_->api();
  const int w = context_->width(), h = context_->height();
  const std::size_t pixels = static_cast<std::size_t>(w) * h;
  gl_rgba_.resize(pixels);
  gl_depth_.resize(pixels);
  gl.Finish();
  gl.PixelStorei(kPackAlignment, 1);
  gl.ReadPixels(0, 0, w, h, GL_RGBA, GL_UNSIGNED_BYTE, gl_rgba_.data());
  gl.ReadPixels(0, 0, w, h, kDepthComponent, kFloat, gl_depth_.data());
  for (float& d : gl_depth_) d = EyeDepthFromWindow(d, o);
  if (!gl_pool_) {
    gl_pool_ = std::make_unique<ParallelExecutor>();
    gl_filler_ = std::make_unique<GapFiller>(gl_pool_.get());
  }
  std::vector<Viewport> viewports;
  for (const EyeView& e : EyeViews(T_world_head, o, w, h))
    viewports.push_back({e.x, 0, e.width, e.height});
  GapFillOptions fill;
  fill.max_gap_px = o.gap_fill_px;
  gl_filler_->Fill(fill, w, h, viewports, gl_rgba_.data(), gl_depth_.data());
  context_->ShowRgba(gl_rgba_.data());
}

void PointRenderer::DrawOverlay(const std::vector<OverlayPoint>& points,
                                const Eigen::Isometry3f& T_world_head, const RenderViewOptions& o,
                                float size_px) {
  overlay_staging_.resize(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    Vertex& v = overlay_staging_[i];
    v.x = points[i].position.x(), v.y = points[i].position.y(), v.z = points[i].position.z();
    v.r = points[i].rgb[0], v.g = points[i].rgb[1], v.b = points[i].rgb[2], v.pad = 255;
    v.radius_m = 0.0f;  // every dot size_px
  }
  const GlApi& gl = context_->api();
  gl.BindBuffer(kArrayBuffer, overlay_buffer_);
  gl.BufferData(kArrayBuffer, static_cast<std::ptrdiff_t>(points.size() * sizeof(Vertex)),
                overlay_staging_.data(), kStreamDraw);
  gl.Disable(GL_DEPTH_TEST);
  DrawEyes(overlay_buffer_, T_world_head, o, 0.5f * size_px, points.size());
  gl.Enable(GL_DEPTH_TEST);
}

void PointRenderer::DrawEyes(GLuint buffer, const Eigen::Isometry3f& T_world_head,
                             const RenderViewOptions& o, float min_radius_px, std::size_t count) {
  const GlApi& gl = context_->api();
  gl.Enable(kVertexProgramPointSize);
  gl.Enable(kPointSprite);
  gl.UseProgram(program_);
  gl.BindBuffer(kArrayBuffer, buffer);
  gl.EnableVertexAttribArray(0);
  gl.EnableVertexAttribArray(1);
  gl.EnableVertexAttribArray(2);
  gl.VertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, sizeof(Vertex),
                         reinterpret_cast<const void*>(offsetof(Vertex, x)));
  gl.VertexAttribPointer(1, 3, GL_UNSIGNED_BYTE, GL_TRUE, sizeof(Vertex),
                         reinterpret_cast<const void*>(offsetof(Vertex, r)));
  gl.VertexAttribPointer(2, 1, GL_FLOAT, GL_FALSE, sizeof(Vertex),
                         reinterpret_cast<const void*>(offsetof(Vertex, radius_m)));
  gl.Uniform1f(u_px_, PxPerUnit(context_->height(), o));
  gl.Uniform1f(u_min_radius_px_, min_radius_px);
  gl.Uniform1f(u_max_radius_px_, 0.5f * kMaxSplatPx);
  const std::vector<EyeView> eyes =
      EyeViews(T_world_head, o, context_->width(), context_->height());
  // Each eye's splats stay in its half: a wide point near the middle would otherwise spill into
  // the other eye's image (GL's viewport does not clip fragments).
  if (eyes.size() > 1) gl.Enable(kScissorTest);
  for (const EyeView& e : eyes) {
    gl.UniformMatrix4fv(u_proj_, 1, GL_FALSE, e.proj.data());
    gl.UniformMatrix4fv(u_view_, 1, GL_FALSE, e.view.data());
    gl.Viewport(e.x, 0, e.width, e.height);
    if (eyes.size() > 1) gl.Scissor(e.x, 0, e.width, e.height);
    gl.DrawArrays(GL_POINTS, 0, static_cast<GLsizei>(count));
  }
  if (eyes.size() > 1) gl.Disable(kScissorTest);
  gl.Disable(kPointSprite);
  gl.UseProgram(0);
}

float EyeDepthFromWindow(float window_depth, const RenderViewOptions& o) {
  if (!(window_depth < 1.0f)) return std::numeric_limits<float>::infinity();
  // The inverse of ProjectionGl's depth: z_ndc = 2·window − 1.
  const float n = o.near_m, f = o.far_m, z_ndc = 2.0f * window_depth - 1.0f;
  return 2.0f * f * n / ((f + n) - z_ndc * (f - n));
}

void PointRenderer::ReadEyeDepth(const RenderViewOptions& o, cv::Mat* depth_m) {
  const int w = context_->width(), h = context_->height();
  depth_m->create(h, w, CV_32FC1);
  const float* bottom_first = nullptr;
  if (last_draw_cpu_ && splatter_) {
    bottom_first = splatter_->depth().data();
  } else if (o.gap_fill_px > 0 && gl_depth_.size() == static_cast<std::size_t>(w) * h) {
    bottom_first = gl_depth_.data();  // the filled frame
  } else {
    const GlApi& gl = context_->api();
    gl_depth_.resize(static_cast<std::size_t>(w) * h);
    gl.Finish();
    gl.PixelStorei(kPackAlignment, 1);
    gl.ReadPixels(0, 0, w, h, kDepthComponent, kFloat, gl_depth_.data());
    for (float& d : gl_depth_) d = EyeDepthFromWindow(d, o);
    bottom_first = gl_depth_.data();
  }
  for (int v = 0; v < h; ++v) {
    const float* in = bottom_first + static_cast<std::size_t>(h - 1 - v) * w;
    float* out = depth_m->ptr<float>(v);
    for (int u = 0; u < w; ++u) out[u] = std::isfinite(in[u]) ? in[u] : 0.0f;
  }
}

Status RenderViewOptions::Validate() const {
  FR_RETURN_IF_ERROR(RequireInRange("view.vertical_fov_deg", vertical_fov_deg, 1.0, 179.0));
  FR_RETURN_IF_ERROR(RequireInRange("view.ipd_m", ipd_m, 0.0, 0.2));
  FR_RETURN_IF_ERROR(RequireInRange("view.splat_scale", splat_scale, 0.0, 16.0));
  FR_RETURN_IF_ERROR(RequireInRange("view.voxel_splat_scale", voxel_splat_scale, 0.0, 16.0));
  FR_RETURN_IF_ERROR(RequireInRange("view.gap_fill_px", gap_fill_px, 0, 16));
  FR_RETURN_IF_ERROR(RequirePositive("view.near_m", near_m));
  if (!(far_m > near_m)) return InvalidArgumentError("view.far_m must exceed near_m");
  for (float c : background) FR_RETURN_IF_ERROR(RequireInRange("view.background", c, 0.0, 1.0));
  return Status::Ok();
}

}  // namespace fr::gl
