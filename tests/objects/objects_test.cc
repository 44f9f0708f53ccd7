// Object layer (thesis Ch. 4): geometric segmentation on the synthetic scene's exact labels,
// the detector on real frames, IoU merging on hand-made masks, stable ids, and the object-aware
// foveation and filtering in the frame encoder.
#include <map>
#include <set>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "foveation/condition.h"
#include "remote_server/objects/object_maps.h"
#include "remote_server/objects/object_pipeline.h"
#include "remote_server/objects/object_scene.h"
#include "remote_server/reconstruction/frame_pyramid.h"
#include "remote_server/sources/source_factory.h"
#include "remote_server/sources/synthetic_source.h"
#include "remote_server/streaming/frame_encoder.h"
#include "tests/support/test_support.h"

namespace fr::objects {
namespace {

struct LabelledFrame {
  RgbdFrame frame;
  cv::Mat truth;  // SyntheticScene::ObjectId per pixel
};

LabelledFrame Synthetic(std::int64_t index, const std::string& scene = "room") {
  auto source = testing::ValueOrDie(
      SyntheticSource::Open(scene, SourceOptions{}, "synthetic:" + scene), "synthetic scene");
  LabelledFrame f;
  f.frame = testing::ValueOrDie(source->ReadFrameWithLabels(index, &f.truth), "synthetic frame");
  return f;
}

// Level 0 as the object layer builds it in raw mode.
recon::PyramidLevel Level0(const RgbdFrame& f) { return SegmentationLevel(f, {}); }

bool IsThing(int id) {
  return id == SyntheticScene::kTable || id == SyntheticScene::kBall ||
         (id >= SyntheticScene::kFirstBox && id < SyntheticScene::kBall);
}

// Objects (table, boxes, ball; at least 3000 pixels of a 640x480 frame) whose best segment
// covers more than 40 % of them and is more than 95 % theirs.
struct SegmentationScore {
  int objects = 0, well_segmented = 0;
  std::string missed;  // "object <id> frame <n>" of the others
};
void ScoreSegmentation(std::int64_t frame, const cv::Mat& truth, const GeometricSegmentation& g,
                       SegmentationScore* score) {
  std::map<int, std::map<int, int>> joint;  // joint[truth][segment] pixel counts
  std::map<int, int> truth_area, segment_area;
  for (int v = 0; v < truth.rows; ++v) {
    for (int u = 0; u < truth.cols; ++u) {
      const int t = truth.at<std::uint16_t>(v, u), s = g.labels.at<int>(v, u);
      ++truth_area[t];
      if (s > 0) ++joint[t][s], ++segment_area[s];
    }
  }
  for (const auto& [t, area] : truth_area) {
    if (!IsThing(t) || area < 3000) continue;
    int best = 0, best_count = 0;
    for (const auto& [s, n] : joint[t]) {
      if (n > best_count) best = s, best_count = n;
    }
    ++score->objects;
    // The table's top and sides are separate parts by design (their convex edge is a depth
    // discontinuity over the window), hence only 40 % coverage; 95 %: no leak into the floor or
    // the walls.
    if (best > 0 && static_cast<double>(best_count) / area > 0.4 &&
        static_cast<double>(best_count) / segment_area[best] > 0.95) {
      ++score->well_segmented;
    } else {
      score->missed += " object " + std::to_string(t) + " frame " + std::to_string(frame);
    }
  }
}

TEST(GeometricSegmenterTest, SeparatesTableBoxesAndBallFromFloorAndWalls) {
  GeometricSegmenter segmenter;
  SegmentationScore score;
  for (std::int64_t index : {0, 40, 80}) {
    const LabelledFrame f = Synthetic(index);
    const GeometricSegmentation g = segmenter.Segment(Level0(f.frame));
    ASSERT_FALSE(g.segments.empty());
    ScoreSegmentation(index, f.truth, g, &score);
  }
  EXPECT_GE(score.objects, 4);
  EXPECT_EQ(score.well_segmented, score.objects) << "not segmented:" << score.missed;
}

TEST(GeometricSegmenterTest, ConcaveFoldAndDepthStepAreEdgesAPlaneIsNot) {
  // A floor (y = 1) meeting a wall (z = 3) in a concave fold, and a box face 0.3 m in front of
  // the wall on the right: three segments, edges along the fold and the step.
  RgbdFrame f;
  f.intrinsics = CameraIntrinsics{};
  f.depth_m = cv::Mat(480, 640, CV_32FC1, cv::Scalar(0));
  for (int v = 0; v < 480; ++v) {
    for (int u = 0; u < 640; ++u) {
      const double ry = (v - 239.5) / 525.0;
      double z = 3.0;
      if (ry > 0 && 1.0 / ry < 3.0) z = 1.0 / ry;  // the floor is hit first
      if (u > 450 && v < 300) z = std::min(z, 2.7);
      f.depth_m.at<float>(v, u) = static_cast<float>(z);
    }
  }
  GeometricSegmenter segmenter;
  const GeometricSegmentation g = segmenter.Segment(Level0(f));
  EXPECT_EQ(g.segments.size(), 3u);
  const int fold_v = static_cast<int>(239.5 + 525.0 / 3.0);
  EXPECT_EQ(g.edges.at<std::uint8_t>(fold_v, 200), 255) << "concave fold";
  EXPECT_EQ(g.edges.at<std::uint8_t>(150, 451), 255) << "depth step";
  EXPECT_EQ(g.edges.at<std::uint8_t>(100, 200), 0) << "inside the wall";
  EXPECT_EQ(g.edges.at<std::uint8_t>(450, 200), 0) << "inside the floor";
}

TEST(MaskMergerTest, IouAboveHalfMergesTheGeometricMaskOtherwiseItIsANewInstance) {
  const cv::Size size(100, 100);
  GeometricSegmentation g;
  g.labels = cv::Mat(size, CV_32S, cv::Scalar(0));
  g.labels(cv::Rect(10, 10, 30, 30)).setTo(1);  // matches the semantic mask well
  g.labels(cv::Rect(60, 60, 30, 30)).setTo(2);  // overlaps it by a sliver only
  g.segments = {{1, cv::Rect(10, 10, 30, 30), 900}, {2, cv::Rect(60, 60, 30, 30), 900}};
  const cv::Mat depth(size, CV_32FC1, cv::Scalar(1.0f));
  Detection d;
  d.class_id = 56;
  d.class_name = "chair";
  d.confidence = 0.8f;
  d.box = cv::Rect(8, 8, 36, 36);
  cv::Mat semantic(size, CV_8U, cv::Scalar(0));
  semantic(cv::Rect(12, 12, 30, 30)).setTo(255);  // IoU with segment 1: 784/1016 = 0.77
  semantic(cv::Rect(60, 60, 5, 5)).setTo(255);    // IoU with segment 2: 25/1775
  EXPECT_NEAR(MaskMerger::Iou(semantic, g.labels == 1), 784.0 / (900 + 925 - 784), 1e-9);
  MaskMergerOptions o;
  o.min_area = 50;
  MaskMerger merger(o);
  const FrameObjects out = merger.Merge({d}, {semantic}, g, depth);
  ASSERT_EQ(out.instances.size(), 3u);  // background, the chair, segment 2
  EXPECT_EQ(out.instances[1].kind, ObjectKind::kSemantic);
  EXPECT_EQ(out.instances[1].class_name, "chair");
  EXPECT_EQ(out.instances[1].geometric_segments, 1);
  // The chair is the semantic mask united with segment 1.
  EXPECT_EQ(out.instances[1].area, cv::countNonZero(semantic | (g.labels == 1)));
  EXPECT_EQ(out.instance_map.at<std::uint16_t>(11, 11), 1);  // segment 1 only
  EXPECT_EQ(out.instances[2].kind, ObjectKind::kGeometric);
  EXPECT_EQ(out.instances[2].area, 900 - 25);  // what the semantic mask did not claim
  EXPECT_EQ(out.instance_map.at<std::uint16_t>(80, 80), 2);
  EXPECT_EQ(out.instance_map.at<std::uint16_t>(50, 50), 0);  // background
}

TEST(MaskMergerTest, BoxOnlyDetectionsTakeTheSegmentsInsideTheBox) {
  const LabelledFrame f = Synthetic(0);
  const GeometricSegmentation g = GeometricSegmenter().Segment(Level0(f.frame));
  // A "detection" around the table's pixels.
  const cv::Rect table_box = cv::boundingRect(f.truth == SyntheticScene::kTable);
  ASSERT_GT(table_box.area(), 1000);
  Detection d;
  d.class_id = 60;
  d.class_name = "diningtable";
  d.confidence = 0.9f;
  d.box = table_box;
  MaskMerger merger;
  const auto masks = merger.SemanticMasks({d}, g, f.frame.depth_m);
  ASSERT_EQ(masks.size(), 1u);
  const cv::Mat table = f.truth == SyntheticScene::kTable;
  const double inside = cv::countNonZero(masks[0] & table);
  EXPECT_GT(inside / cv::countNonZero(table), 0.7);
  // A box also holds the floor seen between the table's legs: segments mostly inside the box join
  // the mask (measured purity 0.54 here; docs/objects.md).
  EXPECT_GT(inside / cv::countNonZero(masks[0]), 0.5);
}

TEST(ObjectTrackerTest, IdsStayStableWhileObjectsStayInView) {
  auto source = SyntheticSource::Open("room-static", SourceOptions{}, "synthetic:room-static");
  ASSERT_TRUE(source.ok());
  auto pipeline = ObjectPipeline::Create({});
  ASSERT_TRUE(pipeline.ok());
  // Per ground-truth object: the id of the instance holding most of its pixels, per frame.
  std::map<int, std::vector<std::uint32_t>> ids;
  for (int i = 0; i < 20; ++i) {
    cv::Mat truth;
    auto frame = (*source)->ReadFrameWithLabels(i, &truth);
    ASSERT_TRUE(frame.ok());
    auto objects = (*pipeline)->Process(*frame);
    ASSERT_TRUE(objects.ok());
    std::map<int, std::map<int, int>> joint;
    for (int v = 0; v < truth.rows; ++v) {
      for (int u = 0; u < truth.cols; ++u) {
        const int k = objects->instance_map.at<std::uint16_t>(v, u);
        if (k > 0) ++joint[truth.at<std::uint16_t>(v, u)][k];
      }
    }
    for (auto& [t, counts] : joint) {
      if (!IsThing(t)) continue;
      int best = 0, n = 0;
      for (auto& [k, c] : counts) {
        if (c > n) best = k, n = c;
      }
      if (n > 3000) ids[t].push_back(objects->instances[static_cast<std::size_t>(best)].id);
    }
  }
  int tracked = 0;
  for (const auto& [t, seq] : ids) {
    if (seq.size() < 15) continue;  // mostly out of view
    std::map<std::uint32_t, int> histogram;
    for (auto id : seq) ++histogram[id];
    int most = 0;
    for (auto& [id, c] : histogram) most = std::max(most, c);
    EXPECT_GE(most, static_cast<int>(seq.size()) - 1) << "object " << t << " changed id";
    ++tracked;
  }
  EXPECT_GE(tracked, 2);
}

TEST(ObjectPipelineTest, TwoDepthFiltersSegmentMoreObjectsOfANoisyRoomThanEither) {
  // The Kinect-noisy room, every 20th frame: the segmentation level (the object layer's filter,
  // then the pyramid's on inverse depth) against each filter alone (docs/objects.md: 28, 24 and
  // 26 of 39 objects).
  auto source = OpenSource("synthetic:?noise=kinect");
  ASSERT_TRUE(source.ok()) << source.status().ToString();
  auto* room = dynamic_cast<SyntheticSource*>(source->get());
  ASSERT_NE(room, nullptr);
  ObjectPipelineOptions object_filter_only;
  recon::FramePyramidOptions pyramid_filter_only;
  pyramid_filter_only.levels = 1;
  pyramid_filter_only.max_depth_m = object_filter_only.max_depth_m;
  GeometricSegmenter segmenter;
  SegmentationScore both, object_only, pyramid_only;
  for (std::int64_t index = 0; index < 300; index += 20) {
    cv::Mat truth;
    auto frame = room->ReadFrameWithLabels(index, &truth);
    ASSERT_TRUE(frame.ok()) << frame.status().ToString();
    const recon::PyramidLevel level = SegmentationLevel(*frame, {});
    ScoreSegmentation(index, truth, segmenter.Segment(level), &both);
    // The object layer's filter alone: its output fed to a pyramid without a pre-filter.
    cv::Mat smoothed;
    cv::bilateralFilter(frame->depth_m, smoothed, 5, object_filter_only.smooth_sigma_depth_m, 4.5);
    smoothed.setTo(0.0f, frame->depth_m <= 0.0f);
    recon::FramePyramidOptions unfiltered = pyramid_filter_only;
    unfiltered.bilateral_sigma_depth_m = 0.0f;
    CameraIntrinsics k = frame->intrinsics;
    k.width = frame->width();
    k.height = frame->height();
    ScoreSegmentation(
        index, truth,
        segmenter.Segment(recon::BuildFramePyramid(smoothed, {}, k, unfiltered).levels[0]),
        &object_only);
    ScoreSegmentation(
        index, truth,
        segmenter.Segment(
            recon::BuildFramePyramid(frame->depth_m, {}, k, pyramid_filter_only).levels[0]),
        &pyramid_only);
    if (index == 100) {
      // The pipeline segments that level when it builds its own.
      auto pipeline = ObjectPipeline::Create({});
      ASSERT_TRUE(pipeline.ok());
      auto own = (*pipeline)->Process(*frame);
      ASSERT_TRUE(own.ok());
      auto handed = (*pipeline)->Process(*frame, &level);
      ASSERT_TRUE(handed.ok());
      EXPECT_EQ(cv::countNonZero(own->instance_map != handed->instance_map), 0);
    }
  }
  EXPECT_GE(both.objects, 30);
  EXPECT_GT(both.well_segmented, object_only.well_segmented) << "of " << both.objects;
  EXPECT_GT(both.well_segmented, pyramid_only.well_segmented) << "of " << both.objects;
}

TEST(ObjectDetectorTest, DecodesYoloRegionRowsAndAppliesNms) {
  cv::Mat rows(3, 5 + 80, CV_32F, cv::Scalar(0));
  auto set = [&](int r, float cx, float cy, float w, float h, float obj, int cls, float score) {
    rows.at<float>(r, 0) = cx, rows.at<float>(r, 1) = cy, rows.at<float>(r, 2) = w;
    rows.at<float>(r, 3) = h, rows.at<float>(r, 4) = obj, rows.at<float>(r, 5 + cls) = score;
  };
  set(0, 0.5f, 0.5f, 0.2f, 0.4f, 0.9f, 56, 0.8f);   // a chair
  set(1, 0.51f, 0.5f, 0.2f, 0.4f, 0.9f, 56, 0.7f);  // the same chair again
  set(2, 0.2f, 0.2f, 0.1f, 0.1f, 0.9f, 41, 0.4f);   // below the threshold
  auto d = ObjectDetector::DecodeRegionRows(rows, cv::Size(640, 480), 0.5f);
  ASSERT_EQ(d.size(), 2u);
  d = ObjectDetector::NonMaximumSuppression(d, 0.45f);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].class_id, 56);
  EXPECT_NEAR(d[0].confidence, 0.8f, 1e-6);
  EXPECT_EQ(d[0].box, cv::Rect(256, 144, 128, 192));
}

TEST(ObjectDetectorTest, DecodesTheYoloV8SegLayout) {
  const int classes = 80, m = 2, anchors = 4;
  const int shape[] = {1, 4 + classes + m, anchors};
  cv::Mat out(3, shape, CV_32F, cv::Scalar(0));
  auto at = [&](int f, int a) -> float& { return out.ptr<float>()[f * anchors + a]; };
  // Anchor 1: a box in the input's left half, class 0 (person), mask = prototype 0.
  at(0, 1) = 160, at(1, 1) = 320, at(2, 1) = 200, at(3, 1) = 400, at(4 + 0, 1) = 0.9f;
  at(4 + classes + 0, 1) = 1.0f;
  const int pshape[] = {1, m, 4, 4};
  cv::Mat protos(4, pshape, CV_32F, cv::Scalar(-10));
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 2; ++x) protos.ptr<float>()[y * 4 + x] = 10;  // proto 0: left half on
  const auto d =
      ObjectDetector::DecodeYoloV8Seg(out, protos, cv::Size(640, 640), cv::Size(640, 480), 0.5f);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].class_id, 0);
  EXPECT_EQ(d[0].box, cv::Rect(60, 90, 200, 300));
  ASSERT_FALSE(d[0].mask.empty());
  EXPECT_EQ(d[0].mask.at<std::uint8_t>(240, 100), 255);  // inside box, prototype on
  EXPECT_EQ(d[0].mask.at<std::uint8_t>(240, 20), 0);     // outside the box
}

TEST(ObjectDetectorTest, AMissingModelIsAClearError) {
  ObjectDetectorOptions o;
  o.model_path = "/nonexistent/model";
  auto d = ObjectDetector::Load(o);
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.status().message().find("/nonexistent/model"), std::string::npos);
}

// What yolo-fastest-1.1-xl really finds (docs/objects.md): chairs in the ICL-NUIM living room,
// a laptop and monitors on the 7-Scenes kitchen's desk (frame 210).
TEST(ObjectDetectorTest, FindsChairsInTheLivingRoomAndAMonitorInTheKitchen) {
  FR_REQUIRE_MODEL(model, "yolo-fastest-1.1-xl");
  FR_REQUIRE_DATASET(icl, "icl_nuim_livingroom1");
  FR_REQUIRE_DATASET(kitchen, "7scenes_redkitchen");
  ObjectDetectorOptions o;
  o.model_path = model;
  auto detector = ObjectDetector::Load(o);
  ASSERT_TRUE(detector.ok()) << detector.status();
  EXPECT_EQ((*detector)->class_names().size(), 80u);
  auto classes_in = [&](const std::string& uri, std::int64_t index) {
    std::set<std::string> names;
    auto source = OpenSource(uri);
    if (!source.ok()) {
      ADD_FAILURE() << source.status();
      return names;
    }
    auto frame = (*source)->ReadFrame(index);
    if (!frame.ok()) {
      ADD_FAILURE() << frame.status();
      return names;
    }
    auto d = (*detector)->Detect(frame->rgb);
    if (!d.ok()) {
      ADD_FAILURE() << d.status();
      return names;
    }
    for (const auto& x : *d) {
      EXPECT_GE(x.confidence, 0.5f);
      names.insert(x.class_name);
    }
    return names;
  };
  int chairs = 0;
  for (std::int64_t i : {0, 60, 150}) chairs += classes_in("icl:" + icl, i).count("chair");
  EXPECT_GE(chairs, 2);
  const auto desk = classes_in("7scenes:" + kitchen, 210);
  EXPECT_TRUE(desk.count("tvmonitor") || desk.count("laptop"));
}

TEST(ObjectMapsTest, EachObjectGetsItsOwnWorldFrameMapAndTheUnionIsTheScene) {
  auto source = SyntheticSource::Open("room-static", SourceOptions{}, "synthetic:room-static");
  ASSERT_TRUE(source.ok());
  auto pipeline = ObjectPipeline::Create({});
  ASSERT_TRUE(pipeline.ok());
  ObjectMaps maps;
  recon::SurfelMap global;
  std::map<std::uint32_t, int> table_votes;
  for (int i = 0; i < 4; ++i) {
    cv::Mat truth;
    auto frame = (*source)->ReadFrameWithLabels(i * 3, &truth);
    ASSERT_TRUE(frame.ok());
    auto objects = (*pipeline)->Process(*frame);
    ASSERT_TRUE(objects.ok());
    const recon::PyramidLevel level = Level0(*frame);
    const Eigen::Isometry3f T = frame->T_world_camera->cast<float>();
    maps.Fuse(level, frame->rgb, *objects, T, i);
    global.Fuse(level, frame->rgb, T, i);
    for (int v = 0; v < truth.rows; v += 4) {
      for (int u = 0; u < truth.cols; u += 4) {
        if (truth.at<std::uint16_t>(v, u) != SyntheticScene::kTable) continue;
        ++table_votes[objects->instances[objects->instance_map.at<std::uint16_t>(v, u)].id];
      }
    }
  }
  EXPECT_GE(maps.object_count(), 5u);
  // Every pixel went into exactly one object map: the union is about the global map's size.
  const double ratio = static_cast<double>(maps.surfel_count()) / global.size();
  EXPECT_GT(ratio, 0.9);
  EXPECT_LT(ratio, 1.3);
  PointCloud cloud;
  SceneObjects layer;
  maps.Extract(false, &cloud, &layer);
  ASSERT_EQ(layer.point_instance.size(), cloud.size());
  EXPECT_EQ(cloud.size(), maps.surfel_count());
  EXPECT_EQ(layer.instances[0].kind, ObjectKind::kBackground);
  EXPECT_TRUE(cloud.has_radii());
  // The object holding most of the table has a map of its own.
  std::uint32_t table = 0;
  int best = 0;
  for (auto& [id, n] : table_votes)
    if (n > best && id != 0) table = id, best = n;
  const recon::SurfelMap* table_map = maps.map(table);
  ASSERT_NE(table_map, nullptr);
  ASSERT_GT(table_map->size(), 1000u);
}

// --- object-aware foveation and filtering in the encoder -------------------------------------

SceneFrame SceneWithObjects(const PointCloud& cloud, const std::vector<ObjectInstance>& instances,
                            const std::vector<std::uint16_t>& point_instance) {
  SceneFrame s;
  s.frame_id = 1;
  s.cloud = cloud;
  auto layer = std::make_shared<SceneObjects>();
  layer->instances = instances;
  layer->point_instance = point_instance;
  layer->point_in_segment.assign(point_instance.size(), 1);
  s.objects = layer;
  return s;
}

// A grid of points on the plane z = 2 m around the gaze (x, y in [-1, 1]).
void Grid(float x0, float x1, PointCloud* c, std::vector<std::uint16_t>* labels,
          std::uint16_t label) {
  for (float x = x0; x < x1; x += 0.01f) {
    for (float y = -1.0f; y < 1.0f; y += 0.01f) {
      c->positions.emplace_back(x, y, 2.0f);
      c->colours_rgb.push_back({100, 100, 100});
      labels->push_back(label);
    }
  }
}

TEST(ObjectFoveationTest, OnlyForegroundObjectsTakeTheFovea) {
  PointCloud cloud;
  std::vector<std::uint16_t> labels;
  Grid(-1.0f, 0.0f, &cloud, &labels, 0);  // background left, including the gaze point
  Grid(0.0f, 1.0f, &cloud, &labels, 1);   // a chair right
  ObjectInstance bg, chair;
  chair.id = 5;
  chair.kind = ObjectKind::kSemantic;
  chair.class_name = "chair";
  const SceneFrame scene = SceneWithObjects(cloud, {bg, chair}, labels);
  foveation::Gaze gaze;
  gaze.origin_m = Eigen::Vector3f(0, 0, 0);
  gaze.direction = Eigen::Vector3f(0, 0, 1);
  FrameEncoder encoder({}, nullptr);
  EncodedFrame out;
  // A filter that keeps everything takes FOV through the object path (without one, FOV is the
  // plain F3 reference).
  ASSERT_TRUE(encoder
                  .Encode(scene, gaze, *foveation::ParseCondition("FOV"), &out,
                          *proto::ParseObjectFilter("drop:999"))
                  .ok());
  std::size_t fovea_chair = 0;
  for (const auto& c : out.chunks) {
    if (c.object.id == 0) {
      EXPECT_GT(c.eccentricity_lo_deg, 0.0f) << "background chunk in the fovea";
    } else if (c.eccentricity_lo_deg == 0.0f) {
      EXPECT_EQ(c.voxel_size_m, 0.0f);  // the fovea is untouched
      EXPECT_EQ(c.object.class_name, "chair");
      fovea_chair += c.point_count;
    }
  }
  EXPECT_GT(fovea_chair, 100u);
}

TEST(ObjectFoveationTest, SemaStreamsOnlySemanticObjectsAndFiltersDropWhatTheyName) {
  PointCloud cloud;
  std::vector<std::uint16_t> labels;
  Grid(-1.0f, -0.5f, &cloud, &labels, 0);
  Grid(-0.5f, 0.0f, &cloud, &labels, 1);
  Grid(0.0f, 1.0f, &cloud, &labels, 2);
  ObjectInstance bg, wall, cup;
  wall.id = 3;
  wall.kind = ObjectKind::kStructure;
  cup.id = 4;
  cup.kind = ObjectKind::kSemantic;
  cup.class_name = "cup";
  const SceneFrame scene = SceneWithObjects(cloud, {bg, wall, cup}, labels);
  foveation::Gaze gaze;
  gaze.direction = Eigen::Vector3f(0, 0, 1);
  FrameEncoder encoder({}, nullptr);
  auto ids = [&](const std::string& condition, const proto::ObjectFilter& f) {
    EncodedFrame out;
    EXPECT_TRUE(encoder.Encode(scene, gaze, *foveation::ParseCondition(condition), &out, f).ok());
    std::set<std::uint32_t> s;
    for (const auto& c : out.chunks)
      if (c.point_count > 0) s.insert(c.object.id);
    return s;
  };
  EXPECT_EQ(ids("SEMA", {}), (std::set<std::uint32_t>{4}));
  EXPECT_EQ(ids("MERG", {}), (std::set<std::uint32_t>{3, 4}));
  EXPECT_EQ(ids("REF", *proto::ParseObjectFilter("drop:999")), (std::set<std::uint32_t>{0, 3, 4}));
  {
    EncodedFrame plain;
    ASSERT_TRUE(encoder.Encode(scene, gaze, *foveation::ParseCondition("REF"), &plain).ok());
    ASSERT_EQ(plain.chunks.size(), 1u);  // the untouched reference, as FREF
    EXPECT_EQ(plain.points, cloud.size());
  }
  EXPECT_EQ(ids("REF", *proto::ParseObjectFilter("drop:background,structure")),
            (std::set<std::uint32_t>{4}));
  EXPECT_EQ(ids("FOV", *proto::ParseObjectFilter("only:3")), (std::set<std::uint32_t>{3}));
  EXPECT_EQ(ids("REF", *proto::ParseObjectFilter("background-only")),
            (std::set<std::uint32_t>{0, 3}));
  // A priority object comes first and untouched.
  EncodedFrame out;
  ASSERT_TRUE(encoder
                  .Encode(scene, gaze, *foveation::ParseCondition("FOV"), &out,
                          *proto::ParseObjectFilter("priority:cup"))
                  .ok());
  ASSERT_FALSE(out.chunks.empty());
  EXPECT_EQ(out.chunks[0].object.id, 4u);
  EXPECT_EQ(out.chunks[0].voxel_size_m, 0.0f);
  EXPECT_EQ(out.chunks[0].point_count,
            static_cast<std::uint32_t>(std::count(labels.begin(), labels.end(), 2)));
  // Without an object layer the object conditions say what is missing.
  SceneFrame plain;
  plain.cloud = cloud;
  const Status s = encoder.Encode(plain, gaze, *foveation::ParseCondition("SEMA"), &out);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("--objects"), std::string::npos);
}

TEST(ObjectConditionTest, ParsesTheThesisObjectConditions) {
  const auto sema = foveation::ParseCondition("SEMA");
  ASSERT_TRUE(sema.ok());
  EXPECT_EQ(sema->kind, foveation::ConditionKind::kReference);
  EXPECT_EQ(sema->objects, foveation::ObjectSelection::kSemantic);
  const auto merg = foveation::ParseCondition("merg_fov");
  ASSERT_TRUE(merg.ok());
  EXPECT_EQ(merg->kind, foveation::ConditionKind::kBanded);
  EXPECT_EQ(merg->bounds_deg, (std::vector<double>{5, 8, 18, 30, 60}));
  EXPECT_EQ(merg->objects, foveation::ObjectSelection::kMerged);
  EXPECT_EQ(foveation::ParseCondition("FOV")->objects, foveation::ObjectSelection::kAll);
  EXPECT_EQ(foveation::ParseCondition("F3")->objects, foveation::ObjectSelection::kNone);
  EXPECT_EQ(foveation::ObjectConditionNames().size(), 8u);
}

}  // namespace
}  // namespace fr::objects
