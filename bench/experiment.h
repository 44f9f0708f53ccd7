// The thesis' experiment protocol (§3.6) over the real server and client code: for each of N
// seeded HMD positions around the scene and each condition, the same source frames are streamed
// over loopback TCP from a StreamServer to RunClient (the code the two binaries run), with the
// same seeded scanpath gaze; per-frame records are kept for the tables and statistics.
//
// Quality is measured next to the stream on sampled frames: the server's own foveation and
// codec path (FrameEncoder) at that frame's position and gaze, decoded by the client's decoder,
// compared with FREF of the same frame and position. The network does not change content, so
// this compares exactly what a client would render.
#pragma once

#include <map>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "codec/region_codec.h"
#include "core/status.h"
#include "foveation/metrics.h"
#include "proto/messages.h"
#include "remote_server/streaming/scene_producer.h"
#include "user_client/client_stats.h"

namespace fr::bench {

struct ExperimentOptions {
  std::string source = "synthetic";
  std::vector<std::string> conditions = {"F0", "F1", "F2", "F3", "FREF"};
  int positions = 5;
  int frames = 400;  // per position and condition (thesis: 400 raw)
  SceneMode mode = SceneMode::kRaw;
  proto::StreamMode streams = proto::StreamMode::kSingle;
  std::uint32_t seed = 1;
  std::string gaze_csv;  // empty: synthetic scanpath seeded per position
  bool render = true;    // off-screen rendering at the HMD resolution
  int width = 1440, height = 1600;
  int quality_samples = 4;  // frames per position for the quality metrics
  double rate_hz = 0.0;     // source rate (0 = nominal)
  codec::CodecId codec = codec::CodecId::kDraco;
  // Object-level conditions (REF, SEMA, ... MERG_FOV): the detector the server's object layer
  // uses (a Darknet directory or .onnx; empty = geometric segments only).
  std::string detector_model;
  // An emulated link for every run (net/link_emulator.h LinkSpec syntax, e.g.
  // "rate=20mbit,delay=20ms" or "rate=50mbit@0s,10mbit@10s"); empty = plain loopback.
  std::string link;
  int target_latency_ms = 0;   // the clients' latency target (0 = the server's default)
  std::string tcp_congestion;  // the server's TCP congestion control ("" = system default)
  std::uint32_t notsent_lowat_bytes = 16u << 10;  // the server's TCP_NOTSENT_LOWAT (0 = off)
  bool progress = true;
  // True when any condition is object-level (the server then runs its object layer).
  bool uses_objects() const;
  Status Validate() const;
};

struct ConditionRun {
  std::string condition;
  int position = 0;
  ClientSummary summary;
  std::vector<FrameRecord> frames;
  // The server's side of the run.
  double send_queue_ms_median = 0.0, send_queue_ms_p95 = 0.0;
  std::size_t max_frames_held = 0;
};

struct QualitySample {
  std::string condition;
  int position = 0;
  std::int64_t source_frame = 0;
  foveation::QualityReport quality;
  std::size_t points = 0, reference_points = 0;
  double voxel_mean_m = 0.0;  // R for the density metrics
};

struct ExperimentResult {
  ExperimentOptions options;
  std::vector<Eigen::Isometry3f> head_poses;
  std::vector<ConditionRun> runs;
  std::vector<QualitySample> quality;
  std::string machine;
  std::string link_description;                          // empty = plain loopback
  std::vector<std::pair<double, double>> link_schedule;  // (time s, bits/s), for the plots
};

StatusOr<ExperimentResult> RunExperiment(const ExperimentOptions& options);

// "<CPU model>, <N> cores", for the tables.
std::string MachineDescription();

// N seeded HMD poses at 0.6–1.4x the first camera's distance from the scene centre, within
// ±25° azimuth and ±10° elevation of its viewing direction, looking at the centre.
std::vector<Eigen::Isometry3f> HmdPositions(const Eigen::Isometry3f& first_camera,
                                            const Eigen::Vector3f& scene_centre, int n,
                                            std::uint32_t seed);

}  // namespace fr::bench
