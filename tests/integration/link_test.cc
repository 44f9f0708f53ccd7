// Streaming over an emulated link: a network namespace made by the test with a tbf-shaped
// server-to-client direction, an in-process delay relay, and a rate schedule. Counts and
// bounds only (no timed assertions). Skipped, with the reason, where the process cannot make
// a network namespace (no root / CAP_SYS_ADMIN, no iproute2).
#include <gtest/gtest.h>

#include "core/clock.h"
#include "net/link_emulator.h"
#include "tests/support/streaming_test_support.h"
#include "tests/support/test_support.h"

namespace fr {
namespace {

using testing::SmallClient;
using testing::TestServer;

TEST(LinkSpecTest, ParsesRatesDelaysAndSchedules) {
  auto s = net::LinkSpec::Parse("rate=20mbit,delay=20ms");
  ASSERT_TRUE(s.ok()) << s.status();
  ASSERT_EQ(s->schedule.size(), 1u);
  EXPECT_EQ(s->schedule[0].rate_bits_per_s, 20e6);
  EXPECT_DOUBLE_EQ(s->one_way_delay_s, 0.02);
  s = net::LinkSpec::Parse("rate=50mbit@0s,10mbit@10s,50mbit@20s,burst=64kb,mtu=9000");
  ASSERT_TRUE(s.ok()) << s.status();
  ASSERT_EQ(s->schedule.size(), 3u);
  EXPECT_EQ(s->schedule[1].rate_bits_per_s, 10e6);
  EXPECT_EQ(s->schedule[2].at_s, 20.0);
  EXPECT_EQ(s->burst_bytes, 64u * 1024);
  EXPECT_EQ(s->mtu, 9000);
  EXPECT_EQ(s->RateAt(5.0), 50e6);
  EXPECT_EQ(s->RateAt(15.0), 10e6);
  EXPECT_TRUE(net::LinkSpec::Parse("delay=5ms")->schedule.empty());
  for (const char* bad : {"rate=20", "rate=fast", "rate=10mbit@5s,5mbit@1s", "speed=1mbit",
                          "rate=10mbit,2mbit", "delay=-1ms", "burst=1b", "mtu=10"}) {
    const auto r = net::LinkSpec::Parse(bad);
    EXPECT_FALSE(r.ok()) << bad;
    if (!r.ok()) {
      EXPECT_NE(r.status().message().find("--link"), std::string::npos) << bad;
    }
  }
}

// Enters a fresh namespace for this test process, or skips.
#define FR_REQUIRE_LINK(var, text)                                                   \
  auto var##_spec = net::LinkSpec::Parse(text);                                      \
  ASSERT_TRUE(var##_spec.ok()) << var##_spec.status();                               \
  auto var##_made = net::EmulatedLink::Create(*var##_spec);                          \
  if (!var##_made.ok()) GTEST_SKIP() << "no emulated link: " << var##_made.status(); \
  auto var = std::move(var##_made).value()

// At 20 Mbit/s `auto` lowers the quality factor below 1, and the server never holds more than
// a frame in flight and one waiting for the client (latency-bounded sending).
void CheckAutoUnderTheLink(const std::string& source, const char* link_text) {
  FR_REQUIRE_LINK(link, link_text);
  TestServer server(source);
  auto port = link->Attach(server.port());
  ASSERT_TRUE(port.ok()) << port.status();
  ClientAppOptions o = SmallClient(*port, "auto");
  o.render = false;
  o.frames = 90;
  std::size_t below_one = 0;
  o.on_decoded = [&](const DecodedFrame& f) { below_one += f.quality_scale < 0.999f; };
  auto report = RunClient(o);
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_TRUE(report->ok()) << report->close_reason;
  EXPECT_EQ(report->summary.frames_rendered, 90u);
  EXPECT_GT(below_one, 30u) << link->Describe();
  EXPECT_TRUE(report->summary.adaptive);
  EXPECT_GT(report->summary.rate_estimate_bps.median, 0.0);
  EXPECT_LE(server.server().max_frames_held(), 2u);
}

TEST(LinkTest, AutoLowersTheQualityOnA20MbitLinkOfIclNuim) {
  FR_REQUIRE_DATASET(dir, "icl_nuim_livingroom1");
  CheckAutoUnderTheLink("icl:" + dir, "rate=20mbit");
}

TEST(LinkTest, AutoLowersTheQualityOnA4MbitLinkOfTheSyntheticRoom) {
  CheckAutoUnderTheLink("synthetic?width=320&height=240", "rate=4mbit");
}

// Fixed conditions with latency-bounded sending only: the server still never holds more than
// two frames, even when the link carries less than the condition's bit rate.
TEST(LinkTest, AFixedConditionAboveTheLinkRateHoldsAtMostTwoFrames) {
  FR_REQUIRE_LINK(link, "rate=4mbit");
  TestServer server("synthetic?width=320&height=240");
  auto port = link->Attach(server.port());
  ASSERT_TRUE(port.ok()) << port.status();
  ClientAppOptions o = SmallClient(*port, "FREF");
  o.render = false;
  o.frames = 20;
  auto report = RunClient(o);
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_EQ(report->summary.frames_rendered, 20u);
  EXPECT_GT(report->summary.frames_dropped, 0u) << "the link should not carry every frame";
  EXPECT_LE(server.server().max_frames_held(), 2u);
}

TEST(LinkTest, TheRelayAddsItsDelayToTheRoundTrip) {
  FR_REQUIRE_LINK(link, "delay=25ms");
  TestServer server("synthetic?width=160&height=120");
  auto port = link->Attach(server.port());
  ASSERT_TRUE(port.ok()) << port.status();
  EXPECT_NE(*port, server.port()) << "no netem here: the relay carries the delay";
  ClientAppOptions o = SmallClient(*port, "F1");
  o.render = false;
  o.frames = 15;
  auto report = RunClient(o);
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_EQ(report->summary.frames_rendered, 15u);
  EXPECT_GE(report->summary.best_rtt_ms, 50.0) << link->Describe();
  EXPECT_LT(report->summary.best_rtt_ms, 500.0);
  EXPECT_GE(report->summary.gaze_to_photon_ms.median, 25.0);
}

TEST(LinkTest, TheScheduleChangesTheRateAndAutoFollows) {
  // A 16 KiB bucket: every frame larger than that is paced by the new rate, however slowly a
  // loaded machine makes frames (a 256 KiB bucket at 2 Mbit/s holds a second of a slow source).
  FR_REQUIRE_LINK(link, "rate=40mbit@0s,2mbit@2s,burst=16kb");
  TestServer server("synthetic?width=320&height=240");
  auto port = link->Attach(server.port());
  ASSERT_TRUE(port.ok()) << port.status();
  link->StartSchedule();
  ClientAppOptions o = SmallClient(*port, "auto");
  o.render = false;
  o.frames = 150;  // at least 5 s at 30 Hz, longer on a slow machine: well past the step
  o.max_run_s = 60.0;
  std::vector<std::pair<double, float>> estimates;  // (seconds since start, bytes/s)
  const std::int64_t start = SteadyNowMicros();
  o.on_decoded = [&](const DecodedFrame& f) {
    estimates.emplace_back((SteadyNowMicros() - start) * 1e-6, f.rate_estimate_bytes_per_s);
  };
  auto report = RunClient(o);
  ASSERT_TRUE(report.ok()) << report.status();
  ASSERT_GE(estimates.size(), 20u);
  const auto last = std::vector<std::pair<double, float>>(estimates.end() - 10, estimates.end());
  EXPECT_GT(last.front().first, 3.0) << "the run ended before the step";
  // The estimate can only follow a link that limits: a slow (sanitized, loaded) build may
  // produce less than 2 Mbit/s after the step, and then there is nothing to follow.
  const auto& frames = report->frames;
  ASSERT_GE(frames.size(), 10u);
  double tail_bytes = 0;
  for (std::size_t i = frames.size() - 10; i < frames.size(); ++i)
    tail_bytes += frames[i].payload_bytes;
  const double tail_s = frames.back().rendered_at_s - frames[frames.size() - 10].rendered_at_s;
  const double demand_bits_per_s = tail_s > 0 ? 8.0 * tail_bytes / tail_s : 0.0;
  if (demand_bits_per_s < 1e6) {
    GTEST_SKIP() << "after the step the server sent " << demand_bits_per_s / 1e6
                 << " Mbit/s, below what the 2 Mbit/s link carries: this build is too slow to "
                    "load the link";
  }
  std::vector<float> values;
  for (const auto& e : last) values.push_back(e.second);
  std::sort(values.begin(), values.end());
  // Within 3x of the new 2 Mbit/s (a twentieth of the 40 it came from): a sanitized build's
  // slow frames lag the estimate (4.6 Mbit/s seen under ASan; under 4 in a release build).
  EXPECT_LT(values[values.size() / 2] * 8.0, 6e6)
      << "the estimate did not follow the step down to 2 Mbit/s (the server sent "
      << demand_bits_per_s / 1e6 << " Mbit/s)";
}

}  // namespace
}  // namespace fr
