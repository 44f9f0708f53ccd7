#include "proto/messages.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>

#include <gtest/gtest.h>

namespace fr::proto {
namespace {

Message RoundTrip(const Message& m) {
  std::vector<std::uint8_t> bytes;
  EncodeMessage(m, &bytes);
  auto h = DecodeHeader(bytes.data(), bytes.size());
  if (!h.ok()) {
    ADD_FAILURE() << h.status();
    return Message(Bye{});
  }
  EXPECT_EQ(h->type, TypeOf(m));
  EXPECT_EQ(h->payload_bytes + kHeaderBytes, bytes.size());
  auto back = DecodePayload(h->type, bytes.data() + kHeaderBytes, h->payload_bytes);
  EXPECT_TRUE(back.ok()) << back.status();
  return back.ok() ? *back : Message(Bye{});
}

TEST(MessagesTest, EveryTypeRoundTrips) {
  Hello hello{"viewer", kProtocolVersion, "5,8,18", StreamMode::kParallel, 4, "secret",
              "drop:7", 1u << 20,         80};
  const auto h = std::get<Hello>(RoundTrip(hello));
  EXPECT_EQ(h.max_message_bytes, 1u << 20);
  EXPECT_EQ(h.target_latency_ms, 80);
  EXPECT_EQ(h.client_name, "viewer");
  EXPECT_EQ(h.condition, "5,8,18");
  EXPECT_EQ(h.stream_mode, StreamMode::kParallel);
  EXPECT_EQ(h.parallel_streams, 4);
  EXPECT_EQ(h.auth_token, "secret");
  EXPECT_EQ(h.object_filter, "drop:7");

  Welcome welcome;
  welcome.session_id = 42;
  welcome.server_info = "remote_server";
  welcome.width = 640;
  welcome.fx = 525.0f;
  welcome.condition = "F2";
  welcome.stream_count = 5;
  welcome.conditions = {{"F1", {5, 8, 18}}, {"FREF", {}}};
  for (std::size_t i = 0; i < welcome.join_secret.size(); ++i) welcome.join_secret[i] = i * 7 + 1;
  const auto w = std::get<Welcome>(RoundTrip(welcome));
  EXPECT_EQ(w.join_secret, welcome.join_secret);
  EXPECT_EQ(w.session_id, 42u);
  EXPECT_EQ(w.fx, 525.0f);
  ASSERT_EQ(w.conditions.size(), 2u);
  EXPECT_EQ(w.conditions[0].bounds_deg, (std::vector<float>{5, 8, 18}));

  Gaze gaze;
  gaze.client_time_us = 123456789;
  gaze.sequence = 9;
  gaze.origin = {1, 2, 3};
  gaze.direction = {0, 0.6f, 0.8f};
  gaze.head_pose[0] = gaze.head_pose[5] = gaze.head_pose[10] = gaze.head_pose[15] = 1;
  gaze.target_time_us = 123506789;
  gaze.uncertainty_deg = 2.5f;
  const auto g = std::get<Gaze>(RoundTrip(gaze));
  EXPECT_EQ(g.client_time_us, 123456789);
  EXPECT_EQ(g.target_time_us, 123506789);
  EXPECT_EQ(g.uncertainty_deg, 2.5f);
  EXPECT_EQ(g.direction, gaze.direction);
  EXPECT_EQ(g.head_pose, gaze.head_pose);

  EXPECT_EQ(std::get<SetCondition>(RoundTrip(SetCondition{"continuous"})).condition, "continuous");

  RegionChunk chunk;
  chunk.frame_id = 77;
  chunk.region_index = 2;
  chunk.region_count = 5;
  chunk.capture_time_us = 1000;
  chunk.send_time_us = 2000;
  chunk.timings.encoding_ms = 3.5f;
  chunk.voxel_size_m = 0.01f;
  chunk.codec = 2;
  chunk.point_count = 3;
  chunk.gaze_sequence = 991;
  chunk.gaze_client_time_us = 123456;
  chunk.quality_scale = 0.625f;
  chunk.quality_stage = 2;
  chunk.rate_estimate_bytes_per_s = 2.5e6f;
  chunk.payload = {1, 2, 3, 4, 5};
  const auto c = std::get<RegionChunk>(RoundTrip(chunk));
  EXPECT_EQ(c.frame_id, 77u);
  EXPECT_EQ(c.gaze_sequence, 991u);
  EXPECT_EQ(c.gaze_client_time_us, 123456);
  EXPECT_EQ(c.quality_scale, 0.625f);
  EXPECT_EQ(c.quality_stage, 2);
  EXPECT_EQ(c.rate_estimate_bytes_per_s, 2.5e6f);
  EXPECT_EQ(c.region_index, 2);
  EXPECT_EQ(c.timings.encoding_ms, 3.5f);
  EXPECT_EQ(c.payload, chunk.payload);

  EXPECT_EQ(std::get<Ping>(RoundTrip(Ping{5, 6})).sequence, 6u);
  const auto p = std::get<Pong>(RoundTrip(Pong{5, 6, 7, 8}));
  EXPECT_EQ(p.server_send_us, 8);
  const auto bye = std::get<Bye>(RoundTrip(Bye{ByeCode::kEndOfStream, "done"}));
  EXPECT_EQ(bye.reason, "done");
  EXPECT_EQ(bye.code, ByeCode::kEndOfStream);
  JoinSecret secret{};
  secret[0] = 5, secret[15] = 250;
  const auto join = std::get<StreamJoin>(RoundTrip(StreamJoin{42, 3, secret}));
  EXPECT_EQ(join.stream_index, 3);
  EXPECT_EQ(join.join_secret, secret);
  FrameReceipt receipt{88, 150000, 4, 5, 1000, 2500, 12.5f};
  const auto r = std::get<FrameReceipt>(RoundTrip(receipt));
  EXPECT_EQ(r.frame_id, 88u);
  EXPECT_EQ(r.bytes, 150000u);
  EXPECT_EQ(r.chunks_received, 4);
  EXPECT_EQ(r.chunk_count, 5);
  EXPECT_EQ(r.first_rx_server_us, 1000);
  EXPECT_EQ(r.complete_server_us, 2500);
  EXPECT_EQ(r.client_processing_ms, 12.5f);
}

// Every string the writer produces, the reader accepts: a Bye echoing a 10 kB condition is cut
// to the limit, not turned into a message the peer rejects.
TEST(MessagesTest, LongStringsAreCutToWhatTheReaderAccepts) {
  const auto bye = std::get<Bye>(RoundTrip(Bye{ByeCode::kRefused, std::string(10000, 'x')}));
  EXPECT_EQ(bye.reason.size(), kMaxStringBytes);
}

// Protocol v5: the delta map fields of RegionChunk and MapResync.
TEST(MessagesTest, DeltaMapChunksAndResyncRoundTripAndAreValidated) {
  RegionChunk update;
  update.frame_id = 9;
  update.region_count = 3;
  update.kind = ChunkKind::kBlockUpdate;
  update.block_key = {-4, 7, 123456};
  update.block_level = 3;
  update.block_version = 17;
  update.map_sequence = 42;
  update.point_count = 2;
  update.payload = {9, 8, 7};
  const auto u = std::get<RegionChunk>(RoundTrip(update));
  EXPECT_EQ(u.kind, ChunkKind::kBlockUpdate);
  EXPECT_EQ(u.block_key, update.block_key);
  EXPECT_EQ(u.block_level, 3);
  EXPECT_EQ(u.block_version, 17u);
  EXPECT_EQ(u.map_sequence, 42u);
  EXPECT_EQ(u.payload, update.payload);
  EXPECT_EQ(std::get<MapResync>(RoundTrip(MapResync{41})).last_sequence, 41u);
  auto payload_of = [](const Message& m) {
    std::vector<std::uint8_t> b;
    EncodeMessage(m, &b);
    return std::vector<std::uint8_t>(b.begin() + kHeaderBytes, b.end());
  };
  auto refused = [&](const RegionChunk& c, const std::string& field) {
    const auto b = payload_of(c);
    const auto m = DecodePayload(MessageType::kRegionChunk, b.data(), b.size());
    ASSERT_FALSE(m.ok()) << field;
    EXPECT_NE(m.status().message().find(field), std::string::npos) << m.status();
  };
  RegionChunk bad = update;
  bad.kind = static_cast<ChunkKind>(4);
  refused(bad, "kind 4");
  bad = update;
  bad.block_level = kMaxBlockLevel + 1;
  refused(bad, "block_level");
  bad = update;
  bad.kind = ChunkKind::kBlockRemove;  // a removal with points and a payload
  refused(bad, "block removal carries points");
  bad.point_count = 0;
  refused(bad, "block removal carries points");
  bad.payload.clear();
  EXPECT_EQ(std::get<RegionChunk>(RoundTrip(bad)).kind, ChunkKind::kBlockRemove);
  bad.kind = ChunkKind::kMapHeartbeat;
  bad.map_sequence = 0;
  refused(bad, "without map_sequence");
  auto b = payload_of(MapResync{1});
  b.push_back(0);
  EXPECT_FALSE(DecodePayload(MessageType::kMapResync, b.data(), b.size()).ok());

  // A later chunk of a delta frame leaves out the frame's fields (protocol 6): what the block
  // needs survives, the frame's fields come back as their defaults, and the chunk is smaller by
  // what it left out; a region chunk or a frame's first chunk may not do it.
  RegionChunk full = update;
  full.region_index = 1;
  full.capture_time_us = 123456789;
  full.gaze_sequence = 77;
  full.rate_estimate_bytes_per_s = 5e6f;
  full.voxel_size_m = 0.008f;
  RegionChunk compact = full;
  compact.frame_fields = false;
  const auto c = std::get<RegionChunk>(RoundTrip(compact));
  EXPECT_FALSE(c.frame_fields);
  EXPECT_EQ(c.block_key, update.block_key);
  EXPECT_EQ(c.block_version, 17u);
  EXPECT_EQ(c.map_sequence, 42u);
  EXPECT_EQ(c.point_count, 2u);
  EXPECT_FLOAT_EQ(c.voxel_size_m, 0.008f);
  EXPECT_EQ(c.payload, update.payload);
  EXPECT_EQ(c.capture_time_us, 0);
  EXPECT_EQ(c.gaze_sequence, 0u);
  EXPECT_TRUE(std::get<RegionChunk>(RoundTrip(full)).frame_fields);
  EXPECT_EQ(payload_of(full).size() - payload_of(compact).size(), 78u);
  EXPECT_EQ(RegionChunkFieldBytes(compact) + compact.payload.size(), payload_of(compact).size());
  EXPECT_EQ(RegionChunkFieldBytes(full) + full.payload.size(), payload_of(full).size());
  bad = compact;
  bad.region_index = 0;
  refused(bad, "first of its frame");
  bad = compact;
  bad.kind = ChunkKind::kRegion;
  bad.map_sequence = 0;
  refused(bad, "first of its frame");
  b = payload_of(compact);
  b[12] = 5;  // the layout byte after frame_id, region_index and region_count: an unknown bit
  const auto layout = DecodePayload(MessageType::kRegionChunk, b.data(), b.size());
  ASSERT_FALSE(layout.ok());
  EXPECT_NE(layout.status().message().find("layout 5"), std::string::npos) << layout.status();
}

TEST(MessagesTest, NewV3FieldsAreValidated) {
  auto payload_of = [](const Message& m) {
    std::vector<std::uint8_t> b;
    EncodeMessage(m, &b);
    return std::vector<std::uint8_t>(b.begin() + kHeaderBytes, b.end());
  };
  // A Bye code outside the table.
  auto b = payload_of(Bye{ByeCode::kTimeout, "t"});
  b[0] = 200;
  auto m = DecodePayload(MessageType::kBye, b.data(), b.size());
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("Bye: code 200"), std::string::npos) << m.status();
  // A receipt that claims more chunks than the frame has, or ends before it began.
  b = payload_of(FrameReceipt{1, 10, 6, 5, 0, 0, 0.0f});
  EXPECT_FALSE(DecodePayload(MessageType::kFrameReceipt, b.data(), b.size()).ok());
  b = payload_of(FrameReceipt{1, 10, 1, 5, 100, 50, 0.0f});
  EXPECT_FALSE(DecodePayload(MessageType::kFrameReceipt, b.data(), b.size()).ok());
  b = payload_of(FrameReceipt{1, 10, 1, 5, 0, 0, std::nanf("")});
  EXPECT_FALSE(DecodePayload(MessageType::kFrameReceipt, b.data(), b.size()).ok());
  // A chunk with a quality factor outside [0, 1] or a non-finite rate estimate.
  RegionChunk chunk;
  chunk.quality_scale = 1.5f;
  b = payload_of(chunk);
  m = DecodePayload(MessageType::kRegionChunk, b.data(), b.size());
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("quality_scale"), std::string::npos);
  chunk.quality_scale = 1.0f;
  chunk.rate_estimate_bytes_per_s = std::numeric_limits<float>::infinity();
  b = payload_of(chunk);
  EXPECT_FALSE(DecodePayload(MessageType::kRegionChunk, b.data(), b.size()).ok());
  // A truncated join secret.
  b = payload_of(StreamJoin{1, 1, {}});
  b.pop_back();
  m = DecodePayload(MessageType::kStreamJoin, b.data(), b.size());
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("join_secret"), std::string::npos);
}

TEST(MessagesTest, TheCaptureSpacingRoundTripsAndIsValidated) {
  auto payload_of = [](const Message& m) {
    std::vector<std::uint8_t> b;
    EncodeMessage(m, &b);
    return std::vector<std::uint8_t>(b.begin() + kHeaderBytes, b.end());
  };
  RegionChunk none;
  none.payload = {1, 2};
  RegionChunk raw = none;
  const CaptureSpacing camera =
      CaptureSpacing::Of(Eigen::Isometry3f(Eigen::Translation3f(1.0f, 2.0f, 3.0f)), 525.0f);
  SetCaptureSpacing(camera, &raw);
  EXPECT_FALSE(HasCaptureSpacing(none));
  ASSERT_TRUE(HasCaptureSpacing(raw));
  // Given: 24 bytes more (flagged in the layout byte); not given: none.
  EXPECT_EQ(RegionChunkFieldBytes(raw), RegionChunkFieldBytes(none) + 24);
  EXPECT_EQ(payload_of(raw).size(), RegionChunkFieldBytes(raw) + raw.payload.size());
  const auto back = std::get<RegionChunk>(RoundTrip(raw));
  const CaptureSpacing s = CaptureSpacingOf(back);
  ASSERT_TRUE(s.valid());
  EXPECT_EQ(s.origin_m, camera.origin_m);
  EXPECT_EQ(s.axis_per_px, camera.axis_per_px);
  // A point 2 m in front of the camera stands for 2 / 525 m of surface.
  EXPECT_NEAR(s.SpacingM(Eigen::Vector3f(1.0f, 2.0f, 5.0f)), 2.0f / 525.0f, 1e-7f);
  EXPECT_FALSE(CaptureSpacingOf(std::get<RegionChunk>(RoundTrip(none))).valid());
  // A layout byte with unknown bits, a non-finite origin, a focal length under a pixel: refused
  // by name.
  for (int bad = 0; bad < 3; ++bad) {
    RegionChunk c = raw;
    if (bad == 1) c.capture_origin_m[1] = std::nanf("");
    if (bad == 2) c.capture_axis_per_px = {0.0f, 0.0f, 2.0f};
    auto b = payload_of(c);
    if (bad == 0) b[8 + 2 + 2] = 4;  // the layout byte follows frame_id and the region numbers
    const auto m = DecodePayload(MessageType::kRegionChunk, b.data(), b.size());
    ASSERT_FALSE(m.ok()) << bad;
    EXPECT_NE(m.status().message().find(bad == 0 ? "layout" : "capture"), std::string::npos)
        << m.status();
  }
}

TEST(MessagesTest, ChunkPrefixPlusPayloadEqualsWholeMessage) {
  RegionChunk chunk;
  chunk.frame_id = 3;
  chunk.region_count = 2;
  chunk.payload = {9, 8, 7};
  std::vector<std::uint8_t> whole, prefix;
  EncodeMessage(chunk, &whole);
  EncodeRegionChunkPrefix(chunk, chunk.payload.size(), &prefix);
  prefix.insert(prefix.end(), chunk.payload.begin(), chunk.payload.end());
  EXPECT_EQ(prefix, whole);
}

std::vector<std::uint8_t> Bytes(const Message& m) {
  std::vector<std::uint8_t> b;
  EncodeMessage(m, &b);
  return b;
}

TEST(MessagesTest, MalformedFramesAreRejectedWithTheRightError) {
  auto b = Bytes(Bye{ByeCode::kClientFinished, "x"});
  b[0] ^= 0xff;  // bad magic
  auto h = DecodeHeader(b.data(), b.size());
  ASSERT_FALSE(h.ok());
  EXPECT_EQ(h.status().code(), StatusCode::kMalformed);
  EXPECT_NE(h.status().message().find("magic"), std::string::npos);

  b = Bytes(Bye{ByeCode::kClientFinished, "x"});
  b[4] = 9;  // version 9
  h = DecodeHeader(b.data(), b.size());
  EXPECT_EQ(h.status().code(), StatusCode::kUnsupportedVersion);

  b = Bytes(Bye{ByeCode::kClientFinished, "x"});
  b[6] = 200;  // unknown type
  h = DecodeHeader(b.data(), b.size());
  EXPECT_EQ(h.status().code(), StatusCode::kMalformed);
  EXPECT_NE(h.status().message().find("unknown message type 200"), std::string::npos);

  b = Bytes(Bye{ByeCode::kClientFinished, "x"});
  b[8] = b[9] = b[10] = 0xff, b[11] = 0x7f;  // oversize length
  h = DecodeHeader(b.data(), b.size());
  EXPECT_EQ(h.status().code(), StatusCode::kResourceExhausted);
  EXPECT_NE(h.status().message().find("exceeds"), std::string::npos);
  EXPECT_EQ(DecodeHeader(b.data(), 5).status().code(), StatusCode::kMalformed);

  // Truncated body: a Gaze cut short names the field where it ends.
  Gaze gaze;
  gaze.direction = {0, 0, 1};
  b = Bytes(gaze);
  auto t = DecodePayload(MessageType::kGaze, b.data() + kHeaderBytes, 20);
  ASSERT_FALSE(t.ok());
  EXPECT_NE(t.status().message().find("Gaze: truncated at field 'origin'"), std::string::npos)
      << t.status();
  // Trailing bytes.
  b = Bytes(Ping{1, 2});
  b.push_back(0);
  EXPECT_FALSE(
      DecodePayload(MessageType::kPing, b.data() + kHeaderBytes, b.size() - kHeaderBytes).ok());
  // A non-unit gaze direction.
  gaze.direction = {0, 0, 2};
  b = Bytes(gaze);
  EXPECT_NE(DecodePayload(MessageType::kGaze, b.data() + kHeaderBytes, b.size() - kHeaderBytes)
                .status()
                .message()
                .find("unit"),
            std::string::npos);
  // A gaze uncertainty outside [0, 30] degrees (or not a number) names the field.
  gaze.direction = {0, 0, 1};
  for (float u : {-1.0f, 31.0f, std::numeric_limits<float>::quiet_NaN()}) {
    gaze.uncertainty_deg = u;
    b = Bytes(gaze);
    const auto bad =
        DecodePayload(MessageType::kGaze, b.data() + kHeaderBytes, b.size() - kHeaderBytes);
    ASSERT_FALSE(bad.ok()) << u;
    EXPECT_NE(bad.status().message().find("uncertainty_deg"), std::string::npos) << bad.status();
  }
  gaze.uncertainty_deg = 0.0f;
  // A chunk whose region index is outside its count.
  RegionChunk chunk;
  chunk.region_index = 3;
  chunk.region_count = 2;
  b = Bytes(chunk);
  EXPECT_FALSE(
      DecodePayload(MessageType::kRegionChunk, b.data() + kHeaderBytes, b.size() - kHeaderBytes)
          .ok());
}

TEST(MessagesTest, ParserReassemblesAByteStream) {
  std::vector<std::uint8_t> stream;
  for (const Message& m : {Message(Ping{1, 1}), Message(Bye{ByeCode::kClientFinished, "a"}),
                           Message(SetCondition{"F1"})}) {
    const auto b = Bytes(m);
    stream.insert(stream.end(), b.begin(), b.end());
  }
  MessageParser parser;
  std::vector<MessageType> got;
  for (std::uint8_t byte : stream) {  // one byte at a time
    parser.Append(&byte, 1);
    for (auto m = parser.Next(); m.ok(); m = parser.Next()) got.push_back(TypeOf(*m));
  }
  EXPECT_EQ(got, (std::vector<MessageType>{MessageType::kPing, MessageType::kBye,
                                           MessageType::kSetCondition}));
  EXPECT_EQ(parser.buffered(), 0u);
  MessageParser small(16);
  const auto big = Bytes(Bye{ByeCode::kClientFinished, std::string(100, 'x')});
  small.Append(big.data(), big.size());
  EXPECT_EQ(small.Next().status().code(), StatusCode::kResourceExhausted);
}

// The way the server and client read: straight into the parser's buffer, as much as a read
// brings. Many small messages come out of one read; a message larger than the buffer grows it,
// and by what has arrived, not by what its header claims.
TEST(MessagesTest, ParserReadsInPlaceAndGrowsOnlyWithWhatArrives) {
  std::vector<std::uint8_t> stream;
  for (int i = 0; i < 300; ++i) {  // a delta frame's worth of small messages
    const auto b = Bytes(SetCondition{"F" + std::to_string(i)});
    stream.insert(stream.end(), b.begin(), b.end());
  }
  RegionChunk chunk;
  chunk.region_count = 1;
  chunk.payload.assign(20000, 7);
  const auto big = Bytes(chunk);
  stream.insert(stream.end(), big.begin(), big.end());
  MessageParser parser(kMaxPayloadBytes, 1024);
  std::size_t at = 0, reads = 0, got = 0, largest = 0;
  while (at < stream.size()) {
    const MessageParser::Space space = parser.FreeSpace();
    ASSERT_GE(space.size, 1u);
    const std::size_t n = std::min<std::size_t>(space.size, stream.size() - at);
    std::copy(stream.begin() + static_cast<std::ptrdiff_t>(at),
              stream.begin() + static_cast<std::ptrdiff_t>(at + n), space.data);
    parser.Commit(n);
    at += n;
    ++reads;
    largest = std::max(largest, parser.capacity());
    for (auto m = parser.Next(); m.ok(); m = parser.Next()) {
      ++got;
      if (got == 301) {
        EXPECT_EQ(std::get<RegionChunk>(*m).payload.size(), 20000u);
        EXPECT_EQ(parser.last_wire_bytes(), big.size());
      } else {
        EXPECT_EQ(std::get<SetCondition>(*m).condition, "F" + std::to_string(got - 1));
      }
    }
  }
  EXPECT_EQ(got, 301u);
  EXPECT_EQ(parser.buffered(), 0u);
  EXPECT_LT(reads, 300u / 4) << "reads should carry many small messages each";
  EXPECT_GE(largest, big.size());
  EXPECT_LE(largest, 2 * big.size());
  parser.FreeSpace();
  EXPECT_EQ(parser.capacity(), 1024u) << "an empty parser returns to its initial buffer";

  // A header announcing 64 MiB followed by a single byte: the buffer stays small.
  MessageParser hostile(kMaxPayloadBytes, 1024);
  std::vector<std::uint8_t> header = Bytes(Bye{ByeCode::kClientFinished, "z"});
  header[8] = 0x00, header[9] = 0x00, header[10] = 0x00, header[11] = 0x04;  // length field
  auto h = DecodeHeader(header.data(), kHeaderBytes);
  ASSERT_TRUE(h.ok()) << h.status();
  ASSERT_EQ(h->payload_bytes, kMaxPayloadBytes);
  hostile.Append(header.data(), kHeaderBytes + 1);
  EXPECT_EQ(hostile.Next().status().code(), StatusCode::kOutOfRange);
  hostile.FreeSpace();
  EXPECT_LE(hostile.capacity(), 1024u);
}

TEST(MessagesTest, ObjectLabelsAndFiltersRoundTrip) {
  RegionChunk chunk;
  chunk.region_count = 3;
  chunk.region_index = 2;
  chunk.object.id = 17;
  chunk.object.kind = 1;
  chunk.object.class_id = 56;
  chunk.object.confidence = 0.76f;
  chunk.object.box = {10, 20, 300, 200};
  chunk.object.class_name = "chair";
  chunk.payload = {1, 2, 3};
  const auto c = std::get<RegionChunk>(RoundTrip(chunk));
  EXPECT_EQ(c.object.id, 17u);
  EXPECT_EQ(c.object.kind, 1);
  EXPECT_EQ(c.object.class_id, 56);
  EXPECT_EQ(c.object.box, chunk.object.box);
  EXPECT_EQ(c.object.class_name, "chair");
  EXPECT_EQ(c.payload, chunk.payload);
  // The scatter-gather prefix agrees with the full encoding.
  std::vector<std::uint8_t> full, prefix;
  EncodeMessage(chunk, &full);
  EncodeRegionChunkPrefix(chunk, chunk.payload.size(), &prefix);
  ASSERT_EQ(prefix.size() + chunk.payload.size(), full.size());
  EXPECT_TRUE(std::equal(prefix.begin(), prefix.end(), full.begin()));

  ObjectFilter f{ObjectFilterMode::kOnly, {3, 9}, {"chair", "background"}};
  const auto b = std::get<ObjectFilter>(RoundTrip(f));
  EXPECT_EQ(b.mode, ObjectFilterMode::kOnly);
  EXPECT_EQ(b.ids, f.ids);
  EXPECT_EQ(b.classes, f.classes);
}

TEST(MessagesTest, ObjectFilterParsesTheUseCases) {
  auto drop = ParseObjectFilter("drop:background");
  ASSERT_TRUE(drop.ok());
  EXPECT_EQ(drop->mode, ObjectFilterMode::kDrop);
  EXPECT_EQ(drop->classes, std::vector<std::string>{"background"});
  auto only = ParseObjectFilter("only:12");
  ASSERT_TRUE(only.ok());
  EXPECT_EQ(only->ids, std::vector<std::uint32_t>{12});
  auto priority = ParseObjectFilter("priority:person,7");
  ASSERT_TRUE(priority.ok());
  EXPECT_EQ(priority->classes, std::vector<std::string>{"person"});
  EXPECT_EQ(priority->ids, std::vector<std::uint32_t>{7});
  EXPECT_EQ(ParseObjectFilter("background-only")->mode, ObjectFilterMode::kBackgroundOnly);
  EXPECT_FALSE(ParseObjectFilter("only").ok());
  const auto bad = ParseObjectFilter("hide:chair");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("hide:chair"), std::string::npos);
}

TEST(MessagesTest, MalformedObjectFilterIsRejectedWithTheField) {
  std::vector<std::uint8_t> bytes;
  EncodeMessage(ObjectFilter{ObjectFilterMode::kDrop, {1}, {}}, &bytes);
  bytes[kHeaderBytes] = 9;  // mode out of range
  auto m = DecodePayload(MessageType::kObjectFilter, bytes.data() + kHeaderBytes,
                         bytes.size() - kHeaderBytes);
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("mode"), std::string::npos);
  auto t = DecodePayload(MessageType::kObjectFilter, bytes.data() + kHeaderBytes, 3);
  ASSERT_FALSE(t.ok());
  EXPECT_NE(t.status().message().find("ObjectFilter"), std::string::npos);
}

}  // namespace
}  // namespace fr::proto
