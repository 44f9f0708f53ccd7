// rgbd_log: inspect, convert, export and back-project any RGB-D source.
//
//   rgbd_log info [--json] <uri>          frames, resolution, intrinsics, depth range, ground truth
//   rgbd_log convert <uri> <out.klg>      record any source as an ElasticFusion .klg log
//   rgbd_log export <uri> <dir>           write any source in the ICL-NUIM / TUM layout
//   rgbd_log cloud <uri> --frame N <out.ply>   back-projected coloured cloud (world frame if posed)
#include <cstdio>
#include <iostream>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "core/ply_io.h"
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
              static_cast<long long>(frame_index),
              frame->T_world_camera ? "world" : "camera", out.c_str());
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

  CLI11_PARSE(app, argc, argv);
  const fr::Status s = cli.Finish();
  if (!s.ok()) return Fail(s);
  if (*info) return RunInfo(uri, cli, json, scan);
  if (*convert) return RunConvertOrExport(uri, out, cli, true);
  if (*exporter) return RunConvertOrExport(uri, out, cli, false);
  return RunCloud(uri, frame_index, out, cli);
}
