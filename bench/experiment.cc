#include "bench/experiment.h"

#include <chrono>
#include <cstdio>
#include <fstream>
#include <optional>
#include <random>
#include <thread>

#include "codec/region_codec.h"
#include "core/clock.h"
#include "core/progress_line.h"
#include "core/units.h"
#include "net/link_emulator.h"
#include "remote_server/objects/object_scene.h"
#include "remote_server/sources/source_factory.h"
#include "remote_server/streaming/frame_encoder.h"
#include "remote_server/streaming/stream_server.h"
#include "user_client/client_app.h"
#include "user_client/decoder_pool.h"

namespace fr::bench {

std::string MachineDescription() {
  std::ifstream cpu("/proc/cpuinfo");
  std::string line, model = "unknown CPU";
  while (std::getline(cpu, line)) {
    if (line.rfind("model name", 0) == 0) {
      model = line.substr(line.find(':') + 2);
      break;
    }
  }
  return model + ", " + std::to_string(std::thread::hardware_concurrency()) + " cores";
}

namespace {

// fr_bench's progress: a ProgressLine over the runs, or nothing.
class Progress {
 public:
  Progress(int total, bool enabled) {
    if (enabled) line_.emplace("fr_bench", total);
  }
  void Step(const std::string& what) {
    ++done_;
    if (line_) line_->Update(done_, what);
  }

 private:
  std::optional<ProgressLine> line_;
  int done_ = 0;
};

// The quality factor the stream of (condition, position) used for source frame `index` (the
// nearest frame it rendered); 1 when it has none.
double StreamedQuality(const ExperimentResult& result, const std::string& condition, int position,
                       std::int64_t index, std::int64_t source_frames) {
  double best = 1.0;
  std::int64_t best_distance = INT64_MAX;
  for (const auto& run : result.runs) {
    if (run.condition != condition || run.position != position) continue;
    for (const auto& f : run.frames) {
      const auto source =
          static_cast<std::int64_t>(f.frame_id - 1) % std::max<std::int64_t>(1, source_frames);
      const std::int64_t d = std::abs(source - index);
      if (d < best_distance) best_distance = d, best = f.quality_scale;
    }
  }
  return best;
}

}  // namespace

Status ExperimentOptions::Validate() const {
  if (positions < 1 || positions > 100)
    return InvalidArgumentError("--positions must be in 1..100");
  if (frames < 2) return InvalidArgumentError("--frames must be >= 2");
  if (conditions.empty()) return InvalidArgumentError("--conditions is empty");
  for (const auto& c : conditions) FR_RETURN_IF_ERROR(foveation::ParseCondition(c).status());
  if (!link.empty()) FR_RETURN_IF_ERROR(net::LinkSpec::Parse(link).status());
  if (target_latency_ms < 0 || target_latency_ms > 10000) {
    return InvalidArgumentError("--target-latency-ms must be in 0..10000");
  }
  return Status::Ok();
}

bool ExperimentOptions::uses_objects() const {
  for (const auto& c : conditions) {
    auto parsed = foveation::ParseCondition(c);
    if (parsed.ok() && parsed->objects != foveation::ObjectSelection::kNone) return true;
  }
  return false;
}

std::vector<Eigen::Isometry3f> HmdPositions(const Eigen::Isometry3f& first_camera,
                                            const Eigen::Vector3f& centre, int n,
                                            std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> scale(0.6f, 1.4f), yaw(-25.0f, 25.0f), pitch(-10.0f, 10.0f);
  const Eigen::Vector3f down = first_camera.linear().col(1);
  const Eigen::Vector3f to_camera = first_camera.translation() - centre;
  const float distance = std::max(0.5f, to_camera.norm());
  const Eigen::Vector3f back = to_camera.norm() > 1e-3f
                                   ? Eigen::Vector3f(to_camera.normalized())
                                   : Eigen::Vector3f(-first_camera.linear().col(2));
  std::vector<Eigen::Isometry3f> out;
  for (int i = 0; i < n; ++i) {
    const float s = i == 0 ? 1.0f : scale(rng);
    const float a = i == 0 ? 0.0f : yaw(rng), e = i == 0 ? 0.0f : pitch(rng);
    const Eigen::Vector3f right = first_camera.linear().col(0);
    const Eigen::Vector3f dir =
        (Eigen::AngleAxisf(DegToRad(a), down) * Eigen::AngleAxisf(DegToRad(e), right) * back)
            .normalized();
    Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
    T.translation() = centre + dir * distance * s;
    const Eigen::Vector3f z = (centre - T.translation()).normalized();
    const Eigen::Vector3f x = down.cross(z).normalized();
    T.linear().col(0) = x;
    T.linear().col(1) = z.cross(x);
    T.linear().col(2) = z;
    out.push_back(T);
  }
  return out;
}

StatusOr<ExperimentResult> RunExperiment(const ExperimentOptions& o) {
  FR_RETURN_IF_ERROR(o.Validate());
  ExperimentResult result;
  result.options = o;
  result.machine = MachineDescription();
  const codec::CodecId codec_id = o.codec;

  // Scene centre and first pose from frame 0.
  FR_ASSIGN_OR_RETURN(auto probe_source, OpenSource(o.source));
  const std::int64_t source_frames = probe_source->info().frame_count;
  FR_ASSIGN_OR_RETURN(RgbdFrame first, probe_source->ReadFrame(0));
  BackProjector projector(first.intrinsics);
  PointCloud first_cloud;
  projector.Project(first, {}, &first_cloud);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const auto& p : first_cloud.positions) sum += p.cast<double>();
  const Eigen::Vector3f centre = first_cloud.empty()
                                     ? Eigen::Vector3f(0, 0, 2)
                                     : Eigen::Vector3f((sum / first_cloud.size()).cast<float>());
  const Eigen::Isometry3f first_pose = first.T_world_camera
                                           ? Eigen::Isometry3f(first.T_world_camera->cast<float>())
                                           : Eigen::Isometry3f::Identity();
  result.head_poses = HmdPositions(first_pose, centre, o.positions, o.seed);

  // The emulated link: this thread (and every thread the runs create) moves into a network
  // namespace whose loopback is shaped; each run's server port is attached to it.
  std::unique_ptr<net::EmulatedLink> link;
  if (!o.link.empty()) {
    FR_ASSIGN_OR_RETURN(const net::LinkSpec spec, net::LinkSpec::Parse(o.link));
    FR_ASSIGN_OR_RETURN(link, net::EmulatedLink::Create(spec));
    result.link_description = link->Describe();
    for (const auto& step : spec.schedule)
      result.link_schedule.emplace_back(step.at_s, step.rate_bits_per_s);
  }

  Progress progress(o.positions * static_cast<int>(o.conditions.size()) + o.positions, o.progress);
  for (int p = 0; p < o.positions; ++p) {
    const std::string gaze =
        o.gaze_csv.empty() ? "scanpath:" + std::to_string(o.seed + p) : "csv:" + o.gaze_csv;
    for (const std::string& condition : o.conditions) {
      FR_ASSIGN_OR_RETURN(auto source, OpenSource(o.source, ServerSourceOptions()));
      SceneProducerOptions producer_options;
      producer_options.playback.rate_hz = o.rate_hz;
      producer_options.playback.frame_count = o.frames;
      producer_options.playback.loop = true;  // shorter sources repeat until `frames` were played
      // Map mode: the map grows from the first frame for every condition and position (the
      // thesis streamed ElasticFusion's growing map); ground-truth poses where the source has them.
      producer_options.scene = o.mode;
      // The whole-map stream (--map-stream full): its quality samples compare each frame's
      // foveated map with the reference. The delta stream is measured by
      // scripts/delta-map-benchmarks.sh (docs/delta_streaming.md).
      producer_options.map_blocks = false;
      producer_options.fusion.pose =
          first.T_world_camera ? recon::PoseMode::kGroundTruth : recon::PoseMode::kTrack;
      SceneProducer producer(std::move(source), producer_options);
      if (o.uses_objects()) {
        objects::ObjectPipelineOptions object_options;
        object_options.detector.model_path = o.detector_model;
        FR_ASSIGN_OR_RETURN(auto pipeline, objects::ObjectPipeline::Create(object_options));
        producer.SetObjectPipeline(std::move(pipeline));
      }
      StreamServerOptions server_options;
      server_options.encoder.codec = codec_id;
      server_options.tcp_congestion = o.tcp_congestion;
      server_options.notsent_lowat_bytes = o.notsent_lowat_bytes;
      StreamServer server(&producer, server_options);
      producer.Start();
      for (int i = 0; i < 500 && producer.frames_published() == 0 && !producer.finished(); ++i) {
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
      FR_RETURN_IF_ERROR(server.Start());
      std::uint16_t port = server.port();
      if (link) {
        FR_ASSIGN_OR_RETURN(port, link->Attach(server.port()));
        link->StartSchedule();
      }
      ClientAppOptions client;
      client.session.port = port;
      client.session.hello.target_latency_ms = static_cast<std::uint16_t>(o.target_latency_ms);
      client.trust_octree = codec_id == codec::CodecId::kPclOctree;  // our own server
      client.session.hello.client_name = "fr_bench";
      client.session.hello.condition = condition;
      client.session.hello.stream_mode = o.streams;
      client.gaze = gaze;
      client.head_pose = result.head_poses[p];
      client.render = o.render;
      client.width = o.width;
      client.height = o.height;
      client.frames = 0;  // until the server's end of stream
      client.timeout_s = 30.0;
      client.source_label = o.source;
      auto report = RunClient(client);
      const StreamServerStats server_stats = server.stats();
      const std::size_t held = server.max_frames_held();
      server.Stop();
      producer.Stop();
      if (link) link->Detach();
      if (!report.ok())
        return report.status().WithContext(condition + " at position " + std::to_string(p));
      ConditionRun run;
      run.condition = condition;
      run.position = p;
      run.summary = report->summary;
      run.frames = std::move(report->frames);
      run.send_queue_ms_median = server_stats.send_queue_ms.median;
      run.send_queue_ms_p95 = server_stats.send_queue_ms.p95;
      run.max_frames_held = held;
      result.runs.push_back(std::move(run));
      progress.Step(condition + " position " + std::to_string(p + 1));
    }

    // Quality on sampled frames: the server's foveation + codec, the client's decoder.
    auto scanpath = MakeGazeSource(gaze, result.head_poses[p]);
    FR_RETURN_IF_ERROR(scanpath.status());
    FR_ASSIGN_OR_RETURN(auto source, OpenSource(o.source));
    const std::int64_t usable =
        source_frames > 0 ? std::min<std::int64_t>(source_frames, o.frames) : o.frames;
    const int samples = std::max(1, o.quality_samples);
    ParallelExecutor pool(2);
    DecoderPool decoder(2);
    // The object layer of the sampled frames: the same pipeline, detecting on each sampled frame.
    std::unique_ptr<objects::ObjectPipeline> sample_objects;
    if (o.uses_objects()) {
      objects::ObjectPipelineOptions object_options;
      object_options.detector.model_path = o.detector_model;
      object_options.synchronous_detection = true;
      FR_ASSIGN_OR_RETURN(sample_objects, objects::ObjectPipeline::Create(object_options));
    }
    std::vector<std::uint32_t> pixels;
    for (int k = 0; k < samples; ++k) {
      const std::int64_t index = usable * (2 * k + 1) / (2 * samples);
      auto rgbd = source->ReadFrame(index);
      if (!rgbd.ok()) continue;  // a bad frame is reported by the stream runs already
      SceneFrame scene;
      scene.frame_id = static_cast<std::uint64_t>(index + 1);
      projector.Project(*rgbd, {}, &scene.cloud, &pixels);
      if (sample_objects != nullptr) {
        FR_ASSIGN_OR_RETURN(const objects::FrameObjects fo, sample_objects->Process(*rgbd));
        scene.objects =
            std::make_shared<objects::SceneObjects>(objects::MakeSceneObjects(fo, pixels));
      }
      const GazeSample g = (*scanpath)->Sample(index / 30.0);
      foveation::Gaze gaze_f;
      gaze_f.origin_m = g.origin_m;
      gaze_f.direction = g.direction;
      for (const std::string& condition : o.conditions) {
        FrameEncoderOptions encoder_options;
        encoder_options.codec = codec_id;
        FrameEncoder encoder(encoder_options, &pool);
        EncodedFrame encoded;
        EncodeRequest request;
        request.gaze = gaze_f;
        request.condition = *foveation::ParseCondition(condition);
        // An adaptive condition is sampled at the quality its stream had at that frame.
        foveation::FixedQualityPlanner streamed(
            StreamedQuality(result, condition, p, index, usable));
        if (request.condition.adaptive) request.planner = &streamed;
        FR_RETURN_IF_ERROR(encoder.Encode(scene, request, &encoded));
        AssembledFrame assembled;
        assembled.frame_id = encoded.frame_id;
        assembled.region_count = static_cast<std::uint16_t>(encoded.chunks.size());
        assembled.chunks = encoded.chunks;
        assembled.complete = true;
        DecodedFrame decoded;
        decoder.Decode(assembled, &decoded);
        PointCloud test;
        double voxel_sum = 0;
        int voxel_regions = 0;
        for (const auto& r : decoded.regions) {
          test.positions.insert(test.positions.end(), r.cloud.positions.begin(),
                                r.cloud.positions.end());
          test.colours_rgb.insert(test.colours_rgb.end(), r.cloud.colours_rgb.begin(),
                                  r.cloud.colours_rgb.end());
          if (r.voxel_size_m > 0) voxel_sum += r.voxel_size_m, ++voxel_regions;
        }
        QualitySample q;
        q.condition = condition;
        q.position = p;
        q.source_frame = index;
        q.points = test.size();
        q.reference_points = scene.cloud.size();
        // R: the mean voxel size across the condition's regions (thesis §3.5.3); FREF has none,
        // so it uses 1 cm.
        q.voxel_mean_m = voxel_regions > 0 ? voxel_sum / voxel_regions : 0.01;
        foveation::QualityOptions qo;
        qo.density_radius_m = q.voxel_mean_m;
        q.quality = foveation::CompareClouds(scene.cloud, test, gaze_f, qo);
        result.quality.push_back(q);
      }
    }
    progress.Step("quality position " + std::to_string(p + 1));
  }
  return result;
}

}  // namespace fr::bench
