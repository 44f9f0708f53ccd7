#include <gtest/gtest.h>

#include "remote_server/sources/source_factory.h"

namespace fr {
namespace {

// No camera is attached to CI machines: opening one must fail cleanly, naming OpenNI2's reason.
TEST(OpenNI2SourceTest, OpenNI2WithoutDeviceIsAClearError) {
  const auto s = OpenSource("openni2");
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().code(), StatusCode::kUnavailable);
  EXPECT_NE(s.status().message().find("openni2"), std::string::npos) << s.status();
}

}  // namespace
}  // namespace fr
