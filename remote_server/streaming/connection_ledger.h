// ConnectionLedger: who holds what of the server before and after authentication — pure
// bookkeeping (no sockets, no threads, the caller's clock), so that every limit is tested on
// its own. The server asks it at each accept, first message, session and failed
// authentication, and does what it answers.
//
// Keys (net/address.h): a *prefix* (IPv4 /24, IPv6 /64) is what one attacker is assumed to
// hold; a *host* is an IPv4 address or an IPv6 /64.
//   pending handshakes   at most `max_pending` in all and `max_pending_per_prefix` per prefix. At
//                        the global cap a new connection evicts the oldest pending one of the
//                        prefix holding the most (an attacker's idle holders churn; a legitimate
//                        handshake, which takes milliseconds, is rarely the oldest). Over half
//                        the cap is "pressure": new connections get a shorter first-message
//                        deadline.
//   accepts              at most `max_accepts_per_prefix_per_s` per prefix (each may cost a TLS
//                        handshake on the io thread).
//   connections          at most `max_connections_per_host` open per host, pending or not.
//   sessions             at most `max_sessions_per_host` per host, and at most
//                        `max_sessions_per_identity` per named identity (a user's own token,
//                        net/auth_tokens.h) wherever they connect from; a shared token's
//                        sessions are bounded by the server's max_clients alone.
//   failed auth          `max_auth_failures_per_prefix` within `auth_failure_window_s`, then
//                        every Hello from the prefix is refused until the window ends.
// Memory: the rate and failure tables are pruned of expired entries beyond kMaxTrackedPrefixes.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>

#include "core/rate_window.h"

namespace fr {

struct LedgerLimits {
  int max_pending = 128;
  int max_pending_per_prefix = 32;
  int max_accepts_per_prefix_per_s = 64;
  int max_connections_per_host = 64;
  int max_sessions_per_host = 8;
  int max_sessions_per_identity = 4;
  int max_auth_failures_per_prefix = 5;
  double auth_failure_window_s = 30.0;
};

class ConnectionLedger {
 public:
  static constexpr std::size_t kMaxTrackedPrefixes = 4096;

  explicit ConnectionLedger(const LedgerLimits& limits) : limits_(limits) {}

  struct AcceptDecision {
    bool accept = false;
    std::string reason;                  // why not (for the log)
    std::optional<std::uint64_t> evict;  // the pending ticket to close to make room
    std::uint64_t ticket = 0;            // this connection's, when accepted
    bool under_pressure = false;         // give it the shorter first-message deadline
  };
  // A connection from `address` arrived. When accepted it is pending and open: call
  // PendingDone(ticket) when its first message arrives or it closes, and ConnectionClosed when
  // it closes. An evicted ticket's PendingDone/ConnectionClosed come when the caller closes it.
  AcceptDecision OnAccept(const std::string& address, std::int64_t now_us);
  void PendingDone(std::uint64_t ticket);
  void ConnectionClosed(const std::string& address);

  // A Hello from `address` passed authentication as `identity` (a named identity, or "" for a
  // shared token or none) and asks for a session: the reason it may not have one, or nothing
  // (then call SessionOpened / SessionClosed with the same arguments).
  std::optional<std::string> RefuseSession(const std::string& address,
                                           const std::string& identity) const;
  void SessionOpened(const std::string& address, const std::string& identity);
  void SessionClosed(const std::string& address, const std::string& identity);

  // Failed authentication from `address`; and whether Hellos from its prefix are refused now
  // (seconds until they are not).
  void AuthFailed(const std::string& address, std::int64_t now_us);
  std::optional<double> AuthThrottled(const std::string& address, std::int64_t now_us);

  std::size_t pending() const { return pending_.size(); }
  std::size_t tracked_prefixes() const { return accepts_.size() + auth_failures_.size(); }

 private:
  struct Pending {
    std::string prefix;
  };
  static void Decrement(std::map<std::string, int>* counts, const std::string& key);
  void Prune(std::map<std::string, RateWindow>* windows, std::int64_t now_us);

  LedgerLimits limits_;
  std::uint64_t next_ticket_ = 1;
  std::map<std::uint64_t, Pending> pending_;  // by ticket: oldest first
  std::map<std::string, int> pending_per_prefix_, connections_per_host_, sessions_per_host_,
      sessions_per_identity_;
  std::map<std::string, RateWindow> accepts_, auth_failures_;  // by prefix
};

}  // namespace fr
