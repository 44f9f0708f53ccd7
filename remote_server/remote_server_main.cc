// remote_server: streams a foveated RGB-D scene to user_client over TCP.
//
//   remote_server --source synthetic --mode raw --port 7878
//   remote_server --source icl:/data/livingroom1 --port 0 --port-file /tmp/port
//   remote_server --source icl:/data/livingroom1 --objects
//                 --detector-model ../shared/models/yolo-fastest-1.1-xl   (object-level streaming)
#include <cstdio>

#include <CLI/CLI.hpp>

#include "core/frame_memory_cli.h"
#include "core/log_cli.h"
#include "net/secrets.h"
#include "net/tls.h"
#include "remote_server/streaming/server_app.h"
#include "remote_server/tools/source_cli.h"

namespace {

int Fail(const fr::Status& s) {
  std::fprintf(stderr, "remote_server: %s\n", s.ToString().c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"remote_server: foveated point-cloud streaming server"};
  std::string source_uri = "synthetic", mode = "raw", codec = "draco", port_file;
  std::string voxel_distance = "fovea", eccentricity_sample = "inner";
  fr::ServerAppOptions app_options;
  fr::SourceCli source_cli;
  source_cli.playback.rate_hz = 0.0;  // the source's own rate
  source_cli.playback.loop = true;    // a server keeps serving: --no-loop to stop at the end
  // The synthetic camera renders beneath the pipeline it feeds (a real camera costs no CPU).
  source_cli.source = fr::ServerSourceOptions();
  fr::StreamServerOptions& options = app_options.server;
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
  fr::SceneProducerOptions& producer_options = app_options.producer;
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
  app.add_option("--block-view", producer_options.blocks.view_aware,
                 "raw blocks: compare a block cut by the camera's view on the part in view only "
                 "(default true; false: compare every block whole)");
  std::string block_grid = "auto";
  app.add_option("--block-grid", block_grid,
                 "block streams: where the block faces lie: auto (default: shifted, once, to where "
                 "the first frame has the fewest points) | zero (at multiples of the block size)")
      ->check(CLI::IsMember({"auto", "zero"}));
  int raw_coarsen_margin = 1;
  app.add_option("--block-coarsen", raw_coarsen_margin,
                 "raw blocks: re-send a block held more than this many levels finer than the gaze "
                 "needs, at the level it needs (default 1; -1 never)");
  app.add_option("--map-frame-bytes", options.delta_map.max_frame_bytes,
                 "delta map: payload bytes per frame at most (default 1 MiB)");
  app.add_option("--block-encode-share", options.delta_map.encode_share_of_frame,
                 "block streams: encoding uncached blocks takes at most this share of the source's "
                 "frame interval per frame, the rest waits (default 1/3; 0 unbounded)");
  app.add_option("--bind", options.bind_address, "address to listen on (default 127.0.0.1)");
  app.add_option("--port", port, "TCP port (0 = any free port; see --port-file)");
  app.add_option("--port-file", app_options.port_file,
                 "write the port actually bound to this file");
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
  std::string token_file;
  fr::net::TlsServerConfig tls;
  app.add_option("--auth-token-file", token_file,
                 "file of the tokens clients must present, one a line: '<token>' (shared) or "
                 "'<name> <token>' (a user's own; mode 600); default: $FR_AUTH_TOKEN (shared)");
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
  app.add_option("--stats-json", app_options.stats_json,
                 "write the server's statistics as JSON at exit");
  app.add_option("--max-clients", options.max_clients, "simultaneous clients");
  app.add_option("--max-sessions-per-host", options.max_sessions_per_host,
                 "simultaneous sessions from one IPv4 address or IPv6 /64 (default 8)");
  app.add_option("--max-sessions-per-token", options.max_sessions_per_token,
                 "simultaneous sessions of one named token, from any host (default 4; a shared "
                 "token is bounded by --max-clients)");
  app.add_option("--max-session-time", options.max_session_s,
                 "seconds after which a session ends whatever it does (0 = never; default 43200)");
  app.add_option("--min-read-rate", options.min_read_bytes_per_s,
                 "bytes/s a client must read while frames wait, over 10 s (0 = no minimum; "
                 "default 8192)");
  app.add_option("--read-rate-window", options.read_rate_window_s,
                 "seconds over which --min-read-rate is judged (default 10)");
  app.add_option("--pipeline-threads", options.pipeline_threads,
                 "foveation/encoding threads per client");
  app.add_option("--write-timeout", options.write_timeout_s,
                 "seconds before a non-reading client is dropped");
  app.add_option("--duration", app_options.duration_s,
                 "stop after this many seconds (0 = until SIGINT or SIGTERM)");
  app.add_flag("--exit-when-done", app_options.exit_when_done,
               "exit when the source ends (with --no-loop)");
  float max_depth = 0.0f;
  int stride = 1;
  app.add_option("--max-depth", max_depth, "ignore depth beyond this many metres (0 = keep all)");
  app.add_option("--stride", stride, "back-project every n-th pixel (1 = all)");
  fr::objects::ObjectPipelineOptions& object_options = app_options.object_pipeline;
  app.add_flag("--objects", app_options.objects,
               "segment every frame into objects (raw: the frame's points; map: one surfel map per "
               "object): enables REF, SEMA, GEOM, MERG, FOV, SEMA_FOV, GEOM_FOV, MERG_FOV");
  app.add_option("--detector-model", object_options.detector.model_path,
                 "COCO detector for --objects: a Darknet model directory (e.g. "
                 "../shared/models/yolo-fastest-1.1-xl) or an .onnx file; none = geometric only");
  app.add_option("--detector-confidence", object_options.detector.confidence,
                 "keep detections above this (default 0.5)");
  source_cli.AddTo(&app);
  app.add_option("--synthetic-nice", source_cli.source.synthetic_render_nice,
                 "synthetic source: the nice value its frames are ray cast at (default 10, below "
                 "the pipeline; 0 = the server's own priority)")
      ->check(CLI::Range(0, 19));
  fr::FrameMemoryOption frame_memory;
  frame_memory.AddTo(&app);
  fr::log::AddLogLevelOption(&app);
  CLI11_PARSE(app, argc, argv);
  frame_memory.Apply();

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
  producer_options.blocks.grid_phase =
      block_grid == "zero" ? fr::BlockGridPhase::kZero : fr::BlockGridPhase::kAuto;
  // Raw blocks change often anyway; coarsening keeps what a client renders near what its gaze
  // needs (docs/delta_streaming.md §5). Map mode keeps the finest level received (§3).
  if (producer_options.scene == fr::SceneMode::kRaw)
    options.delta_map.coarsen_margin_levels = raw_coarsen_margin;
  if (port < 0 || port > 65535) return Fail(fr::InvalidArgumentError("--port out of range"));
  options.port = static_cast<std::uint16_t>(port);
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
  auto tokens = fr::net::AuthTokenTable::Load(token_file, fr::net::kAuthTokenEnv);
  if (!tokens.ok()) return Fail(tokens.status().WithContext("--auth-token-file"));
  options.auth_tokens = *std::move(tokens);
  if (!tls.certificate_chain_file.empty() || !tls.private_key_file.empty()) {
    auto context = fr::net::MakeServerTlsContext(tls);
    if (!context.ok()) return Fail(context.status());
    options.tls = *context;
  }

  app_options.source_uri = source_uri;
  app_options.source = source_cli.source;
  producer_options.playback = source_cli.playback;
  if (max_depth > 0) producer_options.projection.max_depth_m = max_depth;
  producer_options.projection.stride = stride;
  if (const fr::Status s = fr::RunServer(app_options); !s.ok()) return Fail(s);
  return 0;
}
