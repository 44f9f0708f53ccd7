// fr_gaze_eval: how far the foveated gaze is from the true gaze when a frame is shown, per
// prediction method, for one gaze trace and a latency model (bench/gaze_eval.h, docs/gaze.md).
//   fr_gaze_eval --gaze vive:../shared/gaze/htc_vive_pro_eye/TESTNA01_2D_Fist3.csv
//                --latency-ms 50 --json out.json [--out dir]
//   fr_gaze_eval --gaze scanpath --latency-from stats.json --json out.json
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <CLI/CLI.hpp>

#include "bench/gaze_eval.h"
#include "bench/gaze_masking.h"
#include "core/files.h"
#include "core/log_cli.h"
#include "gaze/gaze_source.h"

extern char** environ;

namespace {

int Fail(const fr::Status& s) {
  std::fprintf(stderr, "fr_gaze_eval: %s\n", s.ToString().c_str());
  return 1;
}

fr::Status WriteFile(const std::filesystem::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  out.close();
  if (!out) return fr::IoError(path.string() + ": cannot write");
  return fr::Status::Ok();
}

// gnuplot on `script` (no shell: the paths are arguments); false when it is missing or fails.
bool RunGnuplot(const std::string& script) {
  pid_t pid = 0;
  const char* argv[] = {"gnuplot", script.c_str(), nullptr};
  if (posix_spawnp(&pid, "gnuplot", nullptr, nullptr, const_cast<char* const*>(argv), environ) !=
      0) {
    return false;
  }
  int status = 0;
  if (waitpid(pid, &status, 0) != pid) return false;
  return WIFEXITED(status) && WEXITSTATUS(status) == 0;
}

std::string PlotScript(const fr::bench::GazeEvalResult& r, const std::string& dir) {
  std::ostringstream gp;
  gp << "set terminal pngcairo noenhanced size 1400,500\nset output '" << dir
     << "/gaze_error.png'\n"
     << "set datafile separator ','\nset key top right\nset xlabel 'time (s)'\n"
     << "set ylabel 'error at display (deg)'\nset yrange [0:*]\n"
     << "set title '" << r.trace_name << ": gaze error at display, latency "
     << (r.options.frames.empty()
             ? std::to_string(static_cast<int>(r.options.latency_s * 1e3)) + " ms"
             : std::string("from a recorded run"))
     << " (saccades shaded; dashed: 5 deg fovea)'\n";
  int id = 1;
  for (const auto& s : r.events.saccades()) {
    gp << "set object " << id++ << " rect from " << s.start_s << ", graph 0 to "
       << std::max(s.end_s, s.start_s + 0.004)
       << ", graph 1 fc rgb '#ffd0d0' fs solid 0.6 noborder behind\n";
    // The suppression after the landing: frames displayed here are not visible either.
    gp << "set object " << id++ << " rect from " << std::max(s.end_s, s.start_s + 0.004)
       << ", graph 0 to " << s.end_s + r.options.suppression_after_landing_s
       << ", graph 1 fc rgb '#ffecec' fs solid 0.6 noborder behind\n";
  }
  gp << "plot ";
  for (std::size_t i = 0; i < r.methods.size(); ++i) {
    gp << (i ? ", " : "") << "'" << dir << "/gaze_frames.csv' using 1:" << 6 + 2 * i
       << " with lines lw 1.5 title '" << fr::gaze::PredictionMethodName(r.methods[i].method)
       << "'";
  }
  // The widened fovea of the methods that widen (5° + their uncertainty), dotted.
  for (std::size_t i = 0; i < r.methods.size(); ++i) {
    if (r.methods[i].fovea_area_factor_mean <= 1.0) continue;
    gp << ", '" << dir << "/gaze_frames.csv' using 1:(5+$" << 7 + 2 * i
       << ") with lines dt 3 lw 1 title '" << fr::gaze::PredictionMethodName(r.methods[i].method)
       << ": widened fovea'";
  }
  gp << ", 5 with lines dt 2 lc rgb 'black' title ''\n";
  return gp.str();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"fr_gaze_eval: gaze-to-photon error of gaze prediction on a gaze trace"};
  std::string gaze_spec, latency_from, json_path, out_dir, methods = "none,velocity,saccade";
  double latency_ms = 50.0, horizon_ms = -1.0, duration_s = 60.0;
  fr::bench::GazeEvalOptions o;
  app.add_option("--gaze", gaze_spec, "vive:<file> | csv:<file> | scanpath[:seed] | fixed")
      ->required();
  app.add_option("--latency-ms", latency_ms, "fixed gaze-to-photon latency (default 50)");
  app.add_option("--latency-from", latency_from,
                 "per-frame latencies of a recorded run (user_client --stats-json)");
  app.add_option("--display-rate", o.display_rate_hz, "frames per second displayed (default 30)");
  app.add_option("--gaze-rate", o.gaze_rate_hz, "Gaze messages per second (default 120)");
  app.add_option("--horizon-ms", horizon_ms,
                 "prediction horizon (default: the latency, or the recorded median)");
  app.add_option("--condition", o.condition, "banded condition for the fovea and acuity (F2)");
  app.add_option("--methods", methods, "comma-separated: none, velocity, saccade");
  double suppression_ms = o.suppression_after_landing_s * 1e3;
  app.add_option("--suppression-ms", suppression_ms,
                 "saccadic suppression after a landing: frames displayed from a saccade's onset "
                 "until this long after it lands are not visible (default 50)")
      ->check(CLI::Range(0.0, 500.0));
  app.add_option("--fovea-margin-deg", o.predictor.fovea_margin_deg,
                 "a constant widening of the fovea, every method (user_client --fovea-margin-deg)")
      ->check(CLI::Range(0.0, 10.0));
  app.add_option(
         "--blink-uncertainty-deg", o.predictor.blink_uncertainty_deg,
         "saccade: the widening while the eye is shut, decaying after it reopens (default 6)")
      ->check(CLI::Range(0.0, 10.0));
  app.add_flag("--latency-margin", o.predictor.latency_margin,
               "a fovea margin that follows the horizon: the p95 fixation drift over it "
               "(0.53° + 10.7°/s · H, at most 3°), every method");
  app.add_flag("--onset-widening", o.predictor.widen_on_suspected_onset,
               "saccade: widen on a single fast interval before the onset is confirmed");
  app.add_option("--duration", duration_s, "seconds of a synthetic gaze (scanpath, fixed)");
  std::string mask_eye, masked_path;
  std::uint64_t mask_seed = 1;
  app.add_option("--mask-eye", mask_eye,
                 "vive: only — evaluate the log with this eye lost throughout and the other losing "
                 "blinks, 100-800 ms dropouts and flickers (bench/gaze_masking.h): left | right")
      ->check(CLI::IsMember({"left", "right"}));
  app.add_option("--mask-seed", mask_seed, "the masking's random seed (default 1)");
  fr::bench::EyeMaskOptions mask;
  app.add_option("--mask-blinks", mask.blinks_per_s, "blinks a second on the other eye (0.25)");
  app.add_option("--mask-dropouts", mask.dropouts_per_s,
                 "100-800 ms dropouts a second on the other eye (0.35)");
  app.add_option("--mask-flicker", mask.flicker_probability,
                 "probability of a single lost sample on the other eye (0.1)");
  app.add_option("--write-masked", masked_path, "keep the masked log in this file");
  bool eye_in_head = false;
  app.add_flag("--eye-in-head", eye_in_head,
               "evaluate the eye-in-head gaze, ignoring a Vive log's head poses (by default the "
               "world gaze: head pose times eye-in-head direction)");
  app.add_option("--json", json_path, "write the results as JSON");
  app.add_option("--out", out_dir, "write table, per-frame CSV and plot into this directory");
  fr::log::AddLogLevelOption(&app);
  CLI11_PARSE(app, argc, argv);

  o.latency_s = latency_ms * 1e-3;
  o.horizon_s = horizon_ms < 0 ? -1.0 : horizon_ms * 1e-3;
  o.methods.clear();
  std::stringstream ms(methods);
  for (std::string m; std::getline(ms, m, ',');) {
    auto method = fr::gaze::PredictionMethodFromString(m);
    if (!method.ok()) return Fail(method.status().WithContext("--methods"));
    o.methods.push_back(*method);
  }
  if (o.methods.empty()) return Fail(fr::InvalidArgumentError("--methods: none given"));
  if (!latency_from.empty()) {
    std::ifstream in(latency_from);
    if (!in) return Fail(fr::NotFoundError(latency_from + ": cannot open"));
    const nlohmann::json stats = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
    if (stats.is_discarded()) return Fail(fr::MalformedError(latency_from + ": not JSON"));
    auto frames = fr::bench::FrameLatenciesFromStats(stats, latency_from);
    if (!frames.ok()) return Fail(frames.status());
    o.frames = std::move(frames).value();
  }
  o.suppression_after_landing_s = suppression_ms * 1e-3;
  if (!mask_eye.empty()) {
    if (gaze_spec.rfind("vive:", 0) != 0)
      return Fail(fr::InvalidArgumentError("--mask-eye: needs a vive:<file> trace"));
    const std::string file = gaze_spec.substr(5);
    std::ifstream in(file, std::ios::binary);
    if (!in) return Fail(fr::NotFoundError(file + ": cannot open (--gaze)"));
    std::ostringstream text;
    text << in.rdbuf();
    mask.lost_throughout = mask_eye == "left" ? fr::bench::EyeMaskOptions::Eye::kLeft
                                              : fr::bench::EyeMaskOptions::Eye::kRight;
    mask.seed = mask_seed;
    auto masked = fr::bench::MaskViveLog(text.str(), mask, file);
    if (!masked.ok()) return Fail(masked.status());
    if (masked_path.empty()) {
      masked_path = (std::filesystem::temp_directory_path() /
                     ("fr_gaze_masked_" + std::to_string(getpid()) + ".csv"))
                        .string();
    }
    if (const fr::Status s = WriteFile(masked_path, masked->text); !s.ok()) return Fail(s);
    std::printf("masked: the %s eye lost throughout, %.0f %% of the other's rows lost\n",
                mask_eye.c_str(), 100 * masked->lost_fraction);
    gaze_spec = "vive:" + masked_path;
  }
  auto trace = fr::GazeTraceFromSpec(gaze_spec, duration_s, 120.0);
  if (!trace.ok()) return Fail(trace.status().WithContext("--gaze"));
  auto result = fr::bench::EvaluateGaze(eye_in_head ? *trace : fr::gaze::WorldGazeTrace(*trace), o);
  if (!result.ok()) return Fail(result.status());
  result->trace_name = gaze_spec.substr(gaze_spec.find_last_of("/:") + 1);

  const std::string table = fr::bench::GazeEvalTable(*result);
  const auto& t = result->trace;
  std::string eyes;
  if (t.eyes) {
    char text[160];
    std::snprintf(text, sizeof(text),
                  " (rows: %zu binocular, %zu left eye only, %zu right eye "
                  "only, %zu lost)",
                  t.eyes->binocular, t.eyes->left_only, t.eyes->right_only, t.eyes->lost);
    eyes = text;
  }
  std::printf(
      "%s: %.1f s, %.0f %% valid%s, %.0f %% short losses bridged, %zu saccades (%.1f/s, median "
      "%.1f°, peak %.0f °/s); horizon %.0f ms\n%s",
      result->trace_name.c_str(), t.duration_s, 100 * t.valid_fraction, eyes.c_str(),
      100 * t.short_loss_fraction, t.saccades, t.saccades_per_s, t.median_amplitude_deg,
      t.median_peak_speed_deg_s, result->horizon_s * 1e3, table.c_str());
  if (!json_path.empty()) {
    const fr::Status s = WriteFile(json_path, fr::bench::GazeEvalToJson(*result).dump(2) + "\n");
    if (!s.ok()) return Fail(s);
  }
  if (!out_dir.empty()) {
    if (const fr::Status s = fr::MakeDirectories(out_dir, "--out"); !s.ok()) return Fail(s);
    const std::string dir = std::filesystem::absolute(out_dir).string();
    for (const auto& [name, text] : {std::pair<std::string, std::string>{"gaze_table.md", table},
                                     {"gaze_frames.csv", fr::bench::GazeEvalFramesCsv(*result)},
                                     {"saccades.csv", fr::bench::GazeEvalSaccadesCsv(*result)},
                                     {"gaze_error.gp", PlotScript(*result, dir)}}) {
      const fr::Status s = WriteFile(std::filesystem::path(dir) / name, text);
      if (!s.ok()) return Fail(s);
    }
    if (!RunGnuplot(dir + "/gaze_error.gp"))
      std::fprintf(stderr, "fr_gaze_eval: gnuplot missing or failed; script in %s\n", dir.c_str());
  }
  return 0;
}
