// Test helpers for the networking tests: a self-signed TLS certificate made in-process, and a
// raw protocol peer (a blocking socket that speaks proto/ messages byte for byte), for
// playing a misbehaving client or server.
#pragma once

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <boost/asio.hpp>

#include "core/status.h"
#include "proto/messages.h"

namespace fr::testing {

struct TlsFiles {
  std::string certificate, key;  // PEM files in a scratch directory
};
// A self-signed certificate for CN=localhost with subjectAltName DNS:localhost, IP:127.0.0.1.
TlsFiles MakeSelfSignedCertificate();

// A blocking TCP peer with a receive timeout.
class RawPeer {
 public:
  RawPeer();
  // From `from` (a local address to bind, e.g. another 127.x.y.z) when it is not empty.
  Status Connect(std::uint16_t port, const std::string& host = "127.0.0.1",
                 const std::string& from = "");
  Status Send(const proto::Message& m);
  Status SendBytes(const std::vector<std::uint8_t>& bytes);
  // The next message, or an error (timeout, closed, malformed) within `timeout_s`.
  StatusOr<proto::Message> Receive(double timeout_s = 5.0);
  // Reads until the peer closes or `timeout_s` passes; true when it closed.
  bool WaitClosed(double timeout_s);
  // Sets SO_RCVBUF (before reading, to make a slow reader).
  void SetReceiveBuffer(int bytes);
  boost::asio::ip::tcp::socket& socket() { return socket_; }

 private:
  boost::asio::io_context io_;
  boost::asio::ip::tcp::socket socket_;
  proto::MessageParser parser_;
};

// A minimal in-test server: accepts one connection on a free loopback port; the test then
// plays the server's side of the protocol with RawPeer-like calls.
class RawServer {
 public:
  RawServer();
  std::uint16_t port() const { return port_; }
  // Waits for the client to connect (within `timeout_s`).
  Status Accept(double timeout_s = 5.0);
  Status Send(const proto::Message& m);
  Status SendBytes(const std::vector<std::uint8_t>& bytes);
  StatusOr<proto::Message> Receive(double timeout_s = 5.0);
  void Close();

 private:
  boost::asio::io_context io_;
  boost::asio::ip::tcp::acceptor acceptor_;
  boost::asio::ip::tcp::socket socket_;
  proto::MessageParser parser_;
  std::uint16_t port_ = 0;
};

// A Welcome as the real server would send it (the client accepts it).
proto::Welcome PlausibleWelcome();

// An IPv4 address of this machine that is not loopback (connections to it stay on this
// machine), or nothing when it has none.
std::optional<std::string> NonLoopbackLocalAddress();

// Resident set size of this process, bytes (Linux /proc/self/statm).
std::size_t ResidentBytes();

}  // namespace fr::testing
