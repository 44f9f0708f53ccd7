// Relocalisation: the fern keyframe database on the synthetic room's views, and a kidnapped
// camera (the stream jumps back to a place seen earlier) found again by SurfelFusion.
#include <cstdint>
#include <vector>

#include <gtest/gtest.h>

#include "remote_server/reconstruction/fern_keyframes.h"
#include "remote_server/reconstruction/surfel_fusion.h"
#include "remote_server/sources/source_factory.h"
#include "tests/support/test_support.h"

namespace fr::recon {
namespace {

constexpr const char* kRoom = "synthetic:room-static?width=320&height=240&speed=2&frames=80";
// Views for the database alone: the room at four times its speed, where 80 frames span views
// that differ in up to 0.41 of the ferns.
constexpr const char* kViews = "synthetic:room-static?width=320&height=240&speed=4&frames=80";

RgbdFrame RoomFrame(std::int64_t index) {
  auto source = testing::ValueOrDie(OpenSource(kViews), kViews);
  return testing::ValueOrDie(source->ReadFrame(index), kViews);
}

TEST(FernKeyframesTest, TheSameViewCodesTheSameAndAnotherViewDiffers) {
  const FernKeyframes db;
  const RgbdFrame a = RoomFrame(0), b = RoomFrame(72);
  const FernCode ca = db.Encode(a.rgb, a.depth_m);
  ASSERT_EQ(ca.size(), 500u);
  for (std::uint8_t c : ca) ASSERT_LT(c, 16) << "a 4-bit word per fern";
  EXPECT_EQ(FernKeyframes::Dissimilarity(ca, db.Encode(a.rgb, a.depth_m)), 0.0f);
  EXPECT_EQ(FernKeyframes(FernOptions{}).Encode(a.rgb, a.depth_m), ca) << "a fixed seed";
  const float other = FernKeyframes::Dissimilarity(ca, db.Encode(b.rgb, b.depth_m));
  EXPECT_GT(other, db.options().new_keyframe_dissimilarity) << "72 frames on: another view";
  EXPECT_LE(other, 1.0f);
  EXPECT_EQ(FernKeyframes::Dissimilarity(ca, FernCode{}), 1.0f) << "codes of other ferns";
}

// Keyframes every few frames of the room; a frame between two of them finds the nearer, and a
// view of nothing like the room (no depth, black) finds none.
TEST(FernKeyframesTest, ALostViewFindsTheKeyframeItLooksLike) {
  FernKeyframes db;
  std::vector<std::int64_t> stored;
  for (std::int64_t i = 0; i < 80; i += 4) {
    const RgbdFrame f = RoomFrame(i);
    const FernCode code = db.Encode(f.rgb, f.depth_m);
    if (db.AddIfNovel(code, f.T_world_camera->cast<float>())) stored.push_back(i);
    EXPECT_FALSE(db.AddIfNovel(code, f.T_world_camera->cast<float>())) << "seen already";
  }
  ASSERT_GE(stored.size(), 3u);
  EXPECT_EQ(db.size(), stored.size());
  for (std::size_t k = 1; k + 1 < stored.size(); ++k) {
    const std::int64_t query = stored[k] + 1;  // a frame never stored, next to keyframe k
    const RgbdFrame f = RoomFrame(query);
    const auto match = db.Nearest(db.Encode(f.rgb, f.depth_m));
    ASSERT_TRUE(match.has_value()) << "frame " << query;
    EXPECT_EQ(match->keyframe, k) << "frame " << query;
    EXPECT_LT((match->T_world_camera.translation() - f.T_world_camera->translation().cast<float>())
                  .norm(),
              0.5f);
  }
  const RgbdFrame f = RoomFrame(0);
  const cv::Mat black(f.rgb.size(), CV_8UC3, cv::Scalar::all(0));
  const cv::Mat no_depth(f.depth_m.size(), CV_32FC1, cv::Scalar(0.0f));
  EXPECT_FALSE(db.Nearest(db.Encode(black, no_depth)).has_value());
  EXPECT_FALSE(FernKeyframes().Nearest(db.Encode(f.rgb, f.depth_m)).has_value()) << "empty";
}

TEST(FernKeyframesTest, ItKeepsNoMoreThanItsCap) {
  FernOptions o;
  o.max_keyframes = 2;
  o.new_keyframe_dissimilarity = 0.0f;  // every different view is novel
  FernKeyframes db(o);
  for (std::int64_t i = 0; i < 80; i += 20) {
    const RgbdFrame f = RoomFrame(i);
    db.AddIfNovel(db.Encode(f.rgb, f.depth_m), Eigen::Isometry3f::Identity());
  }
  EXPECT_EQ(db.size(), 2u);
}

TEST(FernKeyframesTest, NonsenseOptionsAreRefusedByName) {
  EXPECT_TRUE(FernOptions{}.Validate().ok());
  FernOptions o;
  o.ferns = 0;
  EXPECT_NE(o.Validate().message().find("ferns"), std::string::npos);
  o = {};
  o.max_depth_m = 0.5f;  // below min_depth_m
  EXPECT_NE(o.Validate().message().find("max_depth_m"), std::string::npos);
  o = {};
  o.max_match_dissimilarity = 1.5f;
  EXPECT_NE(o.Validate().message().find("max_match_dissimilarity"), std::string::npos);
  SurfelFusionOptions f;
  f.relocalisation.thumbnail_width = 0;
  EXPECT_NE(f.Validate().message().find("thumbnail_width"), std::string::npos);
}

struct KidnapResult {
  std::int64_t lost = 0, relocalised = 0;
  double worst_after_m = 0;  // position error of the frames after the jump
};

// The room at twice its speed, every other frame of 0..78, then the stream jumps back to the
// odd frames from 21 on: a place seen 30 frames before, from views never stored.
KidnapResult RunKidnapped(bool relocalise) {
  SurfelFusionOptions o;
  o.relocalise = relocalise;
  o.recover_by_features = false;  // relocalisation alone
  SurfelFusion fusion(o);
  std::vector<std::int64_t> order;
  for (std::int64_t i = 0; i < 80; i += 2) order.push_back(i);
  const std::size_t jump = order.size();
  for (std::int64_t i = 21; i < 60; i += 2) order.push_back(i);
  auto source = testing::ValueOrDie(OpenSource(kRoom), kRoom);
  KidnapResult out;
  for (std::size_t n = 0; n < order.size(); ++n) {
    RgbdFrame frame = testing::ValueOrDie(source->ReadFrame(order[n]), kRoom);
    const auto r = testing::ValueOrDie(fusion.Process(frame), "process");
    if (n < jump) {
      EXPECT_FALSE(r.lost) << "frame " << order[n] << " before the jump: " << r.lost_reason;
      continue;
    }
    out.lost += r.lost ? 1 : 0;
    out.relocalised += r.relocalised ? 1 : 0;
    out.worst_after_m = std::max(out.worst_after_m, (r.T_world_camera.translation().cast<double>() -
                                                     frame.T_world_camera->translation())
                                                        .norm());
  }
  EXPECT_EQ(out.relocalised, fusion.frames_relocalised());
  return out;
}

TEST(SurfelFusionTest, AKidnappedCameraIsRelocalisedFromAKeyframe) {
  const KidnapResult without = RunKidnapped(false);
  EXPECT_GT(without.lost, 10) << "without relocalisation the jump is not tracked";
  EXPECT_GT(without.worst_after_m, 0.3);
  const KidnapResult with = RunKidnapped(true);
  EXPECT_GE(with.relocalised, 1);
  EXPECT_LE(with.lost, 1);
  // Measured: 3.0 cm at the worst after the jump with relocalisation (the room at 320x240 tracks
  // to a few centimetres), 84 cm without.
  EXPECT_LT(with.worst_after_m, 0.08) << "every frame after the jump placed where it was";
}

}  // namespace
}  // namespace fr::recon
