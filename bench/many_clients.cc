#include "bench/many_clients.h"

#include <algorithm>
#include <cstdio>
#include <thread>

#include <nlohmann/json.hpp>

#include "bench/experiment.h"
#include "core/log.h"
#include "core/statistics.h"
#include "remote_server/sources/source_factory.h"
#include "remote_server/streaming/stream_server.h"
#include "user_client/client_app.h"

namespace fr::bench {
namespace {

constexpr int kMaxClients = 64;

double FramesPerSecond(const ClientSummary& s) {
  return s.wall_s > 0 ? s.frames_rendered / s.wall_s : 0.0;
}

bool IsSharedStream(const std::string& stream) { return stream == "blocks" || stream == "delta"; }

StatusOr<ManyClientsRun> RunOnce(const ManyClientsOptions& o, const std::string& stream,
                                 int clients) {
  FR_ASSIGN_OR_RETURN(auto source, OpenSource(o.source, ServerSourceOptions()));
  SceneProducerOptions producer_options;
  producer_options.playback.rate_hz = o.rate_hz;
  producer_options.playback.loop = true;  // the clients stop after their frames
  producer_options.map_blocks = IsSharedStream(stream);
  StreamServerOptions server_options;
  if (o.mode == "map") {
    // Ground-truth poses where the source has them (the map then grows without tracking cost).
    producer_options.scene = SceneMode::kMap;
    producer_options.fusion.pose =
        source->info().has_ground_truth ? recon::PoseMode::kGroundTruth : recon::PoseMode::kTrack;
  } else {
    // As remote_server sets it for raw blocks (docs/delta_streaming.md §5).
    server_options.delta_map.coarsen_margin_levels = 1;
  }
  SceneProducer producer(std::move(source), producer_options);
  server_options.max_clients = std::max(server_options.max_clients, clients);
  StreamServer server(&producer, server_options);
  producer.Start();
  for (int i = 0; i < 500 && producer.frames_published() == 0 && !producer.finished(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  FR_RETURN_IF_ERROR(server.Start());
  std::vector<std::optional<StatusOr<ClientReport>>> reports(clients);
  std::vector<std::thread> threads;
  for (int i = 0; i < clients; ++i) {
    threads.emplace_back([&, i] {
      ClientAppOptions c;
      c.session.port = server.port();
      c.session.hello.client_name = "fr_bench-" + std::to_string(i + 1);
      c.session.hello.condition = o.condition;
      c.gaze = "scanpath:" + std::to_string(o.seed + static_cast<std::uint32_t>(i));
      c.render = false;
      c.frames = o.frames;
      c.timeout_s = 30.0;
      c.source_label = o.source;
      reports[i] = RunClient(c);
    });
  }
  for (auto& t : threads) t.join();
  ManyClientsRun run;
  run.stream = stream;
  run.clients = clients;
  run.block_cache = server.block_cache()->stats();
  server.Stop();
  producer.Stop();
  for (int i = 0; i < clients; ++i) {
    const StatusOr<ClientReport>& r = *reports[i];
    if (!r.ok()) {
      run.failures.push_back("client " + std::to_string(i + 1) + ": " + r.status().ToString());
    } else if (!r->summary.frames_rendered) {
      run.failures.push_back("client " + std::to_string(i + 1) + ": no frame (" + r->close_reason +
                             ")");
    } else {
      run.summaries.push_back(r->summary);
    }
  }
  return run;
}

template <typename F>
Summary OverClients(const ManyClientsRun& run, F value) {
  std::vector<double> v;
  for (const auto& s : run.summaries) v.push_back(value(s));
  return Summarise(std::move(v));
}

double MinOverClients(const ManyClientsRun& run) {
  double m = 0;
  bool first = true;
  for (const auto& s : run.summaries) {
    m = first ? FramesPerSecond(s) : std::min(m, FramesPerSecond(s));
    first = false;
  }
  return m;
}

double MaxE2eOverClients(const ManyClientsRun& run) {
  double m = 0;
  for (const auto& s : run.summaries) m = std::max(m, s.e2e_ms.median);
  return m;
}

}  // namespace

std::vector<std::string> DefaultStreams(const std::string& mode) {
  if (mode == "map") return {"delta", "full"};
  return {"blocks", "regions"};
}

Status ManyClientsOptions::Validate() const {
  if (client_counts.empty()) return InvalidArgumentError("--clients: no client count");
  for (int n : client_counts) {
    if (n < 1 || n > kMaxClients) {
      return InvalidArgumentError("--clients: " + std::to_string(n) + " is outside 1.." +
                                  std::to_string(kMaxClients));
    }
  }
  if (mode != "raw" && mode != "map")
    return InvalidArgumentError("--mode: '" + mode + "' is neither raw nor map");
  const std::vector<std::string> known = DefaultStreams(mode);
  const char* flag = mode == "raw" ? "--raw-stream" : "--map-stream";
  if (streams.empty()) return InvalidArgumentError(std::string(flag) + ": none given");
  for (const auto& s : streams) {
    if (std::find(known.begin(), known.end(), s) == known.end()) {
      return InvalidArgumentError(std::string(flag) + ": '" + s + "' is neither " + known[0] +
                                  " nor " + known[1]);
    }
  }
  if (frames < 1) return InvalidArgumentError("--frames must be at least 1");
  if (rate_hz < 0) return InvalidArgumentError("--rate must not be negative");
  return Status::Ok();
}

StatusOr<ManyClientsResult> RunManyClients(const ManyClientsOptions& options) {
  FR_RETURN_IF_ERROR(options.Validate());
  ManyClientsResult result;
  result.options = options;
  result.machine = MachineDescription();
  for (const std::string& stream : options.streams) {
    for (int n : options.client_counts) {
      if (options.progress) {
        log::Info("fr_bench: {} client{}, {} stream {}", n, n == 1 ? "" : "s", options.mode,
                  stream);
      }
      FR_ASSIGN_OR_RETURN(ManyClientsRun run, RunOnce(options, stream, n));
      result.runs.push_back(std::move(run));
    }
  }
  return result;
}

std::string ManyClientsMarkdown(const ManyClientsResult& result) {
  const ManyClientsOptions& o = result.options;
  std::string md = "## Many clients: " + o.condition + " on " + o.source + " (" + o.mode +
                   " mode), " + std::to_string(o.frames) +
                   " frames per client, no rendering\n\nMachine: " + result.machine +
                   " (server and clients in one process).\n";
  char line[512];
  const std::string flag = o.mode == "raw" ? "--raw-stream " : "--map-stream ";
  for (const std::string& stream : o.streams) {
    md += "\n### " + flag + stream + "\n\n";
    md +=
        "| clients | frames/s per client (median, min) | e2e median ms (median over clients, "
        "max) | e2e p95 ms (median) | dropped per client (median) | kB per frame (median) | "
        "encodings made / shared |\n|---|---|---|---|---|---|---|\n";
    for (const ManyClientsRun& run : result.runs) {
      if (run.stream != stream) continue;
      if (run.summaries.empty()) {
        std::snprintf(line, sizeof(line), "| %d (0 finished) | | | | | | |\n", run.clients);
        md += line;
        continue;
      }
      const Summary fps = OverClients(run, FramesPerSecond);
      const Summary e2e = OverClients(run, [](const ClientSummary& s) { return s.e2e_ms.median; });
      const Summary p95 = OverClients(run, [](const ClientSummary& s) { return s.e2e_ms.p95; });
      const Summary dropped =
          OverClients(run, [](const ClientSummary& s) { return double(s.frames_dropped); });
      const Summary bytes =
          OverClients(run, [](const ClientSummary& s) { return s.bytes_per_frame.median; });
      const std::string encodings = IsSharedStream(stream)
                                        ? std::to_string(run.block_cache.misses) + " / " +
                                              std::to_string(run.block_cache.hits)
                                        : "-";  // each client encodes its own frames
      std::snprintf(line, sizeof(line),
                    "| %d%s | %.1f, %.1f | %.1f, %.1f | %.1f | %.0f | %.1f | %s |\n", run.clients,
                    run.failures.empty()
                        ? ""
                        : (" (" + std::to_string(run.summaries.size()) + " finished)").c_str(),
                    fps.median, MinOverClients(run), e2e.median, MaxE2eOverClients(run), p95.median,
                    dropped.median, bytes.median / 1e3, encodings.c_str());
      md += line;
    }
  }
  for (const ManyClientsRun& run : result.runs) {
    for (const auto& f : run.failures) md += "\n* " + run.stream + ", " + f;
  }
  return md + "\n";
}

std::string ManyClientsJson(const ManyClientsResult& result) {
  nlohmann::json runs = nlohmann::json::array();
  for (const ManyClientsRun& run : result.runs) {
    nlohmann::json clients = nlohmann::json::array();
    for (const auto& s : run.summaries) clients.push_back(SummaryToJson(s, nullptr));
    runs.push_back({{"stream", run.stream},
                    {"clients", run.clients},
                    {"finished", run.summaries.size()},
                    {"failures", run.failures},
                    {"block_encodings_made", run.block_cache.misses},
                    {"block_encodings_shared", run.block_cache.hits},
                    {"client_summaries", clients}});
  }
  const ManyClientsOptions& o = result.options;
  const nlohmann::json j = {
      {"machine", result.machine},     {"source", o.source}, {"condition", o.condition},
      {"frames_per_client", o.frames}, {"seed", o.seed},     {"runs", runs}};
  return j.dump(2) + "\n";
}

}  // namespace fr::bench
