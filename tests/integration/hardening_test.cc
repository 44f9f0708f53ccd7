// The security review's findings (issue 12), each as a test that failed before its fix: peers
// that forge, flood, stall, dribble or lie cost only their own connection, never the server,
// another client, or unbounded memory — and the client does not trust the server either.
#include <sys/resource.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <thread>

#include <gtest/gtest.h>

#include "codec/internal/codecs.h"
#include "core/clock.h"
#include "net/auth_tokens.h"
#include "net/secrets.h"
#include "remote_server/streaming/admission.h"
#include "tests/support/net_test_support.h"
#include "tests/support/streaming_test_support.h"
#include "tests/support/test_support.h"

namespace fr {
namespace {

using testing::kSmallScene;
using testing::RawPeer;
using testing::RawServer;
using testing::SmallClient;
using testing::TestServer;

proto::Hello PlainHello(const std::string& condition = "F2") {
  proto::Hello h;
  h.client_name = "raw";
  h.condition = condition;
  return h;
}

// --- High -----------------------------------------------------------------------------------

// A forged StreamJoin (guessed session id, no secret) used to end the victim's session; now it
// is refused on its own connection and the parallel session streams on to its end.
TEST(HardeningTest, AForgedStreamJoinClosesOnlyTheJoiningConnection) {
  TestServer server(kSmallScene);
  FrameAssembler assembler;
  ClientSessionOptions o;
  o.port = server.port();
  o.hello = PlainHello("F1");
  o.hello.stream_mode = proto::StreamMode::kParallel;
  ClientSession victim(o, &assembler);
  ASSERT_TRUE(victim.Connect().ok());
  const proto::Welcome welcome = victim.welcome();
  ASSERT_GE(welcome.stream_count, 1);
  // Forged joins: wrong secret for an existing stream index, an index out of range, a session
  // that does not exist, and the victim's own (duplicate) index with the right secret.
  struct Attempt {
    proto::StreamJoin join;
    const char* expect;
  };
  proto::JoinSecret wrong = welcome.join_secret;
  wrong[0] ^= 1;
  // Each is given the same reason (issue 37 L3: the reason was an oracle for session ids).
  const Attempt attempts[] = {
      {{welcome.session_id, 1, wrong}, kJoinRefusedReason},
      {{welcome.session_id, 200, welcome.join_secret}, kJoinRefusedReason},
      {{welcome.session_id + 99, 1, welcome.join_secret}, kJoinRefusedReason},
      {{welcome.session_id, 1, welcome.join_secret}, kJoinRefusedReason},
  };
  for (const auto& a : attempts) {
    RawPeer attacker;
    ASSERT_TRUE(attacker.Connect(server.port()).ok());
    ASSERT_TRUE(attacker.Send(a.join).ok());
    auto bye = attacker.Receive();
    ASSERT_TRUE(bye.ok()) << bye.status();
    ASSERT_TRUE(std::holds_alternative<proto::Bye>(*bye));
    EXPECT_EQ(std::get<proto::Bye>(*bye).reason, a.expect);
    EXPECT_TRUE(attacker.WaitClosed(5.0));
  }
  // The victim's frames keep arriving complete.
  int complete = 0;
  for (int i = 0; i < 20 && complete < 5; ++i) {
    auto f = assembler.WaitPop(2000);
    if (f && f->complete) ++complete;
  }
  EXPECT_EQ(complete, 5);
  EXPECT_FALSE(victim.closed()) << victim.close_reason();
  EXPECT_EQ(server.server().active_sessions(), 1u);
  EXPECT_GE(server.server().stats().joins_refused, 4u);
}

// Every Ping used to queue a Pong without bound; a peer that pings without reading now holds
// at most a few Pongs (the newest) and its frames under the one-frame policy, and more than
// kMaxPingsPerSecond Pings in a second end its session.
TEST(HardeningTest, APingFloodThatNeverReadsKeepsTheQueueBoundedAndEndsItsSession) {
  StreamServerOptions options;
  options.encoder.codec = codec::CodecId::kRaw;
  TestServer server(kSmallScene, 30.0, options);
  RawPeer flooder;
  ASSERT_TRUE(flooder.Connect(server.port()).ok());
  flooder.SetReceiveBuffer(4096);
  ASSERT_TRUE(flooder.Send(PlainHello("FREF")).ok());
  std::vector<std::uint8_t> pings;
  for (int i = 0; i < 2000; ++i) {
    std::vector<std::uint8_t> one;
    proto::EncodeMessage(proto::Ping{i, static_cast<std::uint32_t>(i)}, &one);
    pings.insert(pings.end(), one.begin(), one.end());
  }
  std::size_t worst = 0;
  for (int round = 0; round < 25; ++round) {  // up to 50,000 pings, until the server hangs up
    if (!flooder.SendBytes(pings).ok()) break;
    worst = std::max(worst, server.server().queued_bytes());
  }
  // Two raw frames of 76,800 points (15 B each) plus a few Pongs, not 50,000 Pongs.
  EXPECT_LE(worst, 2 * (76800 * 15 + 4096) + 8 * 64) << "queued " << worst << " bytes";
  for (int i = 0; i < 500 && server.server().active_sessions() > 0; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_EQ(server.server().active_sessions(), 0u) << "the flooder's session is still open";
}

// Draco sizes its buffers from the point count in the payload: a 30-byte header claiming half a
// billion points is refused before Draco sees it, as are counts that differ from the chunk's.
TEST(HardeningTest, CraftedDracoHeadersAreRefusedBeforeDecoding) {
  auto codec = codec::MakeCodec(codec::CodecId::kDraco);
  ASSERT_TRUE(codec.ok());
  PointCloud cloud;
  for (int i = 0; i < 100; ++i) {
    cloud.positions.emplace_back(0.01f * i, 0.0f, 1.0f);
    cloud.colours_rgb.push_back({1, 2, 3});
  }
  std::vector<std::uint8_t> payload;
  ASSERT_TRUE((*codec)->Encode(cloud, 0.01, &payload).ok());
  codec::DecodeLimits limits;
  limits.declared_points = 100;
  PointCloud out;
  ASSERT_TRUE((*codec)->Decode(payload.data(), payload.size(), limits, &out).ok());
  ASSERT_EQ(out.size(), 100u);
  // The point count sits right after the 11-byte header.
  auto with_count = [&](std::int32_t n) {
    auto b = payload;
    std::memcpy(b.data() + 11, &n, 4);
    return b;
  };
  auto huge = with_count(500'000'000);
  limits.declared_points = 500'000'000;
  Status s = (*codec)->Decode(huge.data(), huge.size(), limits, &out);
  EXPECT_EQ(s.code(), StatusCode::kResourceExhausted) << s;
  limits.declared_points = 100;
  auto lie = with_count(1'000'000);
  s = (*codec)->Decode(lie.data(), lie.size(), limits, &out);
  EXPECT_EQ(s.code(), StatusCode::kMalformed) << s;
  EXPECT_NE(s.message().find("declared"), std::string::npos);
  // An attribute of a type this codec never writes (bool): refused.
  auto b = payload;
  std::size_t pos = 17;  // first attribute descriptor: type, data type, components, normalized
  b[pos + 1] = 11;       // draco::DT_BOOL
  s = codec::internal::CheckDracoHeader(b.data(), b.size(), limits);
  EXPECT_EQ(s.code(), StatusCode::kMalformed) << s;
  // Truncated headers name what is missing.
  s = codec::internal::CheckDracoHeader(payload.data(), 14, limits);
  EXPECT_NE(s.message().find("header needs"), std::string::npos) << s;
}

// --- Medium ---------------------------------------------------------------------------------

// Connections that never say Hello used to be unlimited; now at most `max_pending_per_prefix`
// wait per /24, the rest are closed at once, and all of them at the Hello deadline.
TEST(HardeningTest, PendingConnectionsAreCappedAndClosedAtTheHelloDeadline) {
  StreamServerOptions options;
  options.max_pending_per_prefix = 8;
  options.hello_timeout_s = 1.0;
  TestServer server(kSmallScene, 30.0, options);
  std::vector<std::unique_ptr<RawPeer>> idle;
  for (int i = 0; i < 20; ++i) {
    idle.push_back(std::make_unique<RawPeer>());
    ASSERT_TRUE(idle.back()->Connect(server.port()).ok());
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const StreamServerStats stats = server.server().stats();
  EXPECT_GE(stats.connections_refused, 12u);
  EXPECT_LE(stats.pending_handshakes, 8u);
  // A real client still gets in (its connection counts once it is a session).
  ClientAppOptions o = SmallClient(server.port(), "F1");
  o.render = false;
  o.frames = 2;
  // The pending ones close at their deadline; then the client has room.
  int closed = 0;
  for (auto& p : idle) closed += p->WaitClosed(3.0) ? 1 : 0;
  EXPECT_EQ(closed, 20);
  auto report = RunClient(o);
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_EQ(report->summary.frames_rendered, 2u);
}

// A peer that dribbles a Hello one byte at a time is closed at the Hello deadline, not kept
// alive by every byte.
TEST(HardeningTest, ADribblingPeerIsClosedAtTheHelloDeadline) {
  StreamServerOptions options;
  options.hello_timeout_s = 1.0;
  TestServer server(kSmallScene, 30.0, options);
  RawPeer dribbler;
  ASSERT_TRUE(dribbler.Connect(server.port()).ok());
  std::vector<std::uint8_t> hello;
  proto::EncodeMessage(PlainHello(), &hello);
  const std::int64_t start = SteadyNowMicros();
  bool closed = false;
  for (std::size_t i = 0; i + 1 < hello.size() && !closed; ++i) {
    if (!dribbler.SendBytes({hello[i]}).ok()) closed = true;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    if ((SteadyNowMicros() - start) > 4'000'000) break;
  }
  EXPECT_TRUE(closed || dribbler.WaitClosed(1.0));
  const double seconds = (SteadyNowMicros() - start) * 1e-6;
  EXPECT_LT(seconds, 3.5) << "the dribbler lived " << seconds << " s";
}

// On descriptor exhaustion the accept loop used to re-arm at once and spin; now it backs off
// and accepts again once descriptors are free.
TEST(HardeningTest, AcceptBacksOffWhenDescriptorsRunOut) {
#if defined(__SANITIZE_ADDRESS__)
  // With every descriptor taken the sanitizer runtime cannot read the process' maps either,
  // and UBSan's vptr check then reports valid objects as having an "invalid vptr".
  GTEST_SKIP() << "descriptor exhaustion breaks the sanitizer runtime itself; the release build "
                  "runs this test";
#endif
  TestServer server(kSmallScene);
  rlimit original;
  ASSERT_EQ(getrlimit(RLIMIT_NOFILE, &original), 0);
  // The test's own peers first (each io_context holds descriptors), then the limit: the
  // descriptors in use plus room for a handful of connections.
  std::vector<std::unique_ptr<RawPeer>> peers;
  for (int i = 0; i < 20; ++i) peers.push_back(std::make_unique<RawPeer>());
  std::size_t used = 0;
  for (const auto& e : std::filesystem::directory_iterator("/proc/self/fd")) {
    (void)e;
    ++used;
  }
  rlimit low = original;
  low.rlim_cur = used + 12;
  ASSERT_EQ(setrlimit(RLIMIT_NOFILE, &low), 0);
  for (auto& p : peers) {
    if (!p->Connect(server.port()).ok()) break;  // the client side ran out too
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const std::uint64_t backoffs = server.server().stats().accept_backoffs;
  peers.clear();
  ASSERT_EQ(setrlimit(RLIMIT_NOFILE, &original), 0);
  EXPECT_GE(backoffs, 1u) << "accept never failed: the limit was not reached";
  EXPECT_LE(backoffs, 30u) << "the accept loop spun";
  ClientAppOptions o = SmallClient(server.port(), "F1");
  o.render = false;
  o.frames = 2;
  auto report = RunClient(o);
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_EQ(report->summary.frames_rendered, 2u);
}

TEST(HardeningTest, NonLoopbackBindNeedsTlsAndATokenOrInsecure) {
  StreamServerOptions o;
  o.bind_address = "0.0.0.0";
  Status s = o.Validate();
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("--insecure"), std::string::npos) << s;
  o.auth_tokens = net::AuthTokenTable::Shared("0123456789abcdef");
  EXPECT_FALSE(o.Validate().ok()) << "a token without TLS goes over the network in clear";
  o.insecure = true;
  EXPECT_TRUE(o.Validate().ok());
  o.insecure = false;
  o.bind_address = "127.0.0.2";
  EXPECT_TRUE(o.Validate().ok());
  o.bind_address = "::1";
  EXPECT_TRUE(o.Validate().ok());
}

TEST(HardeningTest, TheTokenComesFromAPrivateFileOrTheEnvironment) {
  const std::string dir = testing::MakeScratchDir("token");
  const std::string file = dir + "/token";
  std::ofstream(file) << "  s3cret-value \n";
  std::filesystem::permissions(
      file, std::filesystem::perms::owner_read | std::filesystem::perms::owner_write);
  auto t = net::LoadAuthToken(file, nullptr);
  ASSERT_TRUE(t.ok()) << t.status();
  EXPECT_EQ(*t, "s3cret-value");
  std::filesystem::permissions(file, std::filesystem::perms::group_read,
                               std::filesystem::perm_options::add);
  t = net::LoadAuthToken(file, nullptr);
  ASSERT_FALSE(t.ok());
  EXPECT_NE(t.status().message().find("chmod 600"), std::string::npos);
  EXPECT_EQ(net::LoadAuthToken(dir + "/missing", nullptr).status().code(), StatusCode::kNotFound);
  setenv("FR_TEST_TOKEN_ENV", "from-env", 1);
  EXPECT_EQ(*net::LoadAuthToken("", "FR_TEST_TOKEN_ENV"), "from-env");
  unsetenv("FR_TEST_TOKEN_ENV");
  EXPECT_EQ(*net::LoadAuthToken("", "FR_TEST_TOKEN_ENV"), "");
  EXPECT_TRUE(net::ConstantTimeEqual(std::string("abc"), std::string("abc")));
  EXPECT_FALSE(net::ConstantTimeEqual(std::string("abc"), std::string("abd")));
  EXPECT_FALSE(net::ConstantTimeEqual(std::string("abc"), std::string("abcd")));
}

TEST(HardeningTest, ATokenFileGivesEachUserAnIdentityAndRefusesAmbiguousOnes) {
  auto t = net::AuthTokenTable::Parse(
      "# tokens\n\n  shared-0123456789abcdef  \nalice alice-0123456789abcdef\n"
      "bob\tbob-0123456789abcdef01\n",
      "tokens.txt");
  ASSERT_TRUE(t.ok()) << t.status();
  ASSERT_EQ(t->size(), 3u);
  EXPECT_TRUE(t->entries()[0].shared());
  ASSERT_NE(t->Match("alice-0123456789abcdef"), nullptr);
  EXPECT_EQ(t->Match("alice-0123456789abcdef")->name, "alice");
  EXPECT_EQ(t->Match("bob-0123456789abcdef01")->name, "bob");
  EXPECT_TRUE(t->Match("shared-0123456789abcdef")->shared());
  EXPECT_EQ(t->Match("alice"), nullptr);
  EXPECT_EQ(t->Match(""), nullptr);
  EXPECT_EQ(t->Match("alice-0123456789abcdeF"), nullptr);
  // Each mistake is named with its line.
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"alice alice-0123456789abcdef\nalice other-0123456789abcdef\n", "tokens.txt:2"},
      {"alice same-0123456789abcdef0\nbob same-0123456789abcdef0\n", "same as an earlier"},
      {"a b c\n", "tokens.txt:1"},
      {"alice short\n", "at least 16"},
      {"al/ice alice-0123456789abcdef\n", "outside [A-Za-z0-9._@-]"},
      {"# only a comment\n", "no token"},
  };
  for (const auto& [text, expected] : bad) {
    auto r = net::AuthTokenTable::Parse(text, "tokens.txt");
    ASSERT_FALSE(r.ok()) << text;
    EXPECT_NE(r.status().message().find(expected), std::string::npos) << r.status();
  }
  // A user handed their line of the server's file: the client takes the token field.
  const std::string dir = testing::MakeScratchDir("token-line");
  const std::string file = dir + "/mine";
  std::ofstream(file) << "# mine\nalice alice-0123456789abcdef\n";
  std::filesystem::permissions(file, std::filesystem::perms::owner_read);
  auto mine = net::LoadAuthToken(file, nullptr);
  ASSERT_TRUE(mine.ok()) << mine.status();
  EXPECT_EQ(*mine, "alice-0123456789abcdef");
  auto table = net::AuthTokenTable::Load(file, nullptr);
  ASSERT_TRUE(table.ok()) << table.status();
  EXPECT_EQ(table->entries()[0].name, "alice");
}

// ~Session used to join its pipeline thread on the io thread: a client leaving while its frame
// was being encoded stalled every other client's I/O for the whole encode.
TEST(HardeningTest, AClosingSessionNeverBlocksTheIoThreadOnItsEncode) {
  std::atomic<bool> release{false};
  std::atomic<int> blocked{0};
  std::atomic<std::uint64_t> victim_session{0};
  StreamServerOptions options;
  options.before_encode_for_test = [&](std::uint64_t id) {
    if (id != victim_session.load()) return;
    ++blocked;
    while (!release) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  };
  TestServer server(kSmallScene, 30.0, options);
  // The slow session: its pipeline is held inside an "encode" until released.
  RawPeer slow;
  ASSERT_TRUE(slow.Connect(server.port()).ok());
  ASSERT_TRUE(slow.Send(PlainHello("F1")).ok());
  auto welcome = slow.Receive();
  ASSERT_TRUE(welcome.ok() && std::holds_alternative<proto::Welcome>(*welcome));
  victim_session = std::get<proto::Welcome>(*welcome).session_id;
  for (int i = 0; i < 500 && blocked == 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_EQ(blocked, 1);
  // It leaves while its pipeline is busy.
  ASSERT_TRUE(slow.Send(proto::Bye{proto::ByeCode::kClientFinished, "bye"}).ok());
  EXPECT_TRUE(slow.WaitClosed(3.0));
  // Another client is served while that encode still runs: the io thread is free.
  RawPeer other;
  ASSERT_TRUE(other.Connect(server.port()).ok());
  ASSERT_TRUE(other.Send(PlainHello("F0")).ok());
  auto answer = other.Receive(3.0);
  ASSERT_TRUE(answer.ok()) << answer.status() << " (the io thread is blocked)";
  EXPECT_TRUE(std::holds_alternative<proto::Welcome>(*answer));
  ASSERT_TRUE(other.Send(proto::Ping{1, 7}).ok());
  bool pong = false;
  for (int i = 0; i < 50 && !pong; ++i) {
    auto m = other.Receive(3.0);
    ASSERT_TRUE(m.ok()) << m.status();
    pong = std::holds_alternative<proto::Pong>(*m);
  }
  EXPECT_TRUE(pong);
  EXPECT_EQ(blocked, 1) << "the encode was still held";
  release = true;
}

// --- The client does not trust the server ---------------------------------------------------

class HostileServerTest : public ::testing::Test {
 protected:
  // Runs RunClient against `play`, which acts the server's part on an accepted connection.
  ClientReport RunAgainst(const std::function<void(RawServer&)>& play, Status* connect_status,
                          ClientAppOptions o = {}) {
    RawServer server;
    std::thread t([&] {
      if (server.Accept(10.0).ok()) play(server);
    });
    o.session.port = server.port();
    o.session.hello = PlainHello();
    o.session.connect_timeout_s = 2.0;
    o.render = false;
    o.timeout_s = 3.0;
    o.max_run_s = 10.0;
    auto report = RunClient(o);
    t.join();
    *connect_status = report.ok() ? Status::Ok() : report.status();
    return report.ok() ? *report : ClientReport{};
  }
  static void WelcomeThen(RawServer& s, const std::function<void(RawServer&)>& then) {
    if (!s.Receive().ok()) return;  // the Hello
    (void)s.Send(testing::PlausibleWelcome());
    then(s);
  }
};

TEST_F(HostileServerTest, NoWelcomeTimesOutAtTheConnectDeadline) {
  Status s;
  const std::int64_t start = SteadyNowMicros();
  RunAgainst(
      [](RawServer& srv) {
        (void)srv.Receive();
        std::this_thread::sleep_for(std::chrono::seconds(3));
      },
      &s);
  EXPECT_EQ(s.code(), StatusCode::kUnavailable) << s;
  EXPECT_NE(s.message().find("connect timeout"), std::string::npos) << s;
  EXPECT_LT((SteadyNowMicros() - start) * 1e-6, 4.5);
}

TEST_F(HostileServerTest, AWelcomeWithMoreStreamsThanAskedForIsRefused) {
  Status s;
  RunAgainst(
      [](RawServer& srv) {
        (void)srv.Receive();
        auto w = testing::PlausibleWelcome();
        w.stream_count = 255;  // in single mode
        (void)srv.Send(w);
      },
      &s);
  EXPECT_EQ(s.code(), StatusCode::kMalformed) << s;
  EXPECT_NE(s.message().find("stream_count 255"), std::string::npos) << s;
}

TEST_F(HostileServerTest, AHugeHeaderCostsOnlyWhatArrives) {
  Status s;
  ClientAppOptions o;
  o.session.max_buffered_bytes = 4u << 20;
  const std::size_t before = testing::ResidentBytes();
  auto report = RunAgainst(
      [](RawServer& srv) {
        WelcomeThen(srv, [](RawServer& srv2) {
          // A chunk header announcing 64 MiB, then 8 MiB of bytes, then silence.
          std::vector<std::uint8_t> header(proto::kHeaderBytes);
          const std::uint32_t magic = proto::kMagic;
          const std::uint16_t version = proto::kProtocolVersion, type = 5;
          const std::uint32_t length = proto::kMaxPayloadBytes;
          std::memcpy(header.data(), &magic, 4);
          std::memcpy(header.data() + 4, &version, 2);
          std::memcpy(header.data() + 6, &type, 2);
          std::memcpy(header.data() + 8, &length, 4);
          (void)srv2.SendBytes(header);
          (void)srv2.SendBytes(std::vector<std::uint8_t>(8u << 20, 0x41));
          std::this_thread::sleep_for(std::chrono::seconds(2));
        });
      },
      &s, o);
  ASSERT_TRUE(s.ok()) << s;
  EXPECT_FALSE(report.ok());
  EXPECT_NE(report.close_reason.find("receive bound"), std::string::npos) << report.close_reason;
  // Far below the 64 MiB the header asked for.
  EXPECT_LT(testing::ResidentBytes(), before + (40u << 20));
}

TEST_F(HostileServerTest, AFrameIdJumpEndsTheSessionWithAReason) {
  Status s;
  auto report = RunAgainst(
      [](RawServer& srv) {
        WelcomeThen(srv, [](RawServer& srv2) {
          proto::RegionChunk c;
          c.frame_id = 1;
          c.region_count = 1;
          c.codec = 2;  // an empty Draco region: a valid frame of no points
          (void)srv2.Send(c);
          c.frame_id = ~std::uint64_t{0};
          (void)srv2.Send(c);
          std::this_thread::sleep_for(std::chrono::seconds(1));
        });
      },
      &s);
  ASSERT_TRUE(s.ok()) << s;
  EXPECT_FALSE(report.ok());
  EXPECT_NE(report.close_reason.find("frame id jumped"), std::string::npos) << report.close_reason;
}

TEST_F(HostileServerTest, ACraftedDracoPayloadEndsTheSessionWithAReason) {
  Status s;
  auto report = RunAgainst(
      [](RawServer& srv) {
        WelcomeThen(srv, [](RawServer& srv2) {
          auto codec = codec::MakeCodec(codec::CodecId::kDraco);
          PointCloud cloud;
          cloud.positions = {{0, 0, 1}, {0.1f, 0, 1}};
          cloud.colours_rgb = {{1, 2, 3}, {4, 5, 6}};
          proto::RegionChunk c;
          c.frame_id = 1;
          c.region_count = 1;
          c.codec = 2;
          c.point_count = 400'000'000;  // and the payload claims the same
          (void)(*codec)->Encode(cloud, 0.01, &c.payload);
          const std::int32_t n = 400'000'000;
          std::memcpy(c.payload.data() + 11, &n, 4);
          (void)srv2.Send(c);
          std::this_thread::sleep_for(std::chrono::seconds(1));
        });
      },
      &s);
  ASSERT_TRUE(s.ok()) << s;
  EXPECT_FALSE(report.ok());
  // Refused as the chunk arrives: more points than a frame may hold, before any decoding.
  EXPECT_NE(report.close_reason.find("declares over"), std::string::npos) << report.close_reason;
}

// H1 of the second review: a frame of 40 chunks of a few bytes each, every one two hundred
// thousand identical points, once took the client to 1.4 GB. It is refused before decoding.
TEST_F(HostileServerTest, ADecompressionBombEndsTheSessionBeforeItIsDecoded) {
  Status s;
  auto report = RunAgainst(
      [](RawServer& srv) {
        WelcomeThen(srv, [](RawServer& srv2) {
          auto codec = codec::MakeCodec(codec::CodecId::kDraco);
          PointCloud bomb;
          bomb.positions.assign(200'000, Eigen::Vector3f(0.0f, 0.0f, 1.0f));
          bomb.colours_rgb.assign(200'000, Rgb8{1, 2, 3});
          proto::RegionChunk c;
          c.frame_id = 1;
          c.region_count = 40;
          c.codec = 2;
          c.point_count = 200'000;
          (void)(*codec)->Encode(bomb, 0.01, &c.payload);
          for (std::uint16_t i = 0; i < 40; ++i) {
            c.region_index = i;
            if (!srv2.Send(c).ok()) break;
          }
          std::this_thread::sleep_for(std::chrono::seconds(1));
        });
      },
      &s);
  ASSERT_TRUE(s.ok()) << s;
  EXPECT_FALSE(report.ok());
  EXPECT_NE(report.close_reason.find("decompression bomb"), std::string::npos)
      << report.close_reason;
}

TEST_F(HostileServerTest, AServerThatEndsTheSessionEarlyIsAnError) {
  Status s;
  auto report = RunAgainst(
      [](RawServer& srv) {
        WelcomeThen(srv, [](RawServer& srv2) {
          (void)srv2.Send(proto::Bye{proto::ByeCode::kServerShutdown, "maintenance"});
        });
      },
      &s);
  ASSERT_TRUE(s.ok()) << s;
  EXPECT_FALSE(report.ok());
  EXPECT_TRUE(report.end.by_server);
  EXPECT_EQ(report.end.code, proto::ByeCode::kServerShutdown);
  EXPECT_NE(report.close_reason.find("maintenance"), std::string::npos);
}

// --- Low ------------------------------------------------------------------------------------

// The write timeout used to cover a whole message: a real client on a slow link was dropped
// when one large chunk took longer than it. Now only a write that makes no progress is.
TEST(HardeningTest, ASlowButSteadyReaderIsNotDropped) {
  StreamServerOptions options;
  options.encoder.codec = codec::CodecId::kRaw;  // 1.15 MB chunks
  options.write_timeout_s = 1.0;
  options.notsent_lowat_bytes = 0;
  TestServer server(kSmallScene, 30.0, options);
  RawPeer reader;
  ASSERT_TRUE(reader.Connect(server.port()).ok());
  reader.SetReceiveBuffer(16 * 1024);
  ASSERT_TRUE(reader.Send(PlainHello("FREF")).ok());
  // About 400 kB/s: one chunk takes ~3 s, three times the write timeout.
  std::size_t got = 0;
  std::array<std::uint8_t, 4096> buf;
  const std::int64_t start = SteadyNowMicros();
  boost::system::error_code ec;
  while ((SteadyNowMicros() - start) < 4'000'000 && !ec) {
    got += reader.socket().read_some(boost::asio::buffer(buf), ec);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_FALSE(ec) << "dropped: " << ec.message();
  EXPECT_GT(got, 1'000'000u);
  EXPECT_EQ(server.server().active_sessions(), 1u);
}

TEST(HardeningTest, AnIdleClientIsClosedAtTheIdleDeadline) {
  StreamServerOptions options;
  options.idle_timeout_s = 1.0;
  TestServer server(kSmallScene, 30.0, options);
  RawPeer idle;
  ASSERT_TRUE(idle.Connect(server.port()).ok());
  ASSERT_TRUE(idle.Send(PlainHello("F0")).ok());
  // Reads frames but never sends anything: no gaze, no ping.
  std::optional<proto::Bye> bye;
  for (int i = 0; i < 400 && !bye; ++i) {
    auto m = idle.Receive(3.0);
    if (!m.ok()) break;
    if (auto* b = std::get_if<proto::Bye>(&*m)) bye = *b;
  }
  ASSERT_TRUE(bye.has_value());
  EXPECT_EQ(bye->code, proto::ByeCode::kTimeout);
  EXPECT_NE(bye->reason.find("no message"), std::string::npos) << bye->reason;
}

// Parallel sessions used to encode frames before every stream had joined, and drop them.
TEST(HardeningTest, ParallelSessionsWaitForTheirStreamsBeforeEncoding) {
  TestServer server(kSmallScene);
  RawPeer control;
  ASSERT_TRUE(control.Connect(server.port()).ok());
  proto::Hello hello = PlainHello("F1");
  hello.stream_mode = proto::StreamMode::kParallel;
  hello.parallel_streams = 2;
  ASSERT_TRUE(control.Send(hello).ok());
  auto w = control.Receive();
  ASSERT_TRUE(w.ok() && std::holds_alternative<proto::Welcome>(*w));
  const auto welcome = std::get<proto::Welcome>(*w);
  std::this_thread::sleep_for(std::chrono::milliseconds(800));  // ~24 source frames
  RawPeer s1, s2;
  ASSERT_TRUE(s1.Connect(server.port()).ok());
  ASSERT_TRUE(s1.Send(proto::StreamJoin{welcome.session_id, 1, welcome.join_secret}).ok());
  ASSERT_TRUE(s2.Connect(server.port()).ok());
  ASSERT_TRUE(s2.Send(proto::StreamJoin{welcome.session_id, 2, welcome.join_secret}).ok());
  ASSERT_TRUE(s1.Receive().ok());
  EXPECT_LE(server.server().stats().frames_dropped, 2u);
}

// The server never checked a chunk against the client's message limit: a raw region of
// 1.15 MB reached a client that accepts 64 KiB. Now regions are split into chunks that fit.
TEST(HardeningTest, ChunksFitTheClientsMessageLimit) {
  StreamServerOptions options;
  options.encoder.codec = codec::CodecId::kRaw;
  TestServer server(kSmallScene, 30.0, options);
  ClientAppOptions o = SmallClient(server.port(), "FREF");
  o.session.max_incoming_bytes = 64 * 1024;
  o.render = false;
  o.frames = 3;
  // The split is under test, not the assembly deadline (18+ chunks of one frame).
  o.assembly_deadline_ms = testing::kWholeFrameDeadlineMs;
  std::size_t most_chunks = 0, points = 0;
  o.on_decoded = [&](const DecodedFrame& f) {
    EXPECT_TRUE(f.complete);
    most_chunks = std::max<std::size_t>(most_chunks, f.regions.size());
    points = f.points();
  };
  auto report = RunClient(o);
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_TRUE(report->ok()) << report->close_reason;
  EXPECT_EQ(report->summary.frames_rendered, 3u);
  EXPECT_GE(most_chunks, 18u);  // 76,800 points x 15 B / 64 KiB
  EXPECT_GT(points, 50'000u);
}

TEST(HardeningTest, DecodedPositionsMustBeFinite) {
  auto raw = codec::MakeCodec(codec::CodecId::kRaw);
  PointCloud cloud;
  cloud.positions = {{0, 0, std::numeric_limits<float>::quiet_NaN()}};
  cloud.colours_rgb = {{1, 2, 3}};
  std::vector<std::uint8_t> bytes;
  ASSERT_TRUE((*raw)->Encode(cloud, 0, &bytes).ok());
  PointCloud out;
  const Status s = (*raw)->Decode(bytes.data(), bytes.size(), {}, &out);
  EXPECT_EQ(s.code(), StatusCode::kMalformed);
  EXPECT_NE(s.message().find("not finite"), std::string::npos);
  EXPECT_TRUE(out.empty());
}

TEST(HardeningTest, ClientNamesAreSanitisedForLogs) {
  EXPECT_EQ(net::SanitizeForLog("viewer"), "viewer");
  EXPECT_EQ(net::SanitizeForLog("a\nb\x1b[31m"), "a\\x0ab\\x1b[31m");
  EXPECT_EQ(net::SanitizeForLog(std::string(100, 'x'), 8), "xxxxxxxx...");
}

// --- Second review (issue 37) ---------------------------------------------------------------

// M4: data streams carry no client messages but got the control connection's idle deadline, so
// every parallel session died at 30 s. Now only the control connection is held to it: a
// parallel session outlives three idle deadlines while its client only gazes and pings.
TEST(HardeningTest, AParallelSessionOutlivesTheIdleDeadlineOnItsDataStreams) {
  StreamServerOptions options;
  options.idle_timeout_s = 1.0;
  TestServer server(kSmallScene, 30.0, options);
  FrameAssembler assembler;
  ClientSessionOptions o;
  o.port = server.port();
  o.hello = PlainHello("F1");
  o.hello.stream_mode = proto::StreamMode::kParallel;
  o.hello.parallel_streams = 2;
  ClientSession client(o, &assembler);
  ASSERT_TRUE(client.Connect().ok());
  ASSERT_EQ(client.welcome().stream_count, 2);
  const std::int64_t start = SteadyNowMicros();
  int complete = 0;
  while (SteadyNowMicros() - start < 3'500'000 && !client.closed()) {
    auto f = assembler.WaitPop(200);
    if (f && f->complete) ++complete;
  }
  EXPECT_FALSE(client.closed()) << client.close_reason();
  EXPECT_GT(complete, 10);
  EXPECT_EQ(server.server().active_sessions(), 1u);
}

// M1: without --tls the token went into the plain Hello, whoever the peer was. Now the client
// refuses before it says anything to a peer that is not this machine's loopback.
TEST(HardeningTest, TheTokenNeverLeavesInClearForANonLoopbackPeer) {
  const std::optional<std::string> address = testing::NonLoopbackLocalAddress();
  if (!address) GTEST_SKIP() << "this machine has no non-loopback IPv4 address";
  StreamServerOptions options;
  options.bind_address = *address;
  options.insecure = true;
  options.auth_tokens = net::AuthTokenTable::Shared("0123456789abcdef0123456789abcdef");
  TestServer server(kSmallScene, 30.0, options);
  FrameAssembler assembler;
  ClientSessionOptions o;
  o.host = *address;
  o.port = server.port();
  o.hello = PlainHello("F2");
  o.hello.auth_token = "0123456789abcdef0123456789abcdef";
  ClientSession client(o, &assembler);
  const Status s = client.Connect();
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("in clear"), std::string::npos) << s;
  EXPECT_NE(s.message().find("--tls"), std::string::npos) << s;
  EXPECT_EQ(client.tx_bytes(), 0u) << "the Hello was written";
  EXPECT_EQ(server.server().stats().sessions_opened, 0u);
}

// L2: every Gaze was acted on (1.9 M/s from one peer). Now at most kMaxGazePerSecond are, the
// rest dropped and counted; the session goes on.
TEST(HardeningTest, GazeBeyondATrackersRateIsDroppedAndCounted) {
  TestServer server(kSmallScene);
  RawPeer peer;
  ASSERT_TRUE(peer.Connect(server.port()).ok());
  ASSERT_TRUE(peer.Send(PlainHello("F2")).ok());
  auto w = peer.Receive();
  ASSERT_TRUE(w.ok() && std::holds_alternative<proto::Welcome>(*w));
  constexpr int kSent = 6000;
  std::vector<std::uint8_t> burst;
  for (int i = 0; i < kSent; ++i) {
    proto::Gaze g;
    g.sequence = static_cast<std::uint32_t>(i);
    g.direction = {0.0f, 0.0f, 1.0f};
    g.head_pose = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
    std::vector<std::uint8_t> one;
    proto::EncodeMessage(g, &one);
    burst.insert(burst.end(), one.begin(), one.end());
  }
  const std::int64_t start = SteadyNowMicros();
  ASSERT_TRUE(peer.SendBytes(burst).ok());
  StreamServerStats stats;
  for (int i = 0; i < 500; ++i) {
    stats = server.server().stats();
    if (stats.gaze_received == kSent) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  const double seconds = (SteadyNowMicros() - start) * 1e-6;
  ASSERT_EQ(stats.gaze_received, static_cast<std::uint64_t>(kSent));
  // At most one window's allowance per second that passed, plus the first window's.
  const auto acted_on = stats.gaze_received - stats.gaze_dropped;
  EXPECT_LE(acted_on, static_cast<std::uint64_t>(kMaxGazePerSecond * (1.0 + std::ceil(seconds))));
  EXPECT_GE(acted_on, static_cast<std::uint64_t>(kMaxGazePerSecond));
  EXPECT_EQ(server.server().active_sessions(), 1u);
}

// L3: session ids were sequential (the next one guessable, the count of sessions visible).
TEST(HardeningTest, SessionIdsAreRandom) {
  TestServer server(kSmallScene);
  std::vector<std::uint64_t> ids;
  for (int i = 0; i < 3; ++i) {
    RawPeer peer;
    ASSERT_TRUE(peer.Connect(server.port()).ok());
    ASSERT_TRUE(peer.Send(PlainHello("F2")).ok());
    auto w = peer.Receive();
    ASSERT_TRUE(w.ok() && std::holds_alternative<proto::Welcome>(*w));
    ids.push_back(std::get<proto::Welcome>(*w).session_id);
  }
  for (std::size_t i = 1; i < ids.size(); ++i) {
    EXPECT_GT(ids[i] > ids[i - 1] ? ids[i] - ids[i - 1] : ids[i - 1] - ids[i], 1000u)
        << ids[i - 1] << " then " << ids[i];
  }
}

// Says Hello from `from` and returns the server's answer (Welcome or Bye).
StatusOr<proto::Message> HelloFrom(RawPeer& peer, std::uint16_t port, const std::string& from,
                                   const proto::Hello& hello = PlainHello("F2")) {
  FR_RETURN_IF_ERROR(peer.Connect(port, "127.0.0.1", from));
  FR_RETURN_IF_ERROR(peer.Send(hello));
  return peer.Receive(5.0);
}

std::string ByeReason(const StatusOr<proto::Message>& m) {
  if (!m.ok()) return "(" + m.status().ToString() + ")";
  if (auto* bye = std::get_if<proto::Bye>(&*m)) return bye->reason;
  return "(not a Bye)";
}

// M2: 128 pending handshakes in all were a lockout for 4 addresses x 32 idle connections. Now
// the pending are counted per /24, and at the global cap a new connection evicts the oldest of
// the prefix holding the most; those accepted under pressure have a shorter deadline.
TEST(HardeningTest, HandshakeHoldersOnOtherPrefixesDoNotLockOutALegitimateClient) {
  StreamServerOptions options;
  options.max_pending_handshakes = 16;
  options.max_pending_per_prefix = 8;
  options.hello_timeout_s = 8.0;
  TestServer server(kSmallScene, 30.0, options);
  std::vector<std::unique_ptr<RawPeer>> holders;
  for (const char* from : {"127.0.1.1", "127.0.2.1", "127.0.3.1"}) {
    for (int i = 0; i < 8; ++i) {
      holders.push_back(std::make_unique<RawPeer>());
      ASSERT_TRUE(holders.back()->Connect(server.port(), "127.0.0.1", from).ok());
    }
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_LE(server.server().stats().pending_handshakes, 16u);
  int admitted = 0;
  for (int i = 0; i < 9; ++i) {
    RawPeer user;
    auto answer = HelloFrom(user, server.port(), "127.0.0.1");
    admitted += answer.ok() && std::holds_alternative<proto::Welcome>(*answer) ? 1 : 0;
    // Holders come back as fast as they are evicted.
    holders.push_back(std::make_unique<RawPeer>());
    (void)holders.back()->Connect(server.port(), "127.0.0.1", "127.0.4.1");
  }
  EXPECT_EQ(admitted, 9);
  EXPECT_GE(server.server().stats().pending_evicted, 8u);
  // Accepted under pressure: closed well before the 8 s Hello deadline.
  const std::int64_t start = SteadyNowMicros();
  EXPECT_TRUE(holders.back()->WaitClosed(6.0));
  EXPECT_LT((SteadyNowMicros() - start) * 1e-6, 6.0);
}

// L7: each accepted connection may cost a TLS handshake on the io thread; one prefix may open
// at most `max_accepts_per_prefix_per_s` a second.
TEST(HardeningTest, ConnectionsArePacedPerPrefix) {
  StreamServerOptions options;
  options.max_accepts_per_prefix_per_s = 10;
  TestServer server(kSmallScene, 30.0, options);
  std::vector<std::unique_ptr<RawPeer>> peers;
  for (int i = 0; i < 40; ++i) {
    peers.push_back(std::make_unique<RawPeer>());
    (void)peers.back()->Connect(server.port(), "127.0.0.1", "127.0.5.1");
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_GE(server.server().stats().connections_refused, 10u);
  RawPeer other;  // another prefix is not affected
  auto answer = HelloFrom(other, server.port(), "127.0.6.1");
  ASSERT_TRUE(answer.ok()) << answer.status();
  EXPECT_TRUE(std::holds_alternative<proto::Welcome>(*answer)) << ByeReason(answer);
}

// M3: one address took every session slot with slow sessions. Now sessions are capped per host,
// a peer that reads slower than the minimum rate while frames wait is dropped, and a session
// ends at its maximum lifetime.
TEST(HardeningTest, OneHostCannotTakeEverySessionSlot) {
  StreamServerOptions options;
  options.max_clients = 6;
  options.max_sessions_per_host = 2;
  TestServer server(kSmallScene, 30.0, options);
  RawPeer a, b, c, user;
  for (RawPeer* p : {&a, &b}) {
    auto w = HelloFrom(*p, server.port(), "127.0.0.2");
    ASSERT_TRUE(w.ok() && std::holds_alternative<proto::Welcome>(*w)) << ByeReason(w);
  }
  auto refused = HelloFrom(c, server.port(), "127.0.0.2");
  EXPECT_NE(ByeReason(refused).find("too many sessions from 127.0.0.2"), std::string::npos)
      << ByeReason(refused);
  auto welcome = HelloFrom(user, server.port(), "127.0.0.1");
  ASSERT_TRUE(welcome.ok()) << welcome.status();
  EXPECT_TRUE(std::holds_alternative<proto::Welcome>(*welcome)) << ByeReason(welcome);
  EXPECT_GE(server.server().stats().sessions_refused, 1u);
}

TEST(HardeningTest, APeerReadingBelowTheMinimumRateIsDropped) {
  StreamServerOptions options;
  options.encoder.codec = codec::CodecId::kRaw;  // 1.15 MB chunks: frames always wait
  options.notsent_lowat_bytes = 0;
  options.min_read_bytes_per_s = 200'000;
  options.read_rate_window_s = 1.0;
  TestServer server(kSmallScene, 30.0, options);
  RawPeer slow;
  slow.SetReceiveBuffer(4096);
  auto w = HelloFrom(slow, server.port(), "127.0.0.1", PlainHello("FREF"));
  ASSERT_TRUE(w.ok() && std::holds_alternative<proto::Welcome>(*w)) << ByeReason(w);
  // About 20 kB/s (a Ping now and then keeps the idle deadline away): a tenth of the minimum.
  std::array<std::uint8_t, 2048> buf;
  boost::system::error_code ec;
  const std::int64_t start = SteadyNowMicros();
  while (!ec && server.server().active_sessions() > 0 && SteadyNowMicros() - start < 10'000'000) {
    slow.socket().read_some(boost::asio::buffer(buf), ec);
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_EQ(server.server().active_sessions(), 0u) << "still served after 10 s";
  // Dropped with a reset: the kernel does not go on sending the megabytes it held (a frame of
  // 1.15 MB was waiting); what the receive queue holds is read first.
  std::size_t after = 0;
  while (!ec && after < (8u << 20)) after += slow.socket().read_some(boost::asio::buffer(buf), ec);
  EXPECT_EQ(ec, boost::asio::error::connection_reset) << ec.message();
  EXPECT_LT(after, 1u << 20) << "the kernel went on sending after the drop";
}

TEST(HardeningTest, ASessionEndsAtItsMaximumLifetime) {
  StreamServerOptions options;
  options.max_session_s = 1.0;
  TestServer server(kSmallScene, 30.0, options);
  FrameAssembler assembler;
  ClientSessionOptions o;
  o.port = server.port();
  o.hello = PlainHello("F2");
  ClientSession client(o, &assembler);
  ASSERT_TRUE(client.Connect().ok());
  for (int i = 0; i < 400 && !client.closed(); ++i) {
    (void)assembler.WaitPop(10);
  }
  ASSERT_TRUE(client.closed());
  EXPECT_EQ(client.end().code, proto::ByeCode::kTimeout);
  EXPECT_NE(client.end().reason.find("lifetime"), std::string::npos) << client.end().reason;
}

// M3 (per token): a user's own token opens at most `max_sessions_per_token` sessions, from
// whatever hosts; other users and the shared token are not affected.
TEST(HardeningTest, OneUsersTokenCannotTakeEverySessionSlotFromManyHosts) {
  StreamServerOptions options;
  options.max_clients = 8;
  options.max_sessions_per_token = 2;
  auto tokens = net::AuthTokenTable::Parse(
      "shared-0123456789abcdef\nalice alice-0123456789abcdef\nbob bob-0123456789abcdef01\n",
      "tokens");
  ASSERT_TRUE(tokens.ok()) << tokens.status();
  options.auth_tokens = *tokens;
  TestServer server(kSmallScene, 30.0, options);
  auto hello = [](const std::string& token) {
    proto::Hello h = PlainHello("F2");
    h.auth_token = token;
    return h;
  };
  RawPeer a1, a2, a3, b1, s1, s2, s3;
  for (auto [peer, from] : {std::pair{&a1, "127.0.1.1"}, std::pair{&a2, "127.0.2.1"}}) {
    auto w = HelloFrom(*peer, server.port(), from, hello("alice-0123456789abcdef"));
    ASSERT_TRUE(w.ok() && std::holds_alternative<proto::Welcome>(*w)) << ByeReason(w);
  }
  EXPECT_NE(ByeReason(HelloFrom(a3, server.port(), "127.0.3.1", hello("alice-0123456789abcdef")))
                .find("too many sessions for alice"),
            std::string::npos);
  auto b = HelloFrom(b1, server.port(), "127.0.3.1", hello("bob-0123456789abcdef01"));
  EXPECT_TRUE(b.ok() && std::holds_alternative<proto::Welcome>(*b)) << ByeReason(b);
  int shared = 0;
  for (auto [peer, from] :
       {std::pair{&s1, "127.0.4.1"}, std::pair{&s2, "127.0.5.1"}, std::pair{&s3, "127.0.6.1"}}) {
    auto w = HelloFrom(*peer, server.port(), from, hello("shared-0123456789abcdef"));
    shared += w.ok() && std::holds_alternative<proto::Welcome>(*w) ? 1 : 0;
  }
  EXPECT_EQ(shared, 3) << "a shared token is bounded by max_clients alone";
  EXPECT_EQ(server.server().stats().sessions_refused, 1u);
  // A session of alice's ends: her next one is admitted.
  a1.socket().close();
  bool admitted = false;
  for (int i = 0; i < 50 && !admitted; ++i) {  // once the server has seen the close
    RawPeer a4;
    auto w = HelloFrom(a4, server.port(), "127.0.7.1", hello("alice-0123456789abcdef"));
    admitted = w.ok() && std::holds_alternative<proto::Welcome>(*w);
    if (!admitted) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_TRUE(admitted);
}

// L6: a token of any length was accepted and failed attempts were not throttled.
TEST(HardeningTest, TokensHaveAMinimumLengthAndFailedAttemptsAreThrottled) {
  StreamServerOptions short_token;
  short_token.auth_tokens = net::AuthTokenTable::Shared("x");
  const Status refused = short_token.Validate();
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.message().find("at least 16"), std::string::npos) << refused;

  StreamServerOptions options;
  options.auth_tokens = net::AuthTokenTable::Shared("0123456789abcdef0123456789abcdef");
  options.max_auth_failures_per_prefix = 5;
  TestServer server(kSmallScene, 30.0, options);
  proto::Hello wrong = PlainHello("F2");
  wrong.auth_token = "0123456789abcdef0123456789abcdeX";
  for (int i = 0; i < 5; ++i) {
    RawPeer guesser;
    EXPECT_NE(ByeReason(HelloFrom(guesser, server.port(), "127.0.0.2", wrong))
                  .find("authentication failed"),
              std::string::npos);
  }
  proto::Hello right = PlainHello("F2");
  right.auth_token = "0123456789abcdef0123456789abcdef";
  RawPeer throttled;  // even the right token, from the guessers' /24, until the window ends
  EXPECT_NE(ByeReason(HelloFrom(throttled, server.port(), "127.0.0.3", right))
                .find("too many failed authentications"),
            std::string::npos);
  RawPeer user;  // another prefix is not affected
  auto w = HelloFrom(user, server.port(), "127.0.1.1", right);
  ASSERT_TRUE(w.ok()) << w.status();
  EXPECT_TRUE(std::holds_alternative<proto::Welcome>(*w)) << ByeReason(w);
  EXPECT_EQ(server.server().stats().auth_failures, 5u);
}

}  // namespace
}  // namespace fr
