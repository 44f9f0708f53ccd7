// The server's handshake and control-message rules as pure functions — no sockets, no
// threads — so that they can be tested and fuzzed on their own (fuzz/handshake_fuzzer.cc).
//
//   Admit            the first message of a connection: a Hello opens a session (or is refused
//                    with a reason), a StreamJoin asks to join one; anything else is refused.
//   ValidateJoin     a StreamJoin against its session: the join secret (constant time), the
//                    stream index, a duplicate. A bad join costs only the joining connection.
//   InterpretControl a message on an open session's control connection: what it asks for.
#pragma once

#include <cstdint>
#include <string>
#include <variant>
#include <vector>

#include "core/rate_window.h"
#include "foveation/condition.h"
#include "proto/messages.h"

namespace fr {

struct StreamServerOptions;

struct AdmissionContext {
  const StreamServerOptions* options = nullptr;
  std::size_t active_sessions = 0;
  bool has_objects = false;  // the server runs its object layer
};

struct NewSession {
  std::string identity;  // the token's named identity; "" for a shared token or none
  foveation::Condition condition;
  proto::ObjectFilter filter;
  std::uint8_t data_streams = 0;  // parallel mode: extra connections
  std::uint32_t max_message_bytes = proto::kMaxPayloadBytes;
  double target_latency_s = 0.1;
};
struct JoinRequest {
  proto::StreamJoin join;
};
struct Refusal {
  proto::ByeCode code = proto::ByeCode::kRefused;
  std::string reason;
  bool authentication_failed = false;  // a wrong token: counted and throttled per prefix
};
using Admission = std::variant<NewSession, JoinRequest, Refusal>;

Admission Admit(const AdmissionContext& context, const proto::Message& first);

// The one reason a refused StreamJoin is given, whatever was wrong (no such session, a wrong
// secret, index or duplicate): the joiner learns nothing about which sessions exist. The
// server's log has the detail.
inline constexpr const char* kJoinRefusedReason = "StreamJoin refused";

// `joined[i]`: data stream i + 1 is already attached.
Status ValidateJoin(const proto::JoinSecret& secret, std::uint8_t data_streams,
                    const std::vector<bool>& joined, const proto::StreamJoin& join);

// What a control message asks of a session.
struct GazeUpdate {
  proto::Gaze gaze;
};
struct ConditionChange {
  foveation::Condition condition;
};
struct FilterChange {
  proto::ObjectFilter filter;
};
// A client pings a few times a second (4 by default: the clock offset); a peer that pings
// faster than this floods — each Ping commands a Pong — and its session ends.
inline constexpr int kMaxPingsPerSecond = 100;
// Eye trackers sample at up to 1 kHz (the Vive Pro Eye at 120 Hz); Gaze beyond this rate is
// dropped (and counted), not acted on: only the latest gaze matters, and each costs a lock.
inline constexpr int kMaxGazePerSecond = 1000;

struct PingRequest {
  proto::Ping ping;
};
struct ReceiptReport {
  proto::FrameReceipt receipt;
};
struct ClientBye {
  std::string reason;
};
struct ResyncRequest {
  proto::MapResync resync;
};
using ControlAction = std::variant<GazeUpdate, ConditionChange, FilterChange, PingRequest,
                                   ReceiptReport, ResyncRequest, ClientBye, Refusal>;
ControlAction InterpretControl(const proto::Message& message, bool has_objects);

}  // namespace fr
