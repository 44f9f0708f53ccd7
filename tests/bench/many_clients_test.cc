// fr_bench --clients: concurrent clients against one in-process server.
#include "bench/many_clients.h"

#include <gtest/gtest.h>

namespace fr::bench {
namespace {

TEST(ManyClientsTest, TwoClientsOfSharedBlocksShareEncodings) {
  ManyClientsOptions o;
  o.source = "synthetic?width=320&height=240";
  o.client_counts = {2};
  o.raw_streams = {"blocks", "regions"};
  o.frames = 8;
  o.progress = false;
  auto result = RunManyClients(o);
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_EQ(result->runs.size(), 2u);
  for (const ManyClientsRun& run : result->runs) {
    EXPECT_EQ(run.clients, 2);
    ASSERT_EQ(run.summaries.size(), 2u) << run.raw_stream << ": " << run.failures.size();
    for (const ClientSummary& s : run.summaries) {
      EXPECT_EQ(s.frames_rendered, 8u) << run.raw_stream;
      EXPECT_EQ(s.map_delta, run.raw_stream == "blocks") << run.raw_stream;
    }
  }
  const ManyClientsRun& blocks = result->runs[0];
  ASSERT_EQ(blocks.raw_stream, "blocks");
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

TEST(ManyClientsTest, OptionsOutsideTheirRangesAreRefused) {
  ManyClientsOptions o;
  EXPECT_TRUE(o.Validate().ok());
  o.client_counts = {0};
  EXPECT_NE(o.Validate().message().find("--clients"), std::string::npos);
  o.client_counts = {2};
  o.raw_streams = {"tiles"};
  EXPECT_NE(o.Validate().message().find("tiles"), std::string::npos);
  o.raw_streams = {"blocks"};
  o.frames = 0;
  EXPECT_NE(o.Validate().message().find("--frames"), std::string::npos);
}

}  // namespace
}  // namespace fr::bench
