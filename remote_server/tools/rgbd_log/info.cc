// rgbd_log info [--json] <uri>: frames, resolution, intrinsics, depth range, ground truth.
#include <algorithm>
#include <cstdio>
#include <iostream>
#include <memory>
#include <vector>

#include <nlohmann/json.hpp>

#include "remote_server/sources/source_factory.h"
#include "remote_server/tools/rgbd_log/commands.h"

namespace fr::rgbd_log {
namespace {

nlohmann::json IntrinsicsJson(const CameraIntrinsics& k) {
  return {{"width", k.width}, {"height", k.height}, {"fx", k.fx}, {"fy", k.fy}, {"cx", k.cx},
          {"cy", k.cy},       {"k1", k.k1},         {"k2", k.k2}, {"p1", k.p1}, {"p2", k.p2}};
}

int RunInfo(const std::string& uri, const SourceCli& cli, bool json, std::int64_t scan) {
  auto source = OpenSource(uri, cli.source);
  if (!source.ok()) return Fail(source.status());
  const SourceInfo& info = (*source)->info();
  // Depth statistics over `scan` frames spread evenly over the stream (0 = every frame).
  std::int64_t frames_read = 0, bad = 0, valid = 0, total = 0;
  float lo = 0, hi = 0;
  std::vector<std::string> bad_reasons;
  const std::int64_t n = info.frame_count < 0 ? 1 : info.frame_count;
  const std::int64_t step = (scan <= 0 || n <= scan) ? 1 : n / scan;
  for (std::int64_t i = 0; i < n; i += step) {
    auto frame = (*source)->ReadFrame(i);
    if (!frame.ok()) {
      if (frame.status().code() == StatusCode::kOutOfRange) break;
      ++bad;
      bad_reasons.push_back(frame.status().ToString());
      continue;
    }
    const DepthStats s = ComputeDepthStats(frame->depth_m);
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

}  // namespace

Subcommand AddInfoCommand(CLI::App* app, SourceCli* cli) {
  struct Args {
    std::string uri;
    bool json = false;
    std::int64_t scan = 30;
  };
  auto args = std::make_shared<Args>();
  auto* sub = app->add_subcommand("info", "print frames, resolution, intrinsics, depth range");
  sub->add_option("uri", args->uri, "source URI")->required();
  sub->add_flag("--json", args->json, "machine-readable output");
  sub->add_option("--scan", args->scan,
                  "frames to scan for depth statistics (0 = all, default 30)");
  cli->AddTo(sub, false);
  return {sub, [args, cli] { return RunInfo(args->uri, *cli, args->json, args->scan); }};
}

}  // namespace fr::rgbd_log
