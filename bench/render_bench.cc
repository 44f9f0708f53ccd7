// Google Benchmark: the client's CPU rasteriser (CpuSplatter: discs, the blend, the gap fill) on
// a real frame at headset resolution, per condition — the cost docs/rendering.md reports.
//
//   build/bench/render_bench [--benchmark_repetitions=5 --benchmark_report_aggregates_only]
//
// Data: frame 100 of ../shared/datasets/icl_nuim_livingroom1 (FR_DATASETS_DIR), or the synthetic
// room's frame 30 when it is absent; the points are the server's (FrameEncoder, raw codec)
// decoded by the client's DecoderPool, seen from the capture pose with the gaze on its axis.
#include <cstdio>
#include <filesystem>
#include <map>

#include <benchmark/benchmark.h>

#include "foveation/condition.h"
#include "remote_server/sources/back_projection.h"
#include "remote_server/sources/source_factory.h"
#include "remote_server/streaming/frame_encoder.h"
#include "user_client/decoder_pool.h"
#include "user_client/render/cpu_splatter.h"
#include "user_client/render/point_renderer.h"
#include "user_client/render/view_culler.h"

namespace fr {
namespace {

constexpr int kWidth = 1440, kHeight = 1600;

struct Scene {
  Eigen::Isometry3f head = Eigen::Isometry3f::Identity();
  std::map<std::string, std::vector<gl::SplatVertex>> points;  // per condition
};

const std::vector<gl::SplatVertex>& PointsOf(const std::string& condition_name,
                                             Eigen::Isometry3f* head) {
  static Scene scene;
  static const std::string source_uri = [] {
    const std::string dir = std::string(FR_DATASETS_DIR) + "/icl_nuim_livingroom1";
    return std::filesystem::is_directory(dir) ? "icl:" + dir : std::string("synthetic");
  }();
  auto found = scene.points.find(condition_name);
  if (found == scene.points.end()) {
    auto source = OpenSource(source_uri);
    if (!source.ok()) std::abort();
    auto rgbd = (*source)->ReadFrame(source_uri == "synthetic" ? 30 : 100);
    if (!rgbd.ok()) std::abort();
    SceneFrame frame;
    frame.frame_id = 1;
    const BackProjector projector(rgbd->intrinsics);
    projector.Project(*rgbd, {}, &frame.cloud);
    frame.capture_spacing = projector.Spacing(*rgbd, {});
    scene.head = rgbd->T_world_camera->cast<float>();
    foveation::Gaze gaze;
    gaze.origin_m = scene.head.translation();
    gaze.direction = scene.head.linear().col(2);
    auto condition = foveation::ParseCondition(condition_name);
    if (!condition.ok()) std::abort();
    FrameEncoderOptions options;
    options.codec = codec::CodecId::kRaw;
    ParallelExecutor pool(2);
    FrameEncoder encoder(options, &pool);
    EncodedFrame encoded;
    if (!encoder.Encode(frame, gaze, *condition, &encoded).ok()) std::abort();
    AssembledFrame assembled;
    assembled.frame_id = encoded.frame_id;
    assembled.region_count = static_cast<std::uint16_t>(encoded.chunks.size());
    assembled.chunks = std::move(encoded.chunks);
    assembled.complete = true;
    DecodedFrame decoded;
    DecoderPool(2).Decode(assembled, &decoded);
    gl::RenderViewOptions view;
    const gl::ViewCuller culler(scene.head, view, kWidth, kHeight);
    std::vector<gl::SplatVertex> points;
    for (const auto& r : decoded.regions) {
      const gl::RenderRegion region{&r.cloud, r.voxel_size_m, r.capture_spacing};
      for (std::size_t i = 0; i < r.cloud.size(); ++i) {
        const Eigen::Vector3f& p = r.cloud.positions[i];
        if (!culler.MayBeSeen(p)) continue;
        const Rgb8& c = r.cloud.colours_rgb[i];
        points.push_back(
            {p.x(), p.y(), p.z(), c[0], c[1], c[2], 255, gl::SplatRadiusM(region, i, view)});
      }
    }
    std::fprintf(stderr, "render_bench: %s of %s: %zu points\n", condition_name.c_str(),
                 source_uri.c_str(), points.size());
    found = scene.points.emplace(condition_name, std::move(points)).first;
  }
  *head = scene.head;
  return found->second;
}

// Args: blend (0/1), gap fill in pixels.
void BM_CpuSplatter(benchmark::State& state, const char* condition) {
  Eigen::Isometry3f head;
  const std::vector<gl::SplatVertex>& points = PointsOf(condition, &head);
  gl::RenderViewOptions view;
  gl::SplatStyle style;
  style.blend = state.range(0) != 0;
  style.fill.max_gap_px = static_cast<int>(state.range(1));
  gl::CpuSplatter splatter;
  const auto eyes = gl::EyeViews(head, view, kWidth, kHeight);
  const float ppu = gl::PxPerUnit(kHeight, view);
  for (auto _ : state) {
    splatter.Draw(points, points.size(), eyes, kWidth, kHeight, ppu, style, view.background);
    benchmark::DoNotOptimize(splatter.rgba().data());
  }
  state.counters["points"] = static_cast<double>(points.size());
  state.counters["filled_px"] = static_cast<double>(splatter.filled_px());
}
BENCHMARK_CAPTURE(BM_CpuSplatter, F2, "F2")
    ->ArgsProduct({{0, 1}, {0, 3}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_CpuSplatter, FREF, "FREF")
    ->ArgsProduct({{0, 1}, {0, 3}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
}  // namespace fr

BENCHMARK_MAIN();
