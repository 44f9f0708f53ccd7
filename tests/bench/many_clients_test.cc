// fr_bench --clients: concurrent clients against one in-process server.
#include "bench/many_clients.h"

#include <gtest/gtest.h>

namespace fr::bench {
namespace {

TEST(ManyClientsTest, TwoClientsOfSharedBlocksShareEncodings) {
  ManyClientsOptions o;
  o.source = "synthetic?width=320&height=240";
  o.client_counts = {2};
  o.streams = {"blocks", "regions"};
  o.frames = 8;
  o.progress = false;
  auto result = RunManyClients(o);
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_EQ(result->runs.size(), 2u);
  for (const ManyClientsRun& run : result->runs) {
    EXPECT_EQ(run.clients, 2);
    ASSERT_EQ(run.summaries.size(), 2u) << run.stream << ": " << run.failures.size();
    for (const ClientSummary& s : run.summaries) {
      EXPECT_EQ(s.frames_rendered, 8u) << run.stream;
      EXPECT_EQ(s.map_delta, run.stream == "blocks") << run.stream;
    }
  }
  const ManyClientsRun& blocks = result->runs[0];
  ASSERT_EQ(blocks.stream, "blocks");
  // Both clients start holding nothing and see the same frames: the coarse periphery at least is
  // the same (block, level, version) for both, encoded once.
  EXPECT_GT(blocks.block_cache.misses, 0u);
  EXPECT_GT(blocks.block_cache.hits, 0u);
  EXPECT_EQ(result->runs[1].block_cache.misses + result->runs[1].block_cache.hits, 0u);
  const std::string md = ManyClientsMarkdown(*result);
  EXPECT_NE(md.find("### --raw-stream blocks"), std::string::npos) << md;
  EXPECT_NE(md.find("### --raw-stream regions"), std::string::npos) << md;
  EXPECT_NE(md.find("\n| 2 | "), std::string::npos) << md;
  EXPECT_NE(ManyClientsJson(*result).find("\"client_summaries\""), std::string::npos);
}

// Map mode: the delta stream's clients hold a block map, the whole-map stream's do not.
TEST(ManyClientsTest, MapModeRunsBothMapStreams) {
  ManyClientsOptions o;
  o.source = "synthetic:room-static?width=320&height=240&frames=1";
  o.mode = "map";
  o.streams = DefaultStreams("map");
  o.client_counts = {2};
  o.frames = 6;
  o.progress = false;
  auto result = RunManyClients(o);
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_EQ(result->runs.size(), 2u);
  for (const ManyClientsRun& run : result->runs) {
    ASSERT_EQ(run.summaries.size(), 2u) << run.stream;
    for (const ClientSummary& s : run.summaries)
      EXPECT_EQ(s.map_delta, run.stream == "delta") << run.stream;
    // Only the delta stream encodes through the shared cache.
    EXPECT_EQ(run.block_cache.misses > 0, run.stream == "delta") << run.stream;
  }
  EXPECT_NE(ManyClientsMarkdown(*result).find("### --map-stream full"), std::string::npos);
}

TEST(ManyClientsTest, OptionsOutsideTheirRangesAreRefused) {
  ManyClientsOptions o;
  EXPECT_TRUE(o.Validate().ok());
  o.client_counts = {0};
  EXPECT_NE(o.Validate().message().find("--clients"), std::string::npos);
  o.client_counts = {2};
  o.streams = {"tiles"};
  EXPECT_NE(o.Validate().message().find("tiles"), std::string::npos);
  o.streams = {"delta"};  // a map-mode stream
  EXPECT_NE(o.Validate().message().find("--raw-stream"), std::string::npos);
  o.mode = "map";
  EXPECT_TRUE(o.Validate().ok());
  o.mode = "mesh";
  EXPECT_NE(o.Validate().message().find("--mode"), std::string::npos);
  o.mode = "raw";
  o.streams = {"blocks"};
  o.frames = 0;
  EXPECT_NE(o.Validate().message().find("--frames"), std::string::npos);
}

}  // namespace
}  // namespace fr::bench
