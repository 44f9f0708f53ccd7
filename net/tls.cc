#include "net/tls.h"

#include <openssl/err.h>
#include <boost/asio/ssl/error.hpp>

namespace fr::net {
namespace ssl = boost::asio::ssl;

namespace {

std::shared_ptr<ssl::context> NewContext(ssl::context::method method) {
  auto ctx = std::make_shared<ssl::context>(method);
  ctx->set_options(ssl::context::default_workarounds | ssl::context::no_sslv2 |
                   ssl::context::no_sslv3 | ssl::context::no_tlsv1 | ssl::context::no_tlsv1_1 |
                   ssl::context::single_dh_use);
  return ctx;
}

}  // namespace

StatusOr<std::shared_ptr<ssl::context>> MakeServerTlsContext(const TlsServerConfig& config) {
  if (config.certificate_chain_file.empty() || config.private_key_file.empty()) {
    return InvalidArgumentError("TLS needs both a certificate (--tls-cert) and a key (--tls-key)");
  }
  auto ctx = NewContext(ssl::context::tls_server);
  boost::system::error_code ec;
  ctx->use_certificate_chain_file(config.certificate_chain_file, ec);
  if (ec) {
    return InvalidArgumentError(config.certificate_chain_file +
                                ": cannot load the TLS certificate chain: " + DescribeTlsError(ec));
  }
  ctx->use_private_key_file(config.private_key_file, ssl::context::pem, ec);
  if (ec) {
    return InvalidArgumentError(config.private_key_file +
                                ": cannot load the TLS private key: " + DescribeTlsError(ec));
  }
  if (SSL_CTX_check_private_key(ctx->native_handle()) != 1) {
    return InvalidArgumentError(config.private_key_file + ": the key does not match " +
                                config.certificate_chain_file);
  }
  return ctx;
}

StatusOr<std::shared_ptr<ssl::context>> MakeClientTlsContext(const TlsClientConfig& config) {
  auto ctx = NewContext(ssl::context::tls_client);
  boost::system::error_code ec;
  if (config.ca_file.empty()) {
    ctx->set_default_verify_paths(ec);
    if (ec) return UnavailableError("TLS: the system trust store: " + DescribeTlsError(ec));
  } else {
    ctx->load_verify_file(config.ca_file, ec);
    if (ec) {
      return InvalidArgumentError(config.ca_file +
                                  ": cannot load the CA certificates: " + DescribeTlsError(ec));
    }
  }
  ctx->set_verify_mode(config.verify ? ssl::verify_peer : ssl::verify_none);
  return ctx;
}

std::string DescribeTlsError(const boost::system::error_code& ec) {
  std::string text = ec.message();
  if (ec.category() == boost::asio::error::get_ssl_category()) {
    char buf[256];
    ERR_error_string_n(static_cast<unsigned long>(ec.value()), buf, sizeof(buf));
    text = buf;
  }
  if (ec == boost::asio::ssl::error::stream_truncated) text = "the peer closed during TLS";
  return text;
}

}  // namespace fr::net
