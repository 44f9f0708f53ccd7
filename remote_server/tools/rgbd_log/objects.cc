// rgbd_log objects <uri> [--detector-model M] [--every N] [--json F] [--save-dir D]: what the
// object layer detects and segments, and how fast.
#include <algorithm>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/files.h"
#include "core/statistics.h"
#include "remote_server/objects/object_pipeline.h"
#include "remote_server/sources/source_factory.h"
#include "remote_server/tools/rgbd_log/commands.h"

namespace fr::rgbd_log {
namespace {

// A false-colour PNG of the instance map with each object's id (and class) at its box.
void SaveObjectsPng(const fr::objects::FrameObjects& o, const cv::Mat& rgb,
                    const std::string& path) {
  cv::Mat vis;
  cv::cvtColor(rgb, vis, cv::COLOR_RGB2BGR);
  for (std::size_t k = 1; k < o.instances.size(); ++k) {
    const auto& inst = o.instances[k];
    const cv::Scalar colour((37 * inst.id) % 255, (91 * inst.id) % 255, (173 * inst.id) % 255);
    cv::Mat overlay(vis.size(), vis.type(), colour);
    overlay.copyTo(vis, o.instance_map == static_cast<int>(k));
    std::string label = std::to_string(inst.id);
    if (inst.kind == fr::objects::ObjectKind::kSemantic) label += " " + inst.class_name;
    cv::rectangle(vis, inst.box, colour, 1);
    cv::putText(vis, label, inst.box.tl() + cv::Point(2, 12), cv::FONT_HERSHEY_SIMPLEX, 0.4,
                cv::Scalar(255, 255, 255), 1);
  }
  cv::imwrite(path, vis);
}

int RunObjects(const std::string& uri, const SourceCli& cli, const std::string& model, int every,
               const std::string& json_out, const std::string& save_dir) {
  auto source = OpenSource(uri, cli.source);
  if (!source.ok()) return Fail(source.status());
  fr::objects::ObjectPipelineOptions o;
  o.detector.model_path = model;
  o.synchronous_detection = true;  // every sampled frame is detected (a survey, not a stream)
  auto pipeline = fr::objects::ObjectPipeline::Create(o);
  if (!pipeline.ok()) return Fail(pipeline.status().WithContext("--detector-model"));
  if (const Status s = MakeDirectories(save_dir, "--save-dir"); !s.ok()) return Fail(s);
  struct ClassStats {
    int detections = 0, frames = 0;
    double confidence = 0;
  };
  std::map<std::string, ClassStats> classes;
  std::vector<double> seg_ms, merge_ms, detect_ms, instances, semantic, structure;
  std::int64_t frames = 0, bad = 0;
  const std::int64_t total = (*source)->info().frame_count;
  const std::int64_t first = cli.playback.first_frame;
  const std::int64_t end = cli.playback.frame_count > 0 ? first + cli.playback.frame_count : total;
  for (std::int64_t i = first; end < 0 || i < end; i += std::max(1, every)) {
    auto frame = (*source)->ReadFrame(i);
    if (!frame.ok()) {
      if (frame.status().code() == StatusCode::kOutOfRange) break;
      LogSkip(frame.status());
      ++bad;
      continue;
    }
    auto objects = (*pipeline)->Process(*frame);
    if (!objects.ok()) return Fail(objects.status());
    ++frames;
    seg_ms.push_back(objects->segmentation_ms);
    merge_ms.push_back(objects->merge_ms);
    detect_ms.push_back((*pipeline)->last_detect_ms());
    instances.push_back(static_cast<double>(objects->instances.size() - 1));
    int sem = 0, str = 0;
    std::map<std::string, int> seen;
    for (const auto& inst : objects->instances) {
      sem += inst.kind == fr::objects::ObjectKind::kSemantic;
      str += inst.kind == fr::objects::ObjectKind::kStructure;
      if (inst.kind != fr::objects::ObjectKind::kSemantic) continue;
      auto& c = classes[inst.class_name];
      ++c.detections;
      c.confidence += inst.confidence;
      ++seen[inst.class_name];
    }
    for (const auto& [name, n] : seen) ++classes[name].frames;
    semantic.push_back(sem);
    structure.push_back(str);
    if (!save_dir.empty()) {
      SaveObjectsPng(*objects, frame->rgb,
                     save_dir + "/objects_" + std::to_string(frame->index) + ".png");
    }
  }
  std::printf("%s: %lld frames sampled (every %d), %lld unreadable; detector %s\n", uri.c_str(),
              static_cast<long long>(frames), every, static_cast<long long>(bad),
              model.empty() ? "none (geometric only)" : model.c_str());
  std::printf("median ms: geometric segmentation %.1f, detection %.1f, merge + ids %.1f\n",
              Median(seg_ms), Median(detect_ms), Median(merge_ms));
  std::printf("objects / frame (median): %.0f, of which semantic %.0f, structure %.0f\n",
              Median(instances), Median(semantic), Median(structure));
  std::printf("| class | frames with it | instances | mean confidence |\n|---|---|---|---|\n");
  nlohmann::json jc = nlohmann::json::object();
  for (const auto& [name, c] : classes) {
    std::printf("| %s | %d | %d | %.2f |\n", name.c_str(), c.frames, c.detections,
                c.confidence / std::max(1, c.detections));
    jc[name] = {{"frames", c.frames},
                {"instances", c.detections},
                {"mean_confidence", c.confidence / std::max(1, c.detections)}};
  }
  if (!json_out.empty()) {
    nlohmann::json j = {{"uri", uri},
                        {"frames", frames},
                        {"every", every},
                        {"detector", model},
                        {"median_segmentation_ms", Median(seg_ms)},
                        {"median_detection_ms", Median(detect_ms)},
                        {"median_merge_ms", Median(merge_ms)},
                        {"median_objects_per_frame", Median(instances)},
                        {"classes", jc}};
    std::ofstream(json_out) << j.dump(2) << "\n";
  }
  return 0;
}

}  // namespace

Subcommand AddObjectsCommand(CLI::App* app, SourceCli* cli) {
  struct Args {
    std::string uri, model, json_out, save_dir;
    int every = 10;
  };
  auto args = std::make_shared<Args>();
  auto* sub = app->add_subcommand("objects", "segment and detect objects; print what is found");
  sub->add_option("uri", args->uri, "source URI")->required();
  sub->add_option("--detector-model", args->model,
                  "Darknet model directory or .onnx (none = geometric segments only)");
  sub->add_option("--every", args->every, "sample every n-th frame (default 10)");
  sub->add_option("--json", args->json_out, "write the figures as JSON");
  sub->add_option("--save-dir", args->save_dir, "write a labelled PNG per sampled frame");
  cli->AddTo(sub);
  return {sub, [args, cli] {
            return RunObjects(args->uri, *cli, args->model, args->every, args->json_out,
                              args->save_dir);
          }};
}

}  // namespace fr::rgbd_log
