// Many viewers of one server (docs/delta_streaming.md §3, §5): N concurrent clients in this
// process (no rendering, distinct seeded scanpaths) against one in-process server, for each client
// count and each stream: in raw mode shared blocks or the thesis' per-client regions, in map mode
// (ground-truth poses) the delta block map or the whole foveated map every frame. Per run: every
// client's summary and the shared block encodings the server made and reused.
#pragma once

#include <string>
#include <vector>

#include "core/status.h"
#include "remote_server/streaming/delta_map.h"
#include "user_client/client_stats.h"

namespace fr::bench {

// The streams of a mode: the shared one first ("blocks" / "delta"), then the per-client one.
std::vector<std::string> DefaultStreams(const std::string& mode);

struct ManyClientsOptions {
  std::string source = "synthetic";
  std::string condition = "F2";
  std::vector<int> client_counts = {1, 2, 4, 8};
  std::string mode = "raw";  // raw | map
  // raw: blocks | regions (remote_server --raw-stream); map: delta | full (--map-stream).
  std::vector<std::string> streams = {"blocks", "regions"};
  int frames = 300;  // per client
  double rate_hz = 0.0;
  std::uint32_t seed = 1;  // client i follows scanpath seed + i
  bool progress = true;

  Status Validate() const;
};

struct ManyClientsRun {
  std::string stream;
  int clients = 0;
  std::vector<ClientSummary> summaries;  // the clients that finished, in client order
  std::vector<std::string> failures;     // "client i: reason" for those that did not
  BlockCacheStats block_cache;
};

struct ManyClientsResult {
  ManyClientsOptions options;
  std::string machine;
  std::vector<ManyClientsRun> runs;
};

StatusOr<ManyClientsResult> RunManyClients(const ManyClientsOptions& options);

// One table per stream: clients | frames/s per client (median, min) | e2e median ms (median
// over clients, max) | e2e p95 ms (median over clients) | dropped per client (median) | bytes
// per frame (median over clients) | encodings made / shared.
std::string ManyClientsMarkdown(const ManyClientsResult& result);
std::string ManyClientsJson(const ManyClientsResult& result);

}  // namespace fr::bench
