#include "net/tcp_socket.h"

#include <cerrno>
#include <cstring>

// linux/tcp.h, not glibc's netinet/tcp.h: glibc's struct tcp_info stops before the fields the
// rate controller reads (notsent bytes, min RTT, delivery rate).
#include <linux/tcp.h>
#include <netinet/in.h>
#include <sys/socket.h>

namespace fr::net {

StatusOr<TcpInfo> ReadTcpInfo(int fd) {
  struct tcp_info raw;
  std::memset(&raw, 0, sizeof(raw));
  socklen_t len = sizeof(raw);
  if (getsockopt(fd, IPPROTO_TCP, TCP_INFO, &raw, &len) != 0) {
    return UnavailableError(std::string("TCP_INFO: ") + std::strerror(errno));
  }
  TcpInfo info;
  info.rtt_us = raw.tcpi_rtt;
  info.rtt_var_us = raw.tcpi_rttvar;
  info.snd_cwnd = raw.tcpi_snd_cwnd;
  info.snd_mss = raw.tcpi_snd_mss;
  info.unacked = raw.tcpi_unacked;
  info.total_retrans = raw.tcpi_total_retrans;
  // Fields added after the original structure: only valid when the kernel filled them.
  const auto has = [&](const void* field, std::size_t size) {
    return static_cast<std::size_t>(static_cast<const char*>(field) -
                                    reinterpret_cast<const char*>(&raw)) +
               size <=
           len;
  };
  if (has(&raw.tcpi_min_rtt, sizeof(raw.tcpi_min_rtt))) info.min_rtt_us = raw.tcpi_min_rtt;
  if (has(&raw.tcpi_notsent_bytes, sizeof(raw.tcpi_notsent_bytes)))
    info.notsent_bytes = raw.tcpi_notsent_bytes;
  if (has(&raw.tcpi_bytes_acked, sizeof(raw.tcpi_bytes_acked)))
    info.bytes_acked = raw.tcpi_bytes_acked;
  if (has(&raw.tcpi_delivery_rate, sizeof(raw.tcpi_delivery_rate))) {
    info.delivery_rate = raw.tcpi_delivery_rate;
    info.delivery_rate_app_limited = raw.tcpi_delivery_rate_app_limited != 0;
  }
  return info;
}

Status SetNotSentLowat(int fd, std::uint32_t bytes) {
  if (bytes == 0) return Status::Ok();
  if (setsockopt(fd, IPPROTO_TCP, TCP_NOTSENT_LOWAT, &bytes, sizeof(bytes)) != 0) {
    return UnavailableError(std::string("TCP_NOTSENT_LOWAT: ") + std::strerror(errno));
  }
  return Status::Ok();
}

Status SetCongestionControl(int fd, const std::string& name) {
  if (name.empty()) return Status::Ok();
  if (setsockopt(fd, IPPROTO_TCP, TCP_CONGESTION, name.data(),
                 static_cast<socklen_t>(name.size())) != 0) {
    return UnavailableError("TCP_CONGESTION '" + name + "': " + std::strerror(errno) +
                            " (see /proc/sys/net/ipv4/tcp_available_congestion_control)");
  }
  return Status::Ok();
}

StatusOr<std::string> CongestionControl(int fd) {
  char name[32] = {};
  socklen_t len = sizeof(name);
  if (getsockopt(fd, IPPROTO_TCP, TCP_CONGESTION, name, &len) != 0) {
    return UnavailableError(std::string("TCP_CONGESTION: ") + std::strerror(errno));
  }
  return std::string(name, strnlen(name, sizeof(name)));
}

}  // namespace fr::net
