// The remote server as one call, as RunClient is the client: opens the source, starts the scene
// producer (and the object layer), serves clients until SIGINT or SIGTERM (an Asio signal_set),
// the duration, or — with exit_when_done — the end of the source with no session left; then
// stops, logs the run's totals and writes the statistics JSON. remote_server_main.cc only parses
// options into ServerAppOptions.
#pragma once

#include <string>

#include "core/status.h"
#include "remote_server/objects/object_pipeline.h"
#include "remote_server/sources/source_options.h"
#include "remote_server/streaming/scene_producer.h"
#include "remote_server/streaming/stream_server.h"

namespace fr {

struct ServerAppOptions {
  std::string source_uri = "synthetic";
  SourceOptions source;
  SceneProducerOptions producer;
  StreamServerOptions server;
  bool objects = false;  // segment every frame (ObjectPipeline)
  objects::ObjectPipelineOptions object_pipeline;
  std::string port_file;    // the port actually bound, written once listening
  std::string stats_json;   // the run's statistics, written at exit
  double duration_s = 0.0;  // 0 = until a signal
  bool exit_when_done = false;
  // Rejects a negative duration and a detector model without objects; the parts validate
  // their own options.
  Status Validate() const;
};

Status RunServer(const ServerAppOptions& options);

}  // namespace fr
