// ByteStream: one TCP connection, plain or TLS, behind one interface, so that the framed
// protocol code (server Connection, ClientSession) is written once. It models Asio's
// AsyncReadStream / AsyncWriteStream for completion-handler callbacks (asio::async_read and
// async_write compose on it). Not thread-safe: use it from one io thread.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <utility>

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/ssl/stream.hpp>

namespace fr::net {

class ByteStream {
 public:
  using tcp = boost::asio::ip::tcp;
  using executor_type = tcp::socket::executor_type;

  // Plain TCP.
  explicit ByteStream(tcp::socket socket) : plain_(std::move(socket)) {}
  // TLS over `socket` with `context` (kept alive by the stream).
  ByteStream(tcp::socket socket, std::shared_ptr<boost::asio::ssl::context> context)
      : context_(std::move(context)), tls_(std::in_place, std::move(socket), *context_) {}

  bool is_tls() const { return tls_.has_value(); }
  executor_type get_executor() { return lowest_layer().get_executor(); }
  tcp::socket& lowest_layer() { return tls_ ? tls_->next_layer() : *plain_; }
  const tcp::socket& lowest_layer() const { return tls_ ? tls_->next_layer() : *plain_; }
  int native_handle() { return lowest_layer().native_handle(); }
  // The TLS object (for SNI and host-name verification); null for plain TCP.
  boost::asio::ssl::stream<tcp::socket>* tls() { return tls_ ? &*tls_ : nullptr; }

  // TLS handshake (immediate success for plain TCP).
  template <typename Handler>
  void async_handshake(boost::asio::ssl::stream_base::handshake_type type, Handler&& handler) {
    if (tls_) return tls_->async_handshake(type, std::forward<Handler>(handler));
    boost::asio::post(get_executor(), [h = std::forward<Handler>(handler)]() mutable {
      h(boost::system::error_code());
    });
  }
  template <typename MutableBuffers, typename Handler>
  void async_read_some(const MutableBuffers& buffers, Handler&& handler) {
    if (tls_) return tls_->async_read_some(buffers, std::forward<Handler>(handler));
    plain_->async_read_some(buffers, std::forward<Handler>(handler));
  }
  template <typename ConstBuffers, typename Handler>
  void async_write_some(const ConstBuffers& buffers, Handler&& handler) {
    if (tls_) return tls_->async_write_some(buffers, std::forward<Handler>(handler));
    plain_->async_write_some(buffers, std::forward<Handler>(handler));
  }
  // Blocking variants (the client's handshake phase).
  template <typename MutableBuffers>
  std::size_t read_some(const MutableBuffers& buffers, boost::system::error_code& ec) {
    return tls_ ? tls_->read_some(buffers, ec) : plain_->read_some(buffers, ec);
  }
  template <typename ConstBuffers>
  std::size_t write_some(const ConstBuffers& buffers, boost::system::error_code& ec) {
    return tls_ ? tls_->write_some(buffers, ec) : plain_->write_some(buffers, ec);
  }

  // Closes the TCP connection at once (no TLS close_notify: the protocol's Bye ends sessions).
  void Close() {
    boost::system::error_code ec;
    lowest_layer().shutdown(tcp::socket::shutdown_both, ec);
    lowest_layer().close(ec);
  }
  // "address:port" of the peer, or "unknown".
  std::string peer() const {
    boost::system::error_code ec;
    const auto ep = lowest_layer().remote_endpoint(ec);
    return ec ? "unknown" : ep.address().to_string() + ":" + std::to_string(ep.port());
  }

 private:
  std::shared_ptr<boost::asio::ssl::context> context_;
  std::optional<tcp::socket> plain_;
  std::optional<boost::asio::ssl::stream<tcp::socket>> tls_;
};

}  // namespace fr::net
