#include "net/address.h"

#include <boost/asio/ip/address.hpp>

namespace fr::net {
namespace ip = boost::asio::ip;

namespace {

// IPv4-mapped IPv6 (::ffff:a.b.c.d) is the IPv4 host it maps.
ip::address Unmapped(const ip::address& a) {
  if (a.is_v6() && a.to_v6().is_v4_mapped()) {
    return ip::make_address_v4(ip::v4_mapped, a.to_v6());
  }
  return a;
}

}  // namespace

bool IsLoopbackAddress(const std::string& address) {
  boost::system::error_code ec;
  const ip::address a = ip::make_address(address, ec);
  return !ec && Unmapped(a).is_loopback();
}

std::string AddressPrefix(const std::string& address) {
  boost::system::error_code ec;
  const ip::address parsed = ip::make_address(address, ec);
  if (ec) return address;
  const ip::address a = Unmapped(parsed);
  if (a.is_v4()) {
    ip::address_v4::bytes_type b = a.to_v4().to_bytes();
    b[3] = 0;
    return ip::make_address_v4(b).to_string() + "/24";
  }
  ip::address_v6::bytes_type b = a.to_v6().to_bytes();
  for (std::size_t i = 8; i < b.size(); ++i) b[i] = 0;
  return ip::make_address_v6(b).to_string() + "/64";
}

std::string HostKey(const std::string& address) {
  boost::system::error_code ec;
  const ip::address parsed = ip::make_address(address, ec);
  if (ec) return address;
  const ip::address a = Unmapped(parsed);
  return a.is_v4() ? a.to_string() : AddressPrefix(a.to_string());
}

}  // namespace fr::net
