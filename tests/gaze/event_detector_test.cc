// Event detection on hand-built traces whose events are known.
#include "gaze/event_detector.h"

#include <gtest/gtest.h>

#include "tests/gaze/synthetic_gaze.h"

namespace fr::gaze {
namespace {

using testing::TraceBuilder;

TEST(EventDetectorTest, FindsEachSaccadePursuitAndBlinkOfAHandBuiltTrace) {
  TraceBuilder b(120.0, /*jitter_deg=*/0.1);
  b.Fixate(0.5).Saccade(10, 0).Fixate(0.4).Pursue(0.4, 30).Fixate(0.3).Blink(0.1).Fixate(0.3);
  b.Saccade(-4, 3).Fixate(0.3);
  const Trace trace = b.Build();
  const EventClassification c = ClassifyEyeMovements(trace);
  ASSERT_EQ(c.labels.size(), trace.samples.size());
  const auto saccades = c.saccades();
  ASSERT_EQ(saccades.size(), 2u);
  const double dt = 1.0 / 120;
  for (int i = 0; i < 2; ++i) {
    EXPECT_NEAR(saccades[i].start_s, b.saccade_onsets()[i], 1.5 * dt) << i;
  }
  EXPECT_NEAR(saccades[0].amplitude_deg, 10.0, 1.0);
  EXPECT_NEAR(saccades[1].amplitude_deg, 5.0, 1.0);
  EXPECT_GT(saccades[0].peak_speed_deg_s, 200.0);
  // The pursuit: one event inside [0.5 + 0.043 + 0.4, +0.4].
  int pursuits = 0, invalid = 0;
  for (const auto& e : c.events) {
    if (e.type == EyeEvent::kPursuit) {
      ++pursuits;
      EXPECT_GT(e.start_s, 0.9);
      EXPECT_LT(e.end_s, 1.4);
      EXPECT_GT(e.end_s - e.start_s, 0.3);
    }
    if (e.type == EyeEvent::kInvalid) {
      ++invalid;
      EXPECT_GT(e.start_s, 1.6);  // the blink, and nothing else
      EXPECT_LT(e.end_s, 1.9);
    }
  }
  EXPECT_EQ(pursuits, 1);
  EXPECT_EQ(invalid, 1);
}

TEST(EventDetectorTest, TrackerJitterAloneIsAFixation) {
  // 0.3° jitter per sample at 120 Hz: ~50 °/s sample-to-sample, but no event.
  const Trace trace = TraceBuilder(120.0, 0.3, 11).Fixate(3.0).Build();
  const EventClassification c = ClassifyEyeMovements(trace);
  EXPECT_TRUE(c.saccades().empty());
  std::size_t fixation = 0;
  for (EyeEvent e : c.labels) fixation += e == EyeEvent::kFixation;
  EXPECT_GT(static_cast<double>(fixation) / c.labels.size(), 0.9);
}

TEST(EventDetectorTest, AGapInTimeIsMissingDataNotASaccade) {
  TraceBuilder b(120.0);
  b.Fixate(0.5);
  Trace trace = b.Build();
  // 200 ms without samples, then the eye elsewhere: missing data, not a 20° jump at 100 °/s.
  TraceBuilder after(120.0);
  after.Fixate(0.5);
  for (TraceSample s : after.Build().samples) {
    s.t_s += 0.7;
    s.direction = testing::Direction(20, 0);
    trace.samples.push_back(s);
  }
  const EventClassification c = ClassifyEyeMovements(trace);
  EXPECT_TRUE(c.saccades().empty());
  EXPECT_FALSE(DirectionAt(trace, 0.6).has_value());  // nothing is interpolated across it
  EXPECT_TRUE(DirectionAt(trace, 0.3).has_value());
}

}  // namespace
}  // namespace fr::gaze
