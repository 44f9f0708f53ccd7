// fr_bench: the thesis' experiments as one command.
//
//   fr_bench --source icl:../shared/datasets/icl_nuim_livingroom1 --conditions F0,F1,F2,F3,FREF
//            --positions 5 --frames 400 --mode raw --streams single --seed 1 --out out/bench
//   fr_bench --quick --out out/quick            (a short smoke run on the synthetic scene)
//   fr_bench --source icl:../shared/datasets/icl_nuim_livingroom1
//            --conditions REF,SEMA,GEOM,MERG,FOV,SEMA_FOV,GEOM_FOV,MERG_FOV
//            --detector-model ../shared/models/yolo-fastest-1.1-xl   (thesis Tables 4.1–4.8)
//   fr_bench --clients 1,2,4,8,16 --conditions F2 --frames 300 --raw-stream blocks,regions
//            (many viewers of one server, docs/delta_streaming.md §5)
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <CLI/CLI.hpp>

#include "bench/many_clients.h"
#include "bench/report.h"
#include "core/files.h"
#include "core/frame_memory_cli.h"
#include "core/log_cli.h"

namespace {

std::vector<std::string> SplitCommas(const std::string& list) {
  std::vector<std::string> out;
  std::stringstream ss(list);
  for (std::string item; std::getline(ss, item, ',');) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

// fr_bench --clients: the many-clients tables instead of the condition tables.
int RunManyClients(fr::bench::ManyClientsOptions m, const std::string& out) {
  auto result = fr::bench::RunManyClients(m);
  if (!result.ok()) {
    std::fprintf(stderr, "fr_bench: %s\n", result.status().ToString().c_str());
    return 1;
  }
  const std::string md = fr::bench::ManyClientsMarkdown(*result);
  std::printf("%s", md.c_str());
  if (const fr::Status s = fr::MakeDirectories(out, "--out"); !s.ok()) {
    std::fprintf(stderr, "fr_bench: %s\n", s.ToString().c_str());
    return 1;
  }
  std::ofstream(out + "/many_clients.md") << md;
  std::ofstream json(out + "/many_clients.json");
  json << fr::bench::ManyClientsJson(*result);
  if (!json) {
    std::fprintf(stderr, "fr_bench: %s/many_clients.json: cannot write\n", out.c_str());
    return 1;
  }
  std::printf("tables and JSON written to %s\n", out.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"fr_bench: latency, bandwidth, points, density and PSNR tables per condition"};
  fr::bench::ExperimentOptions o;
  std::string conditions = "F0,F1,F2,F3,FREF", out = "out/fr_bench";
  bool quick = false, no_render = false, no_plots = false;
  app.add_option("--source", o.source, "source URI (see remote_server --help)");
  app.add_option("--conditions", conditions, "comma-separated conditions");
  app.add_option("--positions", o.positions, "randomised HMD positions (thesis: 5)");
  app.add_option("--frames", o.frames, "frames per position and condition (thesis: 400 raw)");
  std::string mode = "raw", streams = "single", codec = "draco";
  app.add_option("--mode", mode, "raw (each frame's cloud) | map (the growing surfel map)");
  app.add_option("--streams", streams, "single | parallel");
  app.add_option("--seed", o.seed, "seed of positions and scanpaths");
  app.add_option("--gaze", o.gaze_csv, "gaze CSV instead of the synthetic scanpath");
  app.add_option("--codec", codec, "draco | raw | octree");
  app.add_option("--rate", o.rate_hz, "source rate in Hz (0 = nominal)");
  app.add_option("--quality-samples", o.quality_samples,
                 "frames per position for the PSNR metrics");
  app.add_option("--width", o.width, "render width");
  app.add_option("--height", o.height, "render height");
  app.add_flag("--no-render", no_render, "decode only (no off-screen rendering)");
  app.add_flag("--no-plots", no_plots, "skip the gnuplot PNGs");
  app.add_flag("--quick", quick,
               "smoke run: 1 position, 12 frames, 1 quality sample, 360x400 render");
  app.add_option("--out", out, "output directory for CSV, JSON, Markdown and PNG");
  app.add_option("--link", o.link,
                 "stream through an emulated link made here (needs root): "
                 "rate=20mbit,delay=20ms | rate=50mbit@0s,10mbit@10s,50mbit@20s "
                 "[,burst=256kb,latency=400ms,mtu=1500,both]");
  app.add_option("--target-latency-ms", o.target_latency_ms,
                 "the clients' latency target for auto (default: the server's, 100)");
  app.add_option("--tcp-congestion", o.tcp_congestion,
                 "server TCP congestion control (bbr, cubic)");
  app.add_option("--notsent-lowat", o.notsent_lowat_bytes,
                 "server TCP_NOTSENT_LOWAT bytes (0 = off: the kernel's deep send buffers)");
  app.add_option("--detector-model", o.detector_model,
                 "object-level conditions: COCO detector (Darknet directory or .onnx); none = "
                 "geometric segments only (SEMA then streams nothing)");
  std::string clients, raw_streams = "blocks,regions", map_streams = "delta,full";
  app.add_option("--clients", clients,
                 "many viewers: comma-separated client counts (e.g. 1,2,4,8,16); runs that many "
                 "concurrent no-render clients with distinct scanpath seeds per count instead of "
                 "the condition tables (--mode, one condition, --frames per client)");
  app.add_option("--raw-stream", raw_streams,
                 "with --clients in raw mode: blocks, regions or both (comma-separated; "
                 "remote_server --raw-stream)");
  app.add_option("--map-stream", map_streams,
                 "with --clients in map mode: delta, full or both (remote_server --map-stream)");
  fr::FrameMemoryOption frame_memory;
  frame_memory.AddTo(&app);
  fr::log::AddLogLevelOption(&app);
  CLI11_PARSE(app, argc, argv);
  frame_memory.Apply();
  o.conditions = SplitCommas(conditions);
  const auto scene_mode = fr::SceneModeFromString(mode);
  const auto stream_mode = fr::proto::StreamModeFromString(streams);
  const auto codec_id = fr::codec::CodecIdFromString(codec);
  for (const fr::Status& s :
       {scene_mode.status().WithContext("--mode"), stream_mode.status().WithContext("--streams"),
        codec_id.status().WithContext("--codec")}) {
    if (!s.ok()) {
      std::fprintf(stderr, "fr_bench: %s\n", s.ToString().c_str());
      return 2;
    }
  }
  o.mode = *scene_mode;
  o.streams = *stream_mode;
  o.codec = *codec_id;
  if (!clients.empty()) {
    fr::bench::ManyClientsOptions m;
    m.source = o.source;
    if (o.conditions.size() != 1) {
      std::fprintf(stderr, "fr_bench: --clients takes one condition (--conditions F2)\n");
      return 1;
    }
    m.condition = o.conditions.front();
    m.client_counts.clear();
    for (const std::string& n : SplitCommas(clients)) {
      try {
        std::size_t used = 0;
        m.client_counts.push_back(std::stoi(n, &used));
        if (used != n.size()) throw std::invalid_argument(n);
      } catch (const std::exception&) {
        std::fprintf(stderr, "fr_bench: --clients: '%s' is not a client count\n", n.c_str());
        return 1;
      }
    }
    m.mode = mode;
    m.streams = SplitCommas(mode == "map" ? map_streams : raw_streams);
    if (app.count("--frames") > 0) m.frames = o.frames;
    if (quick) m.frames = 12;
    m.rate_hz = o.rate_hz;
    m.seed = o.seed;
    return RunManyClients(m, out);
  }
  if (quick) {
    o.positions = 1;
    o.frames = 12;
    o.quality_samples = 1;
    o.width = 360;
    o.height = 400;
  }
  o.render = !no_render;
  if (o.uses_objects() && o.detector_model.empty()) {
    std::fprintf(stderr,
                 "fr_bench: no --detector-model: semantic objects will be missing (SEMA empty)\n");
  }
  auto result = fr::bench::RunExperiment(o);
  if (!result.ok()) {
    std::fprintf(stderr, "fr_bench: %s\n", result.status().ToString().c_str());
    return 1;
  }
  const fr::bench::Report report = fr::bench::BuildReport(*result);
  std::printf("%s", report.markdown.c_str());
  const fr::Status s = fr::bench::WriteReport(*result, report, out, !no_plots);
  if (!s.ok()) {
    std::fprintf(stderr, "fr_bench: %s\n", s.ToString().c_str());
    return 1;
  }
  std::printf("tables, JSON and plots written to %s\n", out.c_str());
  return 0;
}
