// rgbd_log: inspect, convert, export and back-project any RGB-D source.
//
//   rgbd_log info [--json] <uri>          frames, resolution, intrinsics, depth range, ground truth
//   rgbd_log convert <uri> <out.klg>      record any source as an ElasticFusion .klg log
//   rgbd_log export <uri> <dir>           write any source in the ICL-NUIM / TUM layout
//   rgbd_log cloud <uri> --frame N <out.ply>   back-projected coloured cloud (world frame if posed)
//   rgbd_log fuse <uri> <out.ply> [--pose track|gt] [--compare-opencv] [--json F]
//                                         surfel fusion: the map as PLY, ATE/RPE, fps, memory
//   rgbd_log objects <uri> [--detector-model M] [--every N] [--json F] [--save-dir D]
//                                         object layer: what is detected and segmented, and how
//                                         fast
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/ply_io.h"
#include "core/progress_line.h"
#include "remote_server/objects/object_pipeline.h"
#include "remote_server/reconstruction/reconstruction_run.h"
#include "remote_server/sources/back_projection.h"
#include "remote_server/sources/klg_log.h"
#include "remote_server/sources/source_factory.h"
#include "remote_server/sources/tum_layout_writer.h"
#include "remote_server/tools/source_cli.h"

namespace {

int Fail(const fr::Status& s) {
  std::fprintf(stderr, "rgbd_log: %s\n", s.ToString().c_str());
  return 1;
}

void LogSkip(const fr::Status& s) {
  std::fprintf(stderr, "rgbd_log: skipped bad frame: %s\n", s.ToString().c_str());
}

nlohmann::json IntrinsicsJson(const fr::CameraIntrinsics& k) {
  return {{"width", k.width}, {"height", k.height}, {"fx", k.fx}, {"fy", k.fy}, {"cx", k.cx},
          {"cy", k.cy},       {"k1", k.k1},         {"k2", k.k2}, {"p1", k.p1}, {"p2", k.p2}};
}

int RunInfo(const std::string& uri, const fr::SourceCli& cli, bool json, std::int64_t scan) {
  auto source = fr::OpenSource(uri, cli.source);
  if (!source.ok()) return Fail(source.status());
  const fr::SourceInfo& info = (*source)->info();
  // Depth statistics over `scan` frames spread evenly over the stream (0 = every frame).
  std::int64_t frames_read = 0, bad = 0, valid = 0, total = 0;
  float lo = 0, hi = 0;
  std::vector<std::string> bad_reasons;
  const std::int64_t n = info.frame_count < 0 ? 1 : info.frame_count;
  const std::int64_t step = (scan <= 0 || n <= scan) ? 1 : n / scan;
  for (std::int64_t i = 0; i < n; i += step) {
    auto frame = (*source)->ReadFrame(i);
    if (!frame.ok()) {
      if (frame.status().code() == fr::StatusCode::kOutOfRange) break;
      ++bad;
      bad_reasons.push_back(frame.status().ToString());
      continue;
    }
    const fr::DepthStats s = fr::ComputeDepthStats(frame->depth_m);
    if (s.valid_pixels > 0) {
      lo = frames_read == 0 || lo == 0 ? s.min_m : std::min(lo, s.min_m);
      hi = std::max(hi, s.max_m);
    }
    valid += s.valid_pixels;
    total += s.total_pixels;
    ++frames_read;
  }
  const double valid_fraction = total > 0 ? static_cast<double>(valid) / total : 0.0;
  if (json) {
    nlohmann::json j = {{"uri", info.uri},
                        {"kind", info.kind},
                        {"frames", info.frame_count},
                        {"width", info.intrinsics.width},
                        {"height", info.intrinsics.height},
                        {"intrinsics", IntrinsicsJson(info.intrinsics)},
                        {"rate_hz", info.nominal_rate_hz},
                        {"has_ground_truth", info.has_ground_truth},
                        {"frames_scanned", frames_read},
                        {"bad_frames", bad},
                        {"bad_frame_errors", bad_reasons},
                        {"depth_min_m", lo},
                        {"depth_max_m", hi},
                        {"valid_depth_fraction", valid_fraction}};
    std::cout << j.dump(2) << "\n";
  } else {
    std::printf("source        %s (%s)\n", info.uri.c_str(), info.kind.c_str());
    std::printf("frames        %lld%s\n", static_cast<long long>(info.frame_count),
                info.frame_count < 0 ? " (live)" : "");
    std::printf("resolution    %dx%d at %.2f Hz\n", info.intrinsics.width, info.intrinsics.height,
                info.nominal_rate_hz);
    std::printf("intrinsics    %s\n", info.intrinsics.ToString().c_str());
    std::printf("ground truth  %s\n", info.has_ground_truth ? "yes" : "no");
    std::printf("depth range   %.3f .. %.3f m over %lld scanned frames (%.1f %% valid pixels)\n",
                lo, hi, static_cast<long long>(frames_read), 100.0 * valid_fraction);
    std::printf("bad frames    %lld\n", static_cast<long long>(bad));
    for (const auto& r : bad_reasons) std::printf("  %s\n", r.c_str());
  }
  return 0;
}

int RunConvertOrExport(const std::string& uri, const std::string& out, const fr::SourceCli& cli,
                       bool to_klg) {
  auto source = fr::OpenSource(uri, cli.source);
  if (!source.ok()) return Fail(source.status());
  const auto& k = (*source)->info().intrinsics;
  std::unique_ptr<fr::KlgWriter> klg;
  std::unique_ptr<fr::TumLayoutWriter> tum;
  if (to_klg) {
    auto w = fr::KlgWriter::Create(out, k);
    if (!w.ok()) return Fail(w.status());
    klg = std::move(w).value();
  } else {
    auto w = fr::TumLayoutWriter::Create(out, k);
    if (!w.ok()) return Fail(w.status());
    tum = std::move(w).value();
  }
  fr::SourcePlayer player(source->get(), cli.playback, LogSkip);
  while (true) {
    auto frame = player.Next();
    if (!frame.ok()) {
      if (frame.status().code() == fr::StatusCode::kOutOfRange) break;
      return Fail(frame.status());
    }
    const fr::Status s = to_klg ? klg->Append(*frame) : tum->Append(*frame);
    if (!s.ok()) return Fail(s);
  }
  if (klg) {
    const fr::Status s = klg->Close();
    if (!s.ok()) return Fail(s);
  }
  std::printf("wrote %lld frames to %s (%lld bad frames skipped)\n",
              static_cast<long long>(player.stats().frames_delivered), out.c_str(),
              static_cast<long long>(player.stats().frames_skipped));
  return 0;
}

int RunCloud(const std::string& uri, std::int64_t frame_index, const std::string& out,
             const fr::SourceCli& cli) {
  auto source = fr::OpenSource(uri, cli.source);
  if (!source.ok()) return Fail(source.status());
  auto frame = (*source)->ReadFrame(frame_index);
  if (!frame.ok()) return Fail(frame.status());
  fr::BackProjector projector(frame->intrinsics);
  fr::PointCloud cloud;
  projector.Project(*frame, {}, &cloud);
  const fr::Status s = fr::WritePly(out, cloud);
  if (!s.ok()) return Fail(s);
  std::printf("wrote %zu points of frame %lld (%s frame) to %s\n", cloud.size(),
              static_cast<long long>(frame_index), frame->T_world_camera ? "world" : "camera",
              out.c_str());
  return 0;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// A false-colour PNG of the instance map with each object's id (and class) at its box.
void SaveObjectsPng(const fr::objects::FrameObjects& o, const cv::Mat& rgb,
                    const std::string& path) {
  cv::Mat vis;
  cv::cvtColor(rgb, vis, cv::COLOR_RGB2BGR);
  for (std::size_t k = 1; k < o.instances.size(); ++k) {
    const auto& inst = o.instances[k];
    const cv::Scalar colour((37 * inst.id) % 255, (91 * inst.id) % 255, (173 * inst.id) % 255);
    cv::Mat overlay(vis.size(), vis.type(), colour);
    overlay.copyTo(vis, o.instance_map == static_cast<int>(k));
    std::string label = std::to_string(inst.id);
    if (inst.kind == fr::objects::ObjectKind::kSemantic) label += " " + inst.class_name;
    cv::rectangle(vis, inst.box, colour, 1);
    cv::putText(vis, label, inst.box.tl() + cv::Point(2, 12), cv::FONT_HERSHEY_SIMPLEX, 0.4,
                cv::Scalar(255, 255, 255), 1);
  }
  cv::imwrite(path, vis);
}

int RunObjects(const std::string& uri, const fr::SourceCli& cli, const std::string& model,
               int every, const std::string& json_out, const std::string& save_dir) {
  auto source = fr::OpenSource(uri, cli.source);
  if (!source.ok()) return Fail(source.status());
  fr::objects::ObjectPipelineOptions o;
  o.detector.model_path = model;
  o.synchronous_detection = true;  // every sampled frame is detected (a survey, not a stream)
  auto pipeline = fr::objects::ObjectPipeline::Create(o);
  if (!pipeline.ok()) return Fail(pipeline.status().WithContext("--detector-model"));
  if (!save_dir.empty()) std::filesystem::create_directories(save_dir);
  struct ClassStats {
    int detections = 0, frames = 0;
    double confidence = 0;
  };
  std::map<std::string, ClassStats> classes;
  std::vector<double> seg_ms, merge_ms, detect_ms, instances, semantic, structure;
  std::int64_t frames = 0, bad = 0;
  const std::int64_t total = (*source)->info().frame_count;
  const std::int64_t first = cli.playback.first_frame;
  const std::int64_t end = cli.playback.frame_count > 0 ? first + cli.playback.frame_count : total;
  for (std::int64_t i = first; end < 0 || i < end; i += std::max(1, every)) {
    auto frame = (*source)->ReadFrame(i);
    if (!frame.ok()) {
      if (frame.status().code() == fr::StatusCode::kOutOfRange) break;
      LogSkip(frame.status());
      ++bad;
      continue;
    }
    auto objects = (*pipeline)->Process(*frame);
    if (!objects.ok()) return Fail(objects.status());
    ++frames;
    seg_ms.push_back(objects->segmentation_ms);
    merge_ms.push_back(objects->merge_ms);
    detect_ms.push_back((*pipeline)->last_detect_ms());
    instances.push_back(static_cast<double>(objects->instances.size() - 1));
    int sem = 0, str = 0;
    std::map<std::string, int> seen;
    for (const auto& inst : objects->instances) {
      sem += inst.kind == fr::objects::ObjectKind::kSemantic;
      str += inst.kind == fr::objects::ObjectKind::kStructure;
      if (inst.kind != fr::objects::ObjectKind::kSemantic) continue;
      auto& c = classes[inst.class_name];
      ++c.detections;
      c.confidence += inst.confidence;
      ++seen[inst.class_name];
    }
    for (const auto& [name, n] : seen) ++classes[name].frames;
    semantic.push_back(sem);
    structure.push_back(str);
    if (!save_dir.empty()) {
      SaveObjectsPng(*objects, frame->rgb,
                     save_dir + "/objects_" + std::to_string(frame->index) + ".png");
    }
  }
  std::printf("%s: %lld frames sampled (every %d), %lld unreadable; detector %s\n", uri.c_str(),
              static_cast<long long>(frames), every, static_cast<long long>(bad),
              model.empty() ? "none (geometric only)" : model.c_str());
  std::printf("median ms: geometric segmentation %.1f, detection %.1f, merge + ids %.1f\n",
              Median(seg_ms), Median(detect_ms), Median(merge_ms));
  std::printf("objects / frame (median): %.0f, of which semantic %.0f, structure %.0f\n",
              Median(instances), Median(semantic), Median(structure));
  std::printf("| class | frames with it | instances | mean confidence |\n|---|---|---|---|\n");
  nlohmann::json jc = nlohmann::json::object();
  for (const auto& [name, c] : classes) {
    std::printf("| %s | %d | %d | %.2f |\n", name.c_str(), c.frames, c.detections,
                c.confidence / std::max(1, c.detections));
    jc[name] = {{"frames", c.frames},
                {"instances", c.detections},
                {"mean_confidence", c.confidence / std::max(1, c.detections)}};
  }
  if (!json_out.empty()) {
    nlohmann::json j = {{"uri", uri},
                        {"frames", frames},
                        {"every", every},
                        {"detector", model},
                        {"median_segmentation_ms", Median(seg_ms)},
                        {"median_detection_ms", Median(detect_ms)},
                        {"median_merge_ms", Median(merge_ms)},
                        {"median_objects_per_frame", Median(instances)},
                        {"classes", jc}};
    std::ofstream(json_out) << j.dump(2) << "\n";
  }
  return 0;
}

nlohmann::json ErrorJson(const fr::recon::TrajectoryError& e) {
  return {{"poses", e.poses},
          {"ate_rmse_m", e.ate_rmse_m},
          {"ate_mean_m", e.ate_mean_m},
          {"ate_median_m", e.ate_median_m},
          {"ate_max_m", e.ate_max_m},
          {"rpe_translation_rmse_m", e.rpe_translation_rmse_m},
          {"rpe_rotation_rmse_deg", e.rpe_rotation_rmse_deg}};
}

int RunFuse(const std::string& uri, const std::string& out, const fr::SourceCli& cli,
            const std::string& pose, bool all, bool compare_opencv, const std::string& json_out,
            const std::string& trajectory_out, float rgb_weight, const std::string& tracker,
            const std::string& loss, const std::string& prediction,
            const std::vector<int>& iterations, double convergence_step) {
  auto source = fr::OpenSource(uri, cli.source);
  if (!source.ok()) return Fail(source.status());
  fr::recon::ReconstructionRunOptions o;
  auto mode = fr::recon::PoseModeFromString(pose);
  if (!mode.ok()) return Fail(mode.status().WithContext("--pose"));
  o.fusion.pose = *mode;
  auto backend = fr::recon::TrackerBackendFromString(tracker);
  if (!backend.ok()) return Fail(backend.status().WithContext("--tracker"));
  o.fusion.tracker_backend = *backend;
  o.fusion.tracker.rgb_weight = rgb_weight;
  o.fusion.tracker.use_rgb = rgb_weight > 0.0f;
  auto robust = fr::recon::RobustLossFromString(loss);
  if (!robust.ok()) return Fail(robust.status().WithContext("--loss"));
  o.fusion.tracker.loss = *robust;
  if (prediction != "stable" && prediction != "all") {
    return Fail(
        fr::InvalidArgumentError("--prediction '" + prediction + "': expected 'stable' or 'all'"));
  }
  o.fusion.predict_stable_only = prediction == "stable";
  if (!iterations.empty()) {
    if (iterations.size() > 3 ||
        std::any_of(iterations.begin(), iterations.end(), [](int n) { return n < 1 || n > 100; })) {
      return Fail(fr::InvalidArgumentError(
          "--iterations: one to three counts in [1, 100], finest level first"));
    }
    o.fusion.tracker.iterations = iterations;
  }
  if (!(convergence_step >= 0.0)) {
    return Fail(fr::InvalidArgumentError("--convergence-step: must be >= 0"));
  }
  o.fusion.tracker.convergence_step = convergence_step;
  o.first = cli.playback.first_frame;
  o.count = cli.playback.frame_count > 0 ? cli.playback.frame_count : 0;
  o.compare_opencv = compare_opencv;
  std::optional<fr::ProgressLine> progress;
  o.progress = [&progress](std::int64_t done, std::int64_t total) {
    if (!progress) progress.emplace("rgbd_log fuse", total);
    progress->Update(done, "frames");
  };
  fr::recon::SurfelFusion fusion(o.fusion);
  auto run = fr::recon::RunReconstruction(source->get(), &fusion, o);
  if (!run.ok()) return Fail(run.status());
  const fr::PointCloud map = fusion.map().ExtractCloud(!all);
  if (const fr::Status s = fr::WritePly(out, map); !s.ok()) return Fail(s);
  std::printf("%s: %zu frames, %lld lost, %lld unreadable; pose %s, tracker %s\n", uri.c_str(),
              run->frames.size(), static_cast<long long>(run->lost),
              static_cast<long long>(run->bad_frames), pose.c_str(), tracker.c_str());
  if (run->predicted_all > 0) {
    std::printf("tracked against every surfel (too little stable map): %lld frames\n",
                static_cast<long long>(run->predicted_all));
  }
  std::printf("map: %zu surfels (%zu stable), %.1f MB (%.0f bytes/surfel); wrote %zu to %s\n",
              run->surfels, run->stable_surfels, run->memory_bytes / 1e6,
              static_cast<double>(sizeof(fr::recon::Surfel)), map.size(), out.c_str());
  std::printf(
      "speed: %.1f frames/s (tracking + fusion); median ms: pyramid %.1f, predict %.1f, track "
      "%.1f, "
      "fuse %.1f, total %.1f\n",
      run->fps, run->median.pyramid_ms, run->median.predict_ms, run->median.track_ms,
      run->median.fuse_ms, run->median.total_ms);
  if (run->error) {
    std::printf(
        "trajectory vs source poses: ATE RMSE %.2f cm (median %.2f, max %.2f), RPE %.2f cm / %.3f "
        "deg per frame\n",
        100 * run->error->ate_rmse_m, 100 * run->error->ate_median_m, 100 * run->error->ate_max_m,
        100 * run->error->rpe_translation_rmse_m, run->error->rpe_rotation_rmse_deg);
  } else {
    std::printf("trajectory: the source has no poses for every frame, no ATE\n");
  }
  if (run->opencv_error) {
    std::printf(
        "OpenCV RgbdICPOdometry (frame-to-frame): ATE RMSE %.2f cm, RPE %.2f cm / %.3f deg, %.1f "
        "frames/s, %lld failures\n",
        100 * run->opencv_error->ate_rmse_m, 100 * run->opencv_error->rpe_translation_rmse_m,
        run->opencv_error->rpe_rotation_rmse_deg, run->opencv_fps,
        static_cast<long long>(run->opencv_failures));
  }
  if (!trajectory_out.empty()) {
    // TUM format: timestamp tx ty tz qx qy qz qw (timestamp = source frame index / 30 s).
    std::FILE* f = std::fopen(trajectory_out.c_str(), "w");
    if (f == nullptr) return Fail(fr::IoError(trajectory_out + ": cannot write"));
    for (std::size_t i = 0; i < run->estimate.size(); ++i) {
      const Eigen::Quaterniond q(run->estimate[i].linear());
      const Eigen::Vector3d t = run->estimate[i].translation();
      std::fprintf(f, "%.6f %.6f %.6f %.6f %.6f %.6f %.6f %.6f\n", run->frames[i] / 30.0, t.x(),
                   t.y(), t.z(), q.x(), q.y(), q.z(), q.w());
    }
    std::fclose(f);
  }
  if (!json_out.empty()) {
    nlohmann::json j = {{"source", uri},
                        {"pose", pose},
                        {"frames", run->frames.size()},
                        {"lost", run->lost},
                        {"predicted_all", run->predicted_all},
                        {"bad_frames", run->bad_frames},
                        {"fps", run->fps},
                        {"median_ms",
                         {{"pyramid", run->median.pyramid_ms},
                          {"predict", run->median.predict_ms},
                          {"track", run->median.track_ms},
                          {"fuse", run->median.fuse_ms},
                          {"total", run->median.total_ms}}},
                        {"surfels", run->surfels},
                        {"stable_surfels", run->stable_surfels},
                        {"memory_bytes", run->memory_bytes},
                        {"bytes_per_surfel", sizeof(fr::recon::Surfel)}};
    if (run->error) j["trajectory"] = ErrorJson(*run->error);
    if (run->opencv_error) {
      j["opencv"] = ErrorJson(*run->opencv_error);
      j["opencv"]["fps"] = run->opencv_fps;
      j["opencv"]["failures"] = run->opencv_failures;
    }
    std::ofstream(json_out) << j.dump(2) << "\n";
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"rgbd_log: inspect, convert, export and back-project RGB-D sources"};
  app.require_subcommand(1);
  fr::SourceCli cli;
  std::string uri, out;
  bool json = false;
  std::int64_t scan = 30, frame_index = 0;

  auto* info = app.add_subcommand("info", "print frames, resolution, intrinsics, depth range");
  info->add_option("uri", uri, "source URI")->required();
  info->add_flag("--json", json, "machine-readable output");
  info->add_option("--scan", scan, "frames to scan for depth statistics (0 = all, default 30)");
  cli.AddTo(info, false);

  auto* convert = app.add_subcommand("convert", "record a source as a .klg log");
  convert->add_option("uri", uri, "source URI")->required();
  convert->add_option("out", out, "output .klg file")->required();
  cli.AddTo(convert);

  auto* exporter = app.add_subcommand("export", "write a source in the ICL-NUIM/TUM layout");
  exporter->add_option("uri", uri, "source URI")->required();
  exporter->add_option("dir", out, "output directory")->required();
  cli.AddTo(exporter);

  auto* cloud = app.add_subcommand("cloud", "write one frame's back-projected cloud as PLY");
  cloud->add_option("uri", uri, "source URI")->required();
  cloud->add_option("--frame", frame_index, "frame index")->required();
  cloud->add_option("out", out, "output .ply file")->required();
  cli.AddTo(cloud, false);

  auto* fuse = app.add_subcommand("fuse", "reconstruct a surfel map; print ATE/RPE, speed, memory");
  std::string pose = "track", json_out, trajectory_out;
  bool all = false, compare_opencv = false;
  fuse->add_option("uri", uri, "source URI")->required();
  fuse->add_option("out", out, "output .ply file (the map)")->required();
  fuse->add_option("--pose", pose, "track (frame-to-model ICP + RGB) | gt (the source's poses)");
  fuse->add_flag("--all", all, "write unstable surfels too");
  std::string tracker = "model";
  fuse->add_option("--tracker", tracker,
                   "model (frame-to-model ICP + RGB, default) | opencv (RgbdICPOdometry)");
  float rgb_weight = fr::recon::TrackerOptions().rgb_weight;
  fuse->add_option("--rgb-weight", rgb_weight, "weight of the photometric term (0 = ICP only)");
  std::string loss = "huber";
  fuse->add_option("--loss", loss, "the model tracker's robust loss: huber | cauchy | tukey");
  std::string prediction = "stable";
  fuse->add_option("--prediction", prediction,
                   "what the model tracker aligns with: stable (surfels, default) | all");
  std::vector<int> iterations;
  fuse->add_option("--iterations", iterations,
                   "the model tracker's Gauss-Newton iterations per level, finest first (2,2,2)")
      ->delimiter(',');
  double convergence_step = fr::recon::TrackerOptions().convergence_step;
  fuse->add_option("--convergence-step", convergence_step,
                   "stop a level when the step's norm falls below this (default 1e-6)");
  fuse->add_flag("--compare-opencv", compare_opencv, "also run OpenCV's RgbdICPOdometry");
  fuse->add_option("--json", json_out, "write the figures as JSON");
  fuse->add_option("--trajectory", trajectory_out, "write the estimated poses (TUM format)");
  cli.AddTo(fuse);

  auto* objects = app.add_subcommand("objects", "segment and detect objects; print what is found");
  std::string model, save_dir;
  int every = 10;
  objects->add_option("uri", uri, "source URI")->required();
  objects->add_option("--detector-model", model,
                      "Darknet model directory or .onnx (none = geometric segments only)");
  objects->add_option("--every", every, "sample every n-th frame (default 10)");
  objects->add_option("--json", json_out, "write the figures as JSON");
  objects->add_option("--save-dir", save_dir, "write a labelled PNG per sampled frame");
  cli.AddTo(objects);

  CLI11_PARSE(app, argc, argv);
  const fr::Status s = cli.Finish();
  if (!s.ok()) return Fail(s);
  if (*info) return RunInfo(uri, cli, json, scan);
  if (*convert) return RunConvertOrExport(uri, out, cli, true);
  if (*exporter) return RunConvertOrExport(uri, out, cli, false);
  if (*objects) return RunObjects(uri, cli, model, every, json_out, save_dir);
  if (*fuse)
    return RunFuse(uri, out, cli, pose, all, compare_opencv, json_out, trajectory_out, rgb_weight,
                   tracker, loss, prediction, iterations, convergence_step);
  return RunCloud(uri, frame_index, out, cli);
}
