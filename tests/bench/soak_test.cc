// A short hostile-peer soak against the built remote_server and user_client (docs/security.md
// has the full run): every misbehaving connection is closed within its deadline, the server's
// memory stays bounded, the real client streams to its end, and against hostile servers the
// client exits non-zero with a message. Bounds that hold on a slow (sanitizer) build.
#include <gtest/gtest.h>

#include "bench/soak.h"

namespace fr::bench {
namespace {

SoakOptions ShortSoak() {
  SoakOptions o;
  o.server_binary = FR_REMOTE_SERVER_BINARY;
  o.client_binary = FR_USER_CLIENT_BINARY;
  o.duration_s = 12.0;
  o.idle_connections = 120;
  o.forged_joins = 40;
  o.oversized_headers = 20;
  o.random_byte_peers = 20;
  o.churn_connections = 200;
  o.hello_timeout_s = 2.0;
  o.write_timeout_s = 3.0;
  o.holders_per_network = 32;
  o.slow_sessions = 12;
  o.baseline_s = 3.0;
  o.min_client_fps = 5.0;  // counts, not speed: the CI machine may be slow and busy
  o.min_fps_ratio = 0.0;   // the full run (docs/security.md) holds 90 %; a sanitizer build need not
  o.server_rss_bound_mb = 1024.0;
  return o;
}

TEST(SoakTest, HostilePeersCostOnlyTheirOwnConnections) {
  auto soak = RunSoak(ShortSoak());
  ASSERT_TRUE(soak.ok()) << soak.status();
  EXPECT_TRUE(soak->passed) << SoakTable(*soak, {});
  EXPECT_EQ(soak->client_exit, 0);
  ASSERT_GE(soak->attacks.size(), 14u);
  for (const auto& a : soak->attacks) {
    EXPECT_EQ(a.closed_by_server, a.must_close ? a.connections : 0) << a.name;
  }
  EXPECT_GT(soak->logins, 0);
  EXPECT_GE(soak->logins_admitted, 0.9 * soak->logins);
}

TEST(SoakTest, TheClientLeavesHostileServersWithAnErrorAndItsMemory) {
  auto cases = RunHostileServers(ShortSoak());
  ASSERT_TRUE(cases.ok()) << cases.status();
  ASSERT_EQ(cases->size(), 6u);
  for (const auto& c : *cases) {
    EXPECT_TRUE(c.passed) << c.name << ": exit " << c.client_exit << ", " << c.client_message
                          << ", " << c.client_max_rss_mb << " MB";
  }
}

}  // namespace
}  // namespace fr::bench
