// The client's options: defaults valid, nonsense refused by name (and by RunClient, before it
// connects anywhere).
#include <gtest/gtest.h>

#include "user_client/client_app.h"

namespace fr {
namespace {

TEST(ClientOptionsTest, DefaultsAreValidAndNonsenseIsRefused) {
  EXPECT_TRUE(gl::RenderViewOptions{}.Validate().ok());
  EXPECT_TRUE(ClientAppOptions{}.Validate().ok());
  ClientAppOptions o;
  o.view.far_m = o.view.near_m;
  EXPECT_NE(o.Validate().message().find("far_m"), std::string::npos);
  o = {};
  o.decode_threads = 0;
  EXPECT_NE(o.Validate().message().find("decode-threads"), std::string::npos);
  const auto report = RunClient(o);
  ASSERT_FALSE(report.ok());
  EXPECT_NE(report.status().message().find("decode-threads"), std::string::npos);
}

}  // namespace
}  // namespace fr
