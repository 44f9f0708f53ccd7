#include <gtest/gtest.h>

#include "net/address.h"

namespace fr::net {
namespace {

TEST(AddressTest, LoopbackIsTheLoopbackRangesOnly) {
  EXPECT_TRUE(IsLoopbackAddress("127.0.0.1"));
  EXPECT_TRUE(IsLoopbackAddress("127.200.3.4"));
  EXPECT_TRUE(IsLoopbackAddress("::1"));
  EXPECT_TRUE(IsLoopbackAddress("::ffff:127.0.0.1"));
  EXPECT_FALSE(IsLoopbackAddress("10.0.0.1"));
  EXPECT_FALSE(IsLoopbackAddress("::ffff:10.0.0.1"));
  EXPECT_FALSE(IsLoopbackAddress("2001:db8::1"));
  EXPECT_FALSE(IsLoopbackAddress("localhost"));  // a name, not an address
  EXPECT_FALSE(IsLoopbackAddress(""));
}

// Issue 37 M2: limits counted per exact address, and an IPv6 /64 is one host.
TEST(AddressTest, PrefixesAreSlash24AndSlash64) {
  EXPECT_EQ(AddressPrefix("192.168.1.77"), "192.168.1.0/24");
  EXPECT_EQ(AddressPrefix("192.168.1.3"), AddressPrefix("192.168.1.250"));
  EXPECT_NE(AddressPrefix("192.168.1.3"), AddressPrefix("192.168.2.3"));
  EXPECT_EQ(AddressPrefix("::ffff:192.168.1.9"), "192.168.1.0/24");
  EXPECT_EQ(AddressPrefix("2001:db8:1:2:aaaa::1"), "2001:db8:1:2::/64");
  EXPECT_EQ(AddressPrefix("2001:db8:1:2:ffff:ffff:ffff:ffff"), AddressPrefix("2001:db8:1:2::5"));
  EXPECT_NE(AddressPrefix("2001:db8:1:2::5"), AddressPrefix("2001:db8:1:3::5"));
  EXPECT_EQ(AddressPrefix("not an address"), "not an address");
}

TEST(AddressTest, AHostIsAnIpv4AddressOrAnIpv6Slash64) {
  EXPECT_EQ(HostKey("192.168.1.77"), "192.168.1.77");
  EXPECT_EQ(HostKey("::ffff:192.168.1.77"), "192.168.1.77");
  EXPECT_EQ(HostKey("2001:db8:1:2::7"), HostKey("2001:db8:1:2:1:2:3:4"));
}

}  // namespace
}  // namespace fr::net
