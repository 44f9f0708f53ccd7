#include "bench/render_eval.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/clock.h"
#include "core/files.h"
#include "core/units.h"
#include "core/validate.h"
#include "foveation/condition.h"
#include "gaze/gaze_source.h"
#include "remote_server/objects/object_pipeline.h"
#include "remote_server/objects/object_scene.h"
#include "remote_server/sources/back_projection.h"
#include "remote_server/sources/source_factory.h"
#include "remote_server/sources/synthetic_source.h"
#include "remote_server/streaming/frame_encoder.h"
#include "user_client/decoder_pool.h"
#include "user_client/render/render_context.h"

namespace fr::bench {
namespace {

struct Rendered {
  cv::Mat rgb;
  cv::Mat depth_m;
  std::size_t points = 0;
  Summary draw_ms;
};

// The server's points for one condition as the client decodes them: FrameEncoder (the sampler of
// the plain conditions, the per-object path of the object conditions) with the raw codec, then
// the client's DecoderPool.
class ServerPoints {
 public:
  StatusOr<DecodedFrame> Foveate(const SceneFrame& scene, const foveation::Gaze& gaze,
                                 const std::string& condition_name) {
    FR_ASSIGN_OR_RETURN(foveation::Condition condition, foveation::ParseCondition(condition_name));
    FrameEncoderOptions options;
    options.codec = codec::CodecId::kRaw;
    FrameEncoder encoder(options, &pool_);
    EncodedFrame encoded;
    FR_RETURN_IF_ERROR(encoder.Encode(scene, gaze, condition, &encoded));
    AssembledFrame assembled;
    assembled.frame_id = encoded.frame_id;
    assembled.region_count = static_cast<std::uint16_t>(encoded.chunks.size());
    assembled.chunks = std::move(encoded.chunks);
    assembled.complete = true;
    DecodedFrame decoded;
    decoder_.Decode(assembled, &decoded);
    for (const auto& r : decoded.regions) {
      if (!r.status.ok()) return r.status.WithContext(condition_name + " region");
    }
    return decoded;
  }

 private:
  ParallelExecutor pool_{2};
  DecoderPool decoder_{2};
};

StatusOr<Rendered> Render(gl::RenderContext* context, gl::PointRenderer* renderer,
                          ServerPoints* server, const SceneFrame& scene,
                          const foveation::Gaze& gaze, const std::string& condition_name,
                          const Eigen::Isometry3f& head, const gl::RenderViewOptions& view,
                          int repeats) {
  FR_ASSIGN_OR_RETURN(const DecodedFrame decoded, server->Foveate(scene, gaze, condition_name));
  std::vector<gl::RenderRegion> regions;
  Rendered out;
  for (const auto& r : decoded.regions) {
    regions.push_back({&r.cloud, r.voxel_size_m, r.capture_spacing});
    out.points += r.cloud.size();
  }
  renderer->Upload(regions, view, head);
  std::vector<double> ms;
  for (int i = 0; i < std::max(1, repeats); ++i) {
    StageTimer t;
    renderer->Draw(head, view);
    context->ReadRgb(&out.rgb);  // waits for the frame: the draw is done when it returns
    ms.push_back(t.ElapsedMs());
  }
  out.draw_ms = Summarise(ms);
  renderer->ReadEyeDepth(view, &out.depth_m);
  return out;
}

bool UsesObjects(const std::vector<std::string>& conditions) {
  for (const std::string& c : conditions) {
    auto parsed = foveation::ParseCondition(c);
    if (parsed.ok() && parsed->objects != foveation::ObjectSelection::kNone) return true;
  }
  return false;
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

StatusOr<std::string> ReferenceCondition(const std::string& condition_name) {
  FR_ASSIGN_OR_RETURN(const foveation::Condition c, foveation::ParseCondition(condition_name));
  if (c.objects == foveation::ObjectSelection::kNone ||
      c.kind == foveation::ConditionKind::kReference) {
    return std::string("FREF");
  }
  switch (c.objects) {
    case foveation::ObjectSelection::kSemantic:
      return std::string("SEMA");
    case foveation::ObjectSelection::kGeometric:
      return std::string("GEOM");
    case foveation::ObjectSelection::kMerged:
      return std::string("MERG");
    default:
      return std::string("REF");
  }
}

StatusOr<ViewerPose> ParseViewerPose(const std::string& spec, const Eigen::Isometry3f& capture,
                                     const Eigen::Isometry3f& first, float axis_depth_m) {
  ViewerPose p;
  p.name = spec;
  const std::size_t colon = spec.find(':');
  const std::string kind = spec.substr(0, colon);
  const std::string arg = colon == std::string::npos ? "" : spec.substr(colon + 1);
  auto number = [&](double* v) {
    char* end = nullptr;
    *v = std::strtod(arg.c_str(), &end);
    return !arg.empty() && end != nullptr && *end == '\0' && std::isfinite(*v);
  };
  auto along_axis = [](const Eigen::Isometry3f& T) { return T.linear().col(2).normalized(); };
  if (kind == "camera" && arg.empty()) {
    p.T_world_head = capture;
  } else if (kind == "first" && arg.empty()) {
    p.T_world_head = first;
  } else if (kind == "nearer") {
    double d = 0;
    if (!number(&d) || d < -10 || d > 10) {
      return InvalidArgumentError("--poses: nearer:<metres in [-10, 10]>, got '" + spec + "'");
    }
    p.T_world_head = capture;
    p.T_world_head.translation() += static_cast<float>(d) * along_axis(capture);
  } else if (kind == "offaxis") {
    double deg = 0;
    if (!number(&deg) || std::abs(deg) > 90) {
      return InvalidArgumentError("--poses: offaxis:<degrees in [-90, 90]>, got '" + spec + "'");
    }
    // A turn about the capture's vertical (its y axis) through the surface point on its axis:
    // that point stays on the turned axis.
    const Eigen::Vector3f target = capture.translation() + axis_depth_m * along_axis(capture);
    const Eigen::Matrix3f turn =
        Eigen::AngleAxisf(static_cast<float>(DegToRad(deg)), capture.linear().col(1).normalized())
            .toRotationMatrix();
    p.T_world_head.linear() = turn * capture.linear();
    p.T_world_head.translation() = target + turn * (capture.translation() - target);
  } else if (kind == "scanpath") {
    const std::size_t at = arg.find('@');
    ScanpathOptions so;
    double t_s = 1.0;
    try {
      if (!arg.empty()) so.seed = static_cast<std::uint32_t>(std::stoul(arg.substr(0, at)));
      if (at != std::string::npos) t_s = std::stod(arg.substr(at + 1));
    } catch (const std::exception&) {
      return InvalidArgumentError("--poses: scanpath[:<seed>[@<seconds>]], got '" + spec + "'");
    }
    if (!(t_s >= 0.0)) return InvalidArgumentError("--poses: '" + spec + "': negative time");
    p.T_world_head = first;
    p.gaze_direction = ScanpathGazeSource(first, so).Sample(t_s).direction.normalized();
    return p;
  } else {
    return InvalidArgumentError("--poses: '" + spec +
                                "' is not camera, first, nearer:<m>, offaxis:<deg> or "
                                "scanpath[:<seed>[@<s>]]");
  }
  p.gaze_direction = along_axis(p.T_world_head);
  return p;
}

const BandQuality& RenderEvalRow::band(const std::string& name) const {
  for (const BandQuality& q : quality)
    if (q.band.name == name) return q;
  static const BandQuality none;
  return none;
}

namespace {

// The depth of the surface on the frame's optical axis: the median valid depth of the 21×21
// pixels around the principal point (1 m when there is none).
float AxisDepth(const RgbdFrame& frame) {
  std::vector<float> d;
  const int cu = static_cast<int>(frame.intrinsics.cx), cv_ = static_cast<int>(frame.intrinsics.cy);
  for (int v = std::max(0, cv_ - 10); v <= std::min(frame.height() - 1, cv_ + 10); ++v)
    for (int u = std::max(0, cu - 10); u <= std::min(frame.width() - 1, cu + 10); ++u)
      if (const float z = frame.depth_m.at<float>(v, u); z > 0.0f) d.push_back(z);
  if (d.empty()) return 1.0f;
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return d[d.size() / 2];
}

// The truth of one viewer pose: the synthetic room ray cast where the capture saw it, a recorded
// frame's depth mesh otherwise.
TruthImage TruthFor(RgbdSource* source, const RgbdFrame& frame,
                    const std::vector<gl::EyeView>& eyes, const RenderEvalOptions& o) {
  if (const auto* synthetic = dynamic_cast<const SyntheticSource*>(source)) {
    const double t_s = synthetic->SceneTimeS(frame.index);
    TruthImage truth = RayCastTruth(synthetic->scene(), t_s, eyes, o.width, o.height);
    CaptureVisibility capture;
    capture.T_world_camera = frame.T_world_camera->cast<float>();
    capture.intrinsics = frame.intrinsics;
    cv::Mat rgb;
    synthetic->scene().Render(t_s, *frame.T_world_camera, frame.intrinsics, &rgb,
                              &capture.exact_depth_m, nullptr);
    capture.measured_depth_m = frame.depth_m;
    MaskByCaptureVisibility(eyes, capture, &truth);
    return truth;
  }
  return DepthMeshTruth(frame, eyes, o.width, o.height, o.mesh);
}

}  // namespace

StatusOr<RenderEvalResult> EvaluateRendering(const RenderEvalOptions& o) {
  FR_RETURN_IF_ERROR(o.Validate());
  FR_ASSIGN_OR_RETURN(auto source, OpenSource(o.source));
  FR_ASSIGN_OR_RETURN(RgbdFrame frame, source->ReadFrame(o.frame));
  FR_ASSIGN_OR_RETURN(const RgbdFrame first_frame, source->ReadFrame(0));
  SceneFrame scene;
  scene.frame_id = static_cast<std::uint64_t>(o.frame + 1);
  scene.T_world_camera = frame.T_world_camera;
  std::vector<std::uint32_t> pixels;
  const BackProjector projector(frame.intrinsics);
  projector.Project(frame, {}, &scene.cloud, &pixels);
  scene.capture_spacing = projector.Spacing(frame, {});
  if (UsesObjects(o.conditions)) {
    objects::ObjectPipelineOptions object_options;
    object_options.detector.model_path = o.detector_model;
    object_options.synchronous_detection = true;
    FR_ASSIGN_OR_RETURN(auto pipeline, objects::ObjectPipeline::Create(object_options));
    FR_ASSIGN_OR_RETURN(const objects::FrameObjects fo, pipeline->Process(frame));
    scene.objects = std::make_shared<objects::SceneObjects>(objects::MakeSceneObjects(fo, pixels));
  }
  const Eigen::Isometry3f capture =
      frame.T_world_camera ? frame.T_world_camera->cast<float>() : Eigen::Isometry3f::Identity();
  const Eigen::Isometry3f first = first_frame.T_world_camera
                                      ? first_frame.T_world_camera->cast<float>()
                                      : Eigen::Isometry3f::Identity();
  FR_ASSIGN_OR_RETURN(auto context, gl::CreateOffscreenContext(o.width, o.height));
  FR_ASSIGN_OR_RETURN(auto renderer, gl::PointRenderer::Create(context.get()));
  FR_RETURN_IF_ERROR(MakeDirectories(o.save_dir, "--save"));
  auto save = [&](const std::string& name, const cv::Mat& rgb) {
    if (o.save_dir.empty()) return;
    cv::Mat bgr;
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    std::string file = name;
    std::replace(file.begin(), file.end(), ':', '_');
    std::replace(file.begin(), file.end(), '@', '_');
    cv::imwrite((std::filesystem::path(o.save_dir) / (file + ".png")).string(), bgr);
  };
  ServerPoints server;
  const std::vector<FieldBand> bands = FieldBands();
  RenderEvalResult result;
  for (std::size_t pi = 0; pi < o.poses.size(); ++pi) {
    FR_ASSIGN_OR_RETURN(const ViewerPose pose,
                        ParseViewerPose(o.poses[pi], capture, first, AxisDepth(frame)));
    foveation::Gaze gaze;
    gaze.origin_m = pose.T_world_head.translation();
    gaze.direction = pose.gaze_direction;
    const std::vector<gl::EyeView> eyes =
        gl::EyeViews(pose.T_world_head, o.view, o.width, o.height);
    const TruthImage truth = TruthFor(source.get(), frame, eyes, o);
    const cv::Mat eccentricity = EccentricityImage(eyes, o.width, o.height, gaze.direction);
    result.truth_covered_px.push_back(truth.covered_px());
    save(pose.name + "_truth", truth.rgb);
    auto render = [&](const std::string& c, int repeats) {
      return Render(context.get(), renderer.get(), &server, scene, gaze, c, pose.T_world_head,
                    o.view, repeats);
    };
    FR_ASSIGN_OR_RETURN(Rendered reference, render("FREF", o.timing_repeats));
    if (pi == 0) {
      result.reference_points = reference.points;
      result.reference_covered_px =
          static_cast<std::size_t>(cv::countNonZero(CoveredMask(reference.rgb, o.view.background)));
      result.reference_draw_ms = reference.draw_ms;
    }
    // Covered masks of the hole measure's references, each rendered once per pose.
    std::map<std::string, cv::Mat> reference_covered = {
        {"FREF", CoveredMask(reference.rgb, o.view.background)}};
    std::map<std::string, cv::Mat> selection_of;  // object selections' truth masks
    std::vector<std::string> conditions = o.conditions;
    if (o.reference == "truth" &&
        std::find(conditions.begin(), conditions.end(), "FREF") == conditions.end()) {
      conditions.insert(conditions.begin(), "FREF");  // the untouched cloud, against the truth too
    }
    for (const std::string& c : conditions) {
      FR_ASSIGN_OR_RETURN(const std::string ref_name, ReferenceCondition(c));
      if (reference_covered.count(ref_name) == 0) {
        FR_ASSIGN_OR_RETURN(Rendered ref, render(ref_name, 1));
        reference_covered[ref_name] = CoveredMask(ref.rgb, o.view.background);
      }
      const cv::Mat& ref_covered = reference_covered[ref_name];
      FR_ASSIGN_OR_RETURN(
          Rendered r, c == "FREF" ? StatusOr<Rendered>(reference) : render(c, o.timing_repeats));
      const cv::Mat covered = CoveredMask(r.rgb, o.view.background);
      cv::Mat holes;
      cv::bitwise_and(ref_covered, ~covered, holes);
      RenderEvalRow row;
      row.pose = pose.name;
      row.condition = c;
      row.reference = ref_name;
      row.points = r.points;
      row.covered_px = static_cast<std::size_t>(cv::countNonZero(covered));
      row.hole_px = static_cast<std::size_t>(cv::countNonZero(holes));
      row.reference_covered_px = static_cast<std::size_t>(cv::countNonZero(ref_covered));
      row.hole_fraction = row.reference_covered_px > 0
                              ? static_cast<double>(row.hole_px) / row.reference_covered_px
                              : 0.0;
      // An object condition that selects objects is held to the truth where its selection lies:
      // the pixels where its selection drawn untouched (without the gap fill, which would add
      // what the selection's own points do not cover) shows the truth's surface. What it leaves
      // out is no crack.
      TruthImage selected;
      const bool selects = ref_name != "FREF" && ref_name != "REF";
      if (selects) {
        if (selection_of.count(ref_name) == 0) {
          gl::RenderViewOptions unfilled = o.view;
          unfilled.gap_fill_px = 0;
          FR_ASSIGN_OR_RETURN(Rendered ref, Render(context.get(), renderer.get(), &server, scene,
                                                   gaze, ref_name, pose.T_world_head, unfilled, 1));
          cv::Mat on_surface = ref.depth_m > 0.0f;
          cv::Mat near = cv::abs(ref.depth_m - truth.depth_m) <=
                         truth.depth_m * o.comparison.depth_relative_tolerance +
                             o.comparison.depth_absolute_tolerance_m;
          selection_of[ref_name] = on_surface & near;
        }
        selected.rgb = truth.rgb.clone();
        selected.depth_m = truth.depth_m.clone();
        selected.depth_m.setTo(0.0f, selection_of[ref_name] == 0);
      }
      row.quality = CompareWithTruth(selects ? selected : truth, {r.rgb, r.depth_m}, eccentricity,
                                     bands, o.comparison);
      row.draw_ms = r.draw_ms;
      result.rows.push_back(row);
      save(pose.name + "_" + c, r.rgb);
    }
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
  SceneFrame scene;
  scene.cloud = std::move(wall);
  ServerPoints server;
  FR_ASSIGN_OR_RETURN(Rendered r, Render(context.get(), renderer.get(), &server, scene, gaze,
                                         condition_name, Eigen::Isometry3f::Identity(), view, 1));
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
  if (poses.empty()) return InvalidArgumentError("--poses: at least one");
  if (reference != "truth" && reference != "fref") {
    return InvalidArgumentError("--reference must be truth or fref, got '" + reference + "'");
  }
  FR_RETURN_IF_ERROR(RequireInRange("mesh.max_relative_step", mesh.max_relative_step, 1e-4, 1.0));
  return RequireInRange("timing_repeats", timing_repeats, 1, 10000);
}

}  // namespace fr::bench
