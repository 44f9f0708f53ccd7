// An in-process server (a source, its SceneProducer and a StreamServer on a free loopback port)
// and a small off-screen client configuration, shared by the streaming integration tests.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <thread>

#include <gtest/gtest.h>
#include <opencv2/core/utility.hpp>

#include "remote_server/sources/source_factory.h"
#include "remote_server/streaming/stream_server.h"
#include "user_client/client_app.h"

namespace fr::testing {

#if defined(__SANITIZE_THREAD__)
// ThreadSanitizer cannot see the synchronisation inside TBB, OpenCV's parallel backend, so the
// work its threads do for the project (and the stack slots they read) shows as races: under
// TSan, OpenCV runs serially and only the project's own threads are checked.
inline const bool kOpenCvSerialUnderTsan = [] {
  cv::setNumThreads(0);
  return true;
}();
#endif

class TestServer {
 public:
  explicit TestServer(const std::string& uri, double rate_hz = 30.0,
                      StreamServerOptions options = {},
                      std::optional<objects::ObjectPipelineOptions> objects = std::nullopt)
      : TestServer(uri, Looped(rate_hz), std::move(options), std::move(objects)) {}
  // With the producer's options (e.g. map mode); playback as given.
  TestServer(const std::string& uri, SceneProducerOptions p, StreamServerOptions options = {},
             std::optional<objects::ObjectPipelineOptions> objects = std::nullopt) {
    auto source = OpenSource(uri);
    EXPECT_TRUE(source.ok()) << source.status();
    producer_ = std::make_unique<SceneProducer>(std::move(source).value(), p);
    if (objects) {
      auto pipeline = objects::ObjectPipeline::Create(*objects);
      EXPECT_TRUE(pipeline.ok()) << pipeline.status();
      producer_->SetObjectPipeline(std::move(pipeline).value());
    }
    producer_->Start();
    for (int i = 0; i < 500 && producer_->frames_published() == 0; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    server_ = std::make_unique<StreamServer>(producer_.get(), options);
    start_status_ = server_->Start();
    EXPECT_TRUE(start_status_.ok()) << start_status_;
  }
  ~TestServer() {
    server_->Stop();
    producer_->Stop();
  }
  std::uint16_t port() const { return server_->port(); }
  StreamServer& server() { return *server_; }
  SceneProducer& producer() { return *producer_; }
  const Status& start_status() const { return start_status_; }
  static SceneProducerOptions Looped(double rate_hz) {
    SceneProducerOptions p;
    p.playback.rate_hz = rate_hz;
    p.playback.loop = true;
    return p;
  }

 private:
  std::unique_ptr<SceneProducer> producer_;
  std::unique_ptr<StreamServer> server_;
  Status start_status_;
};

inline ClientAppOptions SmallClient(std::uint16_t port, const std::string& condition,
                                    proto::StreamMode mode = proto::StreamMode::kSingle) {
  ClientAppOptions o;
  o.session.port = port;
  o.session.hello.client_name = "test";
  o.session.hello.condition = condition;
  o.session.hello.stream_mode = mode;
  o.width = 360;
  o.height = 400;
  o.timeout_s = 30.0;
  o.stats_per_frame = true;
  return o;
}

// For tests that check every frame arrives whole: the stream is under test, not the client's
// assembly deadline. A sanitized build can take longer than the default 100 ms between a
// frame's first and last chunk (seen under TSan, single stream, TLS), and the frame is then
// handed on partial.
inline constexpr double kWholeFrameDeadlineMs = 5000.0;

inline const char* kSmallScene = "synthetic?width=320&height=240";

}  // namespace fr::testing
