// Every options struct of the foveation library: the defaults are valid, a nonsense value is
// refused with the option's name.
#include <cmath>

#include <gtest/gtest.h>

#include "foveation/foveated_sampler.h"
#include "foveation/metrics.h"

namespace fr::foveation {
namespace {

TEST(FoveationOptionsTest, DefaultsAreValidAndNonsenseIsRefused) {
  EXPECT_TRUE(MpegPsnrOptions{}.Validate().ok());
  EXPECT_TRUE(QualityOptions{}.Validate().ok());
  EXPECT_TRUE(PartitionOptions{}.Validate().ok());
  EXPECT_TRUE(FoveationOptions{}.Validate().ok());
  QualityOptions q;
  q.density_radius_m = 0.0;
  EXPECT_NE(q.Validate().message().find("density_radius_m"), std::string::npos);
  q = {};
  q.mpeg.normal_neighbours = 1;
  EXPECT_NE(q.Validate().message().find("normal_neighbours"), std::string::npos);
  q = {};
  q.fovea_deg = std::nan("");
  EXPECT_FALSE(q.Validate().ok());
}

}  // namespace
}  // namespace fr::foveation
