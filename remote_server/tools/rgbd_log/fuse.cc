// rgbd_log fuse <uri> <out.ply> [--pose track|gt] [--compare-opencv] [--json F]: surfel fusion —
// the map as PLY, ATE/RPE against the source's poses, frames per second, memory.
#include <algorithm>
#include <cstdio>
#include <fstream>
#include <memory>
#include <optional>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/ply_io.h"
#include "core/progress_line.h"
#include "remote_server/reconstruction/reconstruction_run.h"
#include "remote_server/sources/source_factory.h"
#include "remote_server/tools/rgbd_log/commands.h"

namespace fr::rgbd_log {
namespace {

struct FuseArgs {
  std::string uri, out;
  std::string pose = "track", tracker = "model", loss = "huber", prediction = "stable";
  std::string json_out, trajectory_out;
  std::string residual_scales = "measured";
  bool all = false, compare_opencv = false, relocalise = true, feature_recovery = true;
  float rgb_weight = recon::TrackerOptions().rgb_weight;
  std::vector<int> iterations;
  double convergence_step = recon::TrackerOptions().convergence_step;
};

nlohmann::json ErrorJson(const recon::TrajectoryError& e) {
  return {{"poses", e.poses},
          {"ate_rmse_m", e.ate_rmse_m},
          {"ate_mean_m", e.ate_mean_m},
          {"ate_median_m", e.ate_median_m},
          {"ate_max_m", e.ate_max_m},
          {"rpe_translation_rmse_m", e.rpe_translation_rmse_m},
          {"rpe_rotation_rmse_deg", e.rpe_rotation_rmse_deg}};
}

int RunFuse(const FuseArgs& a, const SourceCli& cli) {
  const std::string &uri = a.uri, &out = a.out, &pose = a.pose, &tracker = a.tracker;
  const std::string &loss = a.loss, &prediction = a.prediction;
  const std::string &json_out = a.json_out, &trajectory_out = a.trajectory_out;
  const std::vector<int>& iterations = a.iterations;
  const bool all = a.all, compare_opencv = a.compare_opencv;
  const float rgb_weight = a.rgb_weight;
  const double convergence_step = a.convergence_step;
  auto source = OpenSource(uri, cli.source);
  if (!source.ok()) return Fail(source.status());
  recon::ReconstructionRunOptions o;
  auto mode = recon::PoseModeFromString(pose);
  if (!mode.ok()) return Fail(mode.status().WithContext("--pose"));
  o.fusion.pose = *mode;
  auto backend = recon::TrackerBackendFromString(tracker);
  if (!backend.ok()) return Fail(backend.status().WithContext("--tracker"));
  o.fusion.tracker_backend = *backend;
  o.fusion.tracker.rgb_weight = rgb_weight;
  o.fusion.tracker.use_rgb = rgb_weight > 0.0f;
  if (a.residual_scales != "fixed" && a.residual_scales != "measured") {
    return Fail(InvalidArgumentError("--residual-scales '" + a.residual_scales +
                                     "': expected 'measured' or 'fixed'"));
  }
  o.fusion.tracker.measure_scales = a.residual_scales == "measured";
  o.fusion.relocalise = a.relocalise;
  o.fusion.recover_by_features = a.feature_recovery;
  auto robust = recon::RobustLossFromString(loss);
  if (!robust.ok()) return Fail(robust.status().WithContext("--loss"));
  o.fusion.tracker.loss = *robust;
  if (prediction != "stable" && prediction != "all") {
    return Fail(
        InvalidArgumentError("--prediction '" + prediction + "': expected 'stable' or 'all'"));
  }
  o.fusion.predict_stable_only = prediction == "stable";
  if (!iterations.empty()) {
    if (iterations.size() > 6 ||
        std::any_of(iterations.begin(), iterations.end(), [](int n) { return n < 1 || n > 100; })) {
      return Fail(
          InvalidArgumentError("--iterations: one to six counts in [1, 100], finest level first"));
    }
    o.fusion.tracker.iterations = iterations;
    o.fusion.pyramid.levels = static_cast<int>(iterations.size());  // one level per count
  }
  if (!(convergence_step >= 0.0)) {
    return Fail(InvalidArgumentError("--convergence-step: must be >= 0"));
  }
  o.fusion.tracker.convergence_step = convergence_step;
  o.first = cli.playback.first_frame;
  o.count = cli.playback.frame_count > 0 ? cli.playback.frame_count : 0;
  o.compare_opencv = compare_opencv;
  std::optional<ProgressLine> progress;
  o.progress = [&progress](std::int64_t done, std::int64_t total) {
    if (!progress) progress.emplace("rgbd_log fuse", total);
    progress->Update(done, "frames");
  };
  recon::SurfelFusion fusion(o.fusion);
  auto run = recon::RunReconstruction(source->get(), &fusion, o);
  if (!run.ok()) return Fail(run.status());
  const PointCloud map = fusion.map().ExtractCloud(!all);
  if (const Status s = WritePly(out, map); !s.ok()) return Fail(s);
  std::printf("%s: %zu frames, %lld lost, %lld unreadable; pose %s, tracker %s\n", uri.c_str(),
              run->frames.size(), static_cast<long long>(run->lost),
              static_cast<long long>(run->bad_frames), pose.c_str(), tracker.c_str());
  if (run->relocalised > 0) {
    std::printf("relocalised from a keyframe: %lld frames (%zu keyframes)\n",
                static_cast<long long>(run->relocalised), run->keyframes);
  }
  if (run->feature_tries > 0) {
    std::printf(
        "recovered from the features' motion since the last fused frame: %lld frames (%lld "
        "rejected or suspicious frames tried)\n",
        static_cast<long long>(run->recovered), static_cast<long long>(run->feature_tries));
  }
  if (run->predicted_all > 0) {
    std::printf("tracked against every surfel (too little stable map): %lld frames\n",
                static_cast<long long>(run->predicted_all));
  }
  std::printf("map: %zu surfels (%zu stable), %.1f MB (%.0f bytes/surfel); wrote %zu to %s\n",
              run->surfels, run->stable_surfels, run->memory_bytes / 1e6,
              static_cast<double>(sizeof(recon::Surfel)), map.size(), out.c_str());
  std::printf(
      "speed: %.1f frames/s wall-clock (reading and decoding included%s), %.1f frames/s "
      "tracking + fusion; median ms: pyramid %.1f, predict %.1f, track %.1f, fuse %.1f, total "
      "%.1f; reading %.1f beside them, waited for %.1f\n",
      run->wall_fps, compare_opencv ? ", and the OpenCV comparison" : "", run->fps,
      run->median.pyramid_ms, run->median.predict_ms, run->median.track_ms, run->median.fuse_ms,
      run->median.total_ms, run->median_read_ms, run->median_wait_ms);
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
  if (run->versus_opencv) {
    std::printf(
        "the two trackers against each other: ATE RMSE %.2f cm (max %.2f), RPE %.2f cm / "
        "%.3f deg per frame\n",
        100 * run->versus_opencv->ate_rmse_m, 100 * run->versus_opencv->ate_max_m,
        100 * run->versus_opencv->rpe_translation_rmse_m,
        run->versus_opencv->rpe_rotation_rmse_deg);
  }
  if (!trajectory_out.empty()) {
    // TUM format: timestamp tx ty tz qx qy qz qw (timestamp = source frame index / 30 s).
    std::FILE* f = std::fopen(trajectory_out.c_str(), "w");
    if (f == nullptr) return Fail(IoError(trajectory_out + ": cannot write"));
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
                        {"relocalised", run->relocalised},
                        {"recovered", run->recovered},
                        {"feature_tries", run->feature_tries},
                        {"keyframes", run->keyframes},
                        {"predicted_all", run->predicted_all},
                        {"bad_frames", run->bad_frames},
                        {"fps", run->fps},
                        {"wall_fps", run->wall_fps},
                        {"median_read_ms", run->median_read_ms},
                        {"median_wait_ms", run->median_wait_ms},
                        {"median_ms",
                         {{"pyramid", run->median.pyramid_ms},
                          {"predict", run->median.predict_ms},
                          {"track", run->median.track_ms},
                          {"fuse", run->median.fuse_ms},
                          {"total", run->median.total_ms}}},
                        {"surfels", run->surfels},
                        {"stable_surfels", run->stable_surfels},
                        {"memory_bytes", run->memory_bytes},
                        {"bytes_per_surfel", sizeof(recon::Surfel)}};
    if (run->error) j["trajectory"] = ErrorJson(*run->error);
    if (run->opencv_error) {
      j["opencv"] = ErrorJson(*run->opencv_error);
      j["opencv"]["fps"] = run->opencv_fps;
      j["opencv"]["failures"] = run->opencv_failures;
    }
    if (run->versus_opencv) j["model_vs_opencv"] = ErrorJson(*run->versus_opencv);
    std::ofstream(json_out) << j.dump(2) << "\n";
  }
  return 0;
}

}  // namespace

Subcommand AddFuseCommand(CLI::App* app, SourceCli* cli) {
  auto a = std::make_shared<FuseArgs>();
  auto* fuse =
      app->add_subcommand("fuse", "reconstruct a surfel map; print ATE/RPE, speed, memory");
  fuse->add_option("uri", a->uri, "source URI")->required();
  fuse->add_option("out", a->out, "output .ply file (the map)")->required();
  fuse->add_option("--pose", a->pose, "track (frame-to-model ICP + RGB) | gt (the source's poses)");
  fuse->add_flag("--all", a->all, "write unstable surfels too");
  fuse->add_option("--tracker", a->tracker,
                   "model (frame-to-model ICP + RGB, default) | opencv (RgbdICPOdometry)");
  fuse->add_option("--rgb-weight", a->rgb_weight, "weight of the photometric term (0 = ICP only)");
  fuse->add_option("--residual-scales", a->residual_scales,
                   "measured (default: each frame's from the last tracked frame's residuals) | "
                   "fixed (1 cm ICP, 0.05 luma)");
  fuse->add_flag("--relocalise,!--no-relocalise", a->relocalise,
                 "track a rejected frame again from its most similar keyframe's pose (default on)");
  fuse->add_flag("--feature-recovery,!--no-feature-recovery", a->feature_recovery,
                 "track a frame still rejected again from the motion ORB features measure from "
                 "the last fused frame (default on)");
  fuse->add_option("--loss", a->loss, "the model tracker's robust loss: huber | cauchy | tukey");
  fuse->add_option("--prediction", a->prediction,
                   "what the model tracker aligns with: stable (surfels, default) | all");
  fuse->add_option(
          "--iterations", a->iterations,
          "the model tracker's most Gauss-Newton passes per level, finest first (10,5,4,8); "
          "as many pyramid levels as counts")
      ->delimiter(',');
  fuse->add_option("--convergence-step", a->convergence_step,
                   "stop a level when the step's norm falls below this (default 5e-4)");
  fuse->add_flag("--compare-opencv", a->compare_opencv, "also run OpenCV's RgbdICPOdometry");
  fuse->add_option("--json", a->json_out, "write the figures as JSON");
  fuse->add_option("--trajectory", a->trajectory_out, "write the estimated poses (TUM format)");
  cli->AddTo(fuse);
  return {fuse, [a, cli] { return RunFuse(*a, *cli); }};
}

}  // namespace fr::rgbd_log
