// RunClient: the user_client's whole job — connect, send gaze, assemble, decode, convert,
// render (off-screen or in a window), measure — used by the user_client binary, the
// integration tests and fr_bench alike.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "core/status.h"
#include "user_client/client_session.h"
#include "user_client/client_stats.h"
#include "user_client/decoder_pool.h"
#include "user_client/render/point_renderer.h"

namespace fr {

struct ClientAppOptions {
  ClientSessionOptions session;
  std::string gaze = "fixed";  // see gaze_source.h; "mouse" in window mode
  // The head pose the gaze source and the view start from; default: Welcome's initial view
  // (the source's first camera pose).
  std::optional<Eigen::Isometry3f> head_pose;
  bool render = true;               // false: decode only (no GL), e.g. for bandwidth runs
  bool offscreen = true;            // OSMesa; false: a GLFW window
  int width = 1440, height = 1600;  // per eye, HTC Vive Pro Eye
  gl::RenderViewOptions view;
  int frames = 0;           // stop after this many rendered frames (0 = until the server ends)
  double timeout_s = 60.0;  // give up when nothing renders for this long
  double max_run_s = 0.0;   // stop after this long in any case (0 = no limit)
  double assembly_deadline_ms = 100.0;
  int decode_threads = 2;
  // Decode PCL-octree payloads (PCL's decoder trusts its input: only for a trusted server).
  bool trust_octree = false;
  // Bounds on what the server can make this client hold (frames being assembled).
  AssemblerLimits assembler;
  std::string save_frames_dir;  // PNG per rendered frame (every save_every-th)
  int save_every = 1;
  std::string save_ply_dir;  // PLY of every received frame
  // Every rendered frame into this video (.mp4, .mkv, .mov, .avi), placed at the time it was
  // shown so the video plays as the run looked (video_recorder.h).
  std::string save_video;
  double video_fps = 30.0;
  std::string stats_json;  // summary (+ per-frame list) as JSON
  bool stats_per_frame = true;
  // The per-frame list (ClientReport::frames, the JSON's "frames") keeps the first this many
  // frames (18 min at 90 Hz); the summary covers every frame in bounded memory.
  std::size_t max_frame_records = 100'000;
  std::string source_label;  // for the summary only
  // Hooks (tests, bench): after each decoded frame, and after each rendered frame.
  std::function<void(const DecodedFrame&)> on_decoded;
  std::function<void(int rendered, ClientSession& session)> on_rendered;
  Status Validate() const;
};

struct ClientReport {
  ClientSummary summary;
  std::vector<FrameRecord> frames;        // the first ClientAppOptions::max_frame_records
  std::size_t frame_records_dropped = 0;  // frames summarised beyond those
  std::string close_reason;
  std::string renderer;                             // GL renderer description
  gl::Rasteriser rasteriser = gl::Rasteriser::kGl;  // who drew the points (kGl or kCpu)
  // The client stopped itself (--frames reached, --max-run, window closed).
  bool stopped_by_client = false;
  SessionEnd end;  // how the session ended otherwise
  // A successful run: the client stopped itself or the server ended the stream.
  bool ok() const {
    return stopped_by_client || (end.by_server && end.code == proto::ByeCode::kEndOfStream);
  }
};

StatusOr<ClientReport> RunClient(const ClientAppOptions& options);

}  // namespace fr
