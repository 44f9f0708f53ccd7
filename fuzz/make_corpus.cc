// Writes the seed corpora of every fuzz target (fuzz/corpus/<target>/) from the project's own
// encoders, so that the seeds follow the formats when they change:
//   build/fuzz/fr_make_fuzz_corpus fuzz/corpus
// Seeds are valid inputs of every kind plus a few broken ones; the corpus test checks that
// each target accepts some of them.
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "codec/region_codec.h"
#include "core/ply_io.h"
#include "proto/messages.h"
#include "remote_server/sources/klg_log.h"

namespace {

using Bytes = std::vector<std::uint8_t>;
namespace proto = fr::proto;

Bytes Encode(const proto::Message& m) {
  Bytes b;
  proto::EncodeMessage(m, &b);
  return b;
}

Bytes Cat(std::initializer_list<Bytes> parts) {
  Bytes out;
  for (const auto& p : parts) out.insert(out.end(), p.begin(), p.end());
  return out;
}

void Write(const std::filesystem::path& dir, const std::string& name, const Bytes& b) {
  std::filesystem::create_directories(dir);
  std::ofstream out(dir / name, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}

Bytes ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return Bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

fr::PointCloud Cloud(int n, bool normals, bool radii) {
  fr::PointCloud c;
  for (int i = 0; i < n; ++i) {
    c.positions.emplace_back(0.01f * i, 0.02f * (i % 7), 1.0f + 0.001f * i);
    c.colours_rgb.push_back(
        {static_cast<std::uint8_t>(i), 128, static_cast<std::uint8_t>(255 - i)});
    if (normals) c.normals.emplace_back(0.0f, 0.0f, 1.0f);
    if (radii) c.radii_m.push_back(0.002f);
  }
  return c;
}

Bytes WithCount(std::uint32_t n, const Bytes& payload) {
  Bytes b(4);
  std::memcpy(b.data(), &n, 4);
  b.insert(b.end(), payload.begin(), payload.end());
  return b;
}

proto::Hello MakeHello(const std::string& token) {
  proto::Hello h;
  h.client_name = "seed";
  h.condition = "F2";
  h.auth_token = token;
  return h;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s <corpus-dir>\n", argv[0]);
    return 2;
  }
  const std::filesystem::path root = argv[1];

  // message_parser: one of every type, two in a row, and broken frames.
  {
    const auto dir = root / "message_parser";
    proto::Hello hello = MakeHello("");
    proto::Hello parallel = hello;
    parallel.stream_mode = proto::StreamMode::kParallel;
    parallel.parallel_streams = 4;
    parallel.object_filter = "drop:background";
    proto::Welcome welcome;
    welcome.session_id = 7;
    welcome.server_info = "seed";
    welcome.width = 640, welcome.height = 480, welcome.fx = 525;
    welcome.condition = "F2";
    welcome.stream_count = 2;
    welcome.conditions = {{"F1", {5, 8, 18}}, {"FREF", {}}};
    welcome.join_secret[3] = 9;
    proto::Gaze gaze;
    gaze.direction = {0, 0, 1};
    gaze.head_pose = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
    gaze.target_time_us = 50000, gaze.uncertainty_deg = 2.5f;  // a predicted gaze
    proto::RegionChunk chunk;
    chunk.frame_id = 3, chunk.region_count = 2, chunk.point_count = 1;
    chunk.gaze_sequence = 4, chunk.quality_scale = 0.5f, chunk.quality_stage = 1;
    chunk.payload = {1, 2, 3};
    proto::RegionChunk object = chunk;
    object.object = {7, 1, 56, 0.75f, {10, 20, 30, 40}, "chair"};
    proto::RegionChunk block = chunk;  // delta map streaming (v5)
    block.kind = proto::ChunkKind::kBlockUpdate;
    block.block_key = {-3, 1, 4};
    block.block_level = 2, block.block_version = 5, block.map_sequence = 9;
    proto::RegionChunk compact = block;  // a later chunk of a delta frame (v6)
    compact.region_index = 1, compact.frame_fields = false;
    proto::RegionChunk raw = chunk;  // a raw frame's samples with their capture spacing (v7)
    raw.capture_origin_m = {0.5f, -1.0f, 1.5f};
    raw.capture_axis_per_px = {0.0f, 0.0f, 1.0f / 525.0f};
    proto::RegionChunk removal;
    removal.frame_id = 4, removal.kind = proto::ChunkKind::kBlockRemove;
    removal.block_key = {1, 2, 3}, removal.map_sequence = 10;
    Write(dir, "hello", Encode(hello));
    Write(dir, "hello_parallel", Encode(parallel));
    Write(dir, "welcome", Encode(welcome));
    Write(dir, "gaze", Encode(gaze));
    Write(dir, "set_condition", Encode(proto::SetCondition{"auto:F1"}));
    Write(dir, "chunk", Encode(chunk));
    Write(dir, "chunk_object", Encode(object));
    Write(dir, "chunk_spacing", Encode(raw));
    Write(dir, "chunk_block", Encode(block));
    Write(dir, "chunk_block_compact", Encode(compact));
    Write(dir, "chunk_block_removal", Encode(removal));
    Write(dir, "map_resync", Encode(proto::MapResync{9}));
    Write(dir, "ping", Encode(proto::Ping{1, 2}));
    Write(dir, "pong", Encode(proto::Pong{1, 2, 3, 4}));
    Write(dir, "bye", Encode(proto::Bye{proto::ByeCode::kEndOfStream, "done"}));
    Write(dir, "join", Encode(proto::StreamJoin{7, 1, welcome.join_secret}));
    Write(dir, "object_filter",
          Encode(proto::ObjectFilter{proto::ObjectFilterMode::kDrop, {7}, {"background"}}));
    Write(dir, "receipt", Encode(proto::FrameReceipt{3, 100, 2, 2, 10, 20, 5.0f}));
    Write(dir, "two_messages", Cat({Encode(proto::Ping{1, 1}), Encode(proto::Bye{})}));
    Bytes bad = Encode(proto::Bye{});
    bad[0] ^= 0xff;
    Write(dir, "bad_magic", bad);
    bad = Encode(proto::Bye{});
    bad[4] = 9;
    Write(dir, "bad_version", bad);
    bad = Encode(proto::Bye{});
    bad[8] = bad[9] = bad[10] = 0xff, bad[11] = 0x7f;
    Write(dir, "oversize", bad);
    Bytes cut = Encode(gaze);
    cut.resize(30);
    Write(dir, "truncated", cut);
  }

  // Codecs: valid payloads with the declared count, and the same with a wrong count.
  for (auto [name, id] : {std::pair{"raw_decode", fr::codec::CodecId::kRaw},
                          std::pair{"draco_decode", fr::codec::CodecId::kDraco},
                          std::pair{"octree_framing", fr::codec::CodecId::kPclOctree}}) {
    auto codec = fr::codec::MakeCodec(id);
    if (!codec.ok()) continue;  // octree without PCL
    const auto dir = root / name;
    int k = 0;
    for (const auto& cloud : {Cloud(1, false, false), Cloud(50, false, false),
                              Cloud(40, true, false), Cloud(30, false, true)}) {
      Bytes payload;
      if (!(*codec)->Encode(cloud, 0.01, &payload).ok()) continue;
      const auto n = static_cast<std::uint32_t>(cloud.size());
      Write(dir, "cloud_" + std::to_string(k), WithCount(n, payload));
      Write(dir, "wrong_count_" + std::to_string(k), WithCount(n + 1, payload));
      ++k;
    }
    Write(dir, "empty", WithCount(0, {}));
  }

  // assembler: chunk sequences (8-byte records, see fuzz_targets.cc).
  {
    const auto dir = root / "assembler";
    auto rec = [](std::uint8_t op, std::int16_t delta, std::uint8_t index, std::uint8_t count,
                  std::uint8_t kib, std::uint8_t ms) {
      Bytes r(8);
      r[0] = op;
      std::memcpy(r.data() + 1, &delta, 2);
      r[3] = index, r[4] = count, r[5] = kib, r[6] = ms, r[7] = 0x5a;
      return r;
    };
    Write(dir, "two_complete_frames",
          Cat({rec(0, 1, 0, 2, 1, 1), rec(0, 0, 1, 2, 1, 1), rec(1, 0, 0, 0, 0, 1),
               rec(0, 1, 0, 1, 2, 1), rec(1, 0, 0, 0, 0, 1)}));
    Write(dir, "partial_past_deadline",
          Cat({rec(0, 1, 0, 3, 4, 1), rec(0, 0, 2, 3, 4, 1), rec(3, 0, 0, 0, 0, 50)}));
    Write(dir, "over_the_byte_bound",
          Cat({rec(0, 1, 0, 2, 40, 1), rec(0, 1, 0, 2, 40, 1), rec(0, 1, 0, 1, 30, 1),
               rec(1, 0, 0, 0, 0, 1)}));
    Write(dir, "frame_id_jump",
          Cat({rec(0, 1, 0, 1, 1, 1), rec(2, 0, 0, 1, 1, 1), rec(0, 1, 0, 1, 1, 1),
               rec(1, 0, 0, 0, 0, 1)}));
    Write(dir, "older_after_newer",
          Cat({rec(0, 5, 0, 1, 1, 1), rec(1, 0, 0, 0, 0, 1), rec(0, -3, 0, 1, 1, 1),
               rec(1, 0, 0, 0, 0, 1)}));
  }

  // client_decode: server byte streams of real frames (raw and Draco regions, a delta map
  // frame of two blocks and a removal), and a decompression bomb.
  {
    const auto dir = root / "client_decode";
    auto chunk_of = [](fr::codec::CodecId id, const fr::PointCloud& cloud, std::uint64_t frame,
                       std::uint16_t index, std::uint16_t count) {
      proto::RegionChunk c;
      c.frame_id = frame, c.region_index = index, c.region_count = count;
      c.codec = static_cast<std::uint8_t>(id);
      c.point_count = static_cast<std::uint32_t>(cloud.size());
      auto codec = fr::codec::MakeCodec(id);
      if (codec.ok()) (void)(*codec)->Encode(cloud, 0.01, &c.payload);
      return c;
    };
    const auto raw = fr::codec::CodecId::kRaw;
    const auto draco = fr::codec::CodecId::kDraco;
    proto::RegionChunk spaced = chunk_of(raw, Cloud(20, false, false), 2, 1, 2);
    spaced.capture_origin_m = {0.0f, 0.0f, 0.0f};
    spaced.capture_axis_per_px = {0.0f, 0.0f, 1.0f / 525.0f};
    Write(dir, "region_frames",
          Cat({Encode(chunk_of(raw, Cloud(30, false, false), 1, 0, 1)),
               Encode(chunk_of(draco, Cloud(50, false, false), 2, 0, 2)), Encode(spaced),
               Encode(proto::Pong{1, 2, 3, 4}),
               Encode(chunk_of(draco, Cloud(40, true, true), 3, 0, 1))}));
    proto::RegionChunk a = chunk_of(draco, Cloud(30, false, false), 5, 0, 3);
    a.kind = proto::ChunkKind::kBlockUpdate, a.block_key = {0, 0, 1}, a.map_sequence = 1;
    proto::RegionChunk b = chunk_of(raw, Cloud(10, false, false), 5, 1, 3);
    b.kind = proto::ChunkKind::kBlockUpdate, b.block_key = {1, 0, 1}, b.map_sequence = 1;
    b.frame_fields = false;
    proto::RegionChunk gone;
    gone.frame_id = 5, gone.region_index = 2, gone.region_count = 3, gone.frame_fields = false;
    gone.kind = proto::ChunkKind::kBlockRemove, gone.block_key = {2, 0, 1}, gone.map_sequence = 1;
    proto::RegionChunk next = a;
    next.frame_id = 6, next.region_count = 1, next.map_sequence = 2, next.block_version = 1;
    Write(dir, "map_frames", Cat({Encode(a), Encode(b), Encode(gone), Encode(next)}));
    // 200,000 identical points in a few hundred bytes: refused before decoding.
    fr::PointCloud same;
    same.positions.assign(200'000, Eigen::Vector3f(0.0f, 0.0f, 1.0f));
    same.colours_rgb.assign(200'000, fr::Rgb8{1, 2, 3});
    Write(dir, "bomb", Encode(chunk_of(draco, same, 9, 0, 1)));
  }

  // handshake: 3 context bytes, then messages.
  {
    const auto dir = root / "handshake";
    const Bytes ctx = {0, 1, 0};
    proto::JoinSecret secret{};
    for (std::size_t i = 0; i < secret.size(); ++i)
      secret[i] = static_cast<std::uint8_t>(i * 31 + 7);
    proto::Gaze gaze;
    gaze.direction = {0, 0, 1};
    Write(
        dir, "hello_then_control",
        Cat({ctx, Encode(MakeHello("fuzz-token")), Encode(gaze), Encode(proto::SetCondition{"F1"}),
             Encode(proto::SetCondition{"MERG_FOV"}), Encode(proto::Ping{1, 1}),
             Encode(proto::FrameReceipt{1, 10, 1, 1, 5, 6, 1.0f}), Encode(proto::Bye{})}));
    Write(dir, "hello_wrong_token", Cat({ctx, Encode(MakeHello("guess"))}));
    proto::Hello version = MakeHello("fuzz-token");
    version.protocol_version = 2;
    Write(dir, "hello_old_version", Cat({ctx, Encode(version)}));
    Write(dir, "join", Cat({ctx, Encode(proto::StreamJoin{1, 2, secret})}));
    Write(dir, "join_forged", Cat({ctx, Encode(proto::StreamJoin{1, 2, {}})}));
    Write(dir, "join_duplicate", Cat({Bytes{0, 0, 1}, Encode(proto::StreamJoin{1, 1, secret})}));
    Write(dir, "ping_first", Cat({ctx, Encode(proto::Ping{1, 1})}));
    Write(dir, "server_full", Cat({Bytes{3, 0, 0}, Encode(MakeHello("fuzz-token"))}));
  }

  // ply_reader and klg_reader: files the project writes.
  const auto tmp = std::filesystem::temp_directory_path() / "fr_make_fuzz_corpus";
  std::filesystem::create_directories(tmp);
  {
    const auto dir = root / "ply_reader";
    int k = 0;
    for (const auto& cloud :
         {Cloud(3, false, false), Cloud(5, true, true), Cloud(0, false, false)}) {
      const std::string path = (tmp / "c.ply").string();
      if (!fr::WritePly(path, cloud).ok()) return 1;
      Write(dir, "cloud_" + std::to_string(k++), ReadFile(path));
    }
  }
  {
    const auto dir = root / "klg_reader";
    fr::CameraIntrinsics k;
    k.width = 64, k.height = 48, k.fx = k.fy = 60, k.cx = 32, k.cy = 24;
    const std::string path = (tmp / "f.klg").string();
    auto writer = fr::KlgWriter::Create(path, k);
    if (!writer.ok()) return 1;
    for (int i = 0; i < 2; ++i) {
      fr::RgbdFrame f;
      f.index = i, f.timestamp_us = 1000 * i, f.intrinsics = k;
      f.rgb = cv::Mat(48, 64, CV_8UC3, cv::Scalar(10 * i, 100, 200));
      f.depth_m = cv::Mat(48, 64, CV_32FC1, cv::Scalar(1.5 + 0.1 * i));
      if (!(*writer)->Append(f).ok()) return 1;
    }
    if (!(*writer)->Close().ok()) return 1;
    Bytes log = ReadFile(path);
    Write(dir, "two_frames", log);
    Bytes one = log;
    const std::int32_t count = 1;
    std::memcpy(one.data(), &count, 4);  // the first frame only; the rest is trailing data
    Write(dir, "count_one", one);
    log.resize(log.size() / 2);
    Write(dir, "truncated", log);
  }
  {
    const auto dir = root / "open3d_metadata";
    auto text = [](const std::string& s) { return Bytes(s.begin(), s.end()); };
    Write(dir, "trajectory_two_blocks",
          text("0 0 2\n1 0 0 0.5\n0 1 0 0\n0 0 1 0\n0 0 0 1\n"
               "1 1 2\n0 -1 0 0\n1 0 0 0\n0 0 1 0.25\n0 0 0 1\n"));
    Write(dir, "trajectory_short_row", text("0 0 1\n1 0 0\n"));
    Write(dir, "intrinsic_json",
          text(R"({"width": 640, "height": 480, "intrinsic_matrix": )"
               R"([525.0, 0.0, 0.0, 0.0, 525.0, 0.0, 319.5, 239.5, 1.0]})"));
    Write(dir, "intrinsic_json_no_matrix", text(R"({"width": 640, "height": 480})"));
  }
  std::filesystem::remove_all(tmp);
  std::printf("wrote the seed corpora under %s\n", root.string().c_str());
  return 0;
}
