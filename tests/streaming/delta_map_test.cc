// Delta map streaming's server side without sockets: block versioning on edits of a synthetic
// map, the per-client block selection against a brute-force oracle, the shared encode cache,
// the byte budget, and the client's block map (gaps, resyncs).
#include "remote_server/streaming/delta_map.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <random>
#include <set>
#include <thread>

#include <gtest/gtest.h>

#include "foveation/gaze_cone_partitioner.h"
#include "remote_server/streaming/delta_frame_builder.h"
#include "user_client/block_map.h"
#include "user_client/frame_assembler.h"

namespace fr {
namespace {

// A floor (z = 0.13) and a wall (y = 3.07), 4 m wide, a point every 2 cm, with colour ramps;
// off the 0.5 m block boundaries, as a real surface mostly is. Samples sit at the centres of a
// `spacing` grid, so that any spacing that divides 0.5 m gives every block the same mean.
PointCloud Room(float spacing = 0.02f) {
  PointCloud c;
  for (float x = -2.0f + spacing / 2; x < 2.0f; x += spacing) {
    for (float y = spacing / 2; y < 3.0f; y += spacing) {
      c.positions.emplace_back(x, y, 0.13f);
      c.colours_rgb.push_back({120, static_cast<std::uint8_t>(40 * y), 100});
    }
    for (float z = spacing / 2; z < 2.0f; z += spacing) {
      c.positions.emplace_back(x, 3.07f, z);
      c.colours_rgb.push_back({200, 90, static_cast<std::uint8_t>(60 * z)});
    }
  }
  return c;
}

std::map<BlockKey, std::uint32_t> Versions(const BlockSnapshot& s) {
  std::map<BlockKey, std::uint32_t> v;
  for (const auto& b : s.blocks) v[b.key] = b.version;
  return v;
}

TEST(BlockTrackerTest, VersionsBumpOnlyForBlocksThatChanged) {
  BlockTrackerOptions options;
  options.block_size_m = 0.5;
  BlockTracker tracker(options);
  PointCloud map = Room();
  const auto a = tracker.Update(map);
  ASSERT_GT(a->blocks.size(), 40u);
  EXPECT_EQ(a->points(), map.size());
  for (const auto& b : a->blocks) EXPECT_EQ(b.version, 1u);
  // The same map again: no block changes, and the points are shared, not copied.
  const auto b = tracker.Update(map);
  EXPECT_EQ(Versions(*a), Versions(*b));
  for (std::size_t i = 0; i < a->blocks.size(); ++i)
    EXPECT_EQ(a->blocks[i].points.get(), b->blocks[i].points.get());
  // Sub-threshold noise (0.5 mm) changes nothing either.
  PointCloud noisy = map;
  std::mt19937 rng(7);
  std::normal_distribution<float> n(0.0f, 0.0005f);
  for (auto& p : noisy.positions) p += Eigen::Vector3f(n(rng), n(rng), n(rng));
  EXPECT_EQ(Versions(*tracker.Update(noisy)), Versions(*a));
  // Edits: points added in one block, one block recoloured, one block emptied.
  const BlockKey added = BlockKeyOf({0.1f, 0.1f, 0.13f}, 0.5);
  const BlockKey recoloured = BlockKeyOf({-1.9f, 3.07f, 0.1f}, 0.5);
  const BlockKey emptied = BlockKeyOf({1.6f, 1.6f, 0.13f}, 0.5);
  PointCloud edited;
  for (std::size_t i = 0; i < map.size(); ++i) {
    const BlockKey k = BlockKeyOf(map.positions[i], 0.5);
    if (k == emptied) continue;
    edited.positions.push_back(map.positions[i]);
    edited.colours_rgb.push_back(k == recoloured ? Rgb8{20, 20, 250} : map.colours_rgb[i]);
  }
  for (int i = 0; i < 200; ++i) {  // a box standing in the block
    edited.positions.emplace_back(0.05f + 0.002f * (i % 20), 0.05f, 0.14f + 0.01f * (i / 20));
    edited.colours_rgb.push_back({255, 0, 0});
  }
  const auto c = tracker.Update(edited);
  const auto before = Versions(*a), after = Versions(*c);
  EXPECT_EQ(after.count(emptied), 0u);
  EXPECT_EQ(after.at(added), 2u);
  EXPECT_EQ(after.at(recoloured), 2u);
  for (const auto& [key, version] : after) {
    if (key != added && key != recoloured) {
      EXPECT_EQ(version, before.at(key));
    }
  }
  // The emptied block comes back with a version it never had.
  const auto d = tracker.Update(map);
  EXPECT_EQ(Versions(*d).at(emptied), 2u);
}

TEST(BlockTrackerTest, APoolBinsTheSameBlocksAsOneThread) {
  // Both change measures, over a sequence of edits (noise, a shifted copy): the same keys,
  // versions, bounds and points, in the same order, with and without workers.
  for (const BlockChangeMeasure measure :
       {BlockChangeMeasure::kPoints, BlockChangeMeasure::kCoverage}) {
    BlockTrackerOptions options;
    options.measure = measure;
    ParallelExecutor pool(3);
    BlockTracker alone(options), pooled(options, &pool);
    PointCloud map = Room();
    std::mt19937 rng(3);
    std::normal_distribution<float> n(0.0f, 0.004f);
    for (int frame = 0; frame < 4; ++frame) {
      const auto a = alone.Update(map), b = pooled.Update(map);
      ASSERT_EQ(a->blocks.size(), b->blocks.size());
      for (std::size_t i = 0; i < a->blocks.size(); ++i) {
        const MapBlock &x = a->blocks[i], &y = b->blocks[i];
        EXPECT_EQ(x.key, y.key);
        EXPECT_EQ(x.version, y.version);
        EXPECT_EQ(x.lo, y.lo);
        EXPECT_EQ(x.hi, y.hi);
        ASSERT_EQ(x.points->size(), y.points->size());
        EXPECT_EQ(x.points->positions, y.points->positions);
      }
      for (auto& p : map.positions) p += Eigen::Vector3f(n(rng), n(rng), 0.01f * frame);
    }
  }
}

foveation::Gaze GazeAt(const Eigen::Vector3f& eye, const Eigen::Vector3f& target) {
  foveation::Gaze g;
  g.origin_m = eye;
  g.direction = (target - eye).normalized();
  return g;
}

// The level a block needs from its points (the true smallest eccentricity), no shortcuts.
int OracleLevel(const MapBlock& b, const foveation::Gaze& g, const foveation::Condition& c,
                const foveation::FoveatedSampler& sampler, double d0, const DeltaMapOptions& o) {
  double e = 180.0;
  for (const auto& p : b.points->positions) e = std::min(e, foveation::EccentricityDeg(g, p));
  std::size_t region = c.bounds_deg.size();
  for (std::size_t i = 0; i < c.bounds_deg.size(); ++i) {
    if (e <= c.bounds_deg[i]) {
      region = i;
      break;
    }
  }
  if (region == 0) return 0;
  const double v = sampler.BandVoxelSizeM(c, static_cast<int>(region), d0);
  int level = 0;
  while (level < o.max_level && BlockLevelVoxelM(level + 1, o) <= v) ++level;
  return level;
}

TEST(DeltaMapStateTest, RequiredLevelsAreNeverCoarserThanThePointsNeed) {
  BlockTracker tracker;
  const auto snap = tracker.Update(Room());
  const auto c = *foveation::ParseCondition("F1");
  const foveation::FoveatedSampler sampler({});
  const DeltaMapOptions o;
  const auto g = GazeAt({0.0f, -1.0f, 1.6f}, {0.3f, 3.0f, 1.0f});
  const double d0 = FoveaDistanceFromBlocks(*snap, g, 5.0, 1.0);
  EXPECT_NEAR(d0, (Eigen::Vector3f(0.3f, 3.0f, 1.0f) - g.origin_m).norm(), 0.3);
  int fine = 0, coarse = 0;
  for (const auto& b : snap->blocks) {
    const int level = RequiredBlockLevel(c, sampler, ViewOfBlock(b, g), d0, 0.0, o);
    const int oracle = OracleLevel(b, g, c, sampler, d0, o);
    EXPECT_LE(level, oracle);  // conservative: the bounding sphere is nearer the gaze
    fine += level == 0;
    coarse += level >= 3;
  }
  EXPECT_GT(fine, 0);    // the fovea's blocks keep every surfel
  EXPECT_GT(coarse, 0);  // the far periphery is thinned
}

TEST(DeltaMapStateTest, AGazeMoveRefinesExactlyTheBlocksThatBecameFiner) {
  BlockTracker tracker;
  const auto snap = tracker.Update(Room());
  const auto c = *foveation::ParseCondition("F1");
  const foveation::FoveatedSampler sampler({});
  const DeltaMapOptions o;
  auto levels = [&](const foveation::Gaze& g, std::vector<int>* req, std::vector<double>* ecc) {
    const double d0 = FoveaDistanceFromBlocks(*snap, g, 5.0, 1.0);
    req->clear();
    ecc->clear();
    for (const auto& b : snap->blocks) {
      const BlockView v = ViewOfBlock(b, g);
      ecc->push_back(v.min_eccentricity_deg);
      req->push_back(RequiredBlockLevel(c, sampler, v, d0, 0.0, o));
    }
  };
  DeltaMapState state;
  std::vector<int> req_a, req_b;
  std::vector<double> ecc_a, ecc_b;
  levels(GazeAt({0.0f, -1.0f, 1.6f}, {-1.5f, 3.0f, 1.0f}), &req_a, &ecc_a);
  std::vector<BlockKey> removals;
  std::vector<DeltaMapState::Update> updates;
  state.Plan(*snap, req_a, ecc_a, &removals, &updates);
  EXPECT_TRUE(removals.empty());
  ASSERT_EQ(updates.size(), snap->blocks.size());  // a new client lacks everything
  for (std::size_t i = 1; i < updates.size(); ++i)
    EXPECT_LE(updates[i - 1].eccentricity_deg, updates[i].eccentricity_deg);  // fovea first
  for (const auto& u : updates) state.CommitUpdate(u.block->key, u.level, u.block->version);
  state.Plan(*snap, req_a, ecc_a, &removals, &updates);
  EXPECT_TRUE(updates.empty());  // nothing changed, nothing to send
  // The gaze moves across the wall: the oracle is every block whose need got finer.
  levels(GazeAt({0.0f, -1.0f, 1.6f}, {1.5f, 3.0f, 1.0f}), &req_b, &ecc_b);
  std::set<BlockKey> expected, got;
  for (std::size_t i = 0; i < snap->blocks.size(); ++i) {
    if (req_b[i] < req_a[i]) expected.insert(snap->blocks[i].key);
  }
  state.Plan(*snap, req_b, ecc_b, &removals, &updates);
  for (const auto& u : updates) got.insert(u.block->key);
  EXPECT_FALSE(expected.empty());
  EXPECT_EQ(got, expected);
  // Back to the first gaze: the client holds finer than needed everywhere: nothing to send.
  for (const auto& u : updates) state.CommitUpdate(u.block->key, u.level, u.block->version);
  state.Plan(*snap, req_a, ecc_a, &removals, &updates);
  EXPECT_TRUE(updates.empty());
  // With a coarsening margin of one level, the blocks held more than one level finer than the
  // first gaze needs are sent again at the level it needs.
  std::map<BlockKey, int> coarser;
  for (std::size_t i = 0; i < snap->blocks.size(); ++i) {
    if (req_a[i] - std::min(req_a[i], req_b[i]) > 1) coarser[snap->blocks[i].key] = req_a[i];
  }
  state.Plan(*snap, req_a, ecc_a, &removals, &updates, 1);
  std::map<BlockKey, int> resent;
  for (const auto& u : updates) resent[u.block->key] = u.level;
  EXPECT_FALSE(coarser.empty());
  EXPECT_EQ(resent, coarser);
  for (const auto& u : updates) state.CommitUpdate(u.block->key, u.level, u.block->version);
  state.Plan(*snap, req_a, ecc_a, &removals, &updates, 1);
  EXPECT_TRUE(updates.empty());
  // A block that disappears from the map is removed.
  state.CommitUpdate({99, 99, 99}, 3, 1);
  state.Plan(*snap, req_a, ecc_a, &removals, &updates);
  ASSERT_EQ(removals.size(), 1u);
  EXPECT_EQ(removals[0], (BlockKey{99, 99, 99}));
}

SceneFrame SceneOf(std::shared_ptr<const BlockSnapshot> snap, std::uint64_t id) {
  SceneFrame s;
  s.frame_id = id;
  s.blocks = std::move(snap);
  return s;
}

EncodeRequest RequestFor(const foveation::Gaze& g) {
  EncodeRequest r;
  r.gaze = g;
  r.condition = *foveation::ParseCondition("F1");
  return r;
}

TEST(DeltaFrameBuilderTest, TwoClientsWithTheSameGazeShareEveryEncoding) {
  BlockTracker tracker;
  const SceneFrame scene = SceneOf(tracker.Update(Room()), 1);
  auto cache = std::make_shared<BlockEncodeCache>(std::size_t{64} << 20);
  DeltaFrameBuilder first({}, {}, cache), second({}, {}, cache);
  const EncodeRequest request = RequestFor(GazeAt({0.0f, -1.0f, 1.6f}, {0.0f, 3.0f, 1.0f}));
  EncodedFrame a, b;
  ASSERT_TRUE(first.Build(scene, request, std::size_t{64} << 20, &a).ok());
  ASSERT_TRUE(second.Build(scene, request, std::size_t{64} << 20, &b).ok());
  EXPECT_EQ(first.last_stats().updates, scene.blocks->blocks.size());
  EXPECT_EQ(first.last_stats().encoded, first.last_stats().updates);
  EXPECT_EQ(second.last_stats().encoded, 0u);
  EXPECT_EQ(second.last_stats().cache_hits, first.last_stats().updates);
  ASSERT_EQ(a.chunks.size(), b.chunks.size());
  for (std::size_t i = 0; i < a.chunks.size(); ++i) {
    EXPECT_EQ(a.chunks[i].payload, b.chunks[i].payload);
    EXPECT_EQ(a.chunks[i].kind, proto::ChunkKind::kBlockUpdate);
    EXPECT_EQ(a.chunks[i].map_sequence, 1u);
    EXPECT_EQ(a.chunks[i].region_count, a.chunks.size());
  }
  EXPECT_TRUE(a.map_delta);
  // The second frame of an unchanged map and gaze is a heartbeat.
  EncodedFrame c;
  ASSERT_TRUE(first.Build(SceneOf(scene.blocks, 2), request, 1 << 20, &c).ok());
  ASSERT_EQ(c.chunks.size(), 1u);
  EXPECT_EQ(c.chunks[0].kind, proto::ChunkKind::kMapHeartbeat);
  EXPECT_EQ(c.chunks[0].map_sequence, 2u);
  // A resync starts over at sequence 1 with everything.
  first.Resync();
  ASSERT_TRUE(first.Build(SceneOf(scene.blocks, 3), request, std::size_t{64} << 20, &c).ok());
  EXPECT_EQ(c.chunks.size(), scene.blocks->blocks.size());
  EXPECT_EQ(c.chunks[0].map_sequence, 1u);
  EXPECT_GE(cache->stats().hits, first.last_stats().updates * 2);
}

TEST(DeltaFrameBuilderTest, TheBudgetSpreadsTheMapOverFramesFoveaFirst) {
  BlockTracker tracker;
  const auto snap = tracker.Update(Room());
  auto cache = std::make_shared<BlockEncodeCache>(std::size_t{64} << 20);
  DeltaFrameBuilder builder({}, {}, cache);
  const EncodeRequest request = RequestFor(GazeAt({0.0f, -1.0f, 1.6f}, {0.0f, 3.0f, 1.0f}));
  const std::size_t budget = 4'000;
  std::size_t frames = 0, sent = 0;
  double first_max_ecc = 0;
  while (builder.state().held_blocks() < snap->blocks.size() && frames < 500) {
    EncodedFrame f;
    ASSERT_TRUE(builder.Build(SceneOf(snap, frames + 1), request, budget, &f).ok());
    ASSERT_GE(builder.last_stats().updates, 1u);  // progress every frame
    // Over the budget only by the one block a frame always carries.
    if (builder.last_stats().updates > 1) {
      EXPECT_LE(f.payload_bytes, budget);
    }
    if (frames == 0) {
      for (const auto& c : f.chunks)
        first_max_ecc = std::max<double>(first_max_ecc, c.eccentricity_lo_deg);
    }
    sent += builder.last_stats().updates;
    ++frames;
  }
  EXPECT_EQ(sent, snap->blocks.size());
  EXPECT_GT(frames, 2u);
  EXPECT_LT(first_max_ecc, 30.0);  // the first frame holds the blocks nearest the gaze
}

TEST(DeltaFrameBuilderTest, AnEncodeBudgetSendsCachedBlocksAndDefersTheRest) {
  BlockTracker tracker;
  const auto snap = tracker.Update(Room());
  const std::size_t n = snap->blocks.size();
  ASSERT_GT(n, 4u);
  auto cache = std::make_shared<BlockEncodeCache>(std::size_t{64} << 20);
  DeltaFrameBuilder warm({}, {}, cache),
      cold({}, {}, std::make_shared<BlockEncodeCache>(std::size_t{64} << 20)), late({}, {}, cache);
  const EncodeRequest request = RequestFor(GazeAt({0.0f, -1.0f, 1.6f}, {0.0f, 3.0f, 1.0f}));
  const std::size_t bytes = std::size_t{64} << 20;
  // A budget spent by the first encoding: the fovea's blocks all go (they never wait for time),
  // then one block a frame, nearest first.
  const double spent_at_once_ms = 1e-9;
  const double fovea_deg = request.condition.bounds_deg.front();
  EncodedFrame f;
  ASSERT_TRUE(cold.Build(SceneOf(snap, 1), request, bytes, &f, spent_at_once_ms).ok());
  const std::size_t first = cold.last_stats().updates;
  EXPECT_GT(first, 1u);  // the gaze's fovea covers more than one block
  for (std::size_t i = 1; i < f.chunks.size(); ++i) {
    EXPECT_LT(f.chunks[i].eccentricity_lo_deg, fovea_deg);
  }
  EXPECT_EQ(cold.last_stats().encoded, first);
  EXPECT_EQ(cold.last_stats().deferred_for_time, n - first);
  std::size_t frames = 1;
  while (cold.state().held_blocks() < n && frames < 2 * n) {
    ASSERT_TRUE(cold.Build(SceneOf(snap, ++frames), request, bytes, &f, spent_at_once_ms).ok());
    ASSERT_EQ(cold.last_stats().updates, 1u);
    EXPECT_GE(f.chunks[0].eccentricity_lo_deg, fovea_deg);
  }
  EXPECT_EQ(frames, 1 + n - first);  // every other block arrived, one a frame
  // Unbounded (0), everything in one frame; a client after it on the same cache gets all of it
  // from the cache whatever its budget.
  ASSERT_TRUE(warm.Build(SceneOf(snap, 1), request, bytes, &f).ok());
  EXPECT_EQ(warm.last_stats().updates, n);
  EXPECT_EQ(warm.last_stats().deferred, 0u);
  ASSERT_TRUE(late.Build(SceneOf(snap, 1), request, bytes, &f, spent_at_once_ms).ok());
  EXPECT_EQ(late.last_stats().updates, n);
  EXPECT_EQ(late.last_stats().encoded, 0u);
  EXPECT_EQ(late.last_stats().deferred_for_time, 0u);
}

// A client's block map over a made-up delta stream: updates, removals, a heartbeat, a gap.
DecodedFrame MapFrame(std::uint32_t sequence, std::vector<DecodedRegion> regions,
                      bool complete = true) {
  DecodedFrame f;
  f.complete = complete;
  for (auto& r : regions) r.map_sequence = sequence;
  f.regions = std::move(regions);
  f.region_count = static_cast<std::uint16_t>(f.regions.size());
  return f;
}
DecodedRegion Update(BlockKey key, std::size_t points, std::uint32_t version = 1) {
  DecodedRegion r;
  r.kind = proto::ChunkKind::kBlockUpdate;
  r.block_key = key;
  r.block_version = version;
  for (std::size_t i = 0; i < points; ++i) {
    r.cloud.positions.emplace_back(0.01f * i, 0.0f, 0.0f);
    r.cloud.colours_rgb.push_back({1, 2, 3});
  }
  return r;
}
DecodedRegion Removal(BlockKey key) {
  DecodedRegion r;
  r.kind = proto::ChunkKind::kBlockRemove;
  r.block_key = key;
  return r;
}

TEST(ClientBlockMapTest, AppliesChangesAndAsksForAResyncAfterAGap) {
  ClientBlockMap map;
  DecodedFrame f = MapFrame(1, {Update({0, 0, 0}, 10), Update({1, 0, 0}, 20)});
  EXPECT_EQ(map.Apply(&f), ClientBlockMap::Result::kApplied);
  EXPECT_EQ(map.blocks(), 2u);
  EXPECT_EQ(map.points(), 30u);
  f = MapFrame(2, {Update({0, 0, 0}, 5, 2), Removal({1, 0, 0}), Removal({7, 7, 7})});
  EXPECT_EQ(map.Apply(&f), ClientBlockMap::Result::kApplied);
  EXPECT_EQ(map.blocks(), 1u);
  EXPECT_EQ(map.points(), 5u);
  DecodedRegion heartbeat;
  heartbeat.kind = proto::ChunkKind::kMapHeartbeat;
  f = MapFrame(3, {heartbeat});
  EXPECT_EQ(map.Apply(&f), ClientBlockMap::Result::kApplied);
  EXPECT_EQ(map.RenderRegions().size(), 1u);
  // Sequence 5 after 3: frame 4 was lost. The map empties and asks once.
  f = MapFrame(5, {Update({2, 0, 0}, 8)});
  EXPECT_EQ(map.Apply(&f), ClientBlockMap::Result::kNeedsResync);
  EXPECT_EQ(map.resyncs(), 1u);
  EXPECT_EQ(map.blocks(), 1u);              // this frame's block, the rest is gone
  f = MapFrame(7, {Update({3, 0, 0}, 8)});  // still waiting: no second request
  EXPECT_EQ(map.Apply(&f), ClientBlockMap::Result::kApplied);
  EXPECT_EQ(map.resyncs(), 1u);
  // The answer starts at 1 and replaces everything.
  f = MapFrame(1, {Update({0, 0, 0}, 4)});
  EXPECT_EQ(map.Apply(&f), ClientBlockMap::Result::kApplied);
  EXPECT_EQ(map.blocks(), 1u);
  EXPECT_EQ(map.points(), 4u);
  // A partial frame is a loss too; a region frame empties the map.
  f = MapFrame(2, {Update({5, 0, 0}, 4)}, /*complete=*/false);
  EXPECT_EQ(map.Apply(&f), ClientBlockMap::Result::kNeedsResync);
  DecodedFrame region;
  region.regions.resize(1);
  region.complete = true;
  EXPECT_EQ(map.Apply(&region), ClientBlockMap::Result::kNotAMapFrame);
  EXPECT_EQ(map.blocks(), 0u);
  // The first map frame a client sees must be sequence 1.
  ClientBlockMap late;
  f = MapFrame(9, {Update({0, 0, 0}, 4)});
  EXPECT_EQ(late.Apply(&f), ClientBlockMap::Result::kNeedsResync);
}

// A server cannot make the client hold more than its bound: the map empties and says so.
TEST(ClientBlockMapTest, AMapOverItsBoundIsRefused) {
  ClientBlockMap map(100);
  DecodedFrame f = MapFrame(1, {Update({0, 0, 0}, 60), Update({1, 0, 0}, 40)});
  EXPECT_EQ(map.Apply(&f), ClientBlockMap::Result::kApplied);  // exactly at the bound
  EXPECT_EQ(map.points(), 100u);
  f = MapFrame(2, {Update({2, 0, 0}, 1)});
  EXPECT_EQ(map.Apply(&f), ClientBlockMap::Result::kTooLarge);
  EXPECT_EQ(map.points(), 0u);
  EXPECT_EQ(map.blocks(), 0u);
  EXPECT_EQ(ClientBlockMap().max_points(), 8'000'000u);
}

// The points a frame's chunks declare are bounded before anything is decoded.
TEST(FrameAssemblerTest, AFrameDeclaringMorePointsThanTheBoundEndsTheStream) {
  AssemblerLimits limits;
  limits.max_frame_points = 5'000'000;
  FrameAssembler assembler(100.0, limits);
  for (std::uint16_t i = 0; i < 3; ++i) {
    proto::RegionChunk c;
    c.frame_id = 1, c.region_index = i, c.region_count = 3;
    c.point_count = 2'000'000;  // the per-chunk bound, three times
    c.payload = {1, 2, 3};
    const Status s = assembler.Add(c, 0);
    if (i < 2) {
      EXPECT_TRUE(s.ok()) << s;
    } else {
      ASSERT_FALSE(s.ok());
      EXPECT_EQ(s.code(), StatusCode::kResourceExhausted);
      EXPECT_NE(s.message().find("declares over 5000000 points"), std::string::npos) << s;
    }
  }
}

// Map frames change what the client holds: a newer frame never supersedes one, and a newer
// complete frame waits for an older partial map frame until that one's chunks stop coming.
TEST(FrameAssemblerTest, DeltaMapFramesAreHandedOnInOrderAndNeverSuperseded) {
  AssemblerLimits limits;
  limits.map_frame_idle_ms = 200.0;
  FrameAssembler assembler(50.0, limits);
  auto chunk = [](std::uint64_t frame, std::uint16_t index, std::uint16_t count, bool map) {
    proto::RegionChunk c;
    c.frame_id = frame, c.region_index = index, c.region_count = count;
    if (map) c.kind = proto::ChunkKind::kBlockUpdate, c.map_sequence = 1;
    c.payload = {1, 2};
    return c;
  };
  const std::int64_t t = 1'000'000;
  for (std::uint64_t f = 1; f <= 3; ++f) ASSERT_TRUE(assembler.Add(chunk(f, 0, 1, true), t).ok());
  for (std::uint64_t f = 1; f <= 3; ++f) {
    auto popped = assembler.Pop(t);
    ASSERT_TRUE(popped.has_value());
    EXPECT_EQ(popped->frame_id, f);
  }
  // Frame 4 has one of two chunks; frame 5 is complete: 5 waits for 4, past the region frames'
  // deadline, until no chunk of 4 came for the idle time.
  ASSERT_TRUE(assembler.Add(chunk(4, 0, 2, true), t).ok());
  ASSERT_TRUE(assembler.Add(chunk(5, 0, 1, true), t).ok());
  EXPECT_FALSE(assembler.Pop(t + 60'000).has_value());
  EXPECT_FALSE(assembler.Pop(t + 190'000).has_value());
  auto partial = assembler.Pop(t + 210'000);
  ASSERT_TRUE(partial.has_value());
  EXPECT_EQ(partial->frame_id, 4u);
  EXPECT_FALSE(partial->complete);
  EXPECT_EQ(assembler.Pop(t + 210'000)->frame_id, 5u);
  // Region frames are still superseded by newer ones.
  ASSERT_TRUE(assembler.Add(chunk(6, 0, 1, false), t).ok());
  ASSERT_TRUE(assembler.Add(chunk(7, 0, 1, false), t).ok());
  EXPECT_EQ(assembler.Pop(t)->frame_id, 7u);
  EXPECT_EQ(assembler.stats().frames_dropped, 1u);
}

// A large map frame on a slow link arrives over much longer than the region frames' deadline;
// as long as its chunks keep coming it is handed on whole (a partial one costs a resync).
TEST(FrameAssemblerTest, AMapFrameWhoseChunksTrickleInIsHandedOnWhole) {
  AssemblerLimits limits;
  limits.map_frame_idle_ms = 100.0;
  FrameAssembler assembler(50.0, limits);
  const std::uint16_t count = 20;
  std::int64_t t = 1'000'000;
  for (std::uint16_t i = 0; i < count; ++i, t += 80'000) {  // 1.6 s for the frame
    EXPECT_FALSE(assembler.Pop(t).has_value()) << "handed on after chunk " << i;
    proto::RegionChunk c;
    c.frame_id = 1, c.region_index = i, c.region_count = count;
    c.kind = proto::ChunkKind::kBlockUpdate, c.map_sequence = 1;
    c.payload = {1, 2, 3};
    ASSERT_TRUE(assembler.Add(std::move(c), t).ok());
  }
  auto frame = assembler.Pop(t);
  ASSERT_TRUE(frame.has_value());
  EXPECT_TRUE(frame->complete);
  EXPECT_EQ(frame->chunks.size(), count);
  EXPECT_EQ(assembler.stats().frames_partial, 0u);
}

TEST(BlockEncodeCacheTest, EvictsTheLeastRecentlyUsedWithinItsBound) {
  BlockEncodeCache cache(10'000);
  auto entry = [](std::size_t bytes) {
    auto e = std::make_shared<EncodedBlock>();
    e->payload.resize(bytes);
    return e;
  };
  for (int i = 0; i < 5; ++i) cache.Insert({{i, 0, 0}, 0, 2, 1}, entry(3000));
  EXPECT_LE(cache.stats().bytes, 10'000u);
  EXPECT_GE(cache.stats().evictions, 2u);
  EXPECT_EQ(cache.Find({{0, 0, 0}, 0, 2, 1}), nullptr);  // the oldest went first
  EXPECT_NE(cache.Find({{4, 0, 0}, 0, 2, 1}), nullptr);
  EXPECT_EQ(cache.Find({{4, 0, 0}, 1, 2, 1}), nullptr);  // another level is another entry
}

TEST(BlockTrackerTest, BlockKeysRoundDownOnEitherSideOfZero) {
  EXPECT_EQ(BlockKeyOf({0.0f, 0.2499f, 0.25f}, 0.25), (BlockKey{0, 0, 1}));
  EXPECT_EQ(BlockKeyOf({-0.01f, -0.25f, -0.2501f}, 0.25), (BlockKey{-1, -1, -2}));
  EXPECT_EQ(BlockKeyOf({10.0f, -10.0f, 1.0f}, 0.5), (BlockKey{20, -20, 2}));
}

// A floor exactly on a block face (z = 0 on the unshifted grid; the synthetic room's floor and
// walls all are), sampled with a sensor's noise: on the unshifted grid it is cut into two layers
// of blocks whose shares of its samples change every frame; the automatic grid moves the face off
// it, leaving one layer that keeps its versions while nothing but the noise changes.
TEST(BlockTrackerTest, TheGridsFacesAreMovedOffASurfaceThatLiesOnOne) {
  const auto noisy_floor = [](std::uint32_t seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<float> noise(0.0f, 0.003f);  // 3 mm, a Kinect's at about 1.5 m
    PointCloud c;
    for (float x = -0.995f; x < 1.0f; x += 0.01f) {
      for (float y = -0.995f; y < 1.0f; y += 0.01f) {
        c.positions.emplace_back(x, y, noise(rng));
        c.colours_rgb.push_back({120, 120, 120});
      }
    }
    return c;
  };
  constexpr std::size_t kLayer = 8 * 8;  // 2 m × 2 m of 0.25 m blocks
  for (const BlockGridPhase phase : {BlockGridPhase::kZero, BlockGridPhase::kAuto}) {
    const bool automatic = phase == BlockGridPhase::kAuto;
    SCOPED_TRACE(automatic ? "auto" : "zero");
    BlockTrackerOptions options;
    options.block_size_m = 0.25;
    options.measure = BlockChangeMeasure::kCoverage;
    options.grid_phase = phase;
    BlockTracker tracker(options);
    const auto first = tracker.Update(noisy_floor(1));
    EXPECT_EQ(first->blocks.size(), automatic ? kLayer : 2 * kLayer);
    if (automatic) {
      // At least one coverage cell (b/16) between the floor and the nearest face in z; x and y
      // see no plane, and the floor's samples avoid no phase more than another.
      const double z = tracker.grid_offset_m().z();
      EXPECT_GE(std::min(z, 0.25 - z), 0.25 / 16 - 1e-6);
    } else {
      EXPECT_EQ(tracker.grid_offset_m(), Eigen::Vector3f::Zero());
    }
    std::size_t bumps = 0, gone_or_new = 0;
    auto previous = first;
    for (std::uint32_t frame = 2; frame <= 11; ++frame) {
      const auto next = tracker.Update(noisy_floor(frame));
      const auto before = Versions(*previous), now = Versions(*next);
      for (const auto& [key, version] : now) {
        auto it = before.find(key);
        if (it == before.end()) {
          ++gone_or_new;
        } else {
          bumps += version != it->second;
        }
      }
      for (const auto& [key, version] : before) gone_or_new += now.count(key) == 0;
      previous = next;
    }
    if (automatic) {
      // Only the noise's own flicker of the coverage (docs/delta_streaming.md §5) is left.
      EXPECT_EQ(gone_or_new, 0u);
      EXPECT_LE(bumps, kLayer);
    } else {
      // The noise moves about half of the floor's samples across the face every frame.
      EXPECT_GE(bumps + gone_or_new, 4 * kLayer);
    }
  }
}

TEST(BlockTrackerTest, TheGridOffsetAvoidsEveryPlaneItCan) {
  // Walls at x = 0 and x = 0.1 (mod 0.25): the faces go where neither is within a cell (1.6 cm).
  PointCloud c;
  for (float y = 0.0f; y < 1.0f; y += 0.01f) {
    for (float z = 0.0f; z < 1.0f; z += 0.01f) {
      for (const float x : {0.0f, 0.1f, 0.5f, 0.85f}) {
        c.positions.emplace_back(x, y + 0.003f, z + 0.003f);
        c.colours_rgb.push_back({1, 2, 3});
      }
    }
  }
  const Eigen::Vector3f o = ChooseBlockGridOffset(c, 0.25);
  for (const double wall : {0.0, 0.1}) {
    const double d = std::abs(std::remainder(o.x() - wall, 0.25));
    EXPECT_GE(d, 0.25 / 16 - 1e-6) << "offset " << o.x() << " against the wall at " << wall;
  }
  EXPECT_EQ(ChooseBlockGridOffset(PointCloud{}, 0.25), Eigen::Vector3f::Zero());
  // Keys follow the offset: the faces are the planes o + k·b.
  EXPECT_EQ(BlockKeyOf({o.x() + 0.001f, 0.0f, 0.0f}, 0.25, o)[0], 0);
  EXPECT_EQ(BlockKeyOf({o.x() - 0.001f, 0.0f, 0.0f}, 0.25, o)[0], -1);
}

// Raw mode's measure: the same surface at another sampling density (a camera step closer or
// farther) is no change; more surface is. The map's measure counts the points themselves.
TEST(BlockTrackerTest, CoverageIgnoresTheSamplingDensityAndSeesNewSurface) {
  for (const BlockChangeMeasure measure :
       {BlockChangeMeasure::kCoverage, BlockChangeMeasure::kPoints}) {
    SCOPED_TRACE(measure == BlockChangeMeasure::kCoverage ? "coverage" : "points");
    BlockTrackerOptions options;
    options.block_size_m = 0.5;
    options.measure = measure;
    options.grid_phase = BlockGridPhase::kZero;  // the keys below are on the unshifted grid
    BlockTracker tracker(options);
    const auto sparse = tracker.Update(Room(0.02f));
    const auto dense = tracker.Update(Room(0.01f));  // 4x the points on the same surface
    ASSERT_EQ(sparse->blocks.size(), dense->blocks.size());
    std::size_t bumped = 0;
    for (std::size_t i = 0; i < dense->blocks.size(); ++i)
      bumped += dense->blocks[i].version != sparse->blocks[i].version;
    if (measure == BlockChangeMeasure::kCoverage) {
      EXPECT_EQ(bumped, 0u);
    } else {
      EXPECT_EQ(bumped, dense->blocks.size());
    }
    // A box on the floor adds surface to the blocks it stands in, under either measure.
    PointCloud with_box = Room(0.01f);
    for (float x = 0.55f; x < 0.95f; x += 0.01f) {
      for (float z = 0.14f; z < 0.45f; z += 0.01f) {
        with_box.positions.emplace_back(x, 1.3f, z);
        with_box.colours_rgb.push_back({10, 10, 10});
      }
    }
    const auto boxed = tracker.Update(with_box);
    const MapBlock* before = dense->Find(BlockKeyOf({0.7f, 1.3f, 0.2f}, 0.5));
    const MapBlock* after = boxed->Find(BlockKeyOf({0.7f, 1.3f, 0.2f}, 0.5));
    ASSERT_NE(before, nullptr);
    ASSERT_NE(after, nullptr);
    EXPECT_GT(after->version, before->version);
    const MapBlock* untouched = boxed->Find(BlockKeyOf({-1.7f, 0.2f, 0.13f}, 0.5));
    ASSERT_NE(untouched, nullptr);
    EXPECT_EQ(untouched->version, dense->Find(untouched->key)->version);
  }
}

// Raw mode: a block's mean colour that flickers from frame to frame (other pixels of a textured
// surface fall into it as the view shifts, the exposure breathes) is learned as jitter and stops
// bumping; a real recolouring still bumps every block. (Before the colour's jitter term, a
// flicker of ±8 against the threshold of 6 bumped every block every frame.)
TEST(BlockTrackerTest, CoverageLearnsColourFlickerAndStillSeesARecolouring) {
  BlockTrackerOptions options;
  options.block_size_m = 0.5;
  options.measure = BlockChangeMeasure::kCoverage;
  BlockTracker tracker(options);
  const auto blue_shifted = [](int shift) {
    PointCloud c = Room();
    for (auto& rgb : c.colours_rgb)
      rgb[2] = static_cast<std::uint8_t>(std::clamp(rgb[2] + shift, 0, 255));
    return c;
  };
  std::shared_ptr<const BlockSnapshot> s;
  for (int f = 0; f < 10; ++f) s = tracker.Update(blue_shifted(f % 2 ? 8 : -8));
  const auto learned = Versions(*s);
  for (int f = 10; f < 30; ++f) s = tracker.Update(blue_shifted(f % 2 ? 8 : -8));
  EXPECT_EQ(Versions(*s), learned) << "the flicker bumped blocks after it was learned";
  const auto recoloured = tracker.Update(blue_shifted(100));
  std::size_t bumped = 0;
  for (const auto& b : recoloured->blocks) bumped += b.version != learned.at(b.key);
  EXPECT_EQ(bumped, recoloured->blocks.size());
}

// A camera at `centre` looking along +y at the room's wall (image x = world x, image y = -z).
CaptureView LookingAtTheWall(const Eigen::Vector3f& centre) {
  CaptureView view;
  Eigen::Matrix3f R;
  R << 1, 0, 0, 0, 0, -1, 0, 1, 0;
  view.T_camera_world.linear() = R;
  view.T_camera_world.translation() = -(R * centre);
  view.intrinsics.width = 640;
  view.intrinsics.height = 480;
  view.intrinsics.fx = view.intrinsics.fy = 600.0;  // 56° wide: the wall is wider
  view.intrinsics.cx = 319.5;
  view.intrinsics.cy = 239.5;
  view.max_depth_m = 10.0f;
  return view;
}

// What that camera captures of `cloud`: the points in front of it inside its image.
PointCloud Captured(const PointCloud& cloud, const CaptureView& view) {
  PointCloud out;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f p = view.T_camera_world * cloud.positions[i];
    if (p.z() <= 0.1f) continue;
    const float u = static_cast<float>(view.intrinsics.fx) * p.x() / p.z() + 319.5f;
    const float v = static_cast<float>(view.intrinsics.fy) * p.y() / p.z() + 239.5f;
    if (u < -0.5f || v < -0.5f || u >= 639.5f || v >= 479.5f) continue;
    out.positions.push_back(cloud.positions[i]);
    out.colours_rgb.push_back(cloud.colours_rgb[i]);
  }
  return out;
}

// Raw mode: the camera pans, so blocks at its image's edge lose the part that left the view. With
// the view, those blocks keep their versions (nothing in them changed); compared whole, they
// bump. A surface added inside the part in view of such a block still bumps it.
TEST(BlockTrackerTest, ABlockCutByTheViewsEdgeKeepsItsVersionUnlessThePartInViewChanged) {
  BlockTrackerOptions options;
  options.block_size_m = 0.5;
  options.measure = BlockChangeMeasure::kCoverage;
  options.grid_phase = BlockGridPhase::kZero;  // the keys below are on the unshifted grid
  const CaptureView before = LookingAtTheWall({-0.6f, 0.2f, 1.0f});
  const CaptureView after = LookingAtTheWall({0.6f, 0.2f, 1.0f});  // panned 1.2 m to the right
  const PointCloud room = Room(0.01f);
  const PointCloud seen_before = Captured(room, before), seen_after = Captured(room, after);
  std::size_t cut_blocks = 0, bumped_whole = 0, bumped_in_view = 0;
  BlockTracker whole(options), in_view(options);
  const auto first_whole = whole.Update(seen_before);
  const auto first_in_view = in_view.Update(seen_before, &before);
  const auto next_whole = whole.Update(seen_after);
  const auto next_in_view = in_view.Update(seen_after, &after);
  ASSERT_EQ(Versions(*first_whole), Versions(*first_in_view));
  ASSERT_EQ(next_whole->blocks.size(), next_in_view->blocks.size());
  // Points per block in each capture (an unchanged version keeps its old points).
  const auto count = [](const PointCloud& c) {
    std::map<BlockKey, std::size_t> n;
    for (const auto& p : c.positions) ++n[BlockKeyOf(p, 0.5)];
    return n;
  };
  auto n_before = count(seen_before), n_after = count(seen_after);
  const MapBlock* cut = nullptr;  // a wall block (y block 6) cut by the view's edge
  for (std::size_t i = 0; i < next_in_view->blocks.size(); ++i) {
    const MapBlock& b = next_in_view->blocks[i];
    const MapBlock* was = first_in_view->Find(b.key);
    if (was == nullptr) continue;  // came into view: new
    const bool is_cut = n_after[b.key] < n_before[b.key];
    if (!is_cut) continue;
    ++cut_blocks;
    bumped_whole += next_whole->blocks[i].version != was->version;
    bumped_in_view += b.version != was->version;
    if (b.key[1] == 6) cut = &b;
  }
  ASSERT_GE(cut_blocks, 4u) << "the pan should cut the blocks at the image's left edge";
  EXPECT_GE(bumped_whole, cut_blocks / 2) << "compared whole, cut blocks look changed";
  EXPECT_EQ(bumped_in_view, 0u);
  // A box on the wall, inside the view, in a block the view cuts.
  ASSERT_NE(cut, nullptr) << "no wall block cut by the view's edge";
  PointCloud with_box = room;
  const float x_in_view = cut->hi.x() - 0.05f;  // the block's right side is in view
  for (float x = x_in_view - 0.12f; x < x_in_view; x += 0.01f) {
    for (float z = cut->lo.z() + 0.1f; z < cut->lo.z() + 0.3f; z += 0.01f) {
      with_box.positions.emplace_back(x, 3.0f, z);  // 7 cm in front of the wall
      with_box.colours_rgb.push_back({10, 10, 10});
    }
  }
  const auto boxed = in_view.Update(Captured(with_box, after), &after);
  const MapBlock* now = boxed->Find(cut->key);
  ASSERT_NE(now, nullptr);
  EXPECT_GT(now->version, cut->version);
}

TEST(BlockEncodeCacheTest, ManyClientsMissingOneBlockEncodeItOnce) {
  BlockEncodeCache cache(std::size_t{1} << 20);
  const BlockEncodeCache::Key key{{1, 2, 3}, 2, 2, 7};
  std::atomic<int> encodes{0};
  std::vector<std::shared_ptr<const EncodedBlock>> got(6);
  std::vector<int> encoded_here(6, 0);
  std::vector<std::thread> clients;
  for (std::size_t c = 0; c < got.size(); ++c) {
    clients.emplace_back([&, c] {
      bool here = false;
      auto r = cache.FindOrEncode(
          key,
          [&](EncodedBlock* out) {
            ++encodes;
            std::this_thread::sleep_for(std::chrono::milliseconds(50));  // others arrive meanwhile
            out->payload.assign(100, 0xAB);
            return Status::Ok();
          },
          &here);
      ASSERT_TRUE(r.ok()) << r.status().ToString();
      got[c] = *r;
      encoded_here[c] = here;
    });
  }
  for (auto& t : clients) t.join();
  EXPECT_EQ(encodes.load(), 1);
  EXPECT_EQ(std::count(encoded_here.begin(), encoded_here.end(), 1), 1);
  for (const auto& g : got) {
    ASSERT_NE(g, nullptr);
    EXPECT_EQ(g.get(), got[0].get());
  }
  EXPECT_EQ(cache.stats().misses, 1u);
  EXPECT_EQ(cache.stats().hits, got.size() - 1);
}

TEST(BlockEncodeCacheTest, AFailedEncodingIsReportedAndNotCached) {
  BlockEncodeCache cache(std::size_t{1} << 20);
  const BlockEncodeCache::Key key{{0, 0, 0}, 0, 2, 1};
  bool here = false;
  auto failed = cache.FindOrEncode(
      key, [](EncodedBlock*) { return InternalError("codec refused"); }, &here);
  ASSERT_FALSE(failed.ok());
  EXPECT_NE(failed.status().message().find("codec refused"), std::string::npos);
  EXPECT_FALSE(here);
  EXPECT_EQ(cache.Find(key), nullptr);
  auto ok = cache.FindOrEncode(
      key,
      [](EncodedBlock* out) {
        out->payload = {1, 2, 3};
        return Status::Ok();
      },
      &here);
  ASSERT_TRUE(ok.ok());
  EXPECT_TRUE(here);
  EXPECT_EQ((*ok)->payload.size(), 3u);
}

}  // namespace
}  // namespace fr
