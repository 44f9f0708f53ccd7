#include "remote_server/streaming/frame_encoder.h"

#include <algorithm>
#include <atomic>
#include <numeric>

#include "core/clock.h"

namespace fr {

FrameEncoder::ChunkJob FrameEncoder::ChunkJob::ForRegion(const foveation::RegionCloud& region,
                                                         double v0_m,
                                                         const proto::ObjectLabel& label) {
  ChunkJob j;
  j.cloud = &region.cloud;
  j.voxel_m = region.voxel_size_m > 0.0 ? region.voxel_size_m : v0_m;
  j.voxel_size_m = static_cast<float>(region.voxel_size_m);
  j.ecc_lo = static_cast<float>(region.eccentricity_lo_deg);
  j.ecc_hi = static_cast<float>(region.eccentricity_hi_deg);
  j.object = label;
  return j;
}

FrameEncoder::ChunkJob FrameEncoder::ChunkJob::Whole(const PointCloud* cloud, double voxel_m,
                                                     const proto::ObjectLabel& label) {
  ChunkJob j;
  j.cloud = cloud;
  j.voxel_m = voxel_m;
  j.ecc_hi = 180.0f;
  j.object = label;
  return j;
}

Status FrameEncoderOptions::Validate() const {
  FR_RETURN_IF_ERROR(foveation.Validate());
  return codec_options.Validate();
}

FrameEncoder::FrameEncoder(const FrameEncoderOptions& options, ParallelExecutor* executor)
    : options_(options), executor_(executor), sampler_(options.foveation, executor) {
  const std::size_t workers = executor != nullptr ? executor->workers() : 1;
  for (std::size_t w = 0; w < workers; ++w) {
    auto c = codec::MakeCodec(options.codec, options.codec_options);
    if (!c.ok()) {
      init_status_ = c.status();
      return;
    }
    codecs_.push_back(std::move(c).value());
  }
}

namespace {

void AppendPoint(const PointCloud& from, std::size_t i, PointCloud* to) {
  to->positions.push_back(from.positions[i]);
  to->colours_rgb.push_back(from.colours_rgb[i]);
  if (from.has_normals()) to->normals.push_back(from.normals[i]);
  if (from.has_radii()) to->radii_m.push_back(from.radii_m[i]);
}

bool Matches(const proto::ObjectFilter& f, const objects::ObjectInstance& o) {
  if (std::find(f.ids.begin(), f.ids.end(), o.id) != f.ids.end()) return true;
  for (const auto& c : f.classes) {
    if (o.kind == objects::ObjectKind::kSemantic && c == o.class_name) return true;
    if (c == objects::ObjectKindToString(o.kind)) return true;
  }
  return false;
}

proto::ObjectLabel Label(const objects::ObjectInstance& o) {
  proto::ObjectLabel l;
  l.id = o.id;
  l.kind = static_cast<std::uint8_t>(o.kind);
  l.class_id = static_cast<std::int16_t>(o.class_id);
  l.confidence = o.confidence;
  const auto u16 = [](int v) { return static_cast<std::uint16_t>(std::clamp(v, 0, 65535)); };
  l.box = {u16(o.box.x), u16(o.box.y), u16(o.box.width), u16(o.box.height)};
  l.class_name = o.class_name;
  return l;
}

}  // namespace

Status FrameEncoder::EncodeObjects(const SceneFrame& scene, const EncodeRequest& request,
                                   float* partition_ms_out, float* sampling_ms_out) {
  using foveation::ObjectSelection;
  const foveation::Gaze& gaze = request.gaze;
  const foveation::Condition& condition = request.condition;
  const proto::ObjectFilter& filter = request.filter;
  using objects::ObjectKind;
  if (scene.objects == nullptr) {
    return InvalidArgumentError("condition " + condition.name +
                                " needs the server's object layer (remote_server --objects)");
  }
  const objects::SceneObjects& layer = *scene.objects;
  if (layer.point_instance.size() != scene.cloud.size()) {
    return InternalError("object layer has " + std::to_string(layer.point_instance.size()) +
                         " labels for " + std::to_string(scene.cloud.size()) + " points");
  }
  const std::size_t n_objects = layer.instances.size();
  // Which objects the condition and the user's filter keep.
  std::vector<char> keep(n_objects, 0), priority(n_objects, 0);
  for (std::size_t k = 0; k < n_objects; ++k) {
    const auto& o = layer.instances[k];
    bool c =
        condition.objects == ObjectSelection::kAll ||
        (condition.objects == ObjectSelection::kSemantic && o.kind == ObjectKind::kSemantic) ||
        (condition.objects == ObjectSelection::kGeometric && o.kind != ObjectKind::kBackground) ||
        (condition.objects == ObjectSelection::kMerged && o.kind != ObjectKind::kBackground);
    switch (filter.mode) {
      case proto::ObjectFilterMode::kAll:
        break;
      case proto::ObjectFilterMode::kPriority:
        priority[k] = Matches(filter, o);
        break;
      case proto::ObjectFilterMode::kDrop:
        c = c && !Matches(filter, o);
        break;
      case proto::ObjectFilterMode::kOnly:
        c = c && Matches(filter, o);
        break;
      case proto::ObjectFilterMode::kBackgroundOnly:
        c = c && (o.kind == ObjectKind::kBackground || o.kind == ObjectKind::kStructure);
        break;
    }
    keep[k] = c ? 1 : 0;
  }
  object_clouds_.resize(n_objects);
  for (auto& c : object_clouds_) c.clear();
  const bool geometric_only = condition.objects == ObjectSelection::kGeometric;
  for (std::size_t i = 0; i < scene.cloud.size(); ++i) {
    const std::size_t k = layer.point_instance[i];
    if (k >= n_objects || !keep[k]) continue;
    if (geometric_only && !layer.point_in_segment[i]) continue;
    AppendPoint(scene.cloud, i, &object_clouds_[k]);
  }
  double partition_ms = 0.0, sampling_ms = 0.0;
  jobs_.clear();
  const bool foveate = condition.kind != foveation::ConditionKind::kReference;
  double d0 = 0.0;
  if (foveate) {
    // One fovea distance for every object: the selected scene's (foreground first, Algorithm 2),
    // taken over the object clouds in place (copying them into one cloud for it cost more than
    // the partition: foveation_bench BM_EncodeObjects, docs/objects.md).
    const StageTimer t;
    std::vector<const PointCloud*> scene_part;
    for (std::size_t k = 0; k < n_objects; ++k) {
      if (objects::IsForeground(layer.instances[k].kind) && !object_clouds_[k].empty())
        scene_part.push_back(&object_clouds_[k]);
    }
    if (scene_part.empty()) {
      for (const auto& c : object_clouds_) scene_part.push_back(&c);
    }
    d0 = sampler_.FoveaDistanceM(scene_part, gaze);
    partition_ms += t.ElapsedMs();
  }
  object_foveated_.resize(n_objects);
  const double v0 = foveation::BaseVoxelSizeM(options_.foveation.acuity,
                                              d0 > 0 ? d0 : options_.foveation.fallback_distance_m);
  std::vector<ChunkJob> normal, first;
  for (std::size_t k = 0; k < n_objects; ++k) {
    if (object_clouds_[k].empty()) continue;
    const proto::ObjectLabel label = Label(layer.instances[k]);
    if (!foveate || priority[k]) {
      // Untouched: quantised like FREF without foveation (codec default), like the fovea with it.
      (priority[k] ? first : normal)
          .push_back(ChunkJob::Whole(&object_clouds_[k], foveate ? v0 : 0.0, label));
      continue;
    }
    foveation::FoveatedSampler::ObjectOverrides ov;
    ov.d0_m = d0;
    ov.allow_fovea = objects::IsForeground(layer.instances[k].kind);
    foveation::FoveatedFrame& f = object_foveated_[k];
    sampler_.RunObject(object_clouds_[k], gaze, condition, ov, &f);
    partition_ms += f.partition_ms;
    sampling_ms += f.sampling_ms;
    for (const auto& r : f.regions) {
      if (r.cloud.empty()) continue;
      normal.push_back(ChunkJob::ForRegion(r, f.v0_m, label));
    }
  }
  // Send order: priority objects, then inner regions first (the fovea arrives first).
  std::stable_sort(normal.begin(), normal.end(),
                   [](const ChunkJob& a, const ChunkJob& b) { return a.ecc_lo < b.ecc_lo; });
  jobs_ = std::move(first);
  jobs_.insert(jobs_.end(), normal.begin(), normal.end());
  if (jobs_.empty()) {  // nothing selected: one empty chunk still marks the frame
    object_clouds_.emplace_back();
    jobs_.push_back(ChunkJob::Whole(&object_clouds_.back(), 0.0));
  }
  *partition_ms_out = static_cast<float>(partition_ms);
  *sampling_ms_out = static_cast<float>(sampling_ms);
  return Status::Ok();
}

void FrameEncoder::SplitLargeJobs(std::uint32_t max_message_bytes) {
  // Room for the chunk's fields (a class name of at most 64 bytes) below the client's limit.
  const std::size_t room = max_message_bytes > 1024 ? max_message_bytes - 1024 : 0;
  const std::size_t max_points = std::max<std::size_t>(1, room / kMaxPayloadBytesPerPoint);
  slices_.clear();
  std::vector<ChunkJob> split;
  for (const ChunkJob& j : jobs_) {
    const std::size_t n = j.cloud->size();
    if (n <= max_points) {
      split.push_back(j);
      continue;
    }
    for (std::size_t begin = 0; begin < n; begin += max_points) {
      const std::size_t end = std::min(n, begin + max_points);
      PointCloud& slice = slices_.emplace_back();
      const PointCloud& c = *j.cloud;
      slice.positions.assign(c.positions.begin() + begin, c.positions.begin() + end);
      slice.colours_rgb.assign(c.colours_rgb.begin() + begin, c.colours_rgb.begin() + end);
      if (c.has_normals()) slice.normals.assign(c.normals.begin() + begin, c.normals.begin() + end);
      if (c.has_radii()) slice.radii_m.assign(c.radii_m.begin() + begin, c.radii_m.begin() + end);
      ChunkJob part = j;
      part.cloud = &slice;
      split.push_back(part);
    }
  }
  jobs_ = std::move(split);
}

Status FrameEncoder::EncodeJobs(const SceneFrame& scene, const EncodeRequest& request,
                                float partition_ms, float sampling_ms, EncodedFrame* out) {
  SplitLargeJobs(request.max_message_bytes);
  const std::size_t count = jobs_.size();
  if (count > proto::kMaxRegions) {
    return ResourceExhaustedError("frame has " + std::to_string(count) + " chunks, more than " +
                                  std::to_string(proto::kMaxRegions));
  }
  const StageTimer encode_timer;
  out->frame_id = scene.frame_id;
  out->capture_time_us = scene.capture_time_us;
  out->chunks.resize(count);
  std::vector<Status> status(count);
  // Largest clouds first, pulled by whichever worker is free: regions differ by 10x in size.
  std::vector<std::size_t> sizes(count);
  for (std::size_t r = 0; r < count; ++r) sizes[r] = jobs_[r].cloud->size();
  const std::size_t workers = executor_ != nullptr && count > 1 ? executor_->workers() : 1;
  auto encode = [&](std::size_t worker, std::size_t r) {
    status[r] = codecs_[worker]->Encode(*jobs_[r].cloud, jobs_[r].voxel_m, &out->chunks[r].payload);
  };
  if (workers > 1) {
    executor_->ForEachLargestFirst(sizes, encode);
  } else {
    for (std::size_t r = 0; r < count; ++r) encode(0, r);
  }
  const float encoding_ms = static_cast<float>(encode_timer.ElapsedMs());
  out->points = out->payload_bytes = 0;
  for (std::size_t r = 0; r < count; ++r) {
    FR_RETURN_IF_ERROR(status[r]);
    const ChunkJob& j = jobs_[r];
    proto::RegionChunk& c = out->chunks[r];
    c.frame_id = scene.frame_id;
    c.region_index = static_cast<std::uint16_t>(r);
    c.region_count = static_cast<std::uint16_t>(count);
    c.capture_time_us = scene.capture_time_us;
    c.timings.log_read_ms = scene.log_read_ms;
    c.timings.conversion_ms = scene.conversion_ms;
    c.timings.partition_ms = partition_ms;
    c.timings.sampling_ms = sampling_ms;
    c.timings.encoding_ms = encoding_ms;
    c.voxel_size_m = j.voxel_size_m;
    c.eccentricity_lo_deg = j.ecc_lo;
    c.eccentricity_hi_deg = j.ecc_hi;
    c.codec = static_cast<std::uint8_t>(options_.codec);
    c.point_count = static_cast<std::uint32_t>(j.cloud->size());
    SetCaptureSpacing(scene.capture_spacing, &c);
    c.object = j.object;
    c.gaze_sequence = request.gaze_sequence;
    c.gaze_client_time_us = request.gaze_client_time_us;
    c.quality_scale = static_cast<float>(out->quality);
    c.quality_stage = static_cast<std::uint8_t>(out->stage);
    c.rate_estimate_bytes_per_s = request.rate_estimate_bytes_per_s;
    const std::size_t message = proto::RegionChunkFieldBytes(c) + c.payload.size();
    if (message > request.max_message_bytes) {
      return ResourceExhaustedError("chunk " + std::to_string(r) + " of frame " +
                                    std::to_string(scene.frame_id) + " is " +
                                    std::to_string(message) + " bytes, over the client's " +
                                    std::to_string(request.max_message_bytes) + "-byte limit");
    }
    out->points += j.cloud->size();
    out->payload_bytes += c.payload.size();
  }
  out->ready_us = SteadyNowMicros();
  return Status::Ok();
}

Status FrameEncoder::Encode(const SceneFrame& scene, const foveation::Gaze& gaze,
                            const foveation::Condition& condition, EncodedFrame* out,
                            const proto::ObjectFilter& filter) {
  EncodeRequest request;
  request.gaze = gaze;
  request.condition = condition;
  request.filter = filter;
  return Encode(scene, request, out);
}

Status FrameEncoder::Encode(const SceneFrame& scene, const EncodeRequest& request,
                            EncodedFrame* out) {
  FR_RETURN_IF_ERROR(init_status_);
  const foveation::Condition& condition = request.condition;
  out->quality = 1.0;
  out->stage = foveation::QualityStage::kBase;
  out->regions.clear();
  // REF and FOV without a filter are the thesis' references — the system not applied — and
  // stream the whole cloud as FREF and F3 do; with a filter they need the object path.
  const bool reference = condition.objects == foveation::ObjectSelection::kAll &&
                         request.filter.mode == proto::ObjectFilterMode::kAll;
  float partition_ms = 0.0f, sampling_ms = 0.0f;
  if (condition.objects != foveation::ObjectSelection::kNone && !reference) {
    FR_RETURN_IF_ERROR(EncodeObjects(scene, request, &partition_ms, &sampling_ms));
    return EncodeJobs(scene, request, partition_ms, sampling_ms, out);
  }
  sampler_.Run(scene.cloud, request.gaze, condition, &foveated_, request.planner);
  out->quality = foveated_.quality;
  out->stage = foveated_.stage;
  jobs_.clear();
  for (const auto& region : foveated_.regions) {
    jobs_.push_back(ChunkJob::ForRegion(region, foveated_.v0_m));
  }
  FR_RETURN_IF_ERROR(EncodeJobs(scene, request, static_cast<float>(foveated_.partition_ms),
                                static_cast<float>(foveated_.sampling_ms), out));
  // Per-region statistics for the byte model (chunks are regions unless split).
  if (out->chunks.size() == foveated_.regions.size()) {
    for (std::size_t r = 0; r < foveated_.regions.size(); ++r) {
      const auto& region = foveated_.regions[r];
      out->regions.push_back({static_cast<int>(r), region.points_in, region.cloud.size(),
                              region.voxel_size_m, region.keep_fraction,
                              out->chunks[r].payload.size()});
    }
  }
  return Status::Ok();
}

std::size_t EncodedFrame::wire_bytes() const {
  std::size_t n = 0;
  for (const auto& c : chunks)
    n += proto::kHeaderBytes + proto::RegionChunkFieldBytes(c) + c.payload.size();
  return n;
}

}  // namespace fr
