// fr_bench: the thesis' experiments as one command.
//
//   fr_bench --source icl:../shared/datasets/icl_nuim_livingroom1 --conditions F0,F1,F2,F3,FREF
//            --positions 5 --frames 400 --mode raw --streams single --seed 1 --out out/bench
//   fr_bench --quick --out out/quick            (a short smoke run on the synthetic scene)
//   fr_bench --source icl:../shared/datasets/icl_nuim_livingroom1
//            --conditions REF,SEMA,GEOM,MERG,FOV,SEMA_FOV,GEOM_FOV,MERG_FOV
//            --detector-model ../shared/models/yolo-fastest-1.1-xl   (thesis Tables 4.1–4.8)
#include <cstdio>
#include <sstream>

#include <CLI/CLI.hpp>

#include "bench/report.h"

int main(int argc, char** argv) {
  CLI::App app{"fr_bench: latency, bandwidth, points, density and PSNR tables per condition"};
  fr::bench::ExperimentOptions o;
  std::string conditions = "F0,F1,F2,F3,FREF", out = "out/fr_bench";
  bool quick = false, no_render = false, no_plots = false;
  app.add_option("--source", o.source, "source URI (see remote_server --help)");
  app.add_option("--conditions", conditions, "comma-separated conditions");
  app.add_option("--positions", o.positions, "randomised HMD positions (thesis: 5)");
  app.add_option("--frames", o.frames, "frames per position and condition (thesis: 400 raw)");
  app.add_option("--mode", o.mode, "raw (each frame's cloud) | map (the growing surfel map)");
  app.add_option("--streams", o.streams, "single | parallel");
  app.add_option("--seed", o.seed, "seed of positions and scanpaths");
  app.add_option("--gaze", o.gaze_csv, "gaze CSV instead of the synthetic scanpath");
  app.add_option("--codec", o.codec, "draco | raw | octree");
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
  CLI11_PARSE(app, argc, argv);
  std::stringstream ss(conditions);
  o.conditions.clear();
  for (std::string c; std::getline(ss, c, ',');) {
    if (!c.empty()) o.conditions.push_back(c);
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
