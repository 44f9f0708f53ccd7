#include "remote_server/streaming/server_app.h"

#include <chrono>
#include <csignal>
#include <fstream>
#include <thread>

#include <boost/asio.hpp>
#include <nlohmann/json.hpp>

#include "codec/region_codec.h"
#include "core/clock.h"
#include "core/log.h"
#include "remote_server/sources/source_factory.h"

namespace fr {
namespace asio = boost::asio;

namespace {

// Waits until SIGINT or SIGTERM, the duration, or (exit_when_done) the source's end with no
// session left. The end of the source has no event to wait on, so it is checked every 100 ms.
void ServeUntilDone(const ServerAppOptions& o, const SceneProducer& producer,
                    const StreamServer& server) {
  asio::io_context io;
  asio::signal_set signals(io, SIGINT, SIGTERM);
  signals.async_wait([&](const boost::system::error_code& ec, int signal_number) {
    if (!ec) log::Info("remote_server: signal {}: stopping", signal_number);
    io.stop();
  });
  asio::steady_timer deadline(io);
  if (o.duration_s > 0) {
    deadline.expires_after(
        std::chrono::microseconds(static_cast<std::int64_t>(o.duration_s * 1e6)));
    deadline.async_wait([&](const boost::system::error_code& ec) {
      if (!ec) io.stop();
    });
  }
  asio::steady_timer done_check(io);
  std::function<void()> check_done = [&] {
    done_check.expires_after(std::chrono::milliseconds(100));
    done_check.async_wait([&](const boost::system::error_code& ec) {
      if (ec) return;
      if (producer.finished() && server.active_sessions() == 0) {
        io.stop();
        return;
      }
      check_done();
    });
  };
  if (o.exit_when_done) check_done();
  io.run();
}

Status WriteStatsJson(const std::string& path, double seconds, const SceneProducer& producer,
                      const StreamServer& server, const StreamServerStats& stats) {
  const BlockCacheStats cache = server.block_cache()->stats();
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
      {"pending_evicted", stats.pending_evicted},
      {"auth_failures", stats.auth_failures},
      {"sessions_refused", stats.sessions_refused},
      {"gaze_received", stats.gaze_received},
      {"gaze_dropped", stats.gaze_dropped},
      {"accept_backoffs", stats.accept_backoffs},
      {"max_frames_held", server.max_frames_held()},
      {"block_encodings",
       {{"made", cache.misses},
        {"shared", cache.hits},
        {"evicted", cache.evictions},
        {"bytes", cache.bytes}}},
      {"send_queue_ms",
       {{"median", stats.send_queue_ms.median}, {"p95", stats.send_queue_ms.p95}}}};
  std::ofstream out(path);
  out << j.dump(2) << "\n";
  if (!out) return IoError(path + ": cannot write statistics");
  return Status::Ok();
}

}  // namespace

Status ServerAppOptions::Validate() const {
  if (!(duration_s >= 0.0)) return InvalidArgumentError("--duration must be >= 0");
  if (!objects && !object_pipeline.detector.model_path.empty()) {
    return InvalidArgumentError("--detector-model needs --objects");
  }
  FR_RETURN_IF_ERROR(producer.Validate());
  if (objects) FR_RETURN_IF_ERROR(object_pipeline.Validate());
  return server.Validate();
}

Status RunServer(const ServerAppOptions& o) {
  FR_RETURN_IF_ERROR(o.Validate());
  FR_ASSIGN_OR_RETURN(auto source, OpenSource(o.source_uri, o.source));
  const SourceInfo info = source->info();
  SceneProducer producer(std::move(source), o.producer);
  if (o.objects) {
    auto pipeline = objects::ObjectPipeline::Create(o.object_pipeline);
    if (!pipeline.ok()) return pipeline.status().WithContext("--detector-model");
    producer.SetObjectPipeline(std::move(pipeline).value());
  }
  StreamServer server(&producer, o.server);
  // Capture first, so that every Welcome carries the source's first camera pose.
  producer.Start();
  for (int i = 0; i < 1000 && producer.frames_published() == 0 && !producer.finished(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (producer.frames_published() == 0) {
    producer.Stop();
    return UnavailableError(info.uri + ": the source delivered no frame");
  }
  if (Status s = server.Start(); !s.ok()) {
    producer.Stop();
    return s;
  }
  if (!o.port_file.empty()) {
    std::ofstream(o.port_file) << server.port() << "\n";
  }
  const std::size_t tokens = o.server.auth_tokens.size();
  const std::string auth = tokens == 0 ? ""
                           : tokens == 1
                               ? ", token required"
                               : ", one of " + std::to_string(tokens) + " tokens required";
  log::Info("remote_server: {} ({}, {} frames, {}x{}) on {}:{}, codec {}{}{}", info.uri, info.kind,
            info.frame_count, info.intrinsics.width, info.intrinsics.height, o.server.bind_address,
            server.port(), codec::CodecIdToString(o.server.encoder.codec),
            o.server.tls ? ", TLS" : "", auth);

  const StageTimer uptime;
  ServeUntilDone(o, producer, server);
  const StreamServerStats stats = server.stats();
  server.Stop();
  producer.Stop();
  const double seconds = uptime.ElapsedMs() / 1000.0;
  log::Info(
      "remote_server: {:.1f} s, {} frames captured ({} bad skipped), {} sessions, {} frames sent, "
      "{} dropped, {:.2f} MB/s out",
      seconds, producer.frames_published(), producer.frames_skipped(), stats.sessions_opened,
      stats.frames_sent, stats.frames_dropped,
      static_cast<double>(stats.tx_bytes) / 1e6 / std::max(seconds, 1e-3));
  const BlockCacheStats cache = server.block_cache()->stats();
  if (cache.hits + cache.misses > 0) {
    log::Info(
        "remote_server: block encodings: {} made, {} shared ({:.0f} %), {} evicted, {:.1f} MB held",
        cache.misses, cache.hits,
        100.0 * static_cast<double>(cache.hits) / static_cast<double>(cache.hits + cache.misses),
        cache.evictions, static_cast<double>(cache.bytes) / 1e6);
  }
  if (!o.stats_json.empty()) {
    FR_RETURN_IF_ERROR(WriteStatsJson(o.stats_json, seconds, producer, server, stats));
  }
  return Status::Ok();
}

}  // namespace fr
