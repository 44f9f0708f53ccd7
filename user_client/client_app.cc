#include "user_client/client_app.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/clock.h"
#include "core/files.h"
#include "core/ply_io.h"
#include "core/saturating.h"
#include "core/validate.h"
#include "gaze/angles.h"
#include "user_client/block_map.h"
#include "user_client/render/gaze_overlay.h"
#include "user_client/video_recorder.h"
#include "user_client/window_controls.h"

namespace fr {
namespace {

Eigen::Isometry3f InitialHead(const proto::Welcome& w) {
  Eigen::Matrix4f m;
  for (int i = 0; i < 16; ++i) m(i / 4, i % 4) = w.initial_view[i];
  Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
  T.matrix() = m;
  return T;
}

}  // namespace

StatusOr<ClientReport> RunClient(const ClientAppOptions& o) {
  FR_RETURN_IF_ERROR(o.Validate());
  FR_RETURN_IF_ERROR(MakeDirectories(o.save_frames_dir, "--save-frames"));
  FR_RETURN_IF_ERROR(MakeDirectories(o.save_ply_dir, "--save-ply"));
  std::unique_ptr<VideoRecorder> video;
  if (!o.save_video.empty()) {
    if (!o.render) return InvalidArgumentError("--save-video needs rendering (not --no-render)");
    FR_ASSIGN_OR_RETURN(video, VideoRecorder::Open(o.save_video, o.width, o.height, o.video_fps));
  }
  FrameAssembler assembler(o.assembly_deadline_ms, o.assembler);
  ClientSession session(o.session, &assembler);
  // The renderer before connecting: creating it takes a while (an off-screen context at
  // 1440x1600 about half a second), and frames arriving meanwhile would overflow the assembler's
  // bound, which costs a delta map stream its first frame and a resync. Then the gaze source
  // (window mode feeds the mouse gaze source).
  std::unique_ptr<gl::RenderContext> context;
  // Window keys, handled in the loop (GLFW calls back from PollEvents, on this thread).
  std::vector<std::pair<int, bool>> pending_keys;
  std::unique_ptr<gl::PointRenderer> renderer;
  std::unique_ptr<GazeSource> gaze;
  MouseGazeSource* mouse = nullptr;
  if (o.render) {
    if (o.offscreen) {
      FR_ASSIGN_OR_RETURN(context, gl::CreateOffscreenContext(o.width, o.height));
    } else {
      gl::WindowInput input;
      if (o.gaze == "mouse") {
        // `mouse` is set once connected, before the first PollEvents.
        input.on_cursor = [&mouse](float x, float y) { mouse->SetCursor(x, y); };
        input.on_look = [&mouse](float dx, float dy) {
          Eigen::Isometry3f h = mouse->head();
          h.linear() = h.linear() *
                       Eigen::AngleAxisf(dx * 0.003f, Eigen::Vector3f::UnitY()).toRotationMatrix() *
                       Eigen::AngleAxisf(-dy * 0.003f, Eigen::Vector3f::UnitX()).toRotationMatrix();
          mouse->SetHead(h);
        };
        input.on_key = [&mouse](int key) {
          Eigen::Isometry3f h = mouse->head();
          const float step = 0.02f;
          Eigen::Vector3f d = Eigen::Vector3f::Zero();
          if (key == 'W') d.z() += step;
          if (key == 'S') d.z() -= step;
          if (key == 'A') d.x() -= step;
          if (key == 'D') d.x() += step;
          if (key == 'Q') d.y() -= step;
          if (key == 'E') d.y() += step;
          h.translation() += h.linear() * d;
          mouse->SetHead(h);
        };
      }
      input.on_press = [&](int key, bool shift) { pending_keys.emplace_back(key, shift); };
      FR_ASSIGN_OR_RETURN(
          context, gl::CreateWindowContext(o.width, o.height, "user_client", std::move(input)));
    }
    FR_ASSIGN_OR_RETURN(renderer, gl::PointRenderer::Create(context.get()));
  }
  const std::int64_t start_us = SteadyNowMicros();
  FR_RETURN_IF_ERROR(session.Connect());
  const Eigen::Isometry3f head = o.head_pose ? *o.head_pose : InitialHead(session.welcome());
  const float aspect = static_cast<float>(o.width) / (o.view.stereo ? 2 : 1) / o.height;
  if (o.gaze == "mouse") {
    auto m = std::make_unique<MouseGazeSource>(head, o.view.vertical_fov_deg, aspect);
    mouse = m.get();
    gaze = std::move(m);
  } else {
    FR_ASSIGN_OR_RETURN(gaze, MakeGazeSource(o.gaze, head));
  }
  session.StartGaze(gaze.get());

  std::vector<std::string> condition_names;
  for (const auto& c : session.welcome().conditions) condition_names.push_back(c.name);
  WindowControls controls(condition_names, o.session.hello.condition,
                          o.session.hello.object_filter);
  // The rings of the overlay: the bounds of the condition shown (the server's table).
  auto overlay_bounds = [&]() -> std::vector<float> {
    for (const auto& c : session.welcome().conditions)
      if (c.name == controls.condition() && !c.bounds_deg.empty()) return c.bounds_deg;
    return {5.0f};
  };
  if (context && !o.offscreen) std::printf("%s\n", WindowControls::Help().c_str());
  std::int64_t title_us = 0;
  std::size_t title_frames = 0;
  std::uint64_t title_rx = 0;
  DecoderPool decoder(static_cast<std::size_t>(o.decode_threads), {}, o.trust_octree);
  ClientBlockMap block_map;  // delta map streaming
  ClientReport report;
  ClientStatsAccumulator stats;  // every rendered frame, in bounded memory
  if (context) {
    report.renderer = context->description();
    report.rasteriser = renderer->Resolve(o.view.rasteriser);
  }
  std::int64_t last_progress_us = SteadyNowMicros();
  int rendered = 0;
  double g2p_average_ms = -1.0;
  // Decodes a frame, checks it, records what it holds and applies it to the block map.
  auto ingest = [&](const AssembledFrame& assembled_frame, DecodedFrame* decoded,
                    FrameRecord* record) -> Status {
    DecodedFrame& frame = *decoded;
    FrameRecord& rec = *record;
    decoder.Decode(assembled_frame, &frame);
    if (o.on_decoded) o.on_decoded(frame);
    // A payload that does not decode is a broken or hostile server: end the session.
    if (const auto bad = std::find_if(frame.regions.begin(), frame.regions.end(),
                                      [](const DecodedRegion& r) { return !r.status.ok(); });
        bad != frame.regions.end()) {
      return MalformedError("frame " + std::to_string(frame.frame_id) + ": " +
                            bad->status.message());
    }
    rec.frame_id = frame.frame_id;
    rec.complete = frame.complete;
    rec.regions_received = static_cast<int>(frame.regions.size());
    rec.region_count = frame.region_count;
    rec.failed_regions = frame.failed_regions();
    rec.points_per_region.assign(frame.region_count, 0);
    for (const auto& r : frame.regions) {
      if (r.index < frame.region_count) rec.points_per_region[r.index] = r.cloud.size();
    }
    // Object-level streams label their chunks; plain ones leave every label at zero.
    const bool labelled =
        std::any_of(frame.regions.begin(), frame.regions.end(),
                    [](const auto& r) { return r.object.id != 0 || r.object.kind != 0; });
    for (const auto& r : frame.regions) {
      if (!labelled) break;
      auto it = std::find_if(rec.objects.begin(), rec.objects.end(),
                             [&](const ObjectPoints& held) { return held.id == r.object.id; });
      if (it == rec.objects.end()) {
        rec.objects.push_back({r.object.id, r.object.kind, r.object.class_name, 0});
        it = rec.objects.end() - 1;
      }
      it->points += r.cloud.size();
    }
    rec.points = frame.points();
    rec.payload_bytes = frame.payload_bytes();
    rec.decoding_ms = frame.decode_ms;
    // Delta map frames change the persistent block map, which is what is shown.
    const ClientBlockMap::Result map_result = block_map.Apply(&frame);
    if (map_result == ClientBlockMap::Result::kTooLarge) {
      return ResourceExhaustedError(
          "frame " + std::to_string(frame.frame_id) + ": the block map would hold over " +
          std::to_string(block_map.max_points()) + " points, more than the client keeps");
    }
    rec.map_frame = map_result != ClientBlockMap::Result::kNotAMapFrame;
    if (map_result == ClientBlockMap::Result::kNeedsResync)
      session.RequestMapResync(block_map.last_sequence());
    if (rec.map_frame) {
      rec.points_per_region.clear();  // one "region" per block: not a per-region statistic
      rec.map_blocks = block_map.blocks();
      rec.map_points = block_map.points();
    }
    return Status::Ok();
  };
  cv::Mat image;
  bool save_image = false;
  std::uint64_t map_frames_caught_up = 0;
  while (true) {
    if (o.frames > 0 && rendered >= o.frames) {
      report.stopped_by_client = true;
      break;
    }
    if (context && !context->PollEvents()) {
      report.stopped_by_client = true;
      break;
    }
    for (const auto& [key, shift] : pending_keys) {
      const WindowAction a = controls.OnKey(key, shift);
      if (a.condition) session.SetCondition(*a.condition);
      if (a.object_filter) {
        auto filter = proto::ParseObjectFilter(*a.object_filter);
        if (filter.ok()) session.SetObjectFilter(*filter);
      }
      if (a.print) std::printf("%s\n", a.print->c_str());
    }
    pending_keys.clear();
    const std::int64_t now = SteadyNowMicros();
    if (o.max_run_s > 0 && (now - start_us) > o.max_run_s * 1e6) {
      report.stopped_by_client = true;
      break;
    }
    if ((now - last_progress_us) > o.timeout_s * 1e6) {
      report.close_reason = "timed out: no frame for " + std::to_string(o.timeout_s) + " s";
      break;
    }
    auto assembled = assembler.WaitPop(20.0);
    if (!assembled) {
      if (session.closed()) {
        // Drain what is still buffered, then stop.
        assembled = assembler.Pop(SteadyNowMicros() + static_cast<std::int64_t>(1e9));
        if (!assembled) break;
      } else {
        continue;
      }
    }
    DecodedFrame frame;
    FrameRecord rec;
    if (Status st = ingest(*assembled, &frame, &rec); !st.ok()) {
      report.close_reason = st.message();
      break;
    }
    // Catch-up: delta map frames are never dropped, so a client that renders slower than the
    // source would queue them and show an ever older map. It applies every map frame already
    // waiting and renders only the newest (the skipped ones count as caught up, not rendered).
    bool failed = false;
    while (renderer && rec.map_frame) {
      auto next = assembler.Pop(SteadyNowMicros());
      if (!next) break;
      DecodedFrame newer;
      FrameRecord newer_rec;
      if (Status st = ingest(*next, &newer, &newer_rec); !st.ok()) {
        report.close_reason = st.message();
        failed = true;
        break;
      }
      ++map_frames_caught_up;
      newer_rec.decoding_ms += rec.decoding_ms;  // the skipped frames' decoding was paid too
      frame = std::move(newer);
      rec = std::move(newer_rec);
    }
    if (failed) break;
    rec.log_read_ms = frame.server.log_read_ms;
    rec.conversion_server_ms = frame.server.conversion_ms;
    rec.partition_ms = frame.server.partition_ms;
    rec.sampling_ms = frame.server.sampling_ms;
    rec.encoding_ms = frame.server.encoding_ms;
    const std::int64_t offset = session.clock_offset_us();
    rec.timed = frame.timed;
    // The server's times are its word: saturating arithmetic (core/saturating.h).
    if (frame.timed)
      rec.transfer_ms =
          SaturatingSub(SaturatingAdd(frame.last_rx_us, offset), frame.send_time_us) / 1000.0;
    if (renderer) {
      // The head pose of this display, sampled once: the upload keeps what it can see.
      const GazeSample g = gaze->Sample((SteadyNowMicros() - start_us) * 1e-6);
      StageTimer convert;
      std::vector<gl::RenderRegion> regions;
      if (rec.map_frame) {
        regions = block_map.RenderRegions();
      } else {
        for (const auto& r : frame.regions)
          regions.push_back({&r.cloud, r.voxel_size_m, r.capture_spacing});
      }
      renderer->Upload(regions, o.view, g.T_world_head);
      rec.drawn = true;
      rec.points_drawn = renderer->uploaded_points();
      rec.conversion_client_ms = convert.ElapsedMs();
      StageTimer draw;
      renderer->Draw(g.T_world_head, o.view);
      if (!o.offscreen && controls.overlay()) {
        renderer->DrawOverlay(gl::GazeOverlayPoints(g.origin_m, g.direction, overlay_bounds()),
                              g.T_world_head, o.view);
      }
      double read_ms = 0.0;
      save_image = !o.save_frames_dir.empty() && rendered % std::max(1, o.save_every) == 0;
      if (save_image || video) {
        // Read before the window swaps (its back buffer is undefined after); not part of the
        // rendering stage.
        StageTimer read;
        context->ReadRgb(&image);
        read_ms = read.ElapsedMs();
      }
      context->Present();
      rec.rendering_ms = draw.ElapsedMs() - read_ms;
    }
    const std::int64_t done = SteadyNowMicros();
    session.set_processing_ms(rec.decoding_ms + rec.conversion_client_ms + rec.rendering_ms);
    if (frame.timed)
      rec.e2e_ms = SaturatingSub(SaturatingAdd(done, offset), frame.capture_time_us) / 1000.0;
    if (frame.timed && frame.gaze_sequence != 0) {
      rec.gaze_to_photon_ms = SaturatingSub(done, frame.gaze_client_time_us) / 1000.0;
      // The prediction horizon follows the measured latency (a slow average: one late frame
      // does not swing it).
      g2p_average_ms = g2p_average_ms < 0 ? rec.gaze_to_photon_ms
                                          : 0.9 * g2p_average_ms + 0.1 * rec.gaze_to_photon_ms;
      session.set_prediction_horizon_s(g2p_average_ms * 1e-3);
      // A replayed gaze knows where the eye truly is at display.
      if (mouse == nullptr) {
        if (const auto sent = session.GazeSent(frame.gaze_sequence)) {
          const double at_s = (done - session.gaze_start_us()) * 1e-6;
          const GazeSample truth = gaze->Sample(at_s);
          rec.gaze_error_deg = gaze::AngleDeg(truth.direction, sent->direction);
          rec.gaze_uncertainty_deg = sent->uncertainty_deg;
          if (const std::optional<bool> seen = gaze->SeenAt(at_s)) rec.gaze_seen = *seen ? 1 : 0;
        }
      }
    }
    rec.quality_scale = frame.quality_scale;
    rec.quality_stage = frame.quality_stage;
    rec.rate_estimate_bytes_per_s = frame.rate_estimate_bytes_per_s;
    rec.rendered_at_s = (done - start_us) * 1e-6;
    stats.Add(rec);
    if (report.frames.size() < o.max_frame_records) {
      report.frames.push_back(rec);
    } else {
      ++report.frame_records_dropped;
    }
    // The window's title line, twice a second: condition, frame rate, latency, bandwidth.
    if (context && !o.offscreen && done - title_us > 500'000) {
      const double dt = (done - title_us) * 1e-6;
      const std::uint64_t rx = session.rx_bytes();
      if (title_us > 0) {
        context->SetTitle(WindowTitle(controls.condition(), controls.object_filter(),
                                      (stats.frames() - title_frames) / dt, rec.e2e_ms,
                                      (rx - title_rx) / dt / 1e6));
      }
      title_us = done, title_frames = stats.frames(), title_rx = rx;
    }
    ++rendered;
    last_progress_us = done;
    // Saving is outside the measured stages: it is not part of displaying a frame.
    if (video) FR_RETURN_IF_ERROR(video->Write(image, rec.rendered_at_s));
    if (save_image) {
      save_image = false;
      cv::Mat bgr;
      cv::cvtColor(image, bgr, cv::COLOR_RGB2BGR);
      char name[64];
      std::snprintf(name, sizeof(name), "frame_%06d.png", rendered - 1);
      cv::imwrite((std::filesystem::path(o.save_frames_dir) / name).string(), bgr);
    }
    if (!o.save_ply_dir.empty()) {
      PointCloud all;
      auto append = [&all](const PointCloud& c) {
        all.positions.insert(all.positions.end(), c.positions.begin(), c.positions.end());
        all.colours_rgb.insert(all.colours_rgb.end(), c.colours_rgb.begin(), c.colours_rgb.end());
      };
      if (rec.map_frame) {
        for (const auto& [key, b] : block_map.map()) append(b.cloud);
      } else {
        for (const auto& r : frame.regions) append(r.cloud);
      }
      char name[64];
      std::snprintf(name, sizeof(name), "frame_%06d.ply", rendered - 1);
      FR_RETURN_IF_ERROR(WritePly((std::filesystem::path(o.save_ply_dir) / name).string(), all));
    }
    if (o.on_rendered) o.on_rendered(rendered, session);
  }
  const std::int64_t end_us = SteadyNowMicros();
  if (video) FR_RETURN_IF_ERROR(video->Close());
  if (report.close_reason.empty())
    report.close_reason = session.closed() ? session.close_reason() : "done";
  const AssemblerStats astats = assembler.stats();
  report.end = session.end();
  session.Close();
  ClientSummary& s = report.summary;
  s = stats.Summary();
  s.condition = session.welcome().condition;
  s.stream_mode = proto::StreamModeToString(o.session.hello.stream_mode);
  s.source = o.source_label;
  s.frames_dropped = astats.frames_dropped;
  s.late_chunks = astats.late_chunks;
  s.wall_s = (end_us - start_us) * 1e-6;
  s.rx_bytes = session.rx_bytes();
  s.tx_bytes = session.tx_bytes();
  s.rx_bytes_per_s = s.rx_bytes / std::max(s.wall_s, 1e-6);
  s.tx_bytes_per_s = s.tx_bytes / std::max(s.wall_s, 1e-6);
  s.clock_offset_ms = session.clock_offset_us() / 1000.0;
  s.map_resyncs = block_map.resyncs();
  s.map_frames_caught_up = map_frames_caught_up;
  s.best_rtt_ms = session.best_rtt_ms();
  if (!o.stats_json.empty()) {
    std::ofstream out(o.stats_json);
    out << SummaryToJson(s, o.stats_per_frame ? &report.frames : nullptr).dump(2) << "\n";
    if (!out) return IoError(o.stats_json + ": cannot write statistics");
  }
  return report;
}

Status ClientAppOptions::Validate() const {
  FR_RETURN_IF_ERROR(view.Validate());
  FR_RETURN_IF_ERROR(RequireInRange("--width", width, 16, 16384));
  FR_RETURN_IF_ERROR(RequireInRange("--height", height, 16, 16384));
  FR_RETURN_IF_ERROR(RequireNonNegative("--frames", frames));
  FR_RETURN_IF_ERROR(RequirePositive("--timeout", timeout_s));
  FR_RETURN_IF_ERROR(RequireNonNegative("--max-run", max_run_s));
  FR_RETURN_IF_ERROR(RequireInRange("--assembly-deadline-ms", assembly_deadline_ms, 1.0, 60000.0));
  FR_RETURN_IF_ERROR(RequireInRange("--decode-threads", decode_threads, 1, 64));
  FR_RETURN_IF_ERROR(RequireInRange("--save-every", save_every, 1, 1000000));
  return RequireInRange("--video-fps", video_fps, 1.0, 240.0);
}

}  // namespace fr
