// user_client: receives the foveated stream, renders it and measures it.
//
//   user_client --connect 127.0.0.1:7878 --condition F2 --streams single --offscreen
//               --frames 100 --stats-json stats.json --save-frames out/
//   user_client --condition SEMA_FOV --objects drop:background   (server started with --objects)
#include <cstdio>

#include <CLI/CLI.hpp>

#include "core/frame_memory_cli.h"
#include "core/log_cli.h"
#include "net/secrets.h"
#include "net/tls.h"
#include "user_client/client_app.h"

namespace {

int Fail(const fr::Status& s) {
  std::fprintf(stderr, "user_client: %s\n", s.ToString().c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"user_client: foveated point-cloud streaming client"};
  fr::ClientAppOptions o;
  std::string connect = "127.0.0.1:7878", streams = "single";
  bool window = false, no_render = false;
  o.session.hello.client_name = "user_client";
  app.add_option("--connect", connect, "server host:port");
  app.add_option("--condition", o.session.hello.condition,
                 "F0, F1, F2, F3, FREF, continuous, or eccentricity bounds '5,8,18,30'");
  app.add_option("--streams", streams, "single | parallel (one connection per region)");
  app.add_option("--parallel-streams", o.session.hello.parallel_streams,
                 "data connections in parallel mode (0 = one per region)");
  std::string token_file;
  bool tls = false;
  fr::net::TlsClientConfig tls_config;
  app.add_option("--auth-token-file", token_file,
                 "file holding the token the server requires (mode 600); default: $FR_AUTH_TOKEN");
  app.add_flag("--tls", tls, "connect over TLS (the server runs with --tls-cert/--tls-key)");
  app.add_option("--tls-ca", tls_config.ca_file,
                 "CA certificates (PEM) to verify the server with (default: the system store)");
  app.add_option("--target-latency-ms", o.session.hello.target_latency_ms,
                 "capture-to-display latency the auto conditions aim for (default 100)");
  app.add_option("--connect-timeout", o.session.connect_timeout_s,
                 "seconds to connect and complete the handshake (default 5)");
  app.add_flag("--trust-octree", o.trust_octree,
               "decode PCL-octree payloads (PCL does not validate them: trusted servers only)");
  app.add_option("--gaze", o.gaze,
                 "fixed[:yaw,pitch] | scanpath[:seed] | csv:<file> | vive:<file> | mouse (window)");
  app.add_option("--gaze-rate", o.session.gaze_rate_hz, "gaze messages per second (>= 100)");
  std::string gaze_predict = "saccade";
  app.add_option("--gaze-predict", gaze_predict,
                 "predict the gaze at display time: none | velocity | saccade (default; widens the "
                 "fovea while the eye is in flight), docs/gaze.md");
  app.add_option(
      "--fovea-margin-deg", o.session.fovea_margin_deg,
      "widen the server's fovea by this much always (default 0): covers small "
      "unforeseeable gaze shifts and tracker error at a constant byte cost, docs/gaze.md");
  app.add_flag("--latency-margin", o.session.latency_margin,
               "a fovea margin that follows the measured gaze-to-photon time (the p95 gaze drift "
               "over it: 0.53 deg + 10.7 deg/s x latency, at most 3 deg), docs/gaze.md");
  app.add_flag("--offscreen", o.offscreen, "render off-screen through OSMesa (default)");
  app.add_flag("--window", window, "render in a GLFW window (mouse look, WASD)");
  app.add_flag("--no-render", no_render, "decode only, no GL");
  app.add_option("--width", o.width, "render width per eye in pixels (default 1440)");
  app.add_option("--height", o.height, "render height in pixels (default 1600)");
  app.add_option("--fov", o.view.vertical_fov_deg,
                 "vertical field of view in degrees (default 110)");
  app.add_flag("--stereo", o.view.stereo, "side-by-side stereo (width = both eyes)");
  app.add_option("--splat-scale", o.view.splat_scale,
                 "a raw sample's disc radius over its capture spacing (docs/rendering.md)")
      ->capture_default_str();
  app.add_option("--voxel-splat-scale", o.view.voxel_splat_scale,
                 "a voxel sample's disc radius over its voxel")
      ->capture_default_str();
  app.add_flag("!--no-splat-blend", o.view.splat_blend,
               "the nearest disc's colour instead of the overlapping discs' blend (CPU "
               "rasteriser)");
  app.add_option("--gap-fill-px", o.view.gap_fill_px,
                 "fill gaps up to this many pixels between nearer surfaces (0 = off)")
      ->capture_default_str();
  std::string rasteriser = "auto";
  app.add_option("--rasteriser", rasteriser,
                 "auto | gl | cpu: who turns points into pixels (auto: the CPU splatter when GL "
                 "is a software rasteriser such as llvmpipe, else GL; the same pixels)");
  app.add_option("--frames", o.frames, "stop after N rendered frames (0 = until the stream ends)");
  app.add_option("--timeout", o.timeout_s, "give up after this many seconds without a frame");
  app.add_option("--max-run", o.max_run_s, "stop after this many seconds in any case");
  app.add_option("--deadline-ms", o.assembly_deadline_ms,
                 "render a frame with missing regions after this");
  app.add_option("--decode-threads", o.decode_threads, "decoder threads");
  app.add_option("--save-frames", o.save_frames_dir,
                 "write rendered frames as PNG into this directory");
  app.add_option("--save-every", o.save_every, "save every n-th rendered frame");
  app.add_option("--save-ply", o.save_ply_dir, "write received frames as PLY into this directory");
  app.add_option("--save-video", o.save_video,
                 "write the rendered frames as a video (.mp4/.mkv/.mov H.264, .avi Motion JPEG), "
                 "each at the time it was shown");
  app.add_option("--video-fps", o.video_fps, "frame rate of --save-video (default 30)");
  app.add_option("--stats-json", o.stats_json, "write the statistics as JSON");
  std::string objects;
  app.add_option("--objects", objects,
                 "object-level conditions: all | priority:LIST | drop:LIST | only:LIST | "
                 "background-only (LIST: object ids or class names, e.g. drop:background, "
                 "only:chair, priority:person,7)");
  fr::FrameMemoryOption frame_memory;
  frame_memory.AddTo(&app);
  fr::log::AddLogLevelOption(&app);
  CLI11_PARSE(app, argc, argv);
  frame_memory.Apply();
  auto token = fr::net::LoadAuthToken(token_file, fr::net::kAuthTokenEnv);
  if (!token.ok()) return Fail(token.status().WithContext("--auth-token-file"));
  o.session.hello.auth_token = *token;
  if (tls || !tls_config.ca_file.empty()) {
    auto context = fr::net::MakeClientTlsContext(tls_config);
    if (!context.ok()) return Fail(context.status());
    o.session.tls = *context;
  }
  auto parsed_rasteriser = fr::gl::RasteriserFromString(rasteriser);
  if (!parsed_rasteriser.ok()) return Fail(parsed_rasteriser.status());
  o.view.rasteriser = *parsed_rasteriser;
  if (!objects.empty()) {
    auto filter = fr::proto::ParseObjectFilter(objects);
    if (!filter.ok()) return Fail(filter.status().WithContext("--objects"));
    o.session.hello.object_filter = objects;
  }

  const auto colon = connect.rfind(':');
  if (colon == std::string::npos)
    return Fail(fr::InvalidArgumentError("--connect: expected host:port"));
  o.session.host = connect.substr(0, colon);
  const int port = std::atoi(connect.substr(colon + 1).c_str());
  if (port <= 0 || port > 65535) return Fail(fr::InvalidArgumentError("--connect: bad port"));
  o.session.port = static_cast<std::uint16_t>(port);
  auto prediction = fr::gaze::PredictionMethodFromString(gaze_predict);
  if (!prediction.ok()) return Fail(prediction.status().WithContext("--gaze-predict"));
  o.session.gaze_prediction = *prediction;
  auto mode = fr::proto::StreamModeFromString(streams);
  if (!mode.ok()) return Fail(mode.status());
  o.session.hello.stream_mode = *mode;
  if (window) o.offscreen = false;
  o.render = !no_render;
  o.source_label = connect;
  auto report = fr::RunClient(o);
  if (!report.ok()) return Fail(report.status());
  std::printf("%s", fr::SummaryTable(report->summary).c_str());
  if (!report->renderer.empty()) {
    std::printf("renderer: %s; points rasterised by %s (--rasteriser)\n", report->renderer.c_str(),
                fr::gl::RasteriserToString(report->rasteriser).c_str());
  }
  std::printf("stream ended: %s\n", report->close_reason.c_str());
  // Success only when the client stopped itself or the server ended the stream; a session
  // ended for any other reason (refused, protocol error, timeout, shutdown) is an error.
  if (!report->ok()) {
    std::fprintf(stderr, "user_client: the session ended early: %s\n",
                 report->close_reason.c_str());
    return 3;
  }
  return report->summary.frames_rendered > 0 ? 0 : 2;
}
