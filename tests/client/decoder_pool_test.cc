#include "user_client/decoder_pool.h"

#include <gtest/gtest.h>

namespace fr {
namespace {

proto::RegionChunk Removal(std::uint16_t index, bool frame_fields) {
  proto::RegionChunk c;
  c.frame_id = 5;
  c.region_index = index;
  c.region_count = 3;
  c.kind = proto::ChunkKind::kBlockRemove;
  c.map_sequence = 2;
  c.frame_fields = frame_fields;
  if (frame_fields) {
    c.capture_time_us = 1234567;
    c.send_time_us = 1240000;
    c.gaze_sequence = 9;
    c.timings.encoding_ms = 3.5f;
  }
  return c;
}

// From protocol 6 a delta frame's first chunk alone carries the frame's times: the decoded frame
// takes them from it, and a partial frame that lost it is not timed (instead of timing from 0).
TEST(DecoderPoolTest, TheFramesTimesComeFromTheChunkThatCarriesThem) {
  DecoderPool pool(1);
  AssembledFrame frame;
  frame.frame_id = 5;
  frame.region_count = 3;
  frame.map = true;
  frame.chunks = {Removal(0, true), Removal(1, false), Removal(2, false)};
  frame.complete = true;
  DecodedFrame out;
  pool.Decode(frame, &out);
  EXPECT_TRUE(out.timed);
  EXPECT_EQ(out.capture_time_us, 1234567);
  EXPECT_EQ(out.send_time_us, 1240000);
  EXPECT_EQ(out.gaze_sequence, 9u);
  EXPECT_FLOAT_EQ(out.server.encoding_ms, 3.5f);
  ASSERT_EQ(out.regions.size(), 3u);
  for (const auto& r : out.regions) EXPECT_TRUE(r.status.ok()) << r.status;

  frame.chunks = {Removal(1, false), Removal(2, false)};  // the first chunk was lost
  frame.complete = false;
  DecodedFrame partial;
  pool.Decode(frame, &partial);
  EXPECT_FALSE(partial.timed);
  EXPECT_EQ(partial.capture_time_us, 0);
  EXPECT_EQ(partial.gaze_sequence, 0u);
  EXPECT_EQ(partial.regions.size(), 2u);
}

}  // namespace
}  // namespace fr
