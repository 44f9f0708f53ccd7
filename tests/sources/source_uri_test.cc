#include "remote_server/sources/source_uri.h"

#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "remote_server/sources/source_factory.h"

namespace fr {
namespace {

TEST(SourceUriTest, ParsesSchemePathAndQuery) {
  const auto u = SourceUri::Parse("icl:/data/lr kt0?depth_scale=1000&max_gap_s=0.05");
  ASSERT_TRUE(u.ok()) << u.status();
  EXPECT_EQ(u->scheme, "icl");
  EXPECT_EQ(u->path, "/data/lr kt0");
  SourceOptions o;
  ASSERT_TRUE(u->ApplyQuery(&o).ok());
  EXPECT_DOUBLE_EQ(o.depth_scale, 1000.0);
  EXPECT_DOUBLE_EQ(o.max_gap_s, 0.05);
}

TEST(SourceUriTest, BareSchemes) {
  EXPECT_TRUE(SourceUri::Parse("synthetic").ok());
  EXPECT_TRUE(SourceUri::Parse("openni2").ok());
  const auto s = SourceUri::Parse("synthetic:room-static?seed=4&frames=10");
  ASSERT_TRUE(s.ok());
  SourceOptions o;
  ASSERT_TRUE(s->ApplyQuery(&o).ok());
  EXPECT_EQ(o.seed, 4u);
  EXPECT_EQ(o.synthetic_frames, 10);
}

TEST(SourceUriTest, RejectsUnknownSchemeAndKeys) {
  const auto u = SourceUri::Parse("kinect:/dev/0");
  ASSERT_FALSE(u.ok());
  EXPECT_NE(u.status().message().find("unknown scheme 'kinect'"), std::string::npos);
  const auto q = SourceUri::Parse("synthetic?exposure=2");
  ASSERT_TRUE(q.ok());
  SourceOptions o;
  const Status s = q->ApplyQuery(&o);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("'exposure'"), std::string::npos);
  EXPECT_FALSE(OpenSource("icl:").ok());
}

TEST(SourceUriTest, NonFiniteAndNonIntegralValuesAreRefusedNamingTheKey) {
  // Casting NaN or 1e30 to an integer is undefined: such values never reach the options.
  for (const char* query : {"width=nan", "height=1e30", "seed=-1", "seed=2.5", "frames=inf",
                            "depth_scale=nan", "speed=inf", "max_gap_s=nan"}) {
    const auto u = SourceUri::Parse(std::string("synthetic?") + query);
    ASSERT_TRUE(u.ok()) << query;
    SourceOptions o;
    const Status s = u->ApplyQuery(&o);
    EXPECT_FALSE(s.ok()) << query;
    const std::string key = std::string(query).substr(0, std::string(query).find('='));
    EXPECT_NE(s.message().find(key), std::string::npos) << s;
  }
  SourceOptions o;
  o.depth_scale = std::nan("");
  EXPECT_FALSE(o.Validate().ok());
}

TEST(SourceUriTest, DefaultOptionsAreValid) { EXPECT_TRUE(SourceOptions{}.Validate().ok()); }

}  // namespace
}  // namespace fr
