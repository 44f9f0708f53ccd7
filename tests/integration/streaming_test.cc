// Server and client over loopback: what arrives, how it looks, and how the server copes with
// misbehaving clients. The server runs in-process (port 0); clients use the same code as the
// user_client binary.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <thread>

#include <gtest/gtest.h>
#include <boost/asio.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "core/clock.h"
#include "core/statistics.h"
#include "remote_server/sources/source_factory.h"
#include "remote_server/streaming/stream_server.h"
#include "tests/support/streaming_test_support.h"
#include "tests/support/test_support.h"
#include "user_client/client_app.h"

namespace fr {
namespace {

using testing::kSmallScene;
using testing::SmallClient;
using testing::TestServer;

// Whether a pixel differs from the renderer's background.
bool IsCovered(const cv::Vec3b& bgr) {
  return (std::abs(bgr[2] - 20) + std::abs(bgr[1] - 20) + std::abs(bgr[0] - 26)) > 12;
}

// Fraction of pixels that differ from the renderer's background.
double CoveredFraction(const cv::Mat& bgr) {
  int covered = 0;
  for (int v = 0; v < bgr.rows; ++v) {
    for (int u = 0; u < bgr.cols; ++u) covered += IsCovered(bgr.at<cv::Vec3b>(v, u));
  }
  return static_cast<double>(covered) / (bgr.rows * bgr.cols);
}

class StreamModeTest : public ::testing::TestWithParam<proto::StreamMode> {};

TEST_P(StreamModeTest, SyntheticFramesArriveCompleteAndRender) {
  TestServer server(kSmallScene);
  ClientAppOptions o = SmallClient(server.port(), "F2", GetParam());
  o.frames = 6;
  o.assembly_deadline_ms = testing::kWholeFrameDeadlineMs;
  o.save_frames_dir = testing::MakeScratchDir("render");
  int checked = 0;
  o.on_decoded = [&](const DecodedFrame& f) {
    EXPECT_TRUE(f.complete);
    EXPECT_EQ(f.region_count, 5);  // F2: fovea, para, peri, near peripheral, rest
    EXPECT_EQ(f.failed_regions(), 0);
    for (const auto& r : f.regions)
      EXPECT_EQ(r.cloud.size(), r.declared_points) << "region " << r.index;
    ++checked;
  };
  auto report = RunClient(o);
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_EQ(report->summary.frames_rendered, 6u);
  EXPECT_EQ(report->summary.frames_partial, 0u);
  EXPECT_EQ(checked, 6);
  EXPECT_GT(report->summary.points_per_frame.median, 1000.0);
  EXPECT_GT(report->summary.rx_bytes, 10000u);
  const cv::Mat image = cv::imread(o.save_frames_dir + "/frame_000005.png");
  ASSERT_FALSE(image.empty());
  EXPECT_GT(CoveredFraction(image), 0.05) << "the off-screen render is empty";
}

INSTANTIATE_TEST_SUITE_P(Modes, StreamModeTest,
                         ::testing::Values(proto::StreamMode::kSingle,
                                           proto::StreamMode::kParallel),
                         [](const auto& param_info) {
                           return std::string(proto::StreamModeToString(param_info.param));
                         });

// Issue 37 L8: the per-frame list is bounded; the summary still covers every frame.
TEST(StreamingTest, ThePerFrameListIsBoundedAndTheSummaryCoversEveryFrame) {
  TestServer server(kSmallScene);
  ClientAppOptions o = SmallClient(server.port(), "F2");
  o.render = false;
  o.frames = 8;
  o.max_frame_records = 3;
  auto report = RunClient(o);
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_EQ(report->frames.size(), 3u);
  EXPECT_EQ(report->frame_records_dropped, 5u);
  EXPECT_EQ(report->summary.frames_rendered, 8u);
  EXPECT_EQ(report->summary.points_per_frame.n, 8u);
}

TEST(StreamingTest, SaveVideoPlaysTheRunAsItWasShown) {
  TestServer server(kSmallScene);
  ClientAppOptions o = SmallClient(server.port(), "F2");
  o.frames = 12;
  o.save_video = testing::MakeScratchDir("video") + "/run.mp4";
  auto report = RunClient(o);
  ASSERT_TRUE(report.ok()) << report.status();
  ASSERT_EQ(report->frames.size(), 12u);
  cv::VideoCapture capture(o.save_video, cv::CAP_FFMPEG);
  ASSERT_TRUE(capture.isOpened()) << o.save_video;
  std::vector<cv::Mat> frames;
  for (cv::Mat f; capture.read(f);) frames.push_back(f.clone());
  // One video frame per 1/30 s of the run: at least one per distinct display slot, at most the
  // run's length in slots (plus the first).
  const double shown_s = report->frames.back().rendered_at_s - report->frames.front().rendered_at_s;
  EXPECT_GE(frames.size(), 2u);
  EXPECT_LE(frames.size(), static_cast<std::size_t>(shown_s * 30.0 + 2.0));
  ASSERT_FALSE(frames.empty());
  EXPECT_EQ(frames.back().cols, o.width);
  EXPECT_EQ(frames.back().rows, o.height);
  EXPECT_GT(CoveredFraction(frames.back()), 0.05) << "the video shows no scene";
}

TEST(StreamingTest, IclNuimFramesArrive) {
  FR_REQUIRE_DATASET(dir, "icl_nuim_livingroom1");
  TestServer server("icl:" + dir);
  for (auto mode : {proto::StreamMode::kSingle, proto::StreamMode::kParallel}) {
    ClientAppOptions o = SmallClient(server.port(), "F1", mode);
    o.frames = 4;
    o.assembly_deadline_ms = testing::kWholeFrameDeadlineMs;
    o.on_decoded = [](const DecodedFrame& f) {
      EXPECT_TRUE(f.complete);
      EXPECT_EQ(f.failed_regions(), 0);
      for (const auto& r : f.regions) EXPECT_EQ(r.cloud.size(), r.declared_points);
    };
    auto report = RunClient(o);
    ASSERT_TRUE(report.ok()) << report.status();
    EXPECT_EQ(report->summary.frames_rendered, 4u);
    EXPECT_GT(report->summary.points_per_frame.median, 20000.0);  // of ~300k valid pixels
  }
}

// A static scene seen from a fixed head: inside the foveal cone the F2 render matches FREF's.
TEST(StreamingTest, FovealRegionOfF2MatchesTheReferenceRender) {
  TestServer server("synthetic:room-static?width=320&height=240&frames=1");
  cv::Mat images[2];
  const char* conditions[2] = {"F2", "FREF"};
  for (int i = 0; i < 2; ++i) {
    ClientAppOptions o = SmallClient(server.port(), conditions[i]);
    // The last of several frames: the first may still be foveated for the server's default gaze
    // when the client's first Gaze message arrives late (sanitizer builds are slow).
    o.frames = 8;
    o.save_frames_dir = testing::MakeScratchDir(conditions[i]);
    o.save_every = 1;
    auto report = RunClient(o);
    ASSERT_TRUE(report.ok()) << report.status();
    images[i] = cv::imread(o.save_frames_dir + "/frame_000007.png");
    ASSERT_FALSE(images[i].empty());
  }
  // The gaze looks straight ahead: the fovea is a disc at the image centre of radius
  // tan(5°) / tan(55°) · h/2 (110° vertical field of view). Compare inside 80 % of it.
  const int h = images[0].rows, w = images[0].cols;
  const double r_fovea = std::tan(5 * M_PI / 180) / std::tan(55 * M_PI / 180) * h / 2;
  double inside = 0, outside = 0;
  int n_in = 0, n_out = 0;
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const double r = std::hypot(u - (w - 1) / 2.0, v - (h - 1) / 2.0);
      const cv::Vec3b a = images[0].at<cv::Vec3b>(v, u), b = images[1].at<cv::Vec3b>(v, u);
      const double d =
          (std::abs(a[0] - b[0]) + std::abs(a[1] - b[1]) + std::abs(a[2] - b[2])) / 3.0;
      if (r < 0.8 * r_fovea) {
        inside += d, ++n_in;
      } else if (r > 3 * r_fovea && IsCovered(b)) {  // the periphery where FREF shows the room
        outside += d, ++n_out;
      }
    }
  }
  inside /= std::max(n_in, 1);
  outside /= std::max(n_out, 1);
  EXPECT_GT(n_in, 50);
  EXPECT_GT(n_out, 1000) << "too little of the room in the periphery to compare";
  EXPECT_LT(inside, 3.0) << "foveal difference F2 vs FREF";
  EXPECT_GT(outside, inside) << "the periphery should differ more than the fovea";
}

// Map mode (ground-truth poses) on a static scene from a fixed head: the client's block map
// (delta streaming) looks like the whole-map F1 stream inside the fovea, its map grows to the
// whole scene, and once it is built the frames are tiny.
TEST(StreamingTest, DeltaMapStreamMatchesTheFullMapInsideTheFovea) {
  cv::Mat images[2];
  std::optional<ClientReport> reports[2];
  for (int delta = 0; delta < 2; ++delta) {
    SceneProducerOptions p = TestServer::Looped(30.0);
    p.scene = SceneMode::kMap;
    p.fusion.pose = recon::PoseMode::kGroundTruth;
    p.map_blocks = delta == 1;
    TestServer server("synthetic:room-static?width=320&height=240&frames=1", p);
    ClientAppOptions o = SmallClient(server.port(), "F1");
    // The map's surfels become stable over the first ten frames and keep joining the stable map
    // for a few dozen more (each re-fusion raises their confidence).
    o.frames = 60;
    o.save_frames_dir = testing::MakeScratchDir(delta ? "delta" : "full");
    o.save_every = 1;
    auto report = RunClient(o);
    ASSERT_TRUE(report.ok()) << report.status();
    images[delta] = cv::imread(o.save_frames_dir + "/frame_000059.png");
    ASSERT_FALSE(images[delta].empty());
    reports[delta] = std::move(report).value();
  }
  const ClientSummary& full = reports[0]->summary;
  const ClientSummary& delta = reports[1]->summary;
  EXPECT_FALSE(full.map_delta);
  ASSERT_TRUE(delta.map_delta);
  EXPECT_EQ(delta.map_resyncs, 0u);
  EXPECT_EQ(delta.frames_partial, 0u);
  EXPECT_EQ(delta.late_chunks, 0u) << "a map frame was handed on before all of it arrived";
  // The last fifteen frames: the map is built and the head still, so little is sent.
  double delta_bytes = 0, full_bytes = 0;
  for (int i = 45; i < 60; ++i) {
    delta_bytes += reports[1]->frames[i].payload_bytes;
    full_bytes += reports[0]->frames[i].payload_bytes;
  }
  EXPECT_LT(delta_bytes, 0.1 * full_bytes);
  EXPECT_GT(reports[1]->frames.back().map_points, reports[0]->frames.back().points / 2);
  // The map's surfels overlap on each surface, so which of two coplanar surfels wins a pixel
  // depends on the drawing order (regions vs blocks): colours differ slightly at many pixels.
  // Missing or thinned foveal data would differ visibly (> 25 grey levels) at many.
  const int h = images[0].rows, w = images[0].cols;
  const double r_fovea = std::tan(5 * M_PI / 180) / std::tan(55 * M_PI / 180) * h / 2;
  double inside = 0;
  int n_in = 0, covered = 0, visible = 0;
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      if (std::hypot(u - (w - 1) / 2.0, v - (h - 1) / 2.0) >= 0.8 * r_fovea) continue;
      const cv::Vec3b a = images[0].at<cv::Vec3b>(v, u), b = images[1].at<cv::Vec3b>(v, u);
      const double d =
          (std::abs(a[0] - b[0]) + std::abs(a[1] - b[1]) + std::abs(a[2] - b[2])) / 3.0;
      inside += d;
      visible += d > 25.0;
      ++n_in;
      covered += IsCovered(a);
    }
  }
  EXPECT_GT(n_in, 50);
  EXPECT_GT(covered, n_in / 2) << "the full map should cover the fovea";
  EXPECT_LT(inside / std::max(n_in, 1), 6.0) << "foveal difference delta vs full map";
  EXPECT_LT(visible, std::max(1, n_in / 30)) << "pixels that differ visibly in the fovea";
}

// Raw mode's shared blocks (remote_server --raw-stream blocks) against the thesis' per-client
// regions, F2 on a looped static frame from a fixed head: the same inside the fovea, and once
// the client holds the frame's blocks nothing more is sent while the regions are re-sent.
TEST(StreamingTest, RawBlockStreamMatchesTheRegionStreamInsideTheFovea) {
  cv::Mat images[2];
  std::optional<ClientReport> reports[2];
  for (int blocks = 0; blocks < 2; ++blocks) {
    SceneProducerOptions p = TestServer::Looped(30.0);
    p.map_blocks = blocks == 1;
    // The encode budget (DeltaFrameBuilderTest) spreads the first frame's blocks over as many
    // frames as the machine is slow (under ASan, over more than ten); unbounded here, so that
    // frames 10-19 see the client holding the whole frame on any machine.
    StreamServerOptions unbounded;
    unbounded.delta_map.encode_share_of_frame = 0.0;
    TestServer server("synthetic:room-static?width=320&height=240&frames=1", p, unbounded);
    ClientAppOptions o = SmallClient(server.port(), "F2");
    o.frames = 20;
    o.save_frames_dir = testing::MakeScratchDir(blocks ? "raw-blocks" : "raw-regions");
    o.save_every = 1;
    auto report = RunClient(o);
    ASSERT_TRUE(report.ok()) << report.status();
    images[blocks] = cv::imread(o.save_frames_dir + "/frame_000019.png");
    ASSERT_FALSE(images[blocks].empty());
    reports[blocks] = std::move(report).value();
  }
  EXPECT_FALSE(reports[0]->summary.map_delta);
  ASSERT_TRUE(reports[1]->summary.map_delta);
  // On a loaded machine a frame can miss the client's deadline; its map then resyncs (sends
  // everything again) once or twice, which the medians below see through.
  EXPECT_LE(reports[1]->summary.map_resyncs, 2u);
  std::vector<double> block_bytes, region_bytes;
  for (int i = 10; i < 20; ++i) {
    block_bytes.push_back(reports[1]->frames[i].payload_bytes);
    region_bytes.push_back(reports[0]->frames[i].payload_bytes);
  }
  std::sort(block_bytes.begin(), block_bytes.end());
  std::sort(region_bytes.begin(), region_bytes.end());
  EXPECT_GT(region_bytes[5], 0.0);
  EXPECT_LT(block_bytes[5], 0.05 * region_bytes[5]) << "median bytes of frames 10-19";
  const int h = images[0].rows, w = images[0].cols;
  const double r_fovea = std::tan(5 * M_PI / 180) / std::tan(55 * M_PI / 180) * h / 2;
  double inside = 0;
  int n_in = 0, covered = 0, visible = 0;
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      if (std::hypot(u - (w - 1) / 2.0, v - (h - 1) / 2.0) >= 0.8 * r_fovea) continue;
      const cv::Vec3b a = images[0].at<cv::Vec3b>(v, u), b = images[1].at<cv::Vec3b>(v, u);
      const double d =
          (std::abs(a[0] - b[0]) + std::abs(a[1] - b[1]) + std::abs(a[2] - b[2])) / 3.0;
      inside += d;
      visible += d > 25.0;
      ++n_in;
      covered += IsCovered(a);
    }
  }
  EXPECT_GT(n_in, 50);
  EXPECT_GT(covered, n_in / 2) << "the region stream should cover the fovea";
  EXPECT_LT(inside / std::max(n_in, 1), 3.0) << "foveal difference raw blocks vs regions";
  EXPECT_LT(visible, std::max(1, n_in / 30)) << "pixels that differ visibly in the fovea";
}

// A rendering client slower than the source (here 10 frames/s against a 30 Hz scene with a
// moving ball): delta frames are never dropped, so the client applies every map frame already
// waiting and renders only the newest. Without that catch-up it renders each in turn and shows
// a frame that waited behind the ones before it.
TEST(StreamingTest, ASlowRenderingClientCatchesUpOnRawBlocks) {
  SceneProducerOptions p = TestServer::Looped(30.0);
  p.map_blocks = true;
  TestServer server(kSmallScene, p);
  // First a client that keeps up: the pipeline's own latency on this machine.
  ClientAppOptions fast = SmallClient(server.port(), "F2");
  fast.frames = 15;
  auto baseline = RunClient(fast);
  ASSERT_TRUE(baseline.ok()) << baseline.status();
  ClientAppOptions o = SmallClient(server.port(), "F2");
  o.frames = 15;
  o.on_rendered = [](int, ClientSession&) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  };
  auto report = RunClient(o);
  ASSERT_TRUE(report.ok()) << report.status();
  const ClientSummary& s = report->summary;
  ASSERT_TRUE(s.map_delta);
  ASSERT_EQ(s.frames_rendered, 15u);
  // Frames queue only where they arrive faster than this client shows them: with the source at
  // its 30 Hz about two of every three are skipped (~20 of 35); a sanitizer build's slower
  // pipeline may deliver hardly faster than 10 frames/s. Without catch-up: none, at any rate.
  const double arriving = baseline->summary.frames_rendered / baseline->summary.wall_s;
  const double shown = s.frames_rendered / s.wall_s;
  if (arriving > 1.5 * shown) {
    EXPECT_GE(s.map_frames_caught_up, 3u) << arriving << " frames/s arrive, " << shown << " shown";
  } else {
    std::printf(
        "frames arrive at %.1f/s, shown at %.1f/s: too slow here to queue; catch-up "
        "count not checked\n",
        arriving, shown);
  }
  EXPECT_LE(s.map_resyncs, 1u);
  // What is shown is the newest frame that arrived during the last render interval: older than
  // the fast client's by part of that interval (measured: ~20 ms at 10 frames/s shown), not by
  // the two or three intervals a frame queued behind others waits without catch-up (~230 ms).
  // The interval is the slow client's own: under ThreadSanitizer it shows 3 frames/s, and a
  // frame that arrived at the start of a 320 ms interval is 320 ms old when it is shown.
  const double render_interval_ms = 1000.0 / shown;
  EXPECT_LT(s.e2e_ms.median,
            baseline->summary.e2e_ms.median + std::max(150.0, 1.25 * render_interval_ms))
      << "fast client's e2e median " << baseline->summary.e2e_ms.median << " ms, "
      << render_interval_ms << " ms between renders";
}

// Drives a ClientSession directly, returning the mean direction (from the eye) of the fovea
// region's points of each frame received after `skip` frames.
struct FoveaProbe {
  FrameAssembler assembler{100.0};
  std::unique_ptr<FixedGazeSource> gaze;  // outlives the session (destroyed after it)
  std::unique_ptr<ClientSession> session;
  DecoderPool decoder{2};
  Eigen::Vector3f eye = Eigen::Vector3f::Zero();

  Status Connect(std::uint16_t port, const std::string& condition) {
    ClientSessionOptions o;
    o.port = port;
    o.hello.client_name = "probe";
    o.hello.condition = condition;
    session = std::make_unique<ClientSession>(o, &assembler);
    return session->Connect();
  }
  Eigen::Isometry3f Head() const {
    Eigen::Matrix4f m;
    for (int i = 0; i < 16; ++i) m(i / 4, i % 4) = session->welcome().initial_view[i];
    Eigen::Isometry3f T;
    T.matrix() = m;
    return T;
  }
  // Next frame's fovea direction (unit, world), or nullopt.
  std::optional<Eigen::Vector3f> NextFoveaDirection() {
    auto f = assembler.WaitPop(3000);
    if (!f) return std::nullopt;
    DecodedFrame d;
    decoder.Decode(*f, &d);
    for (const auto& r : d.regions) {
      if (r.index != 0 || r.cloud.empty()) continue;
      Eigen::Vector3f mean = Eigen::Vector3f::Zero();
      for (const auto& p : r.cloud.positions) mean += (p - eye).normalized();
      return mean.normalized();
    }
    return Eigen::Vector3f::Zero();
  }
};

double AngleDeg(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0f, 1.0f)) * 180.0 / M_PI;
}

TEST(StreamingTest, DenseRegionFollowsAGazeJumpWithinAFewFrames) {
  TestServer server("synthetic:room-static?width=320&height=240&frames=1");
  FoveaProbe probe;
  ASSERT_TRUE(probe.Connect(server.port(), "F2").ok());
  const Eigen::Isometry3f head = probe.Head();
  probe.eye = head.translation();
  probe.gaze = std::make_unique<FixedGazeSource>(head, -15.0f, 0.0f);
  FixedGazeSource& gaze = *probe.gaze;
  probe.session->StartGaze(&gaze);
  // Settle on the first direction.
  std::optional<Eigen::Vector3f> dir;
  for (int i = 0; i < 8; ++i) dir = probe.NextFoveaDirection();
  ASSERT_TRUE(dir.has_value());
  EXPECT_LT(AngleDeg(*dir, gaze.Sample(0).direction), 5.0);
  gaze.SetAngles(15.0f, 5.0f);  // a 30° saccade
  const Eigen::Vector3f target = gaze.Sample(0).direction;
  int frames_until_follow = -1;
  for (int i = 0; i < 10; ++i) {
    dir = probe.NextFoveaDirection();
    ASSERT_TRUE(dir.has_value());
    if (AngleDeg(*dir, target) < 5.0) {
      frames_until_follow = i + 1;
      break;
    }
  }
  EXPECT_GE(frames_until_follow, 1) << "the fovea never moved to the new gaze";
  EXPECT_LE(frames_until_follow, 4);
}

TEST(StreamingTest, TwoClientsWithDifferentGazesGetTheirOwnFoveation) {
  TestServer server("synthetic:room-static?width=320&height=240&frames=1");
  FoveaProbe left, right;
  ASSERT_TRUE(left.Connect(server.port(), "F2").ok());
  ASSERT_TRUE(right.Connect(server.port(), "F1").ok());
  left.eye = right.eye = left.Head().translation();
  left.gaze = std::make_unique<FixedGazeSource>(left.Head(), -20.0f, 0.0f);
  right.gaze = std::make_unique<FixedGazeSource>(right.Head(), 20.0f, 0.0f);
  const FixedGazeSource& gaze_left = *left.gaze;
  const FixedGazeSource& gaze_right = *right.gaze;
  left.session->StartGaze(&gaze_left);
  right.session->StartGaze(&gaze_right);
  std::optional<Eigen::Vector3f> l, r;
  for (int i = 0; i < 8; ++i) {
    l = left.NextFoveaDirection();
    r = right.NextFoveaDirection();
  }
  ASSERT_TRUE(l && r);
  EXPECT_LT(AngleDeg(*l, gaze_left.Sample(0).direction), 5.0);
  EXPECT_LT(AngleDeg(*r, gaze_right.Sample(0).direction), 5.0);
  EXPECT_GT(AngleDeg(*l, *r), 30.0);
  EXPECT_EQ(server.server().active_sessions(), 2u);
}

TEST(StreamingTest, ConditionSwitchesAtRunTime) {
  TestServer server(kSmallScene);
  ClientAppOptions o = SmallClient(server.port(), "F2");
  o.render = false;
  o.frames = 30;
  std::vector<int> region_counts;
  o.on_decoded = [&](const DecodedFrame& f) { region_counts.push_back(f.region_count); };
  o.on_rendered = [](int rendered, ClientSession& s) {
    if (rendered == 5) s.SetCondition("F0");
  };
  auto report = RunClient(o);
  ASSERT_TRUE(report.ok()) << report.status();
  ASSERT_GE(region_counts.size(), 20u);
  EXPECT_EQ(region_counts.front(), 5);
  EXPECT_EQ(region_counts.back(), 1);
}

// A client that sends Hello and then never reads: the server keeps one frame in flight and one
// waiting, replaces the waiting one, and its queues stay bounded while frames are dropped.
TEST(StreamingTest, AClientThatStopsReadingDoesNotGrowTheServersMemory) {
  StreamServerOptions options;
  options.write_timeout_s = 60.0;
  options.encoder.codec = codec::CodecId::kRaw;  // 76,800 points x 15 B: fills socket buffers fast
  TestServer server("synthetic?width=320&height=240", 30.0, options);
  boost::asio::io_context io;
  boost::asio::ip::tcp::socket socket(io);
  socket.connect({boost::asio::ip::make_address("127.0.0.1"), server.port()});
  socket.set_option(boost::asio::socket_base::receive_buffer_size(4096));
  proto::Hello hello;
  hello.client_name = "stalled";
  hello.condition = "FREF";
  std::vector<std::uint8_t> bytes;
  proto::EncodeMessage(hello, &bytes);
  boost::asio::write(socket, boost::asio::buffer(bytes));
  // Until the kernel's buffers are full nothing is dropped; then every new frame replaces the
  // waiting one. Watch for up to 30 s (sanitizer builds are slow) until 10 frames were dropped.
  std::size_t worst = 0;
  StreamServerStats stats;
  for (int i = 0; i < 300 && stats.frames_dropped < 10; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    worst = std::max(worst, server.server().queued_bytes());
    stats = server.server().stats();
  }
  const std::size_t frame_bytes = 76800 * 15 + 5 * 100;
  EXPECT_LE(worst, 2 * frame_bytes) << "queued bytes grew to " << worst;
  EXPECT_GE(stats.frames_dropped, 10u);
  // The server still serves others.
  ClientAppOptions o = SmallClient(server.port(), "F1");
  o.render = false;
  o.frames = 3;
  auto report = RunClient(o);
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_EQ(report->summary.frames_rendered, 3u);
}

TEST(StreamingTest, MalformedBytesDropThatClientOnly) {
  TestServer server(kSmallScene);
  boost::asio::io_context io;
  boost::asio::ip::tcp::socket socket(io);
  socket.connect({boost::asio::ip::make_address("127.0.0.1"), server.port()});
  const std::string garbage = "GET / HTTP/1.1\r\nHost: x\r\n\r\n";
  boost::asio::write(socket, boost::asio::buffer(garbage));
  // The server answers with a Bye naming the problem and closes.
  std::vector<std::uint8_t> answer(4096);
  boost::system::error_code ec;
  std::size_t got = 0;
  while (!ec && got < answer.size()) {
    got += socket.read_some(boost::asio::buffer(answer.data() + got, answer.size() - got), ec);
  }
  EXPECT_EQ(ec, boost::asio::error::eof);
  proto::MessageParser parser;
  parser.Append(answer.data(), got);
  auto bye = parser.Next();
  ASSERT_TRUE(bye.ok()) << bye.status();
  ASSERT_TRUE(std::holds_alternative<proto::Bye>(*bye));
  EXPECT_NE(std::get<proto::Bye>(*bye).reason.find("bad magic"), std::string::npos);
  // Others are unaffected.
  ClientAppOptions o = SmallClient(server.port(), "F3");
  o.render = false;
  o.frames = 3;
  auto report = RunClient(o);
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_EQ(report->summary.frames_rendered, 3u);
}

TEST(StreamingTest, BadConditionAndBadTokenAreRefusedWithAReason) {
  StreamServerOptions options;
  options.auth_tokens = net::AuthTokenTable::Shared("sesame-sesame-sesame");
  TestServer server(kSmallScene, 30.0, options);
  FrameAssembler assembler;
  ClientSessionOptions o;
  o.port = server.port();
  o.hello.auth_token = "wrong";
  ClientSession wrong(o, &assembler);
  const Status s = wrong.Connect();
  EXPECT_EQ(s.code(), StatusCode::kUnavailable);
  EXPECT_NE(s.message().find("authentication failed"), std::string::npos) << s;
  o.hello.auth_token = "sesame-sesame-sesame";
  o.hello.condition = "F7";
  ClientSession bad(o, &assembler);
  const Status c = bad.Connect();
  EXPECT_NE(c.message().find("F7"), std::string::npos) << c;
  o.hello.condition = "F1";
  ClientSession good(o, &assembler);
  EXPECT_TRUE(good.Connect().ok());
}

TEST(ObjectStreamingTest, ObjectLabelsArriveAndAFilteredObjectNeverReachesTheClient) {
  TestServer server("synthetic:room", 30.0, {}, objects::ObjectPipelineOptions{});
  // 1. Unfiltered: the object conditions label every chunk; GEOM has no background.
  std::set<std::uint32_t> ids;
  std::map<std::uint32_t, int> frames_with_id;
  std::set<std::uint8_t> kinds;
  auto all = SmallClient(server.port(), "MERG_FOV");
  all.render = false;
  all.frames = 8;
  all.on_decoded = [&](const DecodedFrame& f) {
    std::set<std::uint32_t> in_frame;
    for (const auto& r : f.regions) {
      if (r.cloud.empty()) continue;
      ids.insert(r.object.id);
      in_frame.insert(r.object.id);
      kinds.insert(r.object.kind);
    }
    for (std::uint32_t id : in_frame) ++frames_with_id[id];
  };
  auto report = RunClient(all);
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_EQ(report->summary.frames_rendered, 8u);
  EXPECT_GE(ids.size(), 4u);  // table parts, boxes, walls, floor
  EXPECT_FALSE(kinds.count(0)) << "MERG streams no background";
  EXPECT_TRUE(kinds.count(static_cast<std::uint8_t>(objects::ObjectKind::kStructure)));
  EXPECT_FALSE(report->summary.objects.empty());
  // 2. Drop background and structure: neither arrives, the other objects still do.
  std::size_t received = 0, forbidden = 0;
  auto filtered = SmallClient(server.port(), "REF");
  filtered.render = false;
  filtered.frames = 8;
  filtered.session.hello.object_filter = "drop:background,structure";
  filtered.on_decoded = [&](const DecodedFrame& f) {
    for (const auto& r : f.regions) {
      const auto kind = static_cast<objects::ObjectKind>(r.object.kind);
      if (kind == objects::ObjectKind::kBackground || kind == objects::ObjectKind::kStructure) {
        forbidden += r.cloud.size();
      } else {
        received += r.cloud.size();
      }
    }
  };
  report = RunClient(filtered);
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_EQ(forbidden, 0u);
  EXPECT_GT(received, 1000u);
  // 3. One object of interest: only its id arrives.
  // The object seen in most frames, so that it is in view for the next client too.
  ASSERT_FALSE(frames_with_id.empty());
  const std::uint32_t chosen =
      std::max_element(frames_with_id.begin(), frames_with_id.end(),
                       [](const auto& a, const auto& b) { return a.second < b.second; })
          ->first;
  std::set<std::uint32_t> only_ids;
  auto single = SmallClient(server.port(), "FOV");
  single.render = false;
  single.frames = 5;
  single.session.hello.object_filter = "only:" + std::to_string(chosen);
  single.on_decoded = [&](const DecodedFrame& f) {
    for (const auto& r : f.regions) {
      if (!r.cloud.empty()) only_ids.insert(r.object.id);
    }
  };
  report = RunClient(single);
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_EQ(only_ids, std::set<std::uint32_t>{chosen});  // it arrives, and nothing else
  if (!only_ids.empty()) {
    EXPECT_EQ(*only_ids.begin(), chosen);
  }
}

TEST(ObjectStreamingTest, ObjectConditionsNeedTheServersObjectLayer) {
  TestServer server(kSmallScene);
  FrameAssembler assembler;
  ClientSessionOptions o;
  o.port = server.port();
  o.hello.condition = "SEMA_FOV";
  ClientSession session(o, &assembler);
  const Status s = session.Connect();
  EXPECT_EQ(s.code(), StatusCode::kUnavailable);
  EXPECT_NE(s.message().find("--objects"), std::string::npos) << s;
}

TEST(StreamingTest, StatsJsonHoldsWhatScriptsRead) {
  TestServer server(kSmallScene);
  ClientAppOptions o = SmallClient(server.port(), "F1");
  o.frames = 4;
  o.stats_json = testing::MakeScratchDir("stats") + "/stats.json";
  auto report = RunClient(o);
  ASSERT_TRUE(report.ok()) << report.status();
  std::ifstream in(o.stats_json);
  const nlohmann::json j = nlohmann::json::parse(in);
  for (const char* key : {"frames_rendered", "frames_partial", "frames_dropped", "e2e_ms",
                          "stage_ms", "rx_bytes_per_s", "points_per_frame"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["frames_rendered"], 4);
  EXPECT_GT(j["e2e_ms"]["median"].get<double>(), 0.0);
  EXPECT_GT(j["e2e_ms"]["p95"].get<double>(), 0.0);
  // Capture to photon is e2e plus the server's conversion, frame by frame.
  const auto& frames = j["frames"];
  ASSERT_EQ(frames.size(), 4u);
  std::vector<double> with_conversion;
  for (const auto& f : frames) {
    EXPECT_GT(f["stage_ms"]["conversion_server"].get<double>(), 0.0);
    with_conversion.push_back(f["e2e_ms"].get<double>() +
                              f["stage_ms"]["conversion_server"].get<double>());
  }
  EXPECT_NEAR(j["capture_to_photon_ms"]["median"].get<double>(), Summarise(with_conversion).median,
              1e-3);
  EXPECT_GT(j["capture_to_photon_ms"]["median"].get<double>(), j["e2e_ms"]["median"].get<double>());
  EXPECT_GT(j["points_per_frame"]["median"].get<double>(), 0.0);
  EXPECT_TRUE(j["stage_ms"].contains("encoding"));
  EXPECT_TRUE(j["stage_ms"].contains("rendering"));
  // Bandwidth is the socket's bytes over the wall time.
  EXPECT_NEAR(j["rx_bytes_per_s"].get<double>(),
              j["rx_bytes"].get<double>() / j["wall_s"].get<double>(), 1e-6);
}

}  // namespace
}  // namespace fr
