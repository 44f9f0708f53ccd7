// Corrupt inputs each produce an error naming the file and line or frame, and the playback
// policy decides whether the stream goes on.
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "remote_server/sources/dataset_io.h"
#include "remote_server/sources/source_factory.h"
#include "remote_server/sources/source_player.h"
#include "remote_server/sources/tum_layout_writer.h"
#include "tests/support/test_support.h"

namespace fr {
namespace {
namespace fs = std::filesystem;

// A 6-frame ICL-layout directory exported from the synthetic scene at 160x120.
std::string MakeIclDir() {
  const std::string dir = testing::MakeScratchDir("icl");
  auto source = testing::ValueOrDie(OpenSource("synthetic?width=160&height=120"), "synthetic");
  auto writer =
      testing::ValueOrDie(TumLayoutWriter::Create(dir, source->info().intrinsics), dir.c_str());
  for (int i = 0; i < 6; ++i) {
    EXPECT_TRUE(writer->Append(testing::ValueOrDie(source->ReadFrame(i), "synthetic frame")).ok());
  }
  return dir;
}

std::unique_ptr<RgbdSource> Open(const std::string& dir) {
  auto s = OpenSource("icl:" + dir);
  EXPECT_TRUE(s.ok()) << s.status();
  return s.ok() ? std::move(s).value() : nullptr;
}

void ExpectMessageHas(const Status& s, const std::string& a, const std::string& b = "") {
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find(a), std::string::npos) << s;
  if (!b.empty()) {
    EXPECT_NE(s.message().find(b), std::string::npos) << s;
  }
}

TEST(BadInputTest, ExportedDirectoryReadsBack) {
  const std::string dir = MakeIclDir();
  auto s = Open(dir);
  ASSERT_TRUE(s);
  EXPECT_EQ(s->info().frame_count, 6);
  EXPECT_TRUE(s->info().has_ground_truth);
  EXPECT_EQ(s->info().intrinsics.width, 160);
  auto f = s->ReadFrame(3);
  ASSERT_TRUE(f.ok()) << f.status();
  EXPECT_TRUE(f->T_world_camera.has_value());
}

TEST(BadInputTest, MissingImage) {
  const std::string dir = MakeIclDir();
  fs::remove(fs::path(dir) / "depth" / "2.png");
  auto s = Open(dir);
  ExpectMessageHas(s->ReadFrame(2).status(), "depth/2.png", "missing");
  EXPECT_TRUE(s->ReadFrame(3).ok());  // the source stays usable
}

TEST(BadInputTest, CorruptImage) {
  const std::string dir = MakeIclDir();
  { std::ofstream(fs::path(dir) / "rgb" / "1.png", std::ios::trunc) << "not a png"; }
  auto s = Open(dir);
  ExpectMessageHas(s->ReadFrame(1).status(), "rgb/1.png", "corrupt");
}

TEST(BadInputTest, DepthOfWrongSizeOrType) {
  const std::string dir = MakeIclDir();
  cv::imwrite((fs::path(dir) / "depth" / "3.png").string(), cv::Mat(60, 80, CV_16UC1, 1000));
  cv::imwrite((fs::path(dir) / "depth" / "4.png").string(), cv::Mat(120, 160, CV_8UC1, 10));
  auto s = Open(dir);
  ExpectMessageHas(s->ReadFrame(3).status(), "depth/3.png", "80x60, expected 160x120");
  ExpectMessageHas(s->ReadFrame(4).status(), "depth/4.png", "16-bit");
}

TEST(BadInputTest, UnparsablePoseLineNamesFileAndLine) {
  const std::string dir = MakeIclDir();
  const fs::path gt = fs::path(dir) / "groundtruth.txt";
  std::ofstream(gt, std::ios::app) << "0.5 1 2 three 0 0 0 1\n";
  const auto s = OpenSource("icl:" + dir);
  ASSERT_FALSE(s.ok());
  ExpectMessageHas(s.status(), "groundtruth.txt:8", "'three'");
}

TEST(BadInputTest, NonFinitePoseNamesFileLineAndField) {
  const std::string dir = MakeIclDir();
  const fs::path gt = fs::path(dir) / "groundtruth.txt";
  std::ofstream(gt, std::ios::app) << "0.5 1 nan 3 0 0 0 1\n";
  const auto s = OpenSource("icl:" + dir);
  ASSERT_FALSE(s.ok());
  ExpectMessageHas(s.status(), "groundtruth.txt:8", "ty is not finite");
}

TEST(BadInputTest, SkipPolicyCountsAndStopPolicyStops) {
  const std::string dir = MakeIclDir();
  fs::remove(fs::path(dir) / "depth" / "1.png");
  { std::ofstream(fs::path(dir) / "rgb" / "4.png", std::ios::trunc) << "garbage"; }
  auto s = Open(dir);
  PlaybackOptions skip;
  std::vector<std::string> logged;
  SourcePlayer player(s.get(), skip, [&](const Status& e) { logged.push_back(e.message()); });
  std::vector<std::int64_t> delivered;
  while (true) {
    auto f = player.Next();
    if (!f.ok()) {
      EXPECT_EQ(f.status().code(), StatusCode::kOutOfRange);
      break;
    }
    delivered.push_back(f->index);
  }
  EXPECT_EQ(delivered, (std::vector<std::int64_t>{0, 2, 3, 5}));
  EXPECT_EQ(player.stats().frames_skipped, 2);
  ASSERT_EQ(logged.size(), 2u);
  EXPECT_NE(logged[0].find("depth/1.png"), std::string::npos);

  PlaybackOptions stop;
  stop.on_bad_frame = BadFramePolicy::kStop;
  SourcePlayer stopper(s.get(), stop);
  EXPECT_TRUE(stopper.Next().ok());
  const auto err = stopper.Next();
  ASSERT_FALSE(err.ok());
  EXPECT_EQ(err.status().code(), StatusCode::kNotFound);
  EXPECT_EQ(stopper.Next().status().code(), StatusCode::kOutOfRange);
}

TEST(BadInputTest, FrameRangeAndPacing) {
  const std::string dir = MakeIclDir();
  auto s = Open(dir);
  PlaybackOptions range;
  range.first_frame = 2;
  range.frame_count = 3;
  SourcePlayer player(s.get(), range);
  std::vector<std::int64_t> got;
  for (auto f = player.Next(); f.ok(); f = player.Next()) got.push_back(f->index);
  EXPECT_EQ(got, (std::vector<std::int64_t>{2, 3, 4}));
  PlaybackOptions bad;
  bad.first_frame = -3;
  EXPECT_FALSE(bad.Validate().ok());
}

TEST(BadInputTest, SevenScenesFrameMissingInTheMiddleIsSkippedAndNumbersKept) {
  FR_REQUIRE_DATASET(real, "7scenes_redkitchen");
  const std::string dir = testing::MakeScratchDir("7s");
  for (int i = 0; i < 4; ++i) {
    if (i == 2) continue;
    char name[32];
    std::snprintf(name, sizeof(name), "frame-%06d", i);
    for (const char* suffix : {".color.jpg", ".depth.png", ".pose.txt"}) {
      fs::copy_file(fs::path(real) / (std::string(name) + suffix),
                    fs::path(dir) / (std::string(name) + suffix));
    }
  }
  fs::copy_file(fs::path(real) / "camera-intrinsics.txt", fs::path(dir) / "camera-intrinsics.txt");
  auto s = OpenSource("7scenes:" + dir);
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ((*s)->info().frame_count, 3);
  auto third = (*s)->ReadFrame(2);
  ASSERT_TRUE(third.ok()) << third.status();
  EXPECT_EQ(third->source_id, 3) << "frame-000002 is missing: the third frame is frame-000003";
  { std::ofstream(fs::path(dir) / "frame-000003.pose.txt", std::ios::trunc) << "1 0 0\n0 x 1\n"; }
  ExpectMessageHas((*s)->ReadFrame(2).status(), "frame-000003.pose.txt:2", "'x'");
}

// Issue 37 L5: a list file's absolute or '../' paths were followed out of the dataset folder.
TEST(BadInputTest, PathsLeadingOutOfTheDatasetFolderAreRefused) {
  for (const std::string& bad : {std::string("../elsewhere/0.png"), std::string("/etc/passwd"),
                                 std::string("depth/../../0.png")}) {
    const std::string dir = MakeIclDir();
    {
      std::ofstream a(fs::path(dir) / "associations.txt", std::ios::trunc);
      a << "0.000000 depth/0.png 0.000000 rgb/0.png\n";
      a << "1.000000 " << bad << " 1.000000 rgb/1.png\n";
    }
    auto s = OpenSource("icl:" + dir);
    ASSERT_FALSE(s.ok()) << bad;
    ExpectMessageHas(s.status(), "associations.txt:2", bad);
  }
}

// Issue 37 L5: PNGs were decoded before their size was checked (a 778 kB PNG declaring
// 20000 x 20000 16-bit pixels took the server to 5.9 GB). The header is read first.
TEST(BadInputTest, AnImageDeclaringAHugeSizeIsRefusedBeforeDecoding) {
  const std::string dir = MakeIclDir();
  const std::string path = (fs::path(dir) / "depth" / "2.png").string();
  {
    // Signature, then an IHDR of 20000 x 20000, 16-bit greyscale (no data follows: a decoder
    // would allocate before it found out).
    const unsigned char header[] = {0x89, 'P',  'N', 'G', '\r', '\n', 0x1A, '\n', 0,    0, 0,
                                    13,   'I',  'H', 'D', 'R',  0,    0,    0x4E, 0x20, 0, 0,
                                    0x4E, 0x20, 16,  0,   0,    0,    0,    0,    0,    0, 0};
    std::ofstream(path, std::ios::binary | std::ios::trunc)
        .write(reinterpret_cast<const char*>(header), sizeof(header));
  }
  auto s = Open(dir);
  ASSERT_TRUE(s);
  ExpectMessageHas(s->ReadFrame(2).status(), "depth/2.png", "declares 20000x20000");
  ExpectMessageHas(dataset_io::CheckDeclaredImageSize(path, 0, 0), "20000x20000", "beyond");
  EXPECT_TRUE(s->ReadFrame(3).ok());
}

}  // namespace
}  // namespace fr
