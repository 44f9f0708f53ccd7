// fr_render_eval: each condition's render of one source frame against the truth (cracks, spill,
// PSNR and SSIM per band of the visual field) from each viewer pose, or against its reference
// render (--reference fref: the older hole measure), with its drawing time; and the seam profile
// across band boundaries on a flat wall (bench/render_eval.h, docs/rendering.md).
//   fr_render_eval --source icl:../shared/datasets/icl_nuim_livingroom1 --frame 100
//                  --width 720 --height 800 --poses camera,nearer:0.5,offaxis:30
//                  [--stereo] [--save out/render] [--json out.json]
//                  [--conditions F2,FOV,MERG_FOV
//                   --detector-model ../shared/models/yolo-fastest-1.1-xl]
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "bench/render_eval.h"
#include "core/log_cli.h"

int main(int argc, char** argv) {
  CLI::App app{"fr_render_eval: holes, seams and drawing time of the client's renderer"};
  fr::bench::RenderEvalOptions o;
  std::string conditions = "F1,F2,F3,continuous", json_path, seam_condition = "F2";
  app.add_option("--source", o.source, "source URI (default synthetic)");
  app.add_option("--frame", o.frame, "frame index (default 0)");
  app.add_option("--width", o.width, "render width (default 720)");
  app.add_option("--height", o.height, "render height (default 800)");
  app.add_option("--fov", o.view.vertical_fov_deg, "vertical field of view, degrees (110)");
  app.add_flag("--stereo", o.view.stereo, "both eyes side by side (--width is both together)");
  std::string poses = "camera";
  app.add_option("--poses", poses,
                 "comma-separated viewer poses: camera, nearer:<m>, offaxis:<deg>, first, "
                 "scanpath[:<seed>[@<s>]] (camera)");
  app.add_option("--reference", o.reference,
                 "truth (every condition, FREF too, against what the eye would see) | fref (holes "
                 "against each condition's reference render)");
  app.add_option("--splat-scale", o.view.splat_scale,
                 "a raw sample's disc radius over its capture spacing")
      ->capture_default_str();
  app.add_option("--voxel-splat-scale", o.view.voxel_splat_scale,
                 "a voxel sample's disc radius over its voxel")
      ->capture_default_str();
  app.add_flag("!--no-splat-blend", o.view.splat_blend, "the nearest disc's colour, no blend");
  app.add_option("--gap-fill-px", o.view.gap_fill_px, "largest gap filled, pixels (0 = off)")
      ->capture_default_str();
  std::string rasteriser = "auto";
  app.add_option("--rasteriser", rasteriser, "auto (the CPU splatter on software GL) | gl | cpu");
  app.add_option("--conditions", conditions,
                 "comma-separated conditions (F1,F2,F3,continuous); object conditions (FOV, "
                 "SEMA_FOV, ...) are counted against their objects untouched");
  app.add_option("--detector-model", o.detector_model,
                 "object conditions: COCO detector (Darknet directory or .onnx); none = "
                 "geometric segments only");
  app.add_option("--repeats", o.timing_repeats, "draws timed per condition (10)");
  app.add_option("--seam-condition", seam_condition, "condition of the seam test (F2)");
  app.add_option("--save", o.save_dir, "write every render as PNG into this directory");
  app.add_option("--json", json_path, "write the results as JSON");
  fr::log::AddLogLevelOption(&app);
  CLI11_PARSE(app, argc, argv);
  auto parsed_rasteriser = fr::gl::RasteriserFromString(rasteriser);
  if (!parsed_rasteriser.ok()) {
    std::fprintf(stderr, "fr_render_eval: %s\n", parsed_rasteriser.status().ToString().c_str());
    return 1;
  }
  o.view.rasteriser = *parsed_rasteriser;
  o.conditions.clear();
  std::stringstream cs(conditions);
  for (std::string c; std::getline(cs, c, ',');) o.conditions.push_back(c);
  o.poses.clear();
  std::stringstream ps(poses);
  for (std::string p; std::getline(ps, p, ',');) o.poses.push_back(p);

  auto r = fr::bench::EvaluateRendering(o);
  if (!r.ok()) {
    std::fprintf(stderr, "fr_render_eval: %s\n", r.status().ToString().c_str());
    return 1;
  }
  auto seams = fr::bench::MeasureSeams(seam_condition, o.width, o.height, o.view);
  if (!seams.ok()) {
    std::fprintf(stderr, "fr_render_eval: seams: %s\n", seams.status().ToString().c_str());
    return 1;
  }
  std::printf("%s frame %lld, %d x %d%s, splat scale %.2f; FREF: %zu points, draw %.1f ms median\n",
              o.source.c_str(), static_cast<long long>(o.frame), o.width, o.height,
              o.view.stereo ? " (stereo)" : "", o.view.splat_scale, r->reference_points,
              r->reference_draw_ms.median);
  nlohmann::json j = {{"source", o.source},
                      {"frame", o.frame},
                      {"width", o.width},
                      {"height", o.height},
                      {"stereo", o.view.stereo},
                      {"reference", o.reference},
                      {"splat_scale", o.view.splat_scale},
                      {"reference_covered_px", r->reference_covered_px},
                      {"reference_draw_ms", r->reference_draw_ms.median}};
  auto pct = [](double f) { return 100.0 * f; };
  if (o.reference == "truth") {
    std::printf(
        "| pose | condition | points | cracks %% fovea | cracks %% view | spill %% view | PSNR dB "
        "fovea | PSNR dB view | SSIM fovea | SSIM view | draw ms median / p95 |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|\n");
  } else {
    std::printf(
        "| pose | condition | points | reference | holes %% of the reference's covered pixels | "
        "draw ms median / p95 |\n|---|---|---|---|---|---|\n");
  }
  for (const auto& row : r->rows) {
    const auto& fovea = row.band("fovea");
    const auto& view = row.band("view");
    if (o.reference == "truth") {
      std::printf(
          "| %s | %s | %zu | %.2f | %.2f | %.2f | %.2f | %.2f | %.4f | %.4f | %.1f / %.1f |\n",
          row.pose.c_str(), row.condition.c_str(), row.points, pct(fovea.crack_fraction),
          pct(view.crack_fraction), pct(view.spill_fraction), fovea.psnr_db, view.psnr_db,
          fovea.ssim, view.ssim, row.draw_ms.median, row.draw_ms.p95);
    } else {
      char holes[48] = "- (the reference shows nothing)";
      if (row.reference_covered_px > 0) {
        std::snprintf(holes, sizeof holes, "%.2f", pct(row.hole_fraction));
      }
      std::printf("| %s | %s | %zu | %s | %s | %.1f / %.1f |\n", row.pose.c_str(),
                  row.condition.c_str(), row.points, row.reference.c_str(), holes,
                  row.draw_ms.median, row.draw_ms.p95);
    }
    nlohmann::json bands = nlohmann::json::array();
    for (const auto& q : row.quality) {
      bands.push_back({{"band", q.band.name},
                       {"truth_px", q.truth_px},
                       {"crack_px", q.crack_px},
                       {"spill_px", q.spill_px},
                       {"crack_fraction", q.crack_fraction},
                       {"spill_fraction", q.spill_fraction},
                       {"psnr_db", std::isfinite(q.psnr_db) ? q.psnr_db : 999.0},
                       {"ssim", q.ssim}});
    }
    j["rows"].push_back({{"pose", row.pose},
                         {"condition", row.condition},
                         {"points", row.points},
                         {"reference", row.reference},
                         {"reference_covered_px", row.reference_covered_px},
                         {"hole_fraction", row.hole_fraction},
                         {"bands", bands},
                         {"draw_ms_median", row.draw_ms.median},
                         {"draw_ms_p95", row.draw_ms.p95}});
  }
  std::printf(
      "\nseams (%s, flat wall, gaze at its centre):\n| bound ° | inside | outside | jump %% |\n"
      "|---|---|---|---|\n",
      seam_condition.c_str());
  for (const auto& s : *seams) {
    std::printf("| %.0f | %.1f | %.1f | %+.1f |\n", s.bound_deg, s.inside, s.outside, 100 * s.jump);
    j["seams"].push_back({{"bound_deg", s.bound_deg},
                          {"inside", s.inside},
                          {"outside", s.outside},
                          {"jump", s.jump}});
  }
  if (!json_path.empty()) {
    std::ofstream out(json_path);
    out << j.dump(2) << "\n";
    if (!out) {
      std::fprintf(stderr, "fr_render_eval: %s: cannot write\n", json_path.c_str());
      return 1;
    }
  }
  return 0;
}
