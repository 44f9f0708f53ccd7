#include "bench/render_eval.h"

#include <cmath>
#include <filesystem>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/clock.h"
#include "core/files.h"
#include "core/units.h"
#include "core/validate.h"
#include "foveation/condition.h"
#include "foveation/foveated_sampler.h"
#include "remote_server/sources/back_projection.h"
#include "remote_server/sources/source_factory.h"
#include "user_client/render/render_context.h"

namespace fr::bench {
namespace {

struct Rendered {
  cv::Mat rgb;
  std::size_t points = 0;
  Summary draw_ms;
};

StatusOr<Rendered> Render(gl::RenderContext* context, gl::PointRenderer* renderer,
                          const PointCloud& cloud, const foveation::Gaze& gaze,
                          const std::string& condition_name, const Eigen::Isometry3f& head,
                          const gl::RenderViewOptions& view, int repeats) {
  FR_ASSIGN_OR_RETURN(foveation::Condition condition, foveation::ParseCondition(condition_name));
  foveation::FoveatedSampler sampler(foveation::FoveationOptions{});
  foveation::FoveatedFrame frame;
  sampler.Run(cloud, gaze, condition, &frame);
  std::vector<gl::RenderRegion> regions;
  Rendered out;
  for (const auto& r : frame.regions) {
    regions.push_back({&r.cloud, static_cast<float>(r.voxel_size_m)});
    out.points += r.cloud.size();
  }
  renderer->Upload(regions, view);
  std::vector<double> ms;
  for (int i = 0; i < std::max(1, repeats); ++i) {
    StageTimer t;
    renderer->Draw(head, view);
    context->ReadRgb(&out.rgb);  // waits for the frame: the draw is done when it returns
    ms.push_back(t.ElapsedMs());
  }
  out.draw_ms = Summarise(ms);
  return out;
}

}  // namespace

cv::Mat CoveredMask(const cv::Mat& rgb, const std::array<float, 3>& background) {
  const cv::Scalar bg(std::lround(background[0] * 255), std::lround(background[1] * 255),
                      std::lround(background[2] * 255));
  cv::Mat is_bg;
  cv::inRange(rgb, bg - cv::Scalar(1, 1, 1), bg + cv::Scalar(1, 1, 1), is_bg);
  cv::Mat covered;
  cv::bitwise_not(is_bg, covered);
  return covered;
}

StatusOr<RenderEvalResult> EvaluateRendering(const RenderEvalOptions& o) {
  FR_RETURN_IF_ERROR(o.Validate());
  FR_ASSIGN_OR_RETURN(auto source, OpenSource(o.source));
  FR_ASSIGN_OR_RETURN(RgbdFrame frame, source->ReadFrame(o.frame));
  PointCloud cloud;
  BackProjector(frame.intrinsics).Project(frame, {}, &cloud);
  // The eye at the camera, looking along its axis; the head is the camera.
  const Eigen::Isometry3f head =
      frame.T_world_camera ? frame.T_world_camera->cast<float>() : Eigen::Isometry3f::Identity();
  foveation::Gaze gaze;
  gaze.origin_m = head.translation();
  gaze.direction = head.linear().col(2).normalized();
  FR_ASSIGN_OR_RETURN(auto context, gl::CreateOffscreenContext(o.width, o.height));
  FR_ASSIGN_OR_RETURN(auto renderer, gl::PointRenderer::Create(context.get()));
  FR_RETURN_IF_ERROR(MakeDirectories(o.save_dir, "--save"));
  auto save = [&](const std::string& name, const cv::Mat& rgb) {
    if (o.save_dir.empty()) return;
    cv::Mat bgr;
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    cv::imwrite((std::filesystem::path(o.save_dir) / (name + ".png")).string(), bgr);
  };
  RenderEvalResult result;
  FR_ASSIGN_OR_RETURN(Rendered reference, Render(context.get(), renderer.get(), cloud, gaze, "FREF",
                                                 head, o.view, o.timing_repeats));
  const cv::Mat reference_covered = CoveredMask(reference.rgb, o.view.background);
  result.reference_points = reference.points;
  result.reference_covered_px = static_cast<std::size_t>(cv::countNonZero(reference_covered));
  result.reference_draw_ms = reference.draw_ms;
  save("FREF", reference.rgb);
  for (const std::string& c : o.conditions) {
    FR_ASSIGN_OR_RETURN(Rendered r, Render(context.get(), renderer.get(), cloud, gaze, c, head,
                                           o.view, o.timing_repeats));
    const cv::Mat covered = CoveredMask(r.rgb, o.view.background);
    cv::Mat holes;
    cv::bitwise_and(reference_covered, ~covered, holes);
    RenderEvalRow row;
    row.condition = c;
    row.points = r.points;
    row.covered_px = static_cast<std::size_t>(cv::countNonZero(covered));
    row.hole_px = static_cast<std::size_t>(cv::countNonZero(holes));
    row.hole_fraction = result.reference_covered_px > 0
                            ? static_cast<double>(row.hole_px) / result.reference_covered_px
                            : 0.0;
    row.draw_ms = r.draw_ms;
    result.rows.push_back(row);
    save(c, r.rgb);
  }
  return result;
}

StatusOr<std::vector<SeamRow>> MeasureSeams(const std::string& condition_name, int width,
                                            int height, const gl::RenderViewOptions& view,
                                            double ring_deg) {
  FR_ASSIGN_OR_RETURN(foveation::Condition condition, foveation::ParseCondition(condition_name));
  // A wall at z = 2 m, ±2.5 m, sampled every 3 mm (0.09° apart: finer than a pixel at both 720×800
  // and 1440×1600), mid grey: every band boundary up to ~50° crosses it.
  PointCloud wall;
  const float step = 0.003f;
  for (float y = -2.5f; y <= 2.5f; y += step) {
    for (float x = -2.5f; x <= 2.5f; x += step) {
      wall.positions.emplace_back(x, y, 2.0f);
      wall.colours_rgb.push_back({160, 160, 160});
    }
  }
  foveation::Gaze gaze;  // at the origin, along +z
  FR_ASSIGN_OR_RETURN(auto context, gl::CreateOffscreenContext(width, height));
  FR_ASSIGN_OR_RETURN(auto renderer, gl::PointRenderer::Create(context.get()));
  FR_ASSIGN_OR_RETURN(Rendered r, Render(context.get(), renderer.get(), wall, gaze, condition_name,
                                         Eigen::Isometry3f::Identity(), view, 1));
  cv::Mat grey;
  cv::cvtColor(r.rgb, grey, cv::COLOR_RGB2GRAY);
  // Each pixel's eccentricity from the view's optical axis (the gaze).
  const double f = height / (2.0 * std::tan(DegToRad(view.vertical_fov_deg) / 2.0));
  const double cx = (width - 1) / 2.0, cy = (height - 1) / 2.0;
  std::vector<SeamRow> rows;
  for (double b : condition.bounds_deg) {
    double sum_in = 0, sum_out = 0;
    std::size_t n_in = 0, n_out = 0;
    for (int v = 0; v < height; ++v) {
      const auto* row = grey.ptr<std::uint8_t>(v);
      for (int u = 0; u < width; ++u) {
        const double e = RadToDeg(std::atan(std::hypot(u - cx, v - cy) / f));
        if (e >= b - ring_deg && e < b) sum_in += row[u], ++n_in;
        if (e > b && e <= b + ring_deg) sum_out += row[u], ++n_out;
      }
    }
    if (n_in == 0 || n_out == 0) continue;  // the boundary is outside the view
    SeamRow s;
    s.bound_deg = b;
    s.inside = sum_in / n_in;
    s.outside = sum_out / n_out;
    s.jump = s.inside > 0 ? (s.outside - s.inside) / s.inside : 0.0;
    rows.push_back(s);
  }
  return rows;
}

Status RenderEvalOptions::Validate() const {
  FR_RETURN_IF_ERROR(RequireNonNegative("--frame", static_cast<double>(frame)));
  FR_RETURN_IF_ERROR(RequireInRange("--width", width, 16, 16384));
  FR_RETURN_IF_ERROR(RequireInRange("--height", height, 16, 16384));
  FR_RETURN_IF_ERROR(view.Validate());
  if (conditions.empty()) return InvalidArgumentError("--conditions: at least one");
  return RequireInRange("timing_repeats", timing_repeats, 1, 10000);
}

}  // namespace fr::bench
