#include "remote_server/streaming/connection_ledger.h"

#include <algorithm>

#include "net/address.h"

namespace fr {

void ConnectionLedger::Decrement(std::map<std::string, int>* counts, const std::string& key) {
  auto it = counts->find(key);
  if (it == counts->end()) return;
  if (--it->second <= 0) counts->erase(it);
}

void ConnectionLedger::Prune(std::map<std::string, RateWindow>* windows, std::int64_t now_us) {
  if (windows->size() < kMaxTrackedPrefixes) return;
  for (auto it = windows->begin(); it != windows->end();) {
    it = it->second.Expired(now_us) ? windows->erase(it) : std::next(it);
  }
  // Still full of live windows (a wide address range attacking at once): forget the oldest
  // state rather than grow; the pending and connection caps still hold.
  if (windows->size() >= kMaxTrackedPrefixes) windows->clear();
}

ConnectionLedger::AcceptDecision ConnectionLedger::OnAccept(const std::string& address,
                                                            std::int64_t now_us) {
  AcceptDecision d;
  const std::string prefix = net::AddressPrefix(address);
  const std::string host = net::HostKey(address);
  Prune(&accepts_, now_us);
  auto window = accepts_.try_emplace(prefix, limits_.max_accepts_per_prefix_per_s).first;
  if (!window->second.Allow(now_us)) {
    d.reason = "over " + std::to_string(limits_.max_accepts_per_prefix_per_s) +
               " connections a second from " + prefix;
    return d;
  }
  if (auto it = connections_per_host_.find(host);
      it != connections_per_host_.end() && it->second >= limits_.max_connections_per_host) {
    d.reason = std::to_string(it->second) + " connections open from " + host;
    return d;
  }
  if (auto it = pending_per_prefix_.find(prefix);
      it != pending_per_prefix_.end() && it->second >= limits_.max_pending_per_prefix) {
    d.reason = std::to_string(it->second) + " handshakes pending from " + prefix;
    return d;
  }
  if (pending_.size() >= static_cast<std::size_t>(limits_.max_pending)) {
    // The prefix holding the most pending handshakes gives up its oldest.
    const auto most =
        std::max_element(pending_per_prefix_.begin(), pending_per_prefix_.end(),
                         [](const auto& a, const auto& b) { return a.second < b.second; });
    for (const auto& [ticket, p] : pending_) {
      if (p.prefix == most->first) {
        d.evict = ticket;
        break;
      }
    }
  }
  d.accept = true;
  d.under_pressure = 2 * pending_.size() >= static_cast<std::size_t>(limits_.max_pending);
  d.ticket = next_ticket_++;
  pending_[d.ticket] = {prefix};
  ++pending_per_prefix_[prefix];
  ++connections_per_host_[host];
  return d;
}

void ConnectionLedger::PendingDone(std::uint64_t ticket) {
  auto it = pending_.find(ticket);
  if (it == pending_.end()) return;
  Decrement(&pending_per_prefix_, it->second.prefix);
  pending_.erase(it);
}

void ConnectionLedger::ConnectionClosed(const std::string& address) {
  Decrement(&connections_per_host_, net::HostKey(address));
}

std::optional<std::string> ConnectionLedger::RefuseSession(const std::string& address,
                                                           const std::string& identity) const {
  const std::string host = net::HostKey(address);
  auto it = sessions_per_host_.find(host);
  if (it != sessions_per_host_.end() && it->second >= limits_.max_sessions_per_host) {
    return "too many sessions from " + host + " (" + std::to_string(it->second) + ")";
  }
  if (!identity.empty()) {
    auto id = sessions_per_identity_.find(identity);
    if (id != sessions_per_identity_.end() && id->second >= limits_.max_sessions_per_identity) {
      return "too many sessions for " + identity + " (" + std::to_string(id->second) + ")";
    }
  }
  return std::nullopt;
}

void ConnectionLedger::SessionOpened(const std::string& address, const std::string& identity) {
  ++sessions_per_host_[net::HostKey(address)];
  if (!identity.empty()) ++sessions_per_identity_[identity];
}

void ConnectionLedger::SessionClosed(const std::string& address, const std::string& identity) {
  Decrement(&sessions_per_host_, net::HostKey(address));
  if (!identity.empty()) Decrement(&sessions_per_identity_, identity);
}

void ConnectionLedger::AuthFailed(const std::string& address, std::int64_t now_us) {
  Prune(&auth_failures_, now_us);
  const auto window_us = static_cast<std::int64_t>(limits_.auth_failure_window_s * 1e6);
  auto it =
      auth_failures_
          .try_emplace(net::AddressPrefix(address), limits_.max_auth_failures_per_prefix, window_us)
          .first;
  (void)it->second.Allow(now_us);
}

std::optional<double> ConnectionLedger::AuthThrottled(const std::string& address,
                                                      std::int64_t now_us) {
  auto it = auth_failures_.find(net::AddressPrefix(address));
  if (it == auth_failures_.end() || !it->second.Exhausted(now_us)) return std::nullopt;
  return static_cast<double>(it->second.RemainingUs(now_us)) * 1e-6;
}

}  // namespace fr
