#include "remote_server/streaming/admission.h"

#include <algorithm>

#include "net/secrets.h"
#include "remote_server/streaming/stream_server.h"

namespace fr {

Admission Admit(const AdmissionContext& context, const proto::Message& first) {
  const StreamServerOptions& options = *context.options;
  if (auto* join = std::get_if<proto::StreamJoin>(&first)) return JoinRequest{*join};
  auto* hello = std::get_if<proto::Hello>(&first);
  if (hello == nullptr) {
    return Refusal{proto::ByeCode::kProtocolError,
                   std::string("expected Hello or StreamJoin, got ") +
                       proto::MessageTypeToString(proto::TypeOf(first))};
  }
  if (hello->protocol_version != proto::kProtocolVersion) {
    return Refusal{proto::ByeCode::kRefused, "Hello: protocol version " +
                                                 std::to_string(hello->protocol_version) +
                                                 " is not supported (server speaks " +
                                                 std::to_string(proto::kProtocolVersion) + ")"};
  }
  const net::AuthIdentity* identity = nullptr;
  if (!options.auth_tokens.empty()) {
    identity = options.auth_tokens.Match(hello->auth_token);
    if (identity == nullptr) {
      return Refusal{proto::ByeCode::kRefused, "Hello: authentication failed", true};
    }
  }
  if (context.active_sessions >= static_cast<std::size_t>(options.max_clients)) {
    return Refusal{proto::ByeCode::kRefused,
                   "server full (" + std::to_string(options.max_clients) + " clients)"};
  }
  auto condition = foveation::ParseCondition(hello->condition.empty() ? options.default_condition
                                                                      : hello->condition);
  if (!condition.ok()) {
    return Refusal{proto::ByeCode::kRefused, "Hello: " + condition.status().message()};
  }
  NewSession plan;
  if (identity != nullptr) plan.identity = identity->name;
  if (!hello->object_filter.empty()) {
    auto f = proto::ParseObjectFilter(hello->object_filter);
    if (!f.ok()) return Refusal{proto::ByeCode::kRefused, "Hello: " + f.status().message()};
    plan.filter = *f;
  }
  if (condition->objects != foveation::ObjectSelection::kNone && !context.has_objects) {
    return Refusal{proto::ByeCode::kRefused,
                   "Hello: condition " + condition->name +
                       " needs the server's object layer (remote_server --objects)"};
  }
  // Below a few kilobytes no chunk of a region fits: refuse rather than fail on every frame.
  constexpr std::uint32_t kMinMessageBytes = 16 * 1024;
  plan.max_message_bytes = hello->max_message_bytes == 0
                               ? proto::kMaxPayloadBytes
                               : std::min(hello->max_message_bytes, proto::kMaxPayloadBytes);
  if (plan.max_message_bytes < kMinMessageBytes) {
    return Refusal{proto::ByeCode::kRefused,
                   "Hello: max_message_bytes " + std::to_string(plan.max_message_bytes) +
                       " is below the " + std::to_string(kMinMessageBytes) + "-byte minimum"};
  }
  plan.target_latency_s = (hello->target_latency_ms > 0 ? hello->target_latency_ms
                                                        : options.default_target_latency_ms) *
                          1e-3;
  if (hello->stream_mode == proto::StreamMode::kParallel) {
    const int wanted =
        hello->parallel_streams > 0 ? hello->parallel_streams : condition->typical_region_count();
    plan.data_streams =
        static_cast<std::uint8_t>(std::clamp<int>(wanted, 1, options.max_parallel_streams));
  }
  plan.condition = std::move(condition).value();
  return plan;
}

Status ValidateJoin(const proto::JoinSecret& secret, std::uint8_t data_streams,
                    const std::vector<bool>& joined, const proto::StreamJoin& join) {
  if (!net::ConstantTimeEqual(secret.data(), join.join_secret.data(), secret.size())) {
    return InvalidArgumentError("StreamJoin: wrong join secret for session " +
                                std::to_string(join.session_id));
  }
  if (join.stream_index < 1 || join.stream_index > data_streams) {
    return InvalidArgumentError("StreamJoin: stream index " + std::to_string(join.stream_index) +
                                " is not in 1.." + std::to_string(data_streams));
  }
  if (join.stream_index - 1u < joined.size() && joined[join.stream_index - 1]) {
    return InvalidArgumentError("StreamJoin: stream " + std::to_string(join.stream_index) +
                                " already joined");
  }
  return Status::Ok();
}

ControlAction InterpretControl(const proto::Message& message, bool has_objects) {
  if (auto* gaze = std::get_if<proto::Gaze>(&message)) return GazeUpdate{*gaze};
  if (auto* set = std::get_if<proto::SetCondition>(&message)) {
    auto c = foveation::ParseCondition(set->condition);
    if (!c.ok()) return Refusal{proto::ByeCode::kRefused, "SetCondition: " + c.status().message()};
    if (c->objects != foveation::ObjectSelection::kNone && !has_objects) {
      return Refusal{proto::ByeCode::kRefused,
                     "SetCondition: " + c->name +
                         " needs the server's object layer (remote_server --objects)"};
    }
    return ConditionChange{std::move(c).value()};
  }
  if (auto* filter = std::get_if<proto::ObjectFilter>(&message)) return FilterChange{*filter};
  if (auto* ping = std::get_if<proto::Ping>(&message)) return PingRequest{*ping};
  if (auto* receipt = std::get_if<proto::FrameReceipt>(&message)) return ReceiptReport{*receipt};
  if (auto* resync = std::get_if<proto::MapResync>(&message)) return ResyncRequest{*resync};
  if (auto* bye = std::get_if<proto::Bye>(&message)) return ClientBye{bye->reason};
  return Refusal{proto::ByeCode::kProtocolError,
                 std::string("unexpected ") + proto::MessageTypeToString(proto::TypeOf(message)) +
                     " from the client"};
}

}  // namespace fr
