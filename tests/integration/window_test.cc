// The window client under a virtual X server (Xvfb, started by the test; skipped without it):
// the window shows the scene and, on top, the gaze overlay's rings.
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "tests/support/streaming_test_support.h"
#include "tests/support/test_support.h"

extern char** environ;

namespace fr {
namespace {

bool OnPath(const std::string& program) {
  const char* path = std::getenv("PATH");
  std::stringstream ss(path ? path : "");
  for (std::string dir; std::getline(ss, dir, ':');)
    if (!dir.empty() && access((dir + "/" + program).c_str(), X_OK) == 0) return true;
  return false;
}

// Xvfb on a free display number for the life of the object.
class VirtualDisplay {
 public:
  VirtualDisplay() {
    for (int n = 90 + getpid() % 100; n < 400; ++n) {
      if (std::filesystem::exists("/tmp/.X" + std::to_string(n) + "-lock")) continue;
      display_ = ":" + std::to_string(n);
      const std::string socket = "/tmp/.X11-unix/X" + std::to_string(n);
      const char* argv[] = {"Xvfb",       display_.c_str(), "-screen", "0",
                            "640x480x24", "-nolisten",      "tcp",     nullptr};
      if (posix_spawnp(&pid_, "Xvfb", nullptr, nullptr, const_cast<char* const*>(argv), environ) !=
          0) {
        pid_ = 0;
        return;
      }
      for (int i = 0; i < 100 && !std::filesystem::exists(socket); ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
      ok_ = std::filesystem::exists(socket);
      return;
    }
  }
  ~VirtualDisplay() {
    if (pid_ > 0) {
      kill(pid_, SIGTERM);
      int status = 0;
      waitpid(pid_, &status, 0);
    }
  }
  bool ok() const { return ok_; }
  const std::string& display() const { return display_; }

 private:
  pid_t pid_ = 0;
  std::string display_;
  bool ok_ = false;
};

TEST(WindowTest, TheWindowShowsTheSceneAndTheGazeOverlay) {
  if (!OnPath("Xvfb"))
    GTEST_SKIP() << "Xvfb is not installed (apt-get install xvfb): no window test";
  VirtualDisplay display;
  ASSERT_TRUE(display.ok()) << "Xvfb did not start on " << display.display();
  setenv("DISPLAY", display.display().c_str(), 1);
  // Both rasterisers: GL's splats, and the CPU's image drawn into the window, the overlay on top.
  for (const gl::Rasteriser rasteriser : {gl::Rasteriser::kGl, gl::Rasteriser::kCpu}) {
    SCOPED_TRACE(gl::RasteriserToString(rasteriser));
    testing::TestServer server(testing::kSmallScene);
    ClientAppOptions o = testing::SmallClient(server.port(), "F2");
    o.offscreen = false;
    o.width = 480;
    o.height = 400;
    o.gaze = "fixed";
    o.frames = 12;
    o.save_every = 11;
    o.view.rasteriser = rasteriser;
    o.save_frames_dir = fr::testing::MakeScratchDir("window");
    auto report = RunClient(o);
    ASSERT_TRUE(report.ok()) << report.status().ToString();
    EXPECT_EQ(report->renderer, "GLFW window");
    EXPECT_EQ(report->rasteriser, rasteriser);
    EXPECT_EQ(report->frames.size(), 12u);
    const cv::Mat bgr = cv::imread(o.save_frames_dir + "/frame_000011.png");
    ASSERT_FALSE(bgr.empty());
    ASSERT_EQ(bgr.cols, 480);
    int scene = 0, ring = 0;
    for (int v = 0; v < bgr.rows; ++v) {
      for (int u = 0; u < bgr.cols; ++u) {
        const cv::Vec3b p = bgr.at<cv::Vec3b>(v, u);  // B, G, R
        const bool background = std::abs(p[2] - 20) <= 2 && std::abs(p[1] - 20) <= 2;
        scene += !background;
        ring += p[2] > 230 && p[1] > 200 && p[0] < 40;  // the fovea's yellow ring
      }
    }
    // The sensor's 58° view fills the middle of the 110° window.
    EXPECT_GT(scene, bgr.rows * bgr.cols / 20) << "the window shows no scene";
    EXPECT_GT(ring, 30) << "no gaze overlay";
  }
}

}  // namespace
}  // namespace fr
