// The sources' options: defaults valid, nonsense refused by name.
#include <gtest/gtest.h>

#include "remote_server/sources/back_projection.h"
#include "remote_server/sources/depth_noise.h"
#include "remote_server/sources/klg_log.h"
#include "remote_server/sources/synthetic_scene.h"

namespace fr {
namespace {

TEST(SourceOptionsTest, DefaultsAreValidAndNonsenseIsRefused) {
  EXPECT_TRUE(KlgWriterOptions{}.Validate().ok());
  EXPECT_TRUE(SyntheticSceneOptions{}.Validate().ok());
  EXPECT_TRUE(BackProjectionOptions{}.Validate().ok());
  EXPECT_TRUE(DepthNoiseOptions{}.Validate().ok());
  KlgWriterOptions k;
  k.jpeg_quality = 0;
  EXPECT_NE(k.Validate().message().find("jpeg_quality"), std::string::npos);
  BackProjectionOptions b;
  b.stride = 0;
  EXPECT_NE(b.Validate().message().find("stride"), std::string::npos);
  DepthNoiseOptions n;
  n.grazing_limit_deg = 120.0;
  EXPECT_NE(n.Validate().message().find("grazing_limit_deg"), std::string::npos);
}

}  // namespace
}  // namespace fr
