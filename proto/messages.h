// The wire protocol between remote_server and user_client (specified in docs/protocol.md).
//
// Every message is a 12-byte header followed by a payload:
//   u32 magic 'FOVR' (bytes 46 4F 56 52) | u16 version | u16 type | u32 payload length
// little-endian, payload length <= kMaxPayloadBytes (and <= the receiver's own limit).
// This file holds the message types and their (de)serialisation; no sockets, no threads.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <variant>
#include <vector>

#include "core/sample_spacing.h"
#include "core/status.h"

namespace fr::proto {

inline constexpr std::uint32_t kMagic = 0x52564F46;  // "FOVR" on the wire
// 2: object labels, ObjectFilter. 3: join secrets, Bye codes, FrameReceipt, the client's message
// limit and latency target in Hello, gaze echo and rate-control fields in RegionChunk. 4: the
// predicted gaze's target display time and uncertainty in Gaze. 7: the capture's sample spacing
// in RegionChunk.
inline constexpr std::uint16_t kProtocolVersion = 7;
inline constexpr std::size_t kHeaderBytes = 12;
inline constexpr std::uint32_t kMaxPayloadBytes = 64u << 20;  // 64 MiB
// Chunks per frame: regions (split to fit the client's message limit), or regions × objects for
// the object-level conditions.
inline constexpr std::uint16_t kMaxRegions = 2048;
// Every wire string is at most this long, written and read alike.
inline constexpr std::size_t kMaxStringBytes = 4096;
// The largest gaze uncertainty a Gaze message may carry (degrees).
inline constexpr float kMaxGazeUncertaintyDeg = 30.0f;
// The per-session secret every StreamJoin must carry.
inline constexpr std::size_t kJoinSecretBytes = 16;
using JoinSecret = std::array<std::uint8_t, kJoinSecretBytes>;

enum class MessageType : std::uint16_t {
  kHello = 1,
  kWelcome = 2,
  kGaze = 3,
  kSetCondition = 4,
  kRegionChunk = 5,
  kPing = 6,
  kPong = 7,
  kBye = 8,
  kStreamJoin = 9,
  kObjectFilter = 10,
  kFrameReceipt = 11,
  kMapResync = 12,
};
const char* MessageTypeToString(MessageType t);

enum class StreamMode : std::uint8_t { kSingle = 0, kParallel = 1 };
const char* StreamModeToString(StreamMode m);
StatusOr<StreamMode> StreamModeFromString(const std::string& s);  // "single" | "parallel"

struct Header {
  std::uint32_t magic = kMagic;
  std::uint16_t version = kProtocolVersion;
  MessageType type = MessageType::kBye;
  std::uint32_t payload_bytes = 0;
};

// Client -> server, first message of the control connection.
struct Hello {
  std::string client_name;
  std::uint16_t protocol_version = kProtocolVersion;
  std::string condition = "F2";  // "F0".."F3", "FREF", "continuous" or bounds "5,8,18"
  StreamMode stream_mode = StreamMode::kSingle;
  std::uint8_t parallel_streams = 0;  // extra connections the client will open (parallel mode)
  std::string auth_token;             // empty = none
  // Initial object filter (ParseObjectFilter syntax, e.g. "drop:background"); empty = all.
  // Given here so that the very first frame is already filtered; ObjectFilter changes it later.
  std::string object_filter;
  // The largest message the client accepts (payload bytes); the server splits regions into
  // chunks that fit. 0 = kMaxPayloadBytes.
  std::uint32_t max_message_bytes = 0;
  // Capture-to-display latency the client wants, ms; the rate controller of `auto` keeps each
  // frame's transfer within it. 0 = the server's default (100 ms).
  std::uint16_t target_latency_ms = 0;
};

struct ConditionEntry {
  std::string name;
  std::vector<float> bounds_deg;
};

// Server -> client, answer to Hello.
struct Welcome {
  std::uint64_t session_id = 0;
  std::string server_info;
  std::int64_t server_time_us = 0;
  // Intrinsics of the source (width, height, fx, fy, cx, cy).
  std::uint32_t width = 0, height = 0;
  float fx = 0, fy = 0, cx = 0, cy = 0;
  // The source's first camera pose (T_world_camera, row-major; identity without poses): the
  // client's default head pose, so a fixed HMD looks at the scene.
  std::array<float, 16> initial_view{1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  std::string condition;                   // the condition in force
  std::uint8_t stream_count = 0;           // data connections (0: single mode, all on control)
  std::vector<ConditionEntry> conditions;  // the table the server offers
  JoinSecret join_secret{};                // random per session; every StreamJoin carries it
};

// Client -> server: gaze and head pose in the world frame (metres).
struct Gaze {
  std::int64_t client_time_us = 0;
  std::uint32_t sequence = 0;
  std::array<float, 3> origin{};      // eye position H
  std::array<float, 3> direction{};   // unit gaze direction
  std::array<float, 16> head_pose{};  // T_world_head, row-major
  std::uint8_t frame = 0;             // 0 = world frame of the stream (only value accepted)
  // A predicted gaze: the display time (client clock) it was predicted for, 0 = the measured
  // gaze, not a prediction; and how far the true gaze may be from it, degrees in [0, 30]. The
  // server widens the fovea and parafovea by the uncertainty for the frames it foveates with it.
  std::int64_t target_time_us = 0;
  float uncertainty_deg = 0.0f;
};

struct SetCondition {
  std::string condition;
};

// Server stage timings carried with every chunk of a frame (milliseconds).
struct ServerTimings {
  float log_read_ms = 0, conversion_ms = 0, partition_ms = 0, sampling_ms = 0, encoding_ms = 0;
};

// The object a chunk belongs to (object-level conditions; id 0 and kind 0 otherwise).
struct ObjectLabel {
  std::uint32_t id = 0;   // stable over frames; 0 = background / no object layer
  std::uint8_t kind = 0;  // objects::ObjectKind: 0 background, 1 semantic, 2 geometric, 3 structure
  std::int16_t class_id = -1;  // COCO class of a semantic object
  float confidence = 0;
  std::array<std::uint16_t, 4> box{};  // x, y, width, height in the source image (pixels)
  std::string class_name;              // at most 64 bytes
};

// Server -> client: one encoded region of one frame.
// What a RegionChunk carries. Region streams (every mode but delta map streaming) send only
// kRegion. A delta map frame (docs/delta_streaming.md) is a set of changes to the client's
// persistent block map: kBlockUpdate replaces block `block_key` with the payload (sampled at
// `block_level`, of `block_version`), kBlockRemove drops it, kMapHeartbeat says nothing changed
// (both without payload and points).
enum class ChunkKind : std::uint8_t {
  kRegion = 0,
  kBlockUpdate = 1,
  kBlockRemove = 2,
  kMapHeartbeat = 3
};
inline constexpr std::uint8_t kMaxChunkKind = 3;
// Block levels: 0 = every surfel of the block, l >= 1 = one point per voxel of base * 2^(l-1).
inline constexpr std::uint8_t kMaxBlockLevel = 15;

struct RegionChunk {
  std::uint64_t frame_id = 0;
  std::uint16_t region_index = 0;
  std::uint16_t region_count = 1;
  std::int64_t capture_time_us = 0;  // server clock
  std::int64_t send_time_us = 0;     // server clock, when the frame was handed to the socket
  ServerTimings timings;
  float voxel_size_m = 0;  // 0 = untouched
  float eccentricity_lo_deg = 0, eccentricity_hi_deg = 0;
  std::uint8_t codec = 0;  // codec::CodecId
  std::uint32_t point_count = 0;
  // How far apart the chunk's points were captured (core/sample_spacing.h: a point p stands for
  // (p − capture_origin_m) · capture_axis_per_px metres of surface), so that the client sizes
  // their splats; a zero axis = not given (surfels carry their radius, and a voxel sample stands
  // for its voxel). Finite; the axis at most 1 / px (a focal length of at least one pixel).
  std::array<float, 3> capture_origin_m{};
  std::array<float, 3> capture_axis_per_px{};
  ObjectLabel object;
  // The Gaze message this frame was foveated with (sequence 0 = none yet: the camera's view),
  // echoed so that the client can measure gaze-to-photon latency in its own clock.
  std::uint32_t gaze_sequence = 0;
  std::int64_t gaze_client_time_us = 0;
  // Rate control (condition `auto`): the quality factor the frame was made with (1 = the base
  // condition untouched), the ladder stage (QualityStage) and the server's delivery-rate
  // estimate for this client (bytes/s, 0 = none).
  float quality_scale = 1.0f;
  std::uint8_t quality_stage = 0;
  float rate_estimate_bytes_per_s = 0.0f;
  // Delta map streaming (kind != kRegion): the block, its level and version, and the session's
  // count of delta frames (1, 2, 3, ... without gaps: a gap means the client lost one).
  ChunkKind kind = ChunkKind::kRegion;
  std::array<std::int32_t, 3> block_key{};
  std::uint8_t block_level = 0;
  std::uint32_t block_version = 0;
  std::uint32_t map_sequence = 0;
  // false: the chunk leaves out its frame's fields (capture and send times, server timings, the
  // object label, the gaze echo, quality and rate), which the frame's first chunk carries. Only a
  // delta map chunk after the first of its frame may (docs/protocol.md): a delta frame is
  // hundreds of block chunks, and those fields were 78 of each one's 141 bytes of fields.
  bool frame_fields = true;
  std::vector<std::uint8_t> payload;
};

// True when the chunk gives its capture's sample spacing (a non-zero axis).
inline bool HasCaptureSpacing(const RegionChunk& c) {
  return c.capture_axis_per_px[0] != 0.0f || c.capture_axis_per_px[1] != 0.0f ||
         c.capture_axis_per_px[2] != 0.0f;
}
// The chunk's capture spacing, and the chunk fields of one (an invalid spacing clears them).
CaptureSpacing CaptureSpacingOf(const RegionChunk& c);
void SetCaptureSpacing(const CaptureSpacing& spacing, RegionChunk* c);

struct Ping {
  std::int64_t client_time_us = 0;
  std::uint32_t sequence = 0;
};

struct Pong {
  std::int64_t client_time_us = 0;  // echoed
  std::uint32_t sequence = 0;
  std::int64_t server_receive_us = 0, server_send_us = 0;
};

// Why a connection ends. A client exits successfully only on kEndOfStream (or when it stopped
// itself); every other code is an error for it.
enum class ByeCode : std::uint8_t {
  kEndOfStream = 0,     // the server's source ended and the last frame went out
  kClientFinished = 1,  // the client is done
  kServerShutdown = 2,  // the server is stopping
  kProtocolError = 3,   // a malformed, oversized or unexpected message
  kRefused = 4,         // version, authentication, capacity, condition
  kTimeout = 5,         // a deadline passed (hello, idle, write progress)
  kInternalError = 6,   // the server failed (encoding, resources)
};
inline constexpr std::uint8_t kMaxByeCode = 6;
const char* ByeCodeToString(ByeCode c);

struct Bye {
  ByeCode code = ByeCode::kClientFinished;
  std::string reason;
};

// Client -> server, first message of each extra connection in parallel mode.
struct StreamJoin {
  std::uint64_t session_id = 0;
  std::uint8_t stream_index = 0;  // 1..stream_count (0 is the control connection)
  JoinSecret join_secret{};       // Welcome's; compared in constant time
};

// Client -> server, once per frame the client finished receiving (complete, or superseded):
// the rate controller's view of what the link delivered. Times are the server's clock as the
// client estimates it (client clock + Ping/Pong offset); 0 before the first Pong.
struct FrameReceipt {
  std::uint64_t frame_id = 0;
  std::uint32_t bytes = 0;  // wire bytes of the frame's chunks that arrived
  std::uint16_t chunks_received = 0, chunk_count = 0;
  std::int64_t first_rx_server_us = 0;  // first byte of the frame's first chunk
  std::int64_t complete_server_us = 0;  // last byte of the frame's last chunk
  // The client's own time per frame (decode + conversion + rendering of its latest frame, ms):
  // what the rate controller leaves for it within the latency target.
  float client_processing_ms = 0.0f;
};

// Client -> server: the client lost a delta map frame (a gap in map_sequence, a partial or
// evicted frame) and has emptied its block map; the server forgets what it sent and sends every
// block again. `last_sequence` is the last map_sequence the client applied.
struct MapResync {
  std::uint32_t last_sequence = 0;
};

// Client -> server: which objects to stream (thesis §4.5 use cases). Applies to object-level
// conditions; ids and class names select objects (a class name matches semantic objects).
enum class ObjectFilterMode : std::uint8_t {
  kAll = 0,             // every object of the condition
  kPriority = 1,        // selected objects sent first and at full density, the rest as usual
  kDrop = 2,            // never send the selected objects ("background" selects the background)
  kOnly = 3,            // only the selected objects (a single object of interest)
  kBackgroundOnly = 4,  // only the background and structure
};
const char* ObjectFilterModeToString(ObjectFilterMode m);
struct ObjectFilter {
  ObjectFilterMode mode = ObjectFilterMode::kAll;
  std::vector<std::uint32_t> ids;
  std::vector<std::string> classes;  // COCO names, or "background", "structure", "geometric"
};
// "all" | "priority:chair,7" | "drop:background" | "only:12" | "background-only"
StatusOr<ObjectFilter> ParseObjectFilter(const std::string& text);

using Message = std::variant<Hello, Welcome, Gaze, SetCondition, RegionChunk, Ping, Pong, Bye,
                             StreamJoin, ObjectFilter, FrameReceipt, MapResync>;
MessageType TypeOf(const Message& m);

// Serialises `m` (header + payload) into `out` (overwritten).
void EncodeMessage(const Message& m, std::vector<std::uint8_t>* out);
// RegionChunk without its payload bytes: header and fields only, with the header's length
// covering `payload_bytes` that the caller sends right after (scatter-gather, no copy).
void EncodeRegionChunkPrefix(const RegionChunk& chunk, std::size_t payload_bytes,
                             std::vector<std::uint8_t>* out);
// Bytes of a RegionChunk's fields (everything but the codec payload), for message-size limits.
std::size_t RegionChunkFieldBytes(const RegionChunk& chunk);

// Parses a 12-byte header; rejects a bad magic, an unsupported version, an unknown type and a
// length over `max_payload_bytes` (before any payload is read).
StatusOr<Header> DecodeHeader(const std::uint8_t* data, std::size_t size,
                              std::uint32_t max_payload_bytes = kMaxPayloadBytes);
// Parses a payload of the given type; every field is checked, trailing bytes are an error.
StatusOr<Message> DecodePayload(MessageType type, const std::uint8_t* data, std::size_t size);

// Incremental parser for a byte stream (no I/O): bytes are read straight into its buffer
// (FreeSpace(), then Commit() what arrived) or copied in (Append()); then Next() until it returns
// kOutOfRange (needs more bytes). Any other error is fatal for the stream. A header is checked
// as soon as its 12 bytes are in, before any of its payload is read.
//
// One read brings as many messages as the kernel holds, so a stream of small messages (a delta
// frame is hundreds of block chunks of a few hundred bytes) costs a read per buffer instead of
// two per message (docs/protocol.md, "Framing on the wire").
//
// Memory: the buffer grows only to hold the message being read, and by doubling what it holds
// — never by what a header claims — so a peer that announces 64 MiB and sends one byte costs
// nothing; once empty, a buffer grown past four times its initial size returns to it.
class MessageParser {
 public:
  static constexpr std::size_t kDefaultCapacity = std::size_t{64} << 10;
  explicit MessageParser(std::uint32_t max_payload_bytes = kMaxPayloadBytes,
                         std::size_t initial_capacity = kDefaultCapacity);
  struct Space {
    std::uint8_t* data = nullptr;
    std::size_t size = 0;  // >= 1
  };
  // Room to read the next bytes into, valid until the next call to a non-const method.
  Space FreeSpace();
  // `n` bytes of FreeSpace() now hold data.
  void Commit(std::size_t n);
  void Append(const std::uint8_t* data, std::size_t size);
  // The next complete message; kOutOfRange = incomplete, wait for more bytes.
  StatusOr<Message> Next();
  // Header and payload bytes of the message Next() returned last.
  std::size_t last_wire_bytes() const { return last_wire_bytes_; }
  std::size_t buffered() const { return end_ - begin_; }
  std::size_t capacity() const { return capacity_; }  // bytes of buffer held
  void set_max_payload_bytes(std::uint32_t bytes) { max_payload_ = bytes; }

 private:
  void Reallocate(std::size_t capacity);

  std::uint32_t max_payload_;
  std::size_t initial_capacity_;
  std::unique_ptr<std::uint8_t[]> buffer_;
  std::size_t capacity_ = 0;
  std::size_t begin_ = 0, end_ = 0;  // unconsumed bytes: [begin_, end_)
  std::size_t last_wire_bytes_ = 0;
};

}  // namespace fr::proto
