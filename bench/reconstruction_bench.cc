// Google Benchmark: the stages of frame-to-model tracking on a real 640x480 frame pair —
// prediction of the stable map, the tracker's Gauss-Newton, fusion and the pyramid — so that a
// change to one kernel is measured on its own (rgbd_log fuse reports the same stages over a whole
// sequence).
//
//   build/bench/reconstruction_bench [--benchmark_repetitions=5 --benchmark_report_aggregates_only]
//
// Data: frames 0..20 of ../shared/datasets/7scenes_redkitchen (FR_DATASETS_DIR) fused at their
// ground-truth poses, frame 21 tracked; the synthetic room when the dataset is absent.
#include <cstdio>
#include <filesystem>

#include <benchmark/benchmark.h>

#include "core/parallel_executor.h"
#include "remote_server/reconstruction/feature_odometry.h"
#include "remote_server/reconstruction/fern_keyframes.h"
#include "remote_server/reconstruction/frame_pyramid.h"
#include "remote_server/reconstruction/frame_to_model_tracker.h"
#include "remote_server/reconstruction/surfel_map.h"
#include "remote_server/sources/colour_registration.h"
#include "remote_server/sources/source_factory.h"

namespace fr::recon {
namespace {

constexpr int kMapFrames = 20;

struct Scene {
  ParallelExecutor pool;
  SurfelMap map{SurfelMapOptions{}, &pool};
  FramePyramid last, next;  // the last frame fused and the one tracked
  RgbdFrame next_frame;
  Eigen::Isometry3f T_last = Eigen::Isometry3f::Identity();
  CameraIntrinsics k;
};

Scene& TheScene() {
  static Scene* scene = [] {
    auto* s = new Scene;
    const std::string dir = std::string(FR_DATASETS_DIR) + "/7scenes_redkitchen";
    const std::string uri = std::filesystem::is_directory(dir) ? "7scenes:" + dir : "synthetic";
    auto source = OpenSource(uri);
    if (!source.ok()) std::abort();
    for (int i = 0; i <= kMapFrames; ++i) {
      auto frame = (*source)->ReadFrame(i);
      if (!frame.ok() || !frame->T_world_camera) std::abort();
      s->k = frame->intrinsics;
      s->k.width = frame->width();
      s->k.height = frame->height();
      const FramePyramid p = BuildFramePyramid(frame->depth_m, frame->rgb, s->k);
      if (i < kMapFrames) {
        s->T_last = frame->T_world_camera->cast<float>();
        s->map.Fuse(p.levels[0], frame->rgb, s->T_last, i);
        s->last = p;
      } else {
        s->next = p;
        s->next_frame = std::move(*frame);
      }
    }
    std::fprintf(stderr, "reconstruction_bench: %zu surfels (%zu stable) from %s\n", s->map.size(),
                 s->map.stable_count(), uri.c_str());
    return s;
  }();
  return *scene;
}

void BM_PredictStable(benchmark::State& state) {
  Scene& s = TheScene();
  ModelPrediction prediction;
  for (auto _ : state) {
    s.map.Predict(s.T_last, s.k, state.range(0) == 1, 2, &prediction);
    benchmark::DoNotOptimize(prediction.index.data);
  }
}
BENCHMARK(BM_PredictStable)
    ->ArgName("stable_only")
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_Track(benchmark::State& state) {
  Scene& s = TheScene();
  ModelPrediction prediction;
  s.map.Predict(s.T_last, s.k, false, 2, &prediction);
  FrameToModelTracker tracker({}, &s.pool);
  int iterations = 0;
  for (auto _ : state) {
    const TrackResult r = tracker.Track(s.next, prediction, s.T_last, s.T_last);
    benchmark::DoNotOptimize(r.T_world_camera);
    if (!r.ok) state.SkipWithError(r.reason.c_str());
    iterations = r.iterations;
    state.counters["inliers"] = r.inlier_fraction;
    state.counters["rmse_mm"] = r.icp_rmse_m * 1e3;
  }
  // Gauss-Newton iterations the tracker ran (the convergence step can end a level early).
  state.counters["iterations"] = iterations;
}
BENCHMARK(BM_Track)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Fuse(benchmark::State& state) {
  Scene& s = TheScene();
  const Eigen::Isometry3f T = s.next_frame.T_world_camera->cast<float>();
  for (auto _ : state) {
    state.PauseTiming();
    SurfelMap map = s.map;  // fusing changes the map: each iteration fuses into the same one
    state.ResumeTiming();
    const FuseStats stats = map.Fuse(s.next.levels[0], s.next_frame.rgb, T, kMapFrames);
    benchmark::DoNotOptimize(stats.fused);
    state.counters["fused"] = static_cast<double>(stats.fused);
    state.counters["added"] = static_cast<double>(stats.added);
  }
}
BENCHMARK(BM_Fuse)->Unit(benchmark::kMillisecond)->UseRealTime();

// Arg: the bilateral pre-filter's range in disparity (1, the default) or a fixed depth σ (0).
void BM_Pyramid(benchmark::State& state) {
  Scene& s = TheScene();
  FramePyramidOptions o;
  o.bilateral_range_follows_disparity = state.range(0) != 0;
  for (auto _ : state) {
    const FramePyramid p = BuildFramePyramid(s.next_frame.depth_m, s.next_frame.rgb, s.k, o);
    benchmark::DoNotOptimize(p.levels.data());
  }
}
BENCHMARK(BM_Pyramid)
    ->ArgName("disparity")
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// The 7-Scenes reader's colour-to-depth registration of one 640x480 frame (the frame's colour
// is already registered here; the cost does not depend on what the pixels hold).
void BM_ColourRegistration(benchmark::State& state) {
  Scene& s = TheScene();
  const ColourRegistration registration(
      s.k, SevenScenesKinectColourCamera(s.next_frame.width(), s.next_frame.height()));
  for (auto _ : state) {
    auto rgb = registration.Apply(s.next_frame.rgb, s.next_frame.depth_m, "frame");
    if (!rgb.ok()) std::abort();
    benchmark::DoNotOptimize(rgb->data);
  }
}
BENCHMARK(BM_ColourRegistration)->Unit(benchmark::kMillisecond)->UseRealTime();

// What relocalisation costs a tracked frame: its fern code, and the search of a database of
// `range(0)` keyframes for the nearest (AddIfNovel does that search once per frame).
void BM_FernKeyframes(benchmark::State& state) {
  Scene& s = TheScene();
  FernOptions o;
  o.new_keyframe_dissimilarity = 0.0f;  // keep every distinct code
  FernKeyframes db(o);
  const FernCode code = db.Encode(s.next_frame.rgb, s.next_frame.depth_m);
  FernCode other = code;
  for (std::int64_t i = 0; i < state.range(0); ++i) {
    other[static_cast<std::size_t>(i) % other.size()] ^= 1;  // each a different code
    db.AddIfNovel(other, Eigen::Isometry3f::Identity());
  }
  for (auto _ : state) {
    const FernCode c = db.Encode(s.next_frame.rgb, s.next_frame.depth_m);
    benchmark::DoNotOptimize(db.Nearest(c));
  }
  state.counters["keyframes"] = static_cast<double>(db.size());
}
BENCHMARK(BM_FernKeyframes)->Arg(1)->Arg(300)->Unit(benchmark::kMillisecond)->UseRealTime();

// What a rejected or suspicious frame's check by features costs before its second tracking: the
// ORB keypoints of the last fused frame and of the frame, their matching and PnP RANSAC.
void BM_FeatureOdometry(benchmark::State& state) {
  Scene& s = TheScene();
  const FeatureOdometry odometry;
  int inliers = 0;
  for (auto _ : state) {
    const FeatureView reference = odometry.Describe(s.last.levels[0]);
    const FeatureView frame = odometry.Describe(s.next.levels[0]);
    const auto motion = odometry.Estimate(reference, frame);
    inliers = motion ? motion->inliers : 0;
    benchmark::DoNotOptimize(motion);
  }
  state.counters["inliers"] = inliers;
}
BENCHMARK(BM_FeatureOdometry)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace fr::recon

BENCHMARK_MAIN();
