// The hostile-peer soak (docs/security.md): a real remote_server and a real user_client
// (separate processes) stream F2 while this process attacks the server with misbehaving peers
// in parallel — idle connections, dribblers, ping floods that never read, forged joins,
// oversized headers, random bytes, connect/disconnect churn, handshake holders on four other
// networks, slow sessions from one host, one insider's token from many hosts, a gaze flood, Hellos
// with hundreds of `auto:` levels — bounded in count and time, on loopback only (127.x.y.z
// addresses stand for other networks), while legitimate logins from yet another network must keep
// being admitted. Measured: the real client's frame rate and latency, the server's resident memory,
// and how long each misbehaving connection lived against its deadline.
//
// The mirror image: user_client against hostile servers (no Welcome, 255 streams, a 64 MiB
// header, a frame-id jump, a crafted Draco payload): its exit status, message and peak memory.
// FR_SOAK_KEEP=1 keeps the scratch directory with the processes' logs.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/status.h"

namespace fr::bench {

struct SoakOptions {
  std::string server_binary = "build/remote_server/remote_server";
  std::string client_binary = "build/user_client/user_client";
  std::string source = "synthetic?width=320&height=240";
  double duration_s = 30.0;
  int idle_connections = 500;
  int dribblers = 4;
  int ping_flooders = 4;
  int forged_joins = 200;
  int oversized_headers = 100;
  int random_byte_peers = 100;
  int churn_connections = 1000;
  int holders_per_network = 32;    // idle connections from each of 4 other /24s
  int slow_sessions = 16;          // from one host, reading ~2 kB/s
  int token_hog_hosts = 8;         // one insider token, a slow session from each of these hosts
  int max_sessions_per_token = 4;  // passed to the server
  // The client streams unattacked this long first; under attack it must keep min_fps_ratio of
  // that frame rate.
  double baseline_s = 5.0;
  double min_fps_ratio = 0.9;
  // Bounds the soak checks (and reports).
  double min_client_fps = 25.0;
  double server_rss_bound_mb = 512.0;
  double client_rss_bound_mb = 1024.0;
  // The server's deadlines (passed to it) and the slack allowed on top.
  double hello_timeout_s = 5.0;
  double write_timeout_s = 10.0;
  double slack_s = 2.0;
  Status Validate() const;
};

struct AttackResult {
  std::string name;
  int connections = 0;         // opened
  int closed_by_server = 0;    // the server closed them (EOF or reset)
  double max_lifetime_s = 0;   // connect to close, the longest
  double deadline_s = 0;       // what the server's policy allows
  bool must_close = true;      // false: a peer the server serves (its cost is the client's)
  int closed_at_once = 0;      // within a second (and the slack) of connecting
  int must_close_at_once = 0;  // refused outright by the policy
  bool within_deadline() const { return max_lifetime_s <= deadline_s; }
};

struct SoakResult {
  std::vector<AttackResult> attacks;
  double client_fps = 0, client_e2e_median_ms = 0, client_e2e_p95_ms = 0;  // under attack
  double client_fps_unattacked = 0;
  int logins = 0, logins_admitted = 0;  // legitimate Hellos from another network meanwhile
  int client_exit = -1;
  double server_rss_start_mb = 0, server_rss_max_mb = 0;
  bool passed = false;
  std::vector<std::string> failures;
};

struct HostileServerCase {
  std::string name;
  int client_exit = -1;
  std::string client_message;  // the last line the client printed on stderr
  double client_max_rss_mb = 0;
  bool passed = false;  // non-zero exit, a message, within the memory bound
};

StatusOr<SoakResult> RunSoak(const SoakOptions& options);
StatusOr<std::vector<HostileServerCase>> RunHostileServers(const SoakOptions& options);

nlohmann::json SoakToJson(const SoakResult& soak, const std::vector<HostileServerCase>& mirror);
std::string SoakTable(const SoakResult& soak, const std::vector<HostileServerCase>& mirror);

}  // namespace fr::bench
