// Google Benchmark: the cost of foveation on a real 640x480 frame, next to the costs it must
// vanish against (Draco encoding of the full cloud) and the library it replaces (PCL VoxelGrid).
//
//   build/bench/foveation_bench [--benchmark_repetitions=5 --benchmark_report_aggregates_only]
//
// Data: frame 0 of ../shared/datasets/icl_nuim_livingroom1 (FR_DATASETS_DIR), or the synthetic
// scene when it is absent. Gaze: from the camera centre along the optical axis.
#include <cstdio>
#include <filesystem>
#include <memory>

#include <benchmark/benchmark.h>

#ifdef FR_HAVE_PCL
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_types.h>
#endif

#include "codec/region_codec.h"
#include "core/parallel_executor.h"
#include "core/visual_field.h"
#include "foveation/foveated_sampler.h"
#include "remote_server/objects/object_pipeline.h"
#include "remote_server/objects/object_scene.h"
#include "remote_server/sources/back_projection.h"
#include "remote_server/sources/depth_noise.h"
#include "remote_server/sources/source_factory.h"
#include "remote_server/streaming/frame_encoder.h"
#include "remote_server/streaming/map_blocks.h"

namespace fr {
namespace {

struct Frame {
  PointCloud cloud;
  foveation::Gaze gaze;
  std::string source;
};

const Frame& TheFrame() {
  static const Frame frame = [] {
    Frame f;
    const std::string dir = std::string(FR_DATASETS_DIR) + "/icl_nuim_livingroom1";
    f.source = std::filesystem::is_directory(dir) ? "icl:" + dir : "synthetic";
    auto source = OpenSource(f.source);
    if (!source.ok()) std::abort();
    auto rgbd = (*source)->ReadFrame(0);
    if (!rgbd.ok()) std::abort();
    BackProjector(rgbd->intrinsics).Project(*rgbd, {}, &f.cloud);
    f.gaze.origin_m = rgbd->T_world_camera->translation().cast<float>();
    f.gaze.direction = rgbd->T_world_camera->linear().col(2).cast<float>();
    std::fprintf(stderr, "foveation_bench: %zu points from %s\n", f.cloud.size(), f.source.c_str());
    return f;
  }();
  return frame;
}

// Frames 0 and 10 of the same source: a block tracker fed them in turn sees a moved camera.
const PointCloud& TheLaterFrame() {
  static const PointCloud cloud = [] {
    PointCloud c;
    auto source = OpenSource(TheFrame().source);
    if (!source.ok()) std::abort();
    auto rgbd = (*source)->ReadFrame(10);
    if (!rgbd.ok()) std::abort();
    BackProjector(rgbd->intrinsics).Project(*rgbd, {}, &c);
    return c;
  }();
  return cloud;
}

ParallelExecutor& Pool() {
  static ParallelExecutor pool(2);
  return pool;
}

// Raw-mode block streaming bins every frame (SceneProducer): its cost is on the capture thread
// (pool:1 = with the two-worker pool the producer uses).
void BM_BlockTrackerUpdate(benchmark::State& state) {
  BlockTrackerOptions options;
  options.measure =
      state.range(0) == 0 ? BlockChangeMeasure::kPoints : BlockChangeMeasure::kCoverage;
  BlockTracker tracker(options, state.range(1) != 0 ? &Pool() : nullptr);
  const PointCloud* clouds[2] = {&TheFrame().cloud, &TheLaterFrame()};
  std::size_t i = 0;
  for (auto _ : state) {
    auto snapshot = tracker.Update(*clouds[i++ % 2]);
    benchmark::DoNotOptimize(snapshot.get());
  }
  state.counters["points"] = static_cast<double>(TheFrame().cloud.size());
}
BENCHMARK(BM_BlockTrackerUpdate)
    ->ArgNames({"coverage", "pool"})
    ->Args({0, 0})
    ->Args({1, 0})
    ->Args({1, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_PartitionF2(benchmark::State& state) {
  const Frame& f = TheFrame();
  foveation::GazeConePartitioner partitioner(state.range(0) > 1 ? &Pool() : nullptr);
  std::vector<std::uint8_t> labels;
  const std::vector<double> bounds = {kFoveaBoundDeg, kParafoveaBoundDeg, kPerifoveaBoundDeg,
                                      kNearPeripheralBoundDeg};
  for (auto _ : state) {
    partitioner.Partition(f.cloud, f.gaze, bounds, {}, &labels);
    benchmark::DoNotOptimize(labels.data());
  }
  state.counters["points"] = static_cast<double>(f.cloud.size());
}
BENCHMARK(BM_PartitionF2)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Foveate(benchmark::State& state, const char* condition_name) {
  const Frame& f = TheFrame();
  const auto condition = foveation::ParseCondition(condition_name);
  foveation::FoveatedSampler sampler(foveation::FoveationOptions{},
                                     state.range(0) > 1 ? &Pool() : nullptr);
  foveation::FoveatedFrame out;
  double partition_ms = 0, sampling_ms = 0;
  for (auto _ : state) {
    sampler.Run(f.cloud, f.gaze, *condition, &out);
    partition_ms += out.partition_ms;
    sampling_ms += out.sampling_ms;
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["partition_ms"] = partition_ms / n;
  state.counters["sampling_ms"] = sampling_ms / n;
  state.counters["points_out"] = static_cast<double>(out.points_out());
  state.counters["regions"] = static_cast<double>(out.regions.size());
}
BENCHMARK_CAPTURE(BM_Foveate, F0, "F0")
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_Foveate, F1, "F1")
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_Foveate, F2, "F2")
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_Foveate, F3, "F3")
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_Foveate, continuous, "continuous")
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

double FarPeripheralLeafM() {
  const Frame& f = TheFrame();
  foveation::FoveatedSampler sampler(foveation::FoveationOptions{});
  foveation::FoveatedFrame out;
  const auto f0 = foveation::ParseCondition("F0");
  sampler.Run(f.cloud, f.gaze, *f0, &out);
  return out.regions[0].voxel_size_m;
}

#ifdef FR_HAVE_PCL
void BM_PclVoxelGridFarLeaf(benchmark::State& state) {
  const Frame& f = TheFrame();
  auto input = std::make_shared<pcl::PointCloud<pcl::PointXYZRGB>>();
  input->resize(f.cloud.size());
  for (std::size_t i = 0; i < f.cloud.size(); ++i) {
    auto& p = (*input)[i];
    p.x = f.cloud.positions[i].x(), p.y = f.cloud.positions[i].y(), p.z = f.cloud.positions[i].z();
    p.r = f.cloud.colours_rgb[i][0], p.g = f.cloud.colours_rgb[i][1],
    p.b = f.cloud.colours_rgb[i][2];
  }
  const float leaf = static_cast<float>(FarPeripheralLeafM());
  pcl::PointCloud<pcl::PointXYZRGB> output;
  for (auto _ : state) {
    pcl::VoxelGrid<pcl::PointXYZRGB> grid;
    grid.setInputCloud(input);
    grid.setLeafSize(leaf, leaf, leaf);
    grid.filter(output);
    benchmark::DoNotOptimize(output.data());
  }
  state.counters["leaf_mm"] = leaf * 1000.0;
  state.counters["points_out"] = static_cast<double>(output.size());
}
BENCHMARK(BM_PclVoxelGridFarLeaf)->Unit(benchmark::kMillisecond)->UseRealTime();
#endif

// Arg: Draco's speed (0 best compression .. 10 fastest); 7 is Draco's default, 10 the project's.
void BM_DracoEncodeFref(benchmark::State& state) {
  const Frame& f = TheFrame();
  codec::CodecOptions o;
  o.foveated_quantisation = false;  // 11 bits over the whole cloud
  o.draco_speed = static_cast<int>(state.range(0));
  auto codec = codec::MakeCodec(codec::CodecId::kDraco, o);
  std::vector<std::uint8_t> bytes;
  for (auto _ : state) {
    if (!(*codec)->Encode(f.cloud, 0.0, &bytes).ok()) state.SkipWithError("encode failed");
    benchmark::DoNotOptimize(bytes.data());
  }
  state.counters["bytes"] = static_cast<double>(bytes.size());
}
BENCHMARK(BM_DracoEncodeFref)->Arg(7)->Arg(10)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_DracoDecodeFref(benchmark::State& state) {
  const Frame& f = TheFrame();
  codec::CodecOptions o;
  o.foveated_quantisation = false;
  auto codec = codec::MakeCodec(codec::CodecId::kDraco, o);
  std::vector<std::uint8_t> bytes;
  (void)(*codec)->Encode(f.cloud, 0.0, &bytes);
  PointCloud out;
  for (auto _ : state) {
    if (!(*codec)->Decode(bytes.data(), bytes.size(), {}, &out).ok()) {
      state.SkipWithError("decode failed");
    }
    benchmark::DoNotOptimize(out.positions.data());
  }
}
BENCHMARK(BM_DracoDecodeFref)->Unit(benchmark::kMillisecond)->UseRealTime();

// A block-sized cloud: the frame's points nearest its centre point, `points` of them (a 0.25 m
// raw block holds tens to thousands). Encode and decode per point show the codec's fixed cost per
// call, which the block streams pay once per block and level.
PointCloud BlockOfTheFrame(std::size_t points) {
  const Frame& f = TheFrame();
  PointCloud block;
  const std::size_t start = f.cloud.size() / 2;
  for (std::size_t i = start; i < f.cloud.size() && block.size() < points; ++i) {
    block.positions.push_back(f.cloud.positions[i]);
    block.colours_rgb.push_back(f.cloud.colours_rgb[i]);
  }
  return block;
}

void BM_DracoEncodeBlock(benchmark::State& state) {
  const PointCloud block = BlockOfTheFrame(static_cast<std::size_t>(state.range(0)));
  auto codec = codec::MakeCodec(codec::CodecId::kDraco, {});
  std::vector<std::uint8_t> bytes;
  for (auto _ : state) {
    if (!(*codec)->Encode(block, 0.004, &bytes).ok()) state.SkipWithError("encode failed");
    benchmark::DoNotOptimize(bytes.data());
  }
  state.counters["bytes"] = static_cast<double>(bytes.size());
  state.counters["points"] = static_cast<double>(block.size());
}
BENCHMARK(BM_DracoEncodeBlock)->Arg(16)->Arg(64)->Arg(256)->Arg(1024)->Arg(4096);

void BM_DracoDecodeBlock(benchmark::State& state) {
  const PointCloud block = BlockOfTheFrame(static_cast<std::size_t>(state.range(0)));
  auto codec = codec::MakeCodec(codec::CodecId::kDraco, {});
  std::vector<std::uint8_t> bytes;
  (void)(*codec)->Encode(block, 0.004, &bytes);
  PointCloud out;
  for (auto _ : state) {
    if (!(*codec)->Decode(bytes.data(), bytes.size(), {}, &out).ok()) {
      state.SkipWithError("decode failed");
    }
    benchmark::DoNotOptimize(out.positions.data());
  }
  state.counters["points"] = static_cast<double>(block.size());
}
BENCHMARK(BM_DracoDecodeBlock)->Arg(16)->Arg(64)->Arg(256)->Arg(1024)->Arg(4096);

// Foveate + encode every region (the server's per-frame work for one client), single thread
// for the codec so the figure is comparable with BM_DracoEncodeFref.
void BM_FoveateAndEncodeF2(benchmark::State& state) {
  const Frame& f = TheFrame();
  const auto f2 = foveation::ParseCondition("F2");
  foveation::FoveatedSampler sampler(foveation::FoveationOptions{}, &Pool());
  foveation::FoveatedFrame out;
  auto codec = codec::MakeCodec(codec::CodecId::kDraco);
  std::vector<std::uint8_t> bytes;
  std::size_t total = 0;
  for (auto _ : state) {
    sampler.Run(f.cloud, f.gaze, *f2, &out);
    total = 0;
    for (const auto& r : out.regions) {
      const double voxel = r.voxel_size_m > 0 ? r.voxel_size_m : out.v0_m;
      (void)(*codec)->Encode(r.cloud, voxel, &bytes);
      total += bytes.size();
    }
  }
  state.counters["bytes"] = static_cast<double>(total);
}
BENCHMARK(BM_FoveateAndEncodeF2)->Unit(benchmark::kMillisecond)->UseRealTime();

// The object layer's per-frame cost on the same frame: the geometric segmentation alone (edge map
// + opening + connected components; the hot path rewritten with row pointers for it), and the
// whole pipeline without a detector (smoothing, normals, segmentation, merging, ids).
void BM_GeometricSegmentation(benchmark::State& state) {
  const std::string dir = std::string(FR_DATASETS_DIR) + "/icl_nuim_livingroom1";
  auto source = OpenSource(std::filesystem::is_directory(dir) ? "icl:" + dir : "synthetic");
  if (!source.ok()) std::abort();
  auto rgbd = (*source)->ReadFrame(0);
  if (!rgbd.ok()) std::abort();
  const recon::PyramidLevel level = objects::SegmentationLevel(*rgbd, {});
  objects::GeometricSegmenter segmenter;
  for (auto _ : state) benchmark::DoNotOptimize(segmenter.Segment(level));
}
BENCHMARK(BM_GeometricSegmentation)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_ObjectPipelineGeometricOnly(benchmark::State& state) {
  const std::string dir = std::string(FR_DATASETS_DIR) + "/icl_nuim_livingroom1";
  auto source = OpenSource(std::filesystem::is_directory(dir) ? "icl:" + dir : "synthetic");
  if (!source.ok()) std::abort();
  auto rgbd = (*source)->ReadFrame(0);
  if (!rgbd.ok()) std::abort();
  auto pipeline = objects::ObjectPipeline::Create({});
  if (!pipeline.ok()) std::abort();
  for (auto _ : state) benchmark::DoNotOptimize((*pipeline)->Process(*rgbd));
}
BENCHMARK(BM_ObjectPipelineGeometricOnly)->Unit(benchmark::kMillisecond)->UseRealTime();

// The server's per-client work for an object condition with foveation (Algorithm 2) on the same
// frame and its object layer (geometric segments): `partition_ms` is the partitioning stage the
// chunks report (the fovea distance over the foreground objects, then every object's cones).
void BM_EncodeObjects(benchmark::State& state, const char* condition_name) {
  static const SceneFrame scene = [] {
    SceneFrame s;
    auto source = OpenSource(TheFrame().source);
    if (!source.ok()) std::abort();
    auto rgbd = (*source)->ReadFrame(0);
    if (!rgbd.ok()) std::abort();
    std::vector<std::uint32_t> pixels;
    BackProjector(rgbd->intrinsics).Project(*rgbd, {}, &s.cloud, &pixels);
    auto pipeline = objects::ObjectPipeline::Create({});
    if (!pipeline.ok()) std::abort();
    auto frame_objects = (*pipeline)->Process(*rgbd);
    if (!frame_objects.ok()) std::abort();
    s.objects =
        std::make_shared<objects::SceneObjects>(objects::MakeSceneObjects(*frame_objects, pixels));
    s.frame_id = 1;
    return s;
  }();
  const auto condition = foveation::ParseCondition(condition_name);
  if (!condition.ok()) std::abort();
  FrameEncoder encoder(FrameEncoderOptions{}, &Pool());
  EncodedFrame out;
  double partition_ms = 0.0;
  for (auto _ : state) {
    if (!encoder.Encode(scene, TheFrame().gaze, *condition, &out).ok()) std::abort();
    partition_ms += out.chunks.front().timings.partition_ms;
  }
  state.counters["partition_ms"] = partition_ms / static_cast<double>(state.iterations());
  state.counters["chunks"] = static_cast<double>(out.chunks.size());
}
BENCHMARK_CAPTURE(BM_EncodeObjects, GEOM_FOV, "GEOM_FOV")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_EncodeObjects, FOV, "FOV")->Unit(benchmark::kMillisecond)->UseRealTime();

// The embedded synthetic source: ray casting one 640×480 frame (the README demo's log_read),
// and with the structured-light noise model (noise:1, the noisy rows of docs/reconstruction.md).
void BM_SyntheticFrame(benchmark::State& state) {
  auto source = OpenSource(state.range(0) ? "synthetic?noise=kinect" : "synthetic");
  if (!source.ok()) std::abort();
  std::int64_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize((*source)->ReadFrame(i++ % 300));
}
BENCHMARK(BM_SyntheticFrame)
    ->ArgName("noise")
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// The structured-light noise model alone, one thread, on the synthetic room's exact depth.
void BM_StructuredLightNoise(benchmark::State& state) {
  auto source = OpenSource("synthetic");
  if (!source.ok()) std::abort();
  auto frame = (*source)->ReadFrame(40);
  if (!frame.ok()) std::abort();
  std::int64_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(
        ApplyStructuredLightNoise(frame->depth_m, frame->intrinsics, DepthNoiseOptions{}, 1, i++));
  }
}
BENCHMARK(BM_StructuredLightNoise)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace fr

BENCHMARK_MAIN();
