// The gaze trace parsers on small hand-written files (every rule, every error naming its line)
// and on the real Vive recordings when ../shared/gaze is present.
#include "gaze/trace_io.h"

#include <cmath>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "gaze/angles.h"
#include "gaze/trace.h"
#include "tests/support/test_support.h"

namespace fr::gaze {
namespace {

std::string WriteTemp(const std::string& name, const std::string& text) {
  const std::string dir = fr::testing::MakeScratchDir("trace_io");
  const std::string path = dir + "/" + name;
  std::ofstream(path) << text;
  return path;
}

// A Vive header with the columns the parser reads, in SRanipal's order, plus two others.
const char* kViveHeader =
    "time(100ns);frame;eye_valid_L;eye_valid_R;gaze_direct_L.x;gaze_direct_L.y;gaze_direct_L.z;"
    "gaze_direct_R.x;gaze_direct_R.y;gaze_direct_R.z;helmet_pos_x\n";

TEST(TraceIoTest, CsvReadsSamplesSkipsCommentsAndHeaderAndRebasesTime) {
  const std::string path = WriteTemp("g.csv",
                                     "t,ox,oy,oz,dx,dy,dz\n# a comment\n\n"
                                     "10.0, 0,0,0, 0,0,1\n10.5, 0,0,0, 0,0,2\n");
  auto t = LoadGazeCsv(path);
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  ASSERT_EQ(t->samples.size(), 2u);
  EXPECT_DOUBLE_EQ(t->samples[0].t_s, 0.0);
  EXPECT_DOUBLE_EQ(t->samples[1].t_s, 0.5);
  EXPECT_NEAR(t->samples[1].direction.norm(), 1.0f, 1e-6f);
  EXPECT_FALSE(t->head_frame);
}

TEST(TraceIoTest, CsvErrorsNameTheLine) {
  struct Case {
    const char* text;
    const char* expected;
  } cases[] = {
      {"0,0,0,0,0,0,1\n1,0,0,0,0,x,1\n", ":2: 'x' is not a finite number"},
      {"0,0,0,0,0,0,1\n1,0,0,0,0,0\n", ":2: expected 7 values"},
      {"0,0,0,0,0,0,0\n", ":1: zero gaze direction"},
      {"1,0,0,0,0,0,1\n0.5,0,0,0,0,0,1\n", ":2: time does not increase"},
      {"0,0,0,0,0,0,1\n1,0,0,0,0,nan,1\n", ":2: 'nan' is not a finite number"},
      {"# nothing\n", "no gaze samples"},
  };
  for (const Case& c : cases) {
    const std::string path = WriteTemp("bad.csv", c.text);
    auto t = LoadGazeCsv(path);
    ASSERT_FALSE(t.ok()) << c.text;
    EXPECT_NE(t.status().message().find(c.expected), std::string::npos)
        << t.status().ToString() << " for " << c.text;
    EXPECT_NE(t.status().message().find(path), std::string::npos);
  }
}

TEST(TraceIoTest, ViveAveragesEyesMirrorsAxesMarksBlinksAndDropsStaleSamples) {
  const std::string path =
      WriteTemp("v.csv", std::string(kViveHeader) +
                             "0;1;31;31;0;0;1;0;0;1;0\n"            // straight ahead
                             "80000;2;31;0;0.1;0;0.995;9;9;9;0\n"   // left eye only, looking x-left
                             "160000;3;31;0;0.1;0;0.995;9;9;9;0\n"  // the same value again: stale
                             "240000;4;0;0;0;0;1;0;0;1;0\n"         // neither eye valid: a blink
                             "320000;5;31;31;0;0.1;0.995;0;0.1;0.995;0\n"  // both eyes, y-up
                             "400000;6;31;31;0;0;1\n");  // truncated last row: ignored
  auto t = LoadViveGaze(path);
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  EXPECT_TRUE(t->head_frame);
  ASSERT_EQ(t->samples.size(), 4u);
  EXPECT_TRUE(t->samples[0].valid);
  EXPECT_NEAR(t->samples[1].t_s, 0.008, 1e-12);
  EXPECT_LT(t->samples[1].direction.x(), 0.0f);  // SRanipal x-left -> head x-right mirrored
  EXPECT_FALSE(t->samples[2].valid);             // the blink (the stale row is gone)
  EXPECT_NEAR(t->samples[2].t_s, 0.024, 1e-12);
  EXPECT_LT(t->samples[3].direction.y(), 0.0f);  // SRanipal y-up -> head y-down
  // Interpolation skips the blink: two thirds of the way from sample 1 (8 ms) to 3 (32 ms).
  const auto at = DirectionAt(*t, 0.024);
  ASSERT_TRUE(at.has_value());
  EXPECT_NEAR(AngleDeg(*at, Slerp(t->samples[1].direction, t->samples[3].direction, 2.0f / 3)), 0.0,
              1e-3);
  EXPECT_FALSE(DirectionAt(*t, 0.5).has_value());  // after the end
}

TEST(TraceIoTest, ViveHeadPosesTurnTheEyeIntoTheWorldGaze) {
  // The head yaws 30° to the right (Unity rot_y) while the eye looks 30° left in the head
  // (SRanipal x is left): the vestibulo-ocular reflex holds the world gaze straight ahead.
  const std::string s30 = std::to_string(std::sin(M_PI / 6)),
                    c30 = std::to_string(std::cos(M_PI / 6));
  const std::string path = WriteTemp(
      "head.csv",
      "time(100ns);eye_valid_L;eye_valid_R;gaze_direct_L.x;gaze_direct_L.y;gaze_direct_L.z;"
      "gaze_direct_R.x;gaze_direct_R.y;gaze_direct_R.z;helmet_pos_x;helmet_pos_y;helmet_pos_z;"
      "helmet_rot_x;helmet_rot_y;helmet_rot_z\n"
      "0;31;31;0;0;1;0;0;1;0;1.5;0;0;0;0\n"
      "80000;31;31;" +
          s30 + ";0;" + c30 + ";" + s30 + ";0;" + c30 + ";0;1.5;0;0;30;0\n");
  auto t = LoadViveGaze(path);
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  ASSERT_EQ(t->samples.size(), 2u);
  ASSERT_TRUE(t->samples[1].has_head);
  // Unity y up -> y down; a positive Unity yaw turns forward towards +x.
  EXPECT_NEAR(t->samples[0].T_world_head.translation().y(), -1.5f, 1e-6f);
  const Eigen::Vector3f forward = t->samples[1].T_world_head.linear() * Eigen::Vector3f::UnitZ();
  EXPECT_NEAR(forward.x(), 0.5f, 1e-5f);
  EXPECT_NEAR(t->samples[1].direction.x(), -0.5f, 1e-5f);  // the eye turned left in the head
  const Trace world = WorldGazeTrace(*t);
  EXPECT_NEAR(AngleDeg(world.samples[1].direction, Eigen::Vector3f::UnitZ()), 0.0, 1e-3);
  const auto head = HeadAt(*t, 0.004);  // halfway: 15°
  ASSERT_TRUE(head.has_value());
  EXPECT_NEAR(AngleDeg(head->linear() * Eigen::Vector3f::UnitZ(), Eigen::Vector3f::UnitZ()), 15.0,
              1e-3);
}

TEST(TraceIoTest, ViveErrorsNameTheLineAndColumn) {
  struct Case {
    std::string text;
    const char* expected;
  } cases[] = {
      {std::string(kViveHeader) + "0;1;31;31;0;zero;1;0;0;1;0\n",
       ":2: column 'gaze_direct_L.y': 'zero' is not a finite number"},
      {std::string(kViveHeader) + "0;1;31;31;0;0;1\n80000;2;31;31;0;0;1;0;0;1;0\n",
       ":2: row has 7 of the header's 11 columns"},
      {std::string(kViveHeader) + "80000;1;31;31;0;0;1;0;0;1;0\n0;2;31;31;0;0.1;1;0;0;1;0\n",
       ":3: time(100ns) goes backwards"},
      {"time(100ns);frame\n0;1\n", "missing SRanipal column"},
      {std::string(kViveHeader) + "0;1;0;0;0;0;1;0;0;1;0\n", "no valid gaze samples"},
      {"", "empty file"},
  };
  for (const Case& c : cases) {
    const std::string path = WriteTemp("bad_vive.csv", c.text);
    auto t = LoadViveGaze(path);
    ASSERT_FALSE(t.ok()) << c.text;
    EXPECT_NE(t.status().message().find(c.expected), std::string::npos) << t.status().ToString();
  }
  EXPECT_FALSE(LoadViveGaze("/nonexistent/gaze.csv").ok());
}

TEST(TraceIoTest, EveryRealViveRecordingParses) {
  const std::filesystem::path dir =
      std::filesystem::path(fr::testing::DatasetsDir()).parent_path() / "gaze" / "htc_vive_pro_eye";
  if (!std::filesystem::is_directory(dir)) GTEST_SKIP() << dir << " not present";
  int files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".csv") continue;
    auto t = LoadViveGaze(entry.path().string());
    ASSERT_TRUE(t.ok()) << t.status().ToString();
    std::size_t valid = 0;
    for (const auto& s : t->samples) valid += s.valid;
    EXPECT_GT(t->samples.size(), 1000u) << entry.path();
    EXPECT_GT(static_cast<double>(valid) / t->samples.size(), 0.8) << entry.path();
    EXPECT_NEAR(MedianIntervalS(*t), 0.008, 0.002) << entry.path();
    ++files;
  }
  EXPECT_GT(files, 0);
}

}  // namespace
}  // namespace fr::gaze
