#include "remote_server/sources/klg_log.h"

#include <cmath>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include "remote_server/sources/dataset_io.h"
#include "remote_server/sources/source_factory.h"
#include "tests/support/test_support.h"

namespace fr {
namespace {

// Records `n` frames of `uri` to a .klg and checks the replay: depth bit-exact (when the source
// depth is millimetre-representable), colour within JPEG tolerance, timestamps and poses kept.
void RoundTrip(const std::string& uri, int n, bool depth_in_mm) {
  auto source = OpenSource(uri);
  ASSERT_TRUE(source.ok()) << source.status();
  const std::string path = testing::MakeScratchDir("klg") + "/log.klg";
  std::vector<RgbdFrame> written;
  {
    auto writer = KlgWriter::Create(path, (*source)->info().intrinsics);
    ASSERT_TRUE(writer.ok()) << writer.status();
    for (int i = 0; i < n; ++i) {
      auto f = (*source)->ReadFrame(i);
      ASSERT_TRUE(f.ok()) << f.status();
      ASSERT_TRUE((*writer)->Append(*f).ok());
      written.push_back(std::move(f).value());
    }
    ASSERT_TRUE((*writer)->Close().ok());
  }
  const auto& k = (*source)->info().intrinsics;
  auto replay = OpenSource("klg:" + path + "?width=" + std::to_string(k.width) +
                           "&height=" + std::to_string(k.height));
  ASSERT_TRUE(replay.ok()) << replay.status();
  EXPECT_EQ((*replay)->info().frame_count, n);
  EXPECT_EQ((*replay)->info().intrinsics.fx, (*source)->info().intrinsics.fx);
  EXPECT_EQ((*replay)->info().has_ground_truth, (*source)->info().has_ground_truth);
  for (int i = 0; i < n; ++i) {
    auto f = (*replay)->ReadFrame(i);
    ASSERT_TRUE(f.ok()) << f.status();
    EXPECT_EQ(f->timestamp_us, written[i].timestamp_us);
    cv::Mat expected_depth = written[i].depth_m;
    if (!depth_in_mm) {  // the log stores millimetres: compare with the mm-rounded source
      expected_depth = written[i].depth_m.clone();
      expected_depth.forEach<float>([](float& d, const int*) {
        d = static_cast<float>(std::round(static_cast<double>(d) * 1000.0)) *
            static_cast<float>(1.0 / 1000.0);
      });
    }
    EXPECT_EQ(cv::norm(f->depth_m, expected_depth, cv::NORM_INF), 0.0) << "frame " << i;
    cv::Mat diff;
    cv::absdiff(f->rgb, written[i].rgb, diff);
    EXPECT_LT(cv::mean(diff)[0], 3.0) << "JPEG colour error too large at frame " << i;
    if (written[i].T_world_camera) {
      ASSERT_TRUE(f->T_world_camera.has_value());
      EXPECT_LT((f->T_world_camera->matrix() - written[i].T_world_camera->matrix()).norm(), 1e-6);
    }
  }
}

TEST(KlgLogTest, RoundTripSevenScenesIsBitExactForDepth) {
  FR_REQUIRE_DATASET(dir, "7scenes_redkitchen");
  RoundTrip("7scenes:" + dir, 5, true);
}

TEST(KlgLogTest, RoundTripSynthetic) { RoundTrip("synthetic?width=320&height=240", 4, false); }

TEST(KlgLogTest, TruncatedLogReportsTheFrame) {
  const std::string path = testing::MakeScratchDir("klg") + "/trunc.klg";
  auto source = OpenSource("synthetic?width=160&height=120");
  ASSERT_TRUE(source.ok());
  {
    auto writer = KlgWriter::Create(path, (*source)->info().intrinsics);
    ASSERT_TRUE(writer.ok());
    for (int i = 0; i < 3; ++i) ASSERT_TRUE((*writer)->Append(*(*source)->ReadFrame(i)).ok());
  }
  std::filesystem::resize_file(path, std::filesystem::file_size(path) - 100);
  SourceOptions small;
  small.width = 160;
  small.height = 120;
  auto replay = KlgSource::Open(path, small, "klg:" + path);
  ASSERT_TRUE(replay.ok()) << replay.status();
  EXPECT_EQ((*replay)->complete_frames(), 2);
  EXPECT_TRUE((*replay)->ReadFrame(1).ok());
  const auto bad = (*replay)->ReadFrame(2);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), StatusCode::kMalformed);
  EXPECT_NE(bad.status().message().find("frame 2"), std::string::npos) << bad.status();
  EXPECT_NE(bad.status().message().find("trunc.klg"), std::string::npos);
  EXPECT_NE(bad.status().message().find("truncated"), std::string::npos);
}

TEST(KlgLogTest, WrongResolutionIsReported) {
  const std::string path = testing::MakeScratchDir("klg") + "/small.klg";
  auto source = OpenSource("synthetic?width=160&height=120");
  ASSERT_TRUE(source.ok());
  {
    auto writer = KlgWriter::Create(path, (*source)->info().intrinsics);
    ASSERT_TRUE(writer.ok());
    ASSERT_TRUE((*writer)->Append(*(*source)->ReadFrame(0)).ok());
  }
  auto replay = OpenSource("klg:" + path);  // defaults to 640x480
  ASSERT_TRUE(replay.ok());
  const auto f = (*replay)->ReadFrame(0);
  ASSERT_FALSE(f.ok());
  EXPECT_NE(f.status().message().find("wrong width/height"), std::string::npos) << f.status();
}

// A colour JPEG whose frame header declares a huge image is refused from the header, before
// OpenCV would allocate it (a fuzzer's inputs made it allocate tens of MB per frame).
TEST(KlgLogTest, AJpegDeclaringAnotherSizeIsRefusedBeforeDecoding) {
  const std::string path = testing::MakeScratchDir("klg") + "/forged.klg";
  auto source = OpenSource("synthetic?width=160&height=120");
  ASSERT_TRUE(source.ok());
  {
    auto writer = KlgWriter::Create(path, (*source)->info().intrinsics);
    ASSERT_TRUE(writer.ok());
    ASSERT_TRUE((*writer)->Append(*(*source)->ReadFrame(0)).ok());
  }
  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  const std::size_t soi = bytes.find("\xff\xd8\xff");  // the JPEG, after the zlib depth
  ASSERT_NE(soi, std::string::npos);
  const std::size_t sof = bytes.find("\xff\xc0", soi);
  ASSERT_NE(sof, std::string::npos) << "the writer's JPEG has a baseline frame header";
  // Length (2), precision (1), then height and width: 3000 x 4000.
  bytes[sof + 5] = '\x0b', bytes[sof + 6] = '\xb8';
  bytes[sof + 7] = '\x0f', bytes[sof + 8] = '\xa0';
  { std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes; }
  auto replay = OpenSource("klg:" + path + "?width=160&height=120");
  ASSERT_TRUE(replay.ok()) << replay.status();
  const auto f = (*replay)->ReadFrame(0);
  ASSERT_FALSE(f.ok());
  EXPECT_NE(f.status().message().find("colour image is 4000x3000, expected 160x120"),
            std::string::npos)
      << f.status();
}

TEST(KlgLogTest, JpegDimensionsComeFromTheFrameHeader) {
  std::vector<unsigned char> jpeg;
  ASSERT_TRUE(cv::imencode(".jpg", cv::Mat(21, 37, CV_8UC3, cv::Scalar(1, 2, 3)), jpeg));
  const auto size = dataset_io::JpegDimensions(jpeg.data(), jpeg.size());
  ASSERT_TRUE(size.has_value());
  EXPECT_EQ(size->width, 37);
  EXPECT_EQ(size->height, 21);
  EXPECT_FALSE(dataset_io::JpegDimensions(jpeg.data(), 12).has_value()) << "cut before the header";
  std::vector<unsigned char> png;
  ASSERT_TRUE(cv::imencode(".png", cv::Mat(21, 37, CV_8UC3), png));
  EXPECT_FALSE(dataset_io::JpegDimensions(png.data(), png.size()).has_value());
  EXPECT_FALSE(dataset_io::JpegDimensions(nullptr, 0).has_value());
}

TEST(KlgLogTest, GarbageHeaderIsRejected) {
  const std::string path = testing::MakeScratchDir("klg") + "/garbage.klg";
  { std::ofstream(path, std::ios::binary) << "\xff\xff\xff\xff garbage"; }
  const auto s = OpenSource("klg:" + path);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().code(), StatusCode::kMalformed);
  EXPECT_NE(s.status().message().find("frame count"), std::string::npos);
}

}  // namespace
}  // namespace fr
