// What an IP address is, for the connection limits: loopback or not, and the network prefix
// that one attacker is assumed to hold (an IPv4 /24, an IPv6 /64 — a single host usually gets a
// whole /64, so counting exact IPv6 addresses would let it take every slot).
#pragma once

#include <string>

namespace fr::net {

// Whether `address` (text, IPv4 or IPv6) is a loopback address: 127.0.0.0/8, ::1, or an
// IPv4-mapped 127/8. False for anything that does not parse.
bool IsLoopbackAddress(const std::string& address);

// The prefix `address` is counted under: "a.b.c.0/24" for IPv4 (and IPv4-mapped IPv6),
// "x:x:x:x::/64" for IPv6. An unparsable address is its own prefix.
std::string AddressPrefix(const std::string& address);

// The host `address` is counted as: the IPv4 address itself, or the IPv6 /64 (as
// AddressPrefix). Sessions and connections are capped per host; pending handshakes, accepts
// and failed authentications per prefix.
std::string HostKey(const std::string& address);

}  // namespace fr::net
