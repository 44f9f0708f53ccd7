// remote_server: streams a foveated RGB-D scene to user_client over TCP.
//
//   remote_server --source synthetic --mode raw --port 7878
//   remote_server --source icl:/data/livingroom1 --port 0 --port-file /tmp/port
//   remote_server --source icl:/data/livingroom1 --objects
//                 --detector-model ../shared/models/yolo-fastest-1.1-xl   (object-level streaming)
#include <csignal>
#include <cstdio>
#include <fstream>
#include <thread>

#include <CLI/CLI.hpp>

#include <nlohmann/json.hpp>

#include "core/clock.h"
#include "net/secrets.h"
#include "net/tls.h"
#include "remote_server/sources/source_factory.h"
#include "remote_server/streaming/stream_server.h"
#include "remote_server/tools/source_cli.h"

namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

int Fail(const fr::Status& s) {
  std::fprintf(stderr, "remote_server: %s\n", s.ToString().c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"remote_server: foveated point-cloud streaming server"};
  std::string source_uri = "synthetic", mode = "raw", codec = "draco", port_file;
  std::string voxel_distance = "fovea", eccentricity_sample = "inner";
  double duration_s = 0.0;
  bool no_loop = false, exit_when_done = false;
  fr::SourceCli source_cli;
  source_cli.playback.rate_hz = 0.0;  // the source's own rate
  fr::StreamServerOptions options;
  int port = 7878;
  app.add_option(
      "--source", source_uri,
      "source URI: icl:<dir> tum:<dir> 7scenes:<dir> open3d:<dir> klg:<file> openni2[:uri] "
      "synthetic");
  app.add_option(
      "--mode", mode,
      "raw: each frame's back-projected cloud | map: the surfel map reconstructed so far");
  std::string pose_mode = "track";
  bool map_all = false;
  fr::SceneProducerOptions producer_options;
  app.add_option("--pose", pose_mode,
                 "map mode: track (frame-to-model ICP + RGB) | gt (source poses)");
  app.add_flag("--map-all", map_all, "map mode: stream unstable surfels too");
  std::string tracker = "model";
  app.add_option("--tracker", tracker, "map mode with --pose track: opencv | model");
  app.add_option("--max-surfels", producer_options.fusion.map.max_surfels, "map mode: surfel cap");
  std::string map_stream = "delta";
  app.add_option("--map-stream", map_stream,
                 "map mode: delta (each client holds a block map; only changed or refined blocks "
                 "are sent, docs/delta_streaming.md) | full (the foveated map every frame)")
      ->check(CLI::IsMember({"delta", "full"}));
  std::string raw_stream = "blocks";
  app.add_option("--raw-stream", raw_stream,
                 "raw mode: blocks (default: each frame in versioned blocks on a shared level "
                 "ladder, encoded once for every client; only blocks that changed or that the gaze "
                 "needs finer are sent, docs/delta_streaming.md section 5) | regions (each "
                 "client's own foveated regions every frame, the thesis' pipeline)")
      ->check(CLI::IsMember({"blocks", "regions"}));
  app.add_option("--block-size", producer_options.blocks.block_size_m,
                 "delta map: block edge in metres (default 0.25)");
  app.add_option("--block-change", producer_options.blocks.change_fraction,
                 "delta map: a block is sent again when its surfel count changed by this share "
                 "(default 0.05)");
  int raw_coarsen_margin = 1;
  app.add_option("--block-coarsen", raw_coarsen_margin,
                 "raw blocks: re-send a block held more than this many levels finer than the gaze "
                 "needs, at the level it needs (default 1; -1 never)");
  app.add_option("--map-frame-bytes", options.delta_map.max_frame_bytes,
                 "delta map: payload bytes per frame at most (default 1 MiB)");
  app.add_option("--bind", options.bind_address, "address to listen on (default 127.0.0.1)");
  app.add_option("--port", port, "TCP port (0 = any free port; see --port-file)");
  app.add_option("--port-file", port_file, "write the port actually bound to this file");
  app.add_option("--codec", codec, "region codec: draco | raw | octree");
  app.add_option("--draco-speed", options.encoder.codec_options.draco_speed, "Draco speed 0..10");
  app.add_flag("!--no-foveated-quantisation", options.encoder.codec_options.foveated_quantisation,
               "use --position-bits for every region instead of bits from its voxel size");
  app.add_option("--position-bits", options.encoder.codec_options.position_bits,
                 "Draco position bits without foveated quantisation");
  app.add_option("--condition", options.default_condition, "condition when a client names none");
  app.add_option("--voxel-distance", voxel_distance,
                 "fovea (thesis: d0 for all regions) | region (each region's own distance)");
  app.add_option("--eccentricity-sample", eccentricity_sample, "inner | mid | outer band edge");
  app.add_option("--acuity-slope", options.encoder.foveation.acuity.slope,
                 "MAR slope m (0.022..0.034)");
  std::string token_file, stats_json;
  fr::net::TlsServerConfig tls;
  app.add_option("--auth-token-file", token_file,
                 "file holding the token clients must present (mode 600); default: $FR_AUTH_TOKEN");
  app.add_option("--tls-cert", tls.certificate_chain_file, "TLS certificate chain (PEM)");
  app.add_option("--tls-key", tls.private_key_file, "TLS private key (PEM)");
  app.add_flag("--insecure", options.insecure,
               "allow a non-loopback --bind without TLS and a token");
  app.add_option("--notsent-lowat", options.notsent_lowat_bytes,
                 "TCP_NOTSENT_LOWAT bytes: unsent data the kernel may hold per connection "
                 "(0 = system default; default 16384)");
  app.add_option("--tcp-congestion", options.tcp_congestion,
                 "TCP congestion control for every connection (e.g. bbr, cubic)");
  app.add_option("--hello-timeout", options.hello_timeout_s,
                 "seconds a new connection has for its first message (and parallel joins)");
  app.add_option("--idle-timeout", options.idle_timeout_s,
                 "seconds without a message before a client is dropped");
  app.add_option("--target-latency-ms", options.default_target_latency_ms,
                 "latency target of `auto` for clients that name none (default 100)");
  app.add_option("--stats-json", stats_json, "write the server's statistics as JSON at exit");
  app.add_option("--max-clients", options.max_clients, "simultaneous clients");
  app.add_option("--pipeline-threads", options.pipeline_threads,
                 "foveation/encoding threads per client");
  app.add_option("--write-timeout", options.write_timeout_s,
                 "seconds before a non-reading client is dropped");
  app.add_option("--duration", duration_s, "stop after this many seconds (0 = until SIGINT)");
  app.add_flag("--no-loop", no_loop, "do not restart a recorded source at its end");
  app.add_flag("--exit-when-done", exit_when_done, "exit when the source ends (with --no-loop)");
  float max_depth = 0.0f;
  int stride = 1;
  app.add_option("--max-depth", max_depth, "ignore depth beyond this many metres (0 = keep all)");
  app.add_option("--stride", stride, "back-project every n-th pixel (1 = all)");
  bool objects = false;
  fr::objects::ObjectPipelineOptions object_options;
  app.add_flag("--objects", objects,
               "segment every frame into objects (raw: the frame's points; map: one surfel map per "
               "object): enables REF, SEMA, GEOM, MERG, FOV, SEMA_FOV, GEOM_FOV, MERG_FOV");
  app.add_option("--detector-model", object_options.detector.model_path,
                 "COCO detector for --objects: a Darknet model directory (e.g. "
                 "../shared/models/yolo-fastest-1.1-xl) or an .onnx file; none = geometric only");
  app.add_option("--detector-confidence", object_options.detector.confidence,
                 "keep detections above this (default 0.5)");
  source_cli.AddTo(&app);
  CLI11_PARSE(app, argc, argv);

  auto scene_mode = fr::SceneModeFromString(mode);
  if (!scene_mode.ok()) return Fail(scene_mode.status().WithContext("--mode"));
  producer_options.scene = *scene_mode;
  auto pose = fr::recon::PoseModeFromString(pose_mode);
  if (!pose.ok()) return Fail(pose.status().WithContext("--pose"));
  producer_options.fusion.pose = *pose;
  auto backend = fr::recon::TrackerBackendFromString(tracker);
  if (!backend.ok()) return Fail(backend.status().WithContext("--tracker"));
  producer_options.fusion.tracker_backend = *backend;
  producer_options.map_stable_only = !map_all;
  producer_options.map_blocks = producer_options.scene == fr::SceneMode::kMap
                                    ? map_stream == "delta"
                                    : raw_stream == "blocks";
  // Raw blocks change often anyway; coarsening keeps what a client renders near what its gaze
  // needs (docs/delta_streaming.md §5). Map mode keeps the finest level received (§3).
  if (producer_options.scene == fr::SceneMode::kRaw)
    options.delta_map.coarsen_margin_levels = raw_coarsen_margin;
  if (auto s = producer_options.blocks.Validate(); !s.ok())
    return Fail(s.WithContext("--block-size"));
  if (port < 0 || port > 65535) return Fail(fr::InvalidArgumentError("--port out of range"));
  options.port = static_cast<std::uint16_t>(port);
  source_cli.playback.loop = !no_loop;
  if (auto s = source_cli.Finish(); !s.ok()) return Fail(s);
  auto codec_id = fr::codec::CodecIdFromString(codec);
  if (!codec_id.ok()) return Fail(codec_id.status());
  options.encoder.codec = *codec_id;
  if (auto c = fr::codec::MakeCodec(*codec_id, options.encoder.codec_options); !c.ok()) {
    return Fail(c.status());
  }
  auto vd = fr::foveation::VoxelDistanceFromString(voxel_distance);
  if (!vd.ok()) return Fail(vd.status());
  options.encoder.foveation.voxel_distance = *vd;
  auto es = fr::foveation::EccentricitySampleFromString(eccentricity_sample);
  if (!es.ok()) return Fail(es.status());
  options.encoder.foveation.eccentricity_sample = *es;
  auto token = fr::net::LoadAuthToken(token_file, fr::net::kAuthTokenEnv);
  if (!token.ok()) return Fail(token.status().WithContext("--auth-token-file"));
  options.auth_token = *token;
  if (!tls.certificate_chain_file.empty() || !tls.private_key_file.empty()) {
    auto context = fr::net::MakeServerTlsContext(tls);
    if (!context.ok()) return Fail(context.status());
    options.tls = *context;
  }
  if (auto s = options.Validate(); !s.ok()) return Fail(s);

  auto source = fr::OpenSource(source_uri, source_cli.source);
  if (!source.ok()) return Fail(source.status());
  const fr::SourceInfo info = (*source)->info();
  producer_options.playback = source_cli.playback;
  if (max_depth > 0) producer_options.projection.max_depth_m = max_depth;
  producer_options.projection.stride = stride;
  fr::SceneProducer producer(std::move(source).value(), producer_options);
  if (objects) {
    auto pipeline = fr::objects::ObjectPipeline::Create(object_options);
    if (!pipeline.ok()) return Fail(pipeline.status().WithContext("--detector-model"));
    producer.SetObjectPipeline(std::move(pipeline).value());
  } else if (!object_options.detector.model_path.empty()) {
    return Fail(fr::InvalidArgumentError("--detector-model needs --objects"));
  }
  fr::StreamServer server(&producer, options);
  // Capture first, so that every Welcome carries the source's first camera pose.
  producer.Start();
  for (int i = 0; i < 1000 && producer.frames_published() == 0 && !producer.finished(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (producer.frames_published() == 0) {
    return Fail(fr::UnavailableError(info.uri + ": the source delivered no frame"));
  }
  if (auto s = server.Start(); !s.ok()) return Fail(s);
  if (!port_file.empty()) std::ofstream(port_file) << server.port() << "\n";
  std::fprintf(stderr, "remote_server: %s (%s, %lld frames, %dx%d) on %s:%u, codec %s%s%s\n",
               info.uri.c_str(), info.kind.c_str(), static_cast<long long>(info.frame_count),
               info.intrinsics.width, info.intrinsics.height, options.bind_address.c_str(),
               server.port(), codec.c_str(), options.tls ? ", TLS" : "",
               options.auth_token.empty() ? "" : ", token required");

  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  const fr::StageTimer uptime;
  while (!g_stop) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (duration_s > 0 && uptime.ElapsedMs() > duration_s * 1000) break;
    if (exit_when_done && producer.finished() && server.active_sessions() == 0) break;
  }
  const fr::StreamServerStats stats = server.stats();
  server.Stop();
  producer.Stop();
  const double seconds = uptime.ElapsedMs() / 1000.0;
  std::fprintf(stderr,
               "remote_server: %.1f s, %llu frames captured (%lld bad skipped), %llu sessions, "
               "%llu frames sent, %llu dropped, %.2f MB/s out\n",
               seconds, static_cast<unsigned long long>(producer.frames_published()),
               static_cast<long long>(producer.frames_skipped()),
               static_cast<unsigned long long>(stats.sessions_opened),
               static_cast<unsigned long long>(stats.frames_sent),
               static_cast<unsigned long long>(stats.frames_dropped),
               stats.tx_bytes / 1e6 / std::max(seconds, 1e-3));
  const fr::BlockCacheStats cache = server.block_cache()->stats();
  if (cache.hits + cache.misses > 0) {
    std::fprintf(stderr,
                 "remote_server: block encodings: %llu made, %llu shared (%.0f %%), %llu evicted, "
                 "%.1f MB held\n",
                 static_cast<unsigned long long>(cache.misses),
                 static_cast<unsigned long long>(cache.hits),
                 100.0 * cache.hits / static_cast<double>(cache.hits + cache.misses),
                 static_cast<unsigned long long>(cache.evictions), cache.bytes / 1e6);
  }
  if (!stats_json.empty()) {
    const nlohmann::json j = {
        {"wall_s", seconds},
        {"frames_captured", producer.frames_published()},
        {"sessions_opened", stats.sessions_opened},
        {"frames_sent", stats.frames_sent},
        {"frames_dropped", stats.frames_dropped},
        {"tx_bytes", stats.tx_bytes},
        {"rx_bytes", stats.rx_bytes},
        {"connections_refused", stats.connections_refused},
        {"joins_refused", stats.joins_refused},
        {"accept_backoffs", stats.accept_backoffs},
        {"max_frames_held", server.max_frames_held()},
        {"block_encodings",
         {{"made", cache.misses},
          {"shared", cache.hits},
          {"evicted", cache.evictions},
          {"bytes", cache.bytes}}},
        {"send_queue_ms",
         {{"median", stats.send_queue_ms.median}, {"p95", stats.send_queue_ms.p95}}}};
    std::ofstream out(stats_json);
    out << j.dump(2) << "\n";
    if (!out) return Fail(fr::IoError(stats_json + ": cannot write statistics"));
  }
  return 0;
}
