// The server's per-peer bookkeeping on its own (issue 37 M2, M3, L6, L7): no sockets, the
// caller's clock.
#include "remote_server/streaming/connection_ledger.h"

#include <gtest/gtest.h>

namespace fr {
namespace {

LedgerLimits Small() {
  LedgerLimits l;
  l.max_pending = 4;
  l.max_pending_per_prefix = 2;
  l.max_accepts_per_prefix_per_s = 100;
  l.max_connections_per_host = 3;
  l.max_sessions_per_host = 1;
  l.max_auth_failures_per_prefix = 2;
  l.auth_failure_window_s = 10.0;
  return l;
}

TEST(ConnectionLedgerTest, PendingAreCappedPerPrefixAndTheBiggestPrefixGivesUpItsOldest) {
  ConnectionLedger ledger(Small());
  const std::int64_t t = 1'000'000;
  const auto a1 = ledger.OnAccept("10.0.1.1", t);
  const auto a2 = ledger.OnAccept("10.0.1.2", t);  // the same /24
  ASSERT_TRUE(a1.accept && a2.accept);
  EXPECT_FALSE(ledger.OnAccept("10.0.1.3", t).accept) << "a third from 10.0.1.0/24";
  const auto b1 = ledger.OnAccept("10.0.2.1", t);
  ASSERT_TRUE(b1.accept);
  EXPECT_TRUE(b1.under_pressure) << "half the cap is pending";
  const auto c1 = ledger.OnAccept("10.0.3.1", t);  // the fourth: the cap is now full
  ASSERT_TRUE(c1.accept);
  EXPECT_FALSE(c1.evict.has_value());
  const auto d1 = ledger.OnAccept("10.0.4.1", t);  // over the cap: 10.0.1/24 holds the most
  ASSERT_TRUE(d1.accept);
  ASSERT_TRUE(d1.evict.has_value());
  EXPECT_EQ(*d1.evict, a1.ticket) << "the oldest of the prefix holding the most";
  ledger.PendingDone(a1.ticket);  // the caller closed it
  ledger.ConnectionClosed("10.0.1.1");
  EXPECT_EQ(ledger.pending(), 4u);
}

TEST(ConnectionLedgerTest, ConnectionsAndSessionsAreCappedPerHost) {
  ConnectionLedger ledger(Small());
  std::int64_t t = 1'000'000;
  for (int i = 0; i < 3; ++i) {
    const auto d = ledger.OnAccept("10.0.9.9", t);
    ASSERT_TRUE(d.accept) << i;
    ledger.PendingDone(d.ticket);  // each became a session's connection
  }
  EXPECT_FALSE(ledger.OnAccept("10.0.9.9", t).accept) << "a fourth connection from the host";
  ledger.ConnectionClosed("10.0.9.9");
  EXPECT_TRUE(ledger.OnAccept("10.0.9.9", t).accept);
  EXPECT_FALSE(ledger.RefuseSession("10.0.9.9", "").has_value());
  ledger.SessionOpened("10.0.9.9", "");
  const auto why = ledger.RefuseSession("10.0.9.9", "");
  ASSERT_TRUE(why.has_value());
  EXPECT_NE(why->find("10.0.9.9"), std::string::npos) << *why;
  EXPECT_FALSE(ledger.RefuseSession("10.0.9.8", "").has_value()) << "another host";
  // An IPv6 host is its /64.
  ledger.SessionOpened("2001:db8::1", "");
  EXPECT_TRUE(ledger.RefuseSession("2001:db8::ffff", "").has_value());
  ledger.SessionClosed("2001:db8::1", "");
  EXPECT_FALSE(ledger.RefuseSession("2001:db8::ffff", "").has_value());
}

TEST(ConnectionLedgerTest, ANamedIdentityIsCappedWhereverItConnectsFrom) {
  LedgerLimits limits = Small();
  limits.max_sessions_per_identity = 2;
  ConnectionLedger ledger(limits);
  ledger.SessionOpened("10.0.1.1", "alice");
  ledger.SessionOpened("10.0.2.1", "alice");
  const auto why = ledger.RefuseSession("10.0.3.1", "alice");
  ASSERT_TRUE(why.has_value()) << "a third host, the same token";
  EXPECT_NE(why->find("alice"), std::string::npos) << *why;
  EXPECT_FALSE(ledger.RefuseSession("10.0.3.1", "bob").has_value()) << "another user";
  for (int i = 0; i < 5; ++i) {  // a shared token (or none) has no identity cap
    EXPECT_FALSE(ledger.RefuseSession("10.0." + std::to_string(10 + i) + ".1", "").has_value());
    ledger.SessionOpened("10.0." + std::to_string(10 + i) + ".1", "");
  }
  ledger.SessionClosed("10.0.1.1", "alice");
  EXPECT_FALSE(ledger.RefuseSession("10.0.3.1", "alice").has_value());
}

TEST(ConnectionLedgerTest, AcceptsArePacedPerPrefix) {
  LedgerLimits l = Small();
  l.max_accepts_per_prefix_per_s = 3;
  l.max_pending_per_prefix = 100;
  l.max_pending = 100;
  l.max_connections_per_host = 100;
  ConnectionLedger ledger(l);
  int accepted = 0;
  for (int i = 0; i < 10; ++i) accepted += ledger.OnAccept("10.0.5.1", 1'000'000 + i).accept;
  EXPECT_EQ(accepted, 3);
  EXPECT_TRUE(ledger.OnAccept("10.0.6.1", 1'000'100).accept) << "another prefix";
  EXPECT_TRUE(ledger.OnAccept("10.0.5.1", 2'000'001).accept) << "the next second";
}

TEST(ConnectionLedgerTest, FailedAuthenticationsThrottleTheirPrefixForTheWindow) {
  ConnectionLedger ledger(Small());
  const std::int64_t t = 5'000'000;
  EXPECT_FALSE(ledger.AuthThrottled("10.0.7.1", t).has_value());
  ledger.AuthFailed("10.0.7.1", t);
  EXPECT_FALSE(ledger.AuthThrottled("10.0.7.2", t + 1).has_value());
  ledger.AuthFailed("10.0.7.1", t + 2);
  const auto wait = ledger.AuthThrottled("10.0.7.200", t + 3);
  ASSERT_TRUE(wait.has_value()) << "two failures from the /24";
  EXPECT_NEAR(*wait, 10.0, 1e-3);
  EXPECT_FALSE(ledger.AuthThrottled("10.0.8.1", t + 3).has_value());
  EXPECT_FALSE(ledger.AuthThrottled("10.0.7.1", t + 10'000'001).has_value()) << "window over";
}

TEST(ConnectionLedgerTest, ItsTablesStayBoundedUnderAWideAttack) {
  LedgerLimits l = Small();
  l.max_pending = 1'000'000;
  l.max_pending_per_prefix = 1'000'000;
  ConnectionLedger ledger(l);
  for (int i = 0; i < 20'000; ++i) {
    const std::string a =
        "10." + std::to_string(i / 256 % 256) + "." + std::to_string(i % 256) + ".1";
    const auto d = ledger.OnAccept(a, 1'000'000);
    if (d.accept) {
      ledger.PendingDone(d.ticket);
      ledger.ConnectionClosed(a);
    }
    ledger.AuthFailed(a, 1'000'000);
  }
  EXPECT_LE(ledger.tracked_prefixes(), 2 * ConnectionLedger::kMaxTrackedPrefixes);
  EXPECT_EQ(ledger.pending(), 0u);
}

}  // namespace
}  // namespace fr
