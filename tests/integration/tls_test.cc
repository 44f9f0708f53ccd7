// TLS on every connection (control and data), the mismatches between TLS and plain peers, and
// the client binary's exit status (success only when it stopped itself or the stream ended).
#include <spawn.h>
#include <sys/wait.h>

#include <fstream>

#include <gtest/gtest.h>

#include "net/tls.h"
#include "tests/support/net_test_support.h"
#include "tests/support/streaming_test_support.h"
#include "tests/support/test_support.h"

extern char** environ;

namespace fr {
namespace {

using testing::kSmallScene;
using testing::SmallClient;
using testing::TestServer;

StreamServerOptions TlsServerOptions(const testing::TlsFiles& files) {
  StreamServerOptions o;
  o.tls = testing::ValueOrDie(net::MakeServerTlsContext({files.certificate, files.key}),
                              "server TLS context");
  return o;
}

class TlsModeTest : public ::testing::TestWithParam<proto::StreamMode> {};

TEST_P(TlsModeTest, FramesArriveOverTls) {
  const auto files = testing::MakeSelfSignedCertificate();
  TestServer server(kSmallScene, 30.0, TlsServerOptions(files));
  ClientAppOptions o = SmallClient(server.port(), "F2", GetParam());
  auto ctx = net::MakeClientTlsContext({files.certificate});
  ASSERT_TRUE(ctx.ok()) << ctx.status();
  o.session.tls = *ctx;
  o.render = false;
  o.frames = 5;
  o.assembly_deadline_ms = testing::kWholeFrameDeadlineMs;
  o.on_decoded = [](const DecodedFrame& f) {
    EXPECT_TRUE(f.complete);
    EXPECT_EQ(f.failed_regions(), 0);
  };
  auto report = RunClient(o);
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_TRUE(report->ok()) << report->close_reason;
  EXPECT_EQ(report->summary.frames_rendered, 5u);
  EXPECT_GT(report->summary.points_per_frame.median, 1000.0);
}

INSTANTIATE_TEST_SUITE_P(Modes, TlsModeTest,
                         ::testing::Values(proto::StreamMode::kSingle,
                                           proto::StreamMode::kParallel),
                         [](const auto& param_info) {
                           return std::string(proto::StreamModeToString(param_info.param));
                         });

TEST(TlsTest, APlainClientCannotTalkToATlsServer) {
  const auto files = testing::MakeSelfSignedCertificate();
  TestServer server(kSmallScene, 30.0, TlsServerOptions(files));
  FrameAssembler assembler;
  ClientSessionOptions o;
  o.port = server.port();
  o.connect_timeout_s = 3.0;
  ClientSession plain(o, &assembler);
  const Status s = plain.Connect();
  ASSERT_FALSE(s.ok());
  // Issue 37 L8: docs/security.md promised this advice; the client said "End of file".
  EXPECT_NE(s.message().find("this server uses TLS: connect with --tls"), std::string::npos) << s;
}

TEST(TlsTest, ATlsClientCannotTalkToAPlainServer) {
  TestServer server(kSmallScene);
  FrameAssembler assembler;
  ClientSessionOptions o;
  o.port = server.port();
  o.connect_timeout_s = 3.0;
  auto ctx = net::MakeClientTlsContext({});
  ASSERT_TRUE(ctx.ok());
  o.tls = *ctx;
  ClientSession tls(o, &assembler);
  const Status s = tls.Connect();
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("TLS handshake"), std::string::npos) << s;
}

TEST(TlsTest, AnUntrustedCertificateIsRefused) {
  const auto files = testing::MakeSelfSignedCertificate();
  const auto other = testing::MakeSelfSignedCertificate();  // a different CA
  TestServer server(kSmallScene, 30.0, TlsServerOptions(files));
  FrameAssembler assembler;
  ClientSessionOptions o;
  o.port = server.port();
  o.connect_timeout_s = 3.0;
  o.tls = *net::MakeClientTlsContext({other.certificate});
  ClientSession client(o, &assembler);
  const Status s = client.Connect();
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("certificate"), std::string::npos) << s;
}

TEST(TlsTest, MissingOrMismatchedKeyFilesAreNamed) {
  const auto files = testing::MakeSelfSignedCertificate();
  const auto other = testing::MakeSelfSignedCertificate();
  auto missing = net::MakeServerTlsContext({files.certificate, files.key + ".none"});
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find(".none"), std::string::npos);
  auto mismatch = net::MakeServerTlsContext({files.certificate, other.key});
  ASSERT_FALSE(mismatch.ok());
  EXPECT_NE(mismatch.status().message().find(other.key), std::string::npos) << mismatch.status();
}

// The user_client binary: 0 when it stopped itself or the stream ended, non-zero otherwise.
int RunUserClient(const std::vector<std::string>& args) {
  std::vector<std::string> all = {FR_USER_CLIENT_BINARY};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid;
  if (posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), environ) != 0) return -1;
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(ClientExitTest, ZeroOnlyWhenTheClientStoppedOrTheStreamEnded) {
  {
    TestServer server(kSmallScene);
    const std::string where = "127.0.0.1:" + std::to_string(server.port());
    // (A generous handshake deadline: sanitized builds on a loaded machine are slow.)
    EXPECT_EQ(RunUserClient(
                  {"--connect", where, "--no-render", "--frames", "3", "--connect-timeout", "30"}),
              0);
    // Refused (an unknown condition): non-zero.
    EXPECT_NE(RunUserClient({"--connect", where, "--no-render", "--condition", "F9"}), 0);
  }
  {
    // A server that ends the stream: 0.
    auto source = OpenSource("synthetic?width=160&height=120&frames=5");
    ASSERT_TRUE(source.ok());
    SceneProducerOptions p;
    p.playback.rate_hz = 30.0;
    p.playback.loop = false;
    SceneProducer producer(std::move(source).value(), p);
    producer.Start();
    StreamServer server(&producer, {});
    ASSERT_TRUE(server.Start().ok());
    EXPECT_EQ(RunUserClient({"--connect", "127.0.0.1:" + std::to_string(server.port()),
                             "--no-render", "--connect-timeout", "30"}),
              0);
    server.Stop();
    producer.Stop();
  }
  {
    // A server that shuts down mid-stream: non-zero.
    auto server = std::make_unique<TestServer>(kSmallScene);
    const std::string where = "127.0.0.1:" + std::to_string(server->port());
    std::thread stopper([&] {
      std::this_thread::sleep_for(std::chrono::milliseconds(1500));
      server.reset();
    });
    EXPECT_NE(RunUserClient({"--connect", where, "--no-render", "--frames", "100000"}), 0);
    stopper.join();
  }
}

TEST(ClientExitTest, TheEndOfTheStreamWinsOverARacingGazeWrite) {
  // The server sends Bye and closes while the client writes Gaze at 1 kHz: the write fails
  // (EPIPE) with the Bye already received. The session ended because the stream did.
  for (int run = 0; run < 8; ++run) {
    auto source = OpenSource("synthetic?width=160&height=120&frames=3");
    ASSERT_TRUE(source.ok());
    SceneProducerOptions p;
    p.playback.rate_hz = 60.0;
    p.playback.loop = false;
    SceneProducer producer(std::move(source).value(), p);
    producer.Start();
    StreamServer server(&producer, {});
    ASSERT_TRUE(server.Start().ok());
    ClientAppOptions o = SmallClient(server.port(), "F2");
    o.render = false;
    o.session.gaze_rate_hz = 1000.0;
    auto report = RunClient(o);
    ASSERT_TRUE(report.ok()) << report.status().ToString();
    EXPECT_TRUE(report->ok()) << "run " << run << ": " << report->close_reason;
    server.Stop();
    producer.Stop();
  }
}

}  // namespace
}  // namespace fr
