// The object layer's options: defaults valid, nonsense refused by name (and by Create).
#include <gtest/gtest.h>

#include "remote_server/objects/object_pipeline.h"

namespace fr::objects {
namespace {

TEST(ObjectOptionsTest, DefaultsAreValidAndNonsenseIsRefused) {
  EXPECT_TRUE(ObjectPipelineOptions{}.Validate().ok());
  ObjectPipelineOptions o;
  o.detector.confidence = 1.5f;
  EXPECT_NE(o.Validate().message().find("confidence"), std::string::npos);
  EXPECT_FALSE(ObjectPipeline::Create(o).ok());
  o = {};
  o.geometry.step = 0;
  EXPECT_NE(o.Validate().message().find("geometry.step"), std::string::npos);
  o = {};
  o.tracking.min_iou = -0.1f;
  EXPECT_NE(o.Validate().message().find("min_iou"), std::string::npos);
  o = {};
  o.merge.structure_fraction = 2.0f;
  EXPECT_NE(o.Validate().message().find("structure_fraction"), std::string::npos);
}

}  // namespace
}  // namespace fr::objects
