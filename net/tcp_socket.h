// TCP socket options the streaming code sets, and the kernel's per-connection view (TCP_INFO).
// Linux; on other systems the setters report kUnsupported... and ReadTcpInfo kUnavailable.
#pragma once

#include <cstdint>
#include <string>

#include "core/status.h"

namespace fr::net {

// What the kernel knows about one TCP connection (a subset of struct tcp_info).
struct TcpInfo {
  std::uint32_t rtt_us = 0;         // smoothed round-trip time
  std::uint32_t rtt_var_us = 0;     // its mean deviation
  std::uint32_t min_rtt_us = 0;     // windowed minimum RTT (0 when the kernel has none)
  std::uint32_t snd_cwnd = 0;       // congestion window, segments
  std::uint32_t snd_mss = 0;        // sender MSS, bytes
  std::uint32_t unacked = 0;        // segments sent and not yet acknowledged
  std::uint32_t notsent_bytes = 0;  // bytes written by the application, not yet sent
  std::uint64_t bytes_acked = 0;    // cumulative
  std::uint64_t delivery_rate = 0;  // the kernel's latest delivery-rate sample, bytes/s
  bool delivery_rate_app_limited = false;
  std::uint32_t total_retrans = 0;
  // Bytes sent and not yet acknowledged (segments x MSS: an upper bound).
  std::uint64_t unacked_bytes() const { return std::uint64_t{unacked} * snd_mss; }
};

StatusOr<TcpInfo> ReadTcpInfo(int fd);

// TCP_NOTSENT_LOWAT: the socket reports writable (and accepts new data) only while fewer than
// `bytes` written bytes wait unsent in the kernel, so data queues where the application can
// still replace it. 0 leaves the system default.
Status SetNotSentLowat(int fd, std::uint32_t bytes);
// TCP_CONGESTION (e.g. "bbr", "cubic"); empty leaves the system default.
Status SetCongestionControl(int fd, const std::string& name);
// The congestion control a socket uses.
StatusOr<std::string> CongestionControl(int fd);

}  // namespace fr::net
