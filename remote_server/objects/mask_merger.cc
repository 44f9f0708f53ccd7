#include "remote_server/objects/mask_merger.h"
#include "core/validate.h"

#include <algorithm>

#include <opencv2/imgproc.hpp>

namespace fr::objects {

MaskMerger::MaskMerger(const MaskMergerOptions& options) : options_(options) {}

double MaskMerger::Iou(const cv::Mat& a, const cv::Mat& b) {
  const double inter = cv::countNonZero(a & b);
  const double uni = cv::countNonZero(a | b);
  return uni > 0 ? inter / uni : 0.0;
}

namespace {

int ValidPixels(const cv::Mat& depth_m) { return cv::countNonZero(depth_m > 0.0f); }

// Pixels of each segment label inside `region` (CV_8U mask over the frame or a box).
std::vector<int> LabelHistogram(const cv::Mat& labels, const cv::Mat& mask, const cv::Rect& box,
                                std::size_t label_count) {
  std::vector<int> h(label_count + 1, 0);
  for (int y = box.y; y < box.y + box.height; ++y) {
    const int* l = labels.ptr<int>(y);
    const std::uint8_t* m = mask.empty() ? nullptr : mask.ptr<std::uint8_t>(y);
    for (int x = box.x; x < box.x + box.width; ++x) {
      if (m != nullptr && m[x] == 0) continue;
      ++h[static_cast<std::size_t>(l[x])];
    }
  }
  return h;
}

}  // namespace

std::vector<cv::Mat> MaskMerger::SemanticMasks(const std::vector<Detection>& detections,
                                               const GeometricSegmentation& geometry,
                                               const cv::Mat& depth_m) const {
  std::vector<cv::Mat> masks;
  for (const Detection& d : detections) {
    cv::Mat mask(depth_m.size(), CV_8U, cv::Scalar(0));
    const cv::Rect box = d.box & cv::Rect(0, 0, depth_m.cols, depth_m.rows);
    if (!d.mask.empty() && d.mask.size() == depth_m.size()) {
      mask = d.mask & (depth_m > 0.0f);
      masks.push_back(mask);
      continue;
    }
    if (box.area() <= 0) {
      masks.push_back(mask);
      continue;
    }
    const auto inside = LabelHistogram(geometry.labels, cv::Mat(), box, geometry.segments.size());
    std::vector<std::uint8_t> take(geometry.segments.size() + 1, 0);
    bool any = false;
    for (const GeometricSegment& s : geometry.segments) {
      if (inside[static_cast<std::size_t>(s.label)] >=
          options_.segment_inside_fraction * static_cast<float>(s.area)) {
        take[static_cast<std::size_t>(s.label)] = 1;
        any = true;
      }
    }
    if (any) {
      for (int y = box.y; y < box.y + box.height; ++y) {
        const int* l = geometry.labels.ptr<int>(y);
        std::uint8_t* m = mask.ptr<std::uint8_t>(y);
        for (int x = box.x; x < box.x + box.width; ++x) {
          if (take[static_cast<std::size_t>(l[x])]) m[x] = 255;
        }
      }
    } else {
      // Depth-consistent pixels around the median depth of the box's central half.
      const cv::Rect centre(box.x + box.width / 4, box.y + box.height / 4,
                            std::max(1, box.width / 2), std::max(1, box.height / 2));
      std::vector<float> depths;
      for (int y = centre.y; y < centre.y + centre.height; ++y) {
        const float* z = depth_m.ptr<float>(y);
        for (int x = centre.x; x < centre.x + centre.width; ++x) {
          if (z[x] > 0.0f) depths.push_back(z[x]);
        }
      }
      if (!depths.empty()) {
        std::nth_element(depths.begin(), depths.begin() + depths.size() / 2, depths.end());
        const float median = depths[depths.size() / 2];
        const float band = options_.depth_band_m + options_.depth_band_relative * median;
        for (int y = box.y; y < box.y + box.height; ++y) {
          const float* z = depth_m.ptr<float>(y);
          std::uint8_t* m = mask.ptr<std::uint8_t>(y);
          for (int x = box.x; x < box.x + box.width; ++x) {
            if (z[x] > 0.0f && std::fabs(z[x] - median) <= band) m[x] = 255;
          }
        }
      }
    }
    masks.push_back(mask);
  }
  return masks;
}

FrameObjects MaskMerger::Merge(const std::vector<Detection>& detections,
                               const std::vector<cv::Mat>& semantic_masks,
                               const GeometricSegmentation& geometry,
                               const cv::Mat& depth_m) const {
  FrameObjects out;
  const cv::Size size = depth_m.size();
  out.instance_map = cv::Mat(size, CV_16U, cv::Scalar(0));
  out.in_segment = geometry.labels > 0;
  out.instances.push_back(ObjectInstance{});  // the background, index 0
  const int structure_area =
      static_cast<int>(options_.structure_fraction * static_cast<float>(ValidPixels(depth_m)));
  const std::size_t segments = geometry.segments.size();

  // Best semantic mask of each geometric segment by IoU.
  std::vector<int> merged_into(segments + 1, -1);
  std::vector<double> best_iou(segments + 1, 0.0);
  for (std::size_t s = 0; s < semantic_masks.size(); ++s) {
    const int mask_area = cv::countNonZero(semantic_masks[s]);
    if (mask_area == 0) continue;
    const auto inter = LabelHistogram(geometry.labels, semantic_masks[s],
                                      cv::Rect(0, 0, size.width, size.height), segments);
    for (const GeometricSegment& g : geometry.segments) {
      const double i = inter[static_cast<std::size_t>(g.label)];
      const double iou = i / (g.area + mask_area - i);
      if (iou > options_.iou_threshold && iou > best_iou[static_cast<std::size_t>(g.label)]) {
        best_iou[static_cast<std::size_t>(g.label)] = iou;
        merged_into[static_cast<std::size_t>(g.label)] = static_cast<int>(s);
      }
    }
  }
  // Semantic instances: their masks (more confident detections first claim shared pixels) plus
  // the geometric segments merged into them.
  std::vector<int> order(detections.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    return detections[static_cast<std::size_t>(a)].confidence >
           detections[static_cast<std::size_t>(b)].confidence;
  });
  std::vector<int> instance_of_detection(detections.size(), -1);
  for (int di : order) {
    const Detection& d = detections[static_cast<std::size_t>(di)];
    const cv::Mat& mask = semantic_masks[static_cast<std::size_t>(di)];
    const auto index = static_cast<std::uint16_t>(out.instances.size());
    int area = 0, merged = 0;
    for (int y = 0; y < size.height; ++y) {
      const std::uint8_t* m = mask.ptr<std::uint8_t>(y);
      const int* l = geometry.labels.ptr<int>(y);
      std::uint16_t* o = out.instance_map.ptr<std::uint16_t>(y);
      for (int x = 0; x < size.width; ++x) {
        if (o[x] != 0) continue;
        if (m[x] != 0 || (l[x] > 0 && merged_into[static_cast<std::size_t>(l[x])] == di)) {
          o[x] = index;
          ++area;
        }
      }
    }
    for (std::size_t g = 1; g <= segments; ++g) merged += merged_into[g] == di ? 1 : 0;
    if (area < options_.min_area) {
      if (area > 0) out.instance_map.setTo(0, out.instance_map == index);
      continue;
    }
    ObjectInstance inst;
    inst.kind = ObjectKind::kSemantic;
    inst.class_id = d.class_id;
    inst.class_name = d.class_name;
    inst.confidence = d.confidence;
    inst.area = area;
    inst.geometric_segments = merged;
    inst.box = cv::boundingRect(out.instance_map == index);
    instance_of_detection[static_cast<std::size_t>(di)] = static_cast<int>(out.instances.size());
    out.instances.push_back(inst);
  }
  // Unmerged segments: new geometric (or structure) instances of their unclaimed pixels.
  std::vector<int> seg_instance(segments + 1, 0);
  std::vector<int> seg_area(segments + 1, 0);
  for (const GeometricSegment& g : geometry.segments) {
    if (merged_into[static_cast<std::size_t>(g.label)] >= 0) continue;
    seg_instance[static_cast<std::size_t>(g.label)] = static_cast<int>(out.instances.size());
    ObjectInstance inst;
    // Structure (a wall, the floor): large and running out of the image on two or more sides;
    // a large object close to the camera is not.
    const int borders = (g.box.x <= 0) + (g.box.y <= 0) + (g.box.x + g.box.width >= size.width) +
                        (g.box.y + g.box.height >= size.height);
    inst.kind =
        g.area >= structure_area && borders >= 2 ? ObjectKind::kStructure : ObjectKind::kGeometric;
    inst.geometric_segments = 1;
    out.instances.push_back(inst);
  }
  for (int y = 0; y < size.height; ++y) {
    const int* l = geometry.labels.ptr<int>(y);
    std::uint16_t* o = out.instance_map.ptr<std::uint16_t>(y);
    for (int x = 0; x < size.width; ++x) {
      if (o[x] != 0 || l[x] <= 0) continue;
      const int i = seg_instance[static_cast<std::size_t>(l[x])];
      if (i > 0) {
        o[x] = static_cast<std::uint16_t>(i);
        ++out.instances[static_cast<std::size_t>(i)].area;
      }
    }
  }
  // Compact: drop geometric instances that semantic masks left too small; boxes.
  std::vector<std::uint16_t> remap(out.instances.size(), 0);
  std::vector<ObjectInstance> kept = {out.instances[0]};
  for (std::size_t i = 1; i < out.instances.size(); ++i) {
    if (out.instances[i].area < options_.min_area) continue;
    remap[i] = static_cast<std::uint16_t>(kept.size());
    kept.push_back(out.instances[i]);
  }
  std::vector<cv::Point> lo(kept.size(), cv::Point(size.width, size.height)), hi(kept.size());
  for (int y = 0; y < size.height; ++y) {
    std::uint16_t* o = out.instance_map.ptr<std::uint16_t>(y);
    for (int x = 0; x < size.width; ++x) {
      o[x] = remap[o[x]];
      const std::uint16_t k = o[x];
      if (k == 0) continue;
      lo[k].x = std::min(lo[k].x, x);
      lo[k].y = std::min(lo[k].y, y);
      hi[k].x = std::max(hi[k].x, x);
      hi[k].y = std::max(hi[k].y, y);
    }
  }
  for (std::size_t k = 1; k < kept.size(); ++k) {
    kept[k].box = cv::Rect(lo[k], hi[k] + cv::Point(1, 1));
  }
  kept[0].area = cv::countNonZero(out.instance_map == 0);
  out.instances = std::move(kept);
  (void)instance_of_detection;
  return out;
}

Status MaskMergerOptions::Validate() const {
  FR_RETURN_IF_ERROR(RequireInRange("merge.iou_threshold", iou_threshold, 0.0, 1.0));
  FR_RETURN_IF_ERROR(
      RequireInRange("merge.segment_inside_fraction", segment_inside_fraction, 0.0, 1.0));
  FR_RETURN_IF_ERROR(RequireNonNegative("merge.depth_band_m", depth_band_m));
  FR_RETURN_IF_ERROR(RequireNonNegative("merge.depth_band_relative", depth_band_relative));
  FR_RETURN_IF_ERROR(RequireNonNegative("merge.min_area", min_area));
  return RequireInRange("merge.structure_fraction", structure_fraction, 0.0, 1.0);
}

}  // namespace fr::objects
