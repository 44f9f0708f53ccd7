// The gaze library's options: defaults valid, nonsense refused by name.
#include <gtest/gtest.h>

#include "gaze/event_detector.h"
#include "gaze/gaze_predictor.h"
#include "gaze/gaze_source.h"

namespace fr::gaze {
namespace {

TEST(GazeOptionsTest, DefaultsAreValidAndNonsenseIsRefused) {
  EXPECT_TRUE(EventDetectorOptions{}.Validate().ok());
  EXPECT_TRUE(PredictorOptions{}.Validate().ok());
  EXPECT_TRUE(ScanpathOptions{}.Validate().ok());
  EventDetectorOptions e;
  e.saccade_onset_deg_s = 10.0;  // below the offset threshold
  EXPECT_NE(e.Validate().message().find("saccade_onset"), std::string::npos);
  PredictorOptions p;
  p.uncertainty_share_after_peak = 1.5;
  EXPECT_NE(p.Validate().message().find("uncertainty_share_after_peak"), std::string::npos);
  ScanpathOptions s;
  s.fixation_max_s = 0.1;  // shorter than the minimum fixation
  EXPECT_NE(s.Validate().message().find("fixation_max_s"), std::string::npos);
}

}  // namespace
}  // namespace fr::gaze
