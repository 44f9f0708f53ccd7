// EmulatedLink: a constrained network for tests and benchmarks, made by the process itself.
//
// Create() moves the calling thread — and every thread it creates afterwards — into a new
// network namespace (needs root / CAP_SYS_ADMIN; the process's older threads stay outside) with
// its loopback up at the spec's MTU, segmentation offload limited to it (so the shaper sees
// packets of a real link's size, not 64 KiB loopback super-packets). Attach(server_port) then
// shapes the server -> client direction with the kernel's token bucket (tbf under an htb class
// selected by the server's source port; acknowledgements and the client's messages pass
// unshaped, as on a real downlink) and, for a delay, either puts netem beside the shaper (when
// the kernel has it) or starts an in-process TCP relay that holds each direction's bytes for
// the one-way delay. Clients connect to the port Attach() returns. A rate schedule
// ("50mbit@0s,10mbit@10s") is applied by a thread with `tc qdisc change` from StartSchedule().
//
// The relay is a split connection: the server's TCP sees the bottleneck rate (tbf sits between
// the server and the relay) but not the added delay, which the application sees (Ping/Pong,
// frame receipts, end-to-end latency). Where netem exists, TCP sees the delay too.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "core/status.h"

namespace fr::net {

struct LinkSpec {
  struct Step {
    double at_s = 0.0;
    double rate_bits_per_s = 0.0;  // 0 = unshaped
  };
  std::vector<Step> schedule;  // empty = unshaped
  double one_way_delay_s = 0.0;
  std::size_t burst_bytes = 256 * 1024;
  double queue_latency_s = 0.4;  // tbf's `latency`: the longest a packet may wait
  int mtu = 1500;
  // Shape every packet on the loopback, both directions in one bucket (the plain
  // `tc qdisc add dev lo root tbf ...` of a quick manual test) instead of the downlink only.
  bool shape_both_directions = false;

  // "rate=20mbit,delay=20ms", "rate=50mbit@0s,10mbit@10s,50mbit@20s", with optional
  // burst=256kb, latency=400ms, mtu=1500, both (shape both directions). Units: bit, kbit,
  // mbit, gbit; b, kb, mb (bytes); s, ms.
  static StatusOr<LinkSpec> Parse(const std::string& text);
  std::string ToString() const;
  bool shaped() const { return !schedule.empty(); }
  // The scheduled rate at `t_s` seconds (0 = unshaped).
  double RateAt(double t_s) const;
  double duration_s() const { return schedule.empty() ? 0.0 : schedule.back().at_s; }
};

class EmulatedLink {
 public:
  // kUnavailable (with the reason: no privilege, no `ip`/`tc`) when a namespace cannot be made.
  static StatusOr<std::unique_ptr<EmulatedLink>> Create(const LinkSpec& spec);
  ~EmulatedLink();
  EmulatedLink(const EmulatedLink&) = delete;
  EmulatedLink& operator=(const EmulatedLink&) = delete;

  // Shapes traffic from `server_port` and adds the delay; returns the port clients use.
  StatusOr<std::uint16_t> Attach(std::uint16_t server_port);
  // Starts the rate schedule's clock now (its first step is applied by Attach()).
  void StartSchedule();
  // Undoes Attach(): stops the schedule and the relay, removes the shaping (so that another
  // server port can be attached).
  void Detach();
  const LinkSpec& spec() const { return spec_; }
  bool uses_netem() const { return netem_; }
  bool uses_relay() const { return relay_ != nullptr; }
  // "tbf 20 Mbit/s burst 256 KiB (downlink), MTU 1500, delay 20 ms by relay".
  std::string Describe() const;
  class Relay;

 private:
  explicit EmulatedLink(const LinkSpec& spec);
  Status ApplyRate(double rate_bits_per_s, bool first);

  LinkSpec spec_;
  int original_ns_fd_ = -1;
  bool netem_ = false;
  std::uint16_t shaped_port_ = 0;
  std::unique_ptr<Relay> relay_;
  std::thread scheduler_;
  std::atomic<bool> stop_{false};
};

// Runs a program (argv[0] looked up in PATH) and waits for it; its stderr in the error.
Status RunCommand(const std::vector<std::string>& argv);

}  // namespace fr::net
