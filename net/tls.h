// TLS contexts for the streaming connections (Boost.Asio's SSL layer over OpenSSL). TLS 1.2 is
// the oldest version either side accepts; the server presents a certificate chain, the client
// verifies it against a CA file (or the system's store) and the host name it connected to.
#pragma once

#include <memory>
#include <string>

#include <boost/asio/ssl/context.hpp>

#include "core/status.h"

namespace fr::net {

struct TlsServerConfig {
  std::string certificate_chain_file;  // PEM
  std::string private_key_file;        // PEM
};
StatusOr<std::shared_ptr<boost::asio::ssl::context>> MakeServerTlsContext(
    const TlsServerConfig& config);

struct TlsClientConfig {
  std::string ca_file;  // PEM; empty = the system's default trust store
  bool verify = true;   // false only for tests that exercise a failing peer
};
StatusOr<std::shared_ptr<boost::asio::ssl::context>> MakeClientTlsContext(
    const TlsClientConfig& config);

// The OpenSSL error queue as one line (for handshake failures).
std::string DescribeTlsError(const boost::system::error_code& ec);

}  // namespace fr::net
