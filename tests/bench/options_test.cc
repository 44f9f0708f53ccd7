// The benchmark tools' options: defaults valid, nonsense refused by name.
#include <gtest/gtest.h>

#include "bench/gaze_eval.h"
#include "bench/render_eval.h"

namespace fr::bench {
namespace {

TEST(BenchOptionsTest, DefaultsAreValidAndNonsenseIsRefused) {
  EXPECT_TRUE(GazeEvalOptions{}.Validate().ok());
  EXPECT_TRUE(RenderEvalOptions{}.Validate().ok());
  GazeEvalOptions g;
  g.methods.clear();
  EXPECT_NE(g.Validate().message().find("methods"), std::string::npos);
  RenderEvalOptions r;
  r.timing_repeats = 0;
  EXPECT_NE(r.Validate().message().find("timing_repeats"), std::string::npos);
}

}  // namespace
}  // namespace fr::bench
