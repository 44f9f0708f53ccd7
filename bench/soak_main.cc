// fr_soak: the hostile-peer soak (bench/soak.h) against the built binaries, on loopback.
//
//   build/bench/fr_soak --duration 30 --json out/soak.json
//   build/bench/fr_soak --duration 10 --idle 100 --churn 200     (a short run)
#include <cstdio>
#include <fstream>

#include <CLI/CLI.hpp>

#include "bench/soak.h"
#include "core/log_cli.h"

int main(int argc, char** argv) {
  CLI::App app{"fr_soak: stream F2 while hostile peers attack the server, and the mirror image"};
  fr::bench::SoakOptions o;
  std::string json;
  bool no_mirror = false;
  app.add_option("--server", o.server_binary, "remote_server binary");
  app.add_option("--client", o.client_binary, "user_client binary");
  app.add_option("--source", o.source, "the server's source");
  app.add_option("--duration", o.duration_s, "seconds the real client streams");
  app.add_option("--idle", o.idle_connections, "idle connections");
  app.add_option("--dribblers", o.dribblers, "slow dribblers");
  app.add_option("--ping-floods", o.ping_flooders, "ping floods that never read");
  app.add_option("--forged-joins", o.forged_joins, "forged StreamJoins");
  app.add_option("--oversized", o.oversized_headers, "oversized headers");
  app.add_option("--random", o.random_byte_peers, "peers sending random bytes");
  app.add_option("--churn", o.churn_connections, "connect/disconnect churn");
  app.add_option("--holders", o.holders_per_network,
                 "idle connections from each of four other networks");
  app.add_option("--slow-sessions", o.slow_sessions, "slow sessions from one host");
  app.add_option("--token-hogs", o.token_hog_hosts,
                 "hosts spending one insider's token, a slow session each");
  app.add_option("--baseline", o.baseline_s, "seconds the real client streams unattacked first");
  app.add_option("--min-fps-ratio", o.min_fps_ratio,
                 "the share of its unattacked frame rate the client must keep under attack");
  app.add_option("--min-fps", o.min_client_fps, "the real client's frame rate bound");
  app.add_option("--server-rss-mb", o.server_rss_bound_mb, "the server's memory bound");
  app.add_option("--client-rss-mb", o.client_rss_bound_mb, "the client's memory bound (mirror)");
  app.add_flag("--no-mirror", no_mirror, "skip the hostile-server half");
  app.add_option("--json", json, "write the results as JSON");
  fr::log::AddLogLevelOption(&app);
  CLI11_PARSE(app, argc, argv);
  auto soak = fr::bench::RunSoak(o);
  if (!soak.ok()) {
    std::fprintf(stderr, "fr_soak: %s\n", soak.status().ToString().c_str());
    return 1;
  }
  std::vector<fr::bench::HostileServerCase> mirror;
  if (!no_mirror) {
    auto m = fr::bench::RunHostileServers(o);
    if (!m.ok()) {
      std::fprintf(stderr, "fr_soak: %s\n", m.status().ToString().c_str());
      return 1;
    }
    mirror = *m;
  }
  std::printf("%s", fr::bench::SoakTable(*soak, mirror).c_str());
  const auto j = fr::bench::SoakToJson(*soak, mirror);
  if (!json.empty()) std::ofstream(json) << j.dump(2) << "\n";
  return j["passed"].get<bool>() ? 0 : 1;
}
