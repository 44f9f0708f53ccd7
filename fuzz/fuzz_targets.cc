#include "fuzz/fuzz_targets.h"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>

#include "codec/internal/codecs.h"
#include "codec/region_codec.h"
#include "core/ply_io.h"
#include "proto/messages.h"
#include "remote_server/sources/klg_log.h"
#include "remote_server/sources/open3d_source.h"
#include "remote_server/streaming/admission.h"
#include "remote_server/streaming/stream_server.h"
#include "user_client/block_map.h"
#include "user_client/decoder_pool.h"
#include "user_client/frame_assembler.h"

// A broken invariant: abort, so that libFuzzer (and the corpus test) report it.
#define FR_FUZZ_CHECK(cond)                                                                    \
  do {                                                                                         \
    if (!(cond)) {                                                                             \
      std::fprintf(stderr, "fuzz invariant broken at %s:%d: %s\n", __FILE__, __LINE__, #cond); \
      std::abort();                                                                            \
    }                                                                                          \
  } while (0)

namespace fr::fuzz {
namespace {

bool Decode(codec::CodecId id, const std::uint8_t* data, std::size_t size) {
  static thread_local std::unique_ptr<codec::RegionCodec> codecs[4];
  auto& codec = codecs[static_cast<int>(id)];
  if (!codec) codec = std::move(codec::MakeCodec(id)).value();
  if (size < 4) return false;
  codec::DecodeLimits limits;
  limits.max_points = 200'000;
  std::memcpy(&limits.declared_points, data, 4);
  PointCloud out;
  const Status s = codec->Decode(data + 4, size - 4, limits, &out);
  if (!s.ok()) {
    FR_FUZZ_CHECK(out.empty());
    return false;
  }
  FR_FUZZ_CHECK(out.IsConsistent());
  FR_FUZZ_CHECK(out.size() <= limits.max_points);
  if (id != codec::CodecId::kPclOctree && limits.declared_points != 0) {
    FR_FUZZ_CHECK(out.size() == limits.declared_points);
  }
  FR_FUZZ_CHECK(codec::CheckFinite(out, "fuzz").ok());
  return true;
}

std::string ScratchPath(const char* suffix) {
  const char* dir = std::getenv("TMPDIR");
  return std::string(dir != nullptr ? dir : "/tmp") + "/fr_fuzz_" + std::to_string(getpid()) +
         suffix;
}

bool WriteScratch(const std::string& path, const std::uint8_t* data, std::size_t size) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return static_cast<bool>(out);
}

}  // namespace

bool MessageParser(const std::uint8_t* data, std::size_t size) {
  proto::MessageParser parser(1u << 20);
  parser.Append(data, size);
  std::size_t offset = 0;
  bool any = false;
  for (int i = 0; i < 256; ++i) {
    const std::size_t before = parser.buffered();
    auto m = parser.Next();
    if (!m.ok()) break;
    const std::size_t consumed = before - parser.buffered();
    std::vector<std::uint8_t> again;
    proto::EncodeMessage(*m, &again);
    // What decodes re-encodes to exactly the bytes it came from.
    FR_FUZZ_CHECK(again.size() == consumed);
    FR_FUZZ_CHECK(std::memcmp(again.data(), data + offset, consumed) == 0);
    offset += consumed;
    any = true;
  }
  return any;
}

bool RawDecode(const std::uint8_t* data, std::size_t size) {
  return Decode(codec::CodecId::kRaw, data, size);
}
bool DracoDecode(const std::uint8_t* data, std::size_t size) {
  return Decode(codec::CodecId::kDraco, data, size);
}
bool OctreeFraming(const std::uint8_t* data, std::size_t size) {
  if (size < 4) return false;
  codec::DecodeLimits limits;
  limits.max_points = 200'000;
  std::memcpy(&limits.declared_points, data, 4);
  return codec::internal::CheckOctreeFraming(data + 4, size - 4, limits).ok();
}

bool Assembler(const std::uint8_t* data, std::size_t size) {
  // Records of 8 bytes: op, frame delta (i16), region index, region count, payload size in
  // 128-byte units, time step (ms), fill byte (odd: a delta map chunk). Small bounds so that the
  // input can reach them: payloads up to 32 KiB against a 16 KiB byte bound (larger payloads only
  // cost allocation and memset under ASan, 366 executions/s with 255 KiB; fuzz.sh --runs needs
  // thousands).
  AssemblerLimits limits;
  limits.max_pending_frames = 4;
  limits.max_pending_bytes = 16 * 1024;
  limits.max_frame_id_jump = 1000;
  FrameAssembler assembler(20.0, limits);
  std::int64_t now = 1'000'000;
  std::uint64_t frame = 1000, last_popped = 0;
  bool any = false;
  for (std::size_t at = 0; at + 8 <= size; at += 8) {
    const std::uint8_t* r = data + at;
    std::int16_t delta;
    std::memcpy(&delta, r + 1, 2);
    now += r[6] * 1000;
    switch (r[0] % 4) {
      case 0:
      case 2: {
        proto::RegionChunk c;
        frame = static_cast<std::uint64_t>(std::max<std::int64_t>(
            1, static_cast<std::int64_t>(frame) + delta + (r[0] % 4 == 2 ? (1ll << 40) : 0)));
        c.frame_id = frame;
        c.region_count = static_cast<std::uint16_t>(std::max(1, r[4] % 9));
        c.region_index = static_cast<std::uint16_t>(r[3] % 9);
        if (c.region_index >= c.region_count) break;  // the parser never lets such a chunk in
        c.payload.assign(static_cast<std::size_t>(r[5]) * 128, r[7]);
        // Delta map frames follow other rules (never superseded): odd fill bytes make one.
        if (r[7] & 1) c.kind = proto::ChunkKind::kBlockUpdate, c.map_sequence = 1;
        (void)assembler.Add(std::move(c), now);
        break;
      }
      default: {
        auto f = assembler.Pop(now);
        if (!f) break;
        any = true;
        FR_FUZZ_CHECK(f->frame_id > last_popped);  // never an older frame after a newer one
        last_popped = f->frame_id;
        FR_FUZZ_CHECK(f->chunks.size() <= f->region_count);
        for (std::size_t i = 0; i < f->chunks.size(); ++i) {
          FR_FUZZ_CHECK(f->chunks[i].region_index < f->region_count);
          if (i > 0) FR_FUZZ_CHECK(f->chunks[i].region_index > f->chunks[i - 1].region_index);
        }
      }
    }
    FR_FUZZ_CHECK(assembler.pending_bytes() <= limits.max_pending_bytes);
  }
  return any;
}

bool Handshake(const std::uint8_t* data, std::size_t size) {
  if (size < 3) return false;
  static const StreamServerOptions options = [] {
    StreamServerOptions o;
    o.auth_tokens = net::AuthTokenTable::Shared("fuzz-token");
    o.max_clients = 2;
    return o;
  }();
  AdmissionContext context;
  context.options = &options;
  context.active_sessions = data[0] % 4;
  context.has_objects = (data[1] & 1) != 0;
  proto::JoinSecret secret{};
  for (std::size_t i = 0; i < secret.size(); ++i) secret[i] = static_cast<std::uint8_t>(i * 31 + 7);
  std::vector<bool> joined(3);
  for (int i = 0; i < 3; ++i) joined[i] = (data[2] >> i) & 1;
  proto::MessageParser parser(options.max_pending_bytes);
  parser.Append(data + 3, size - 3);
  auto first = parser.Next();
  if (!first.ok()) return false;
  const Admission admission = Admit(context, *first);
  bool accepted = false;
  if (auto* plan = std::get_if<NewSession>(&admission)) {
    const auto& hello = std::get<proto::Hello>(*first);
    // A wrong token is never admitted.
    FR_FUZZ_CHECK(hello.auth_token == options.auth_tokens.entries().front().token);
    FR_FUZZ_CHECK(context.active_sessions < static_cast<std::size_t>(options.max_clients));
    FR_FUZZ_CHECK(plan->condition.Validate().ok());
    FR_FUZZ_CHECK(plan->data_streams <= options.max_parallel_streams);
    FR_FUZZ_CHECK(plan->max_message_bytes <= proto::kMaxPayloadBytes);
    accepted = true;
  } else if (auto* join = std::get_if<JoinRequest>(&admission)) {
    const Status s = ValidateJoin(secret, 3, joined, join->join);
    if (s.ok()) {
      FR_FUZZ_CHECK(join->join.join_secret == secret);
      FR_FUZZ_CHECK(join->join.stream_index >= 1 && join->join.stream_index <= 3);
      FR_FUZZ_CHECK(!joined[join->join.stream_index - 1]);
      accepted = true;
    }
  }
  // What an admitted session then hears on its control connection.
  for (int i = 0; i < 64; ++i) {
    auto m = parser.Next();
    if (!m.ok()) break;
    const ControlAction action = InterpretControl(*m, context.has_objects);
    if (auto* change = std::get_if<ConditionChange>(&action)) {
      FR_FUZZ_CHECK(change->condition.Validate().ok());
      FR_FUZZ_CHECK(context.has_objects ||
                    change->condition.objects == foveation::ObjectSelection::kNone);
    }
  }
  return accepted;
}

bool PlyReader(const std::uint8_t* data, std::size_t size) {
  static const std::string path = ScratchPath(".ply");
  if (!WriteScratch(path, data, size)) return false;
  auto cloud = ReadPly(path);
  if (!cloud.ok()) return false;
  FR_FUZZ_CHECK(cloud->IsConsistent());
  return true;
}

bool KlgReader(const std::uint8_t* data, std::size_t size) {
  static const std::string path = ScratchPath(".klg");
  if (!WriteScratch(path, data, size)) return false;
  SourceOptions options;
  options.width = 64;  // the corpus' frames; keeps each decode small
  options.height = 48;
  options.intrinsics = "60,60,32,24";
  auto source = KlgSource::Open(path, options, "klg:" + path);
  if (!source.ok()) return false;
  bool any = false;
  const std::int64_t n = std::min<std::int64_t>((*source)->info().frame_count, 4);
  for (std::int64_t i = 0; i < n; ++i) {
    auto frame = (*source)->ReadFrame(i);
    if (!frame.ok()) continue;
    FR_FUZZ_CHECK(frame->width() == 64 && frame->height() == 48);
    any = true;
  }
  return any;
}

bool Open3dMetadata(const std::uint8_t* data, std::size_t size) {
  static const std::string log_path = ScratchPath(".log");
  static const std::string json_path = ScratchPath(".json");
  if (!WriteScratch(log_path, data, size) || !WriteScratch(json_path, data, size)) return false;
  bool any = false;
  if (auto poses = LoadRedwoodLog(log_path); poses.ok()) {
    for (const auto& T : *poses) {
      const Eigen::Matrix3d R = T.linear();
      FR_FUZZ_CHECK(T.matrix().allFinite());
      FR_FUZZ_CHECK((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() <= 1e-3);
    }
    any = !poses->empty();
  }
  if (auto k = LoadOpen3dIntrinsicJson(json_path); k.ok()) {
    FR_FUZZ_CHECK(k->Validate().ok() && k->width > 0 && k->height > 0);
    any = true;
  }
  return any;
}

bool ClientDecode(const std::uint8_t* data, std::size_t size) {
  // The bytes a server sends on a connection, through what the client does with them: the
  // parser (a client's message bound), the assembler, the decoders, the block map. Smaller
  // bounds than the client's so that an input can reach them; what they promise is checked:
  // no frame decodes to more points than its chunks declared (at most the frame bound), the
  // map never holds more than its bound. A decompression bomb the bounds miss shows as an
  // out-of-memory finding under -rss_limit_mb.
  constexpr std::uint64_t kMaxFramePoints = 200'000;
  AssemblerLimits limits;
  limits.max_pending_frames = 4;
  limits.max_pending_bytes = 4u << 20;
  limits.max_frame_points = kMaxFramePoints;
  FrameAssembler assembler(20.0, limits);
  static DecoderPool decoder(1);
  ClientBlockMap map(400'000);
  proto::MessageParser parser(1u << 20, 4096);
  std::int64_t now = 1'000'000;
  bool any = false;
  auto drain = [&] {
    while (auto frame = assembler.Pop(now)) {
      std::uint64_t declared = 0;
      for (const auto& c : frame->chunks) declared += c.point_count;
      FR_FUZZ_CHECK(declared <= kMaxFramePoints);
      DecodedFrame decoded;
      decoder.Decode(*frame, &decoded);
      FR_FUZZ_CHECK(decoded.points() <= declared);
      any = true;
      if (map.Apply(&decoded) == ClientBlockMap::Result::kTooLarge) return false;  // session ends
      FR_FUZZ_CHECK(map.points() <= map.max_points());
    }
    return true;
  };
  std::size_t at = 0;
  while (at < size) {
    const proto::MessageParser::Space space = parser.FreeSpace();
    const std::size_t n = std::min(space.size, size - at);
    std::memcpy(space.data, data + at, n);
    parser.Commit(n);
    at += n;
    while (true) {
      auto message = parser.Next();
      if (!message.ok()) {
        if (message.status().code() == StatusCode::kOutOfRange) break;  // needs more bytes
        return any;  // a protocol error ends the session
      }
      auto* chunk = std::get_if<proto::RegionChunk>(&*message);
      if (chunk == nullptr) continue;
      now += 1000;
      if (!assembler.Add(std::move(*chunk), now).ok()) return any;  // the session ends
      if (!drain()) return any;
    }
  }
  now += 10'000'000;  // what is left is handed on partial
  (void)drain();
  return any;
}

const std::vector<NamedTarget>& Targets() {
  static const std::vector<NamedTarget> kTargets = {{"message_parser", MessageParser},
                                                    {"raw_decode", RawDecode},
                                                    {"draco_decode", DracoDecode},
                                                    {"octree_framing", OctreeFraming},
                                                    {"assembler", Assembler},
                                                    {"handshake", Handshake},
                                                    {"ply_reader", PlyReader},
                                                    {"klg_reader", KlgReader},
                                                    {"open3d_metadata", Open3dMetadata},
                                                    {"client_decode", ClientDecode}};
  return kTargets;
}

}  // namespace fr::fuzz
