#include "tests/support/net_test_support.h"

#include <ifaddrs.h>
#include <netinet/in.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <memory>

#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/x509.h>
#include <openssl/x509v3.h>

#include "tests/support/test_support.h"

namespace fr::testing {
namespace asio = boost::asio;
using asio::ip::tcp;

namespace {

void AddExtension(X509* cert, int nid, const char* value) {
  X509V3_CTX ctx;
  X509V3_set_ctx_nodb(&ctx);
  X509V3_set_ctx(&ctx, cert, cert, nullptr, nullptr, 0);
  X509_EXTENSION* ext = X509V3_EXT_conf_nid(nullptr, &ctx, nid, value);
  X509_add_ext(cert, ext, -1);
  X509_EXTENSION_free(ext);
}

StatusOr<proto::Message> ReceiveOn(asio::io_context& io, tcp::socket& socket,
                                   proto::MessageParser& parser, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::microseconds(static_cast<std::int64_t>(timeout_s * 1e6));
  std::array<std::uint8_t, 65536> buf;
  while (true) {
    auto m = parser.Next();
    if (m.ok() || m.status().code() != StatusCode::kOutOfRange) return m;
    std::optional<boost::system::error_code> result;
    std::size_t n = 0;
    socket.async_read_some(asio::buffer(buf), [&](boost::system::error_code ec, std::size_t got) {
      result = ec;
      n = got;
    });
    io.restart();
    io.run_until(deadline);
    if (!result) {
      socket.cancel();
      io.restart();
      io.run();
      return UnavailableError("timed out waiting for a message");
    }
    if (*result) return UnavailableError("connection closed: " + result->message());
    parser.Append(buf.data(), n);
  }
}

Status SendOn(tcp::socket& socket, const std::vector<std::uint8_t>& bytes) {
  boost::system::error_code ec;
  asio::write(socket, asio::buffer(bytes), ec);
  return ec ? IoError("send: " + ec.message()) : Status::Ok();
}

}  // namespace

TlsFiles MakeSelfSignedCertificate() {
  EVP_PKEY* key = EVP_EC_gen("P-256");
  X509* cert = X509_new();
  X509_set_version(cert, 2);
  ASN1_INTEGER_set(X509_get_serialNumber(cert), 1);
  X509_gmtime_adj(X509_getm_notBefore(cert), -3600);
  X509_gmtime_adj(X509_getm_notAfter(cert), 86400);
  X509_set_pubkey(cert, key);
  X509_NAME* name = X509_get_subject_name(cert);
  X509_NAME_add_entry_by_txt(name, "CN", MBSTRING_ASC,
                             reinterpret_cast<const unsigned char*>("localhost"), -1, -1, 0);
  X509_set_issuer_name(cert, name);
  AddExtension(cert, NID_subject_alt_name, "DNS:localhost,IP:127.0.0.1");
  AddExtension(cert, NID_basic_constraints, "critical,CA:TRUE");
  X509_sign(cert, key, EVP_sha256());
  const std::string dir = MakeScratchDir("tls");
  TlsFiles files{dir + "/cert.pem", dir + "/key.pem"};
  FILE* c = std::fopen(files.certificate.c_str(), "w");
  PEM_write_X509(c, cert);
  std::fclose(c);
  FILE* k = std::fopen(files.key.c_str(), "w");
  PEM_write_PrivateKey(k, key, nullptr, nullptr, 0, nullptr, nullptr);
  std::fclose(k);
  X509_free(cert);
  EVP_PKEY_free(key);
  return files;
}

RawPeer::RawPeer() : socket_(io_), parser_(proto::kMaxPayloadBytes) {}

Status RawPeer::Connect(std::uint16_t port, const std::string& host, const std::string& from) {
  boost::system::error_code ec;
  if (!from.empty()) {
    const asio::ip::tcp::endpoint local(asio::ip::make_address(from), 0);
    socket_.open(local.protocol(), ec);
    if (!ec) socket_.bind(local, ec);
    if (ec) return UnavailableError("bind " + from + ": " + ec.message());
  }
  socket_.connect({asio::ip::make_address(host), port}, ec);
  return ec ? UnavailableError("connect: " + ec.message()) : Status::Ok();
}

Status RawPeer::Send(const proto::Message& m) {
  std::vector<std::uint8_t> bytes;
  proto::EncodeMessage(m, &bytes);
  return SendOn(socket_, bytes);
}

Status RawPeer::SendBytes(const std::vector<std::uint8_t>& bytes) { return SendOn(socket_, bytes); }

StatusOr<proto::Message> RawPeer::Receive(double timeout_s) {
  return ReceiveOn(io_, socket_, parser_, timeout_s);
}

bool RawPeer::WaitClosed(double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::microseconds(static_cast<std::int64_t>(timeout_s * 1e6));
  std::array<std::uint8_t, 65536> buf;
  while (std::chrono::steady_clock::now() < deadline) {
    std::optional<boost::system::error_code> result;
    socket_.async_read_some(asio::buffer(buf),
                            [&](boost::system::error_code ec, std::size_t) { result = ec; });
    io_.restart();
    io_.run_until(deadline);
    if (!result) {
      socket_.cancel();
      io_.restart();
      io_.run();
      return false;
    }
    if (*result) return true;
  }
  return false;
}

void RawPeer::SetReceiveBuffer(int bytes) {
  boost::system::error_code ec;
  socket_.set_option(asio::socket_base::receive_buffer_size(bytes), ec);
}

RawServer::RawServer()
    : acceptor_(io_, tcp::endpoint(asio::ip::make_address("127.0.0.1"), 0)),
      socket_(io_),
      parser_(proto::kMaxPayloadBytes) {
  port_ = acceptor_.local_endpoint().port();
}

Status RawServer::Accept(double timeout_s) {
  std::optional<boost::system::error_code> result;
  acceptor_.async_accept(socket_, [&](boost::system::error_code ec) { result = ec; });
  io_.restart();
  io_.run_for(std::chrono::microseconds(static_cast<std::int64_t>(timeout_s * 1e6)));
  if (!result) return UnavailableError("no client connected");
  return *result ? UnavailableError(result->message()) : Status::Ok();
}

Status RawServer::Send(const proto::Message& m) {
  std::vector<std::uint8_t> bytes;
  proto::EncodeMessage(m, &bytes);
  return SendOn(socket_, bytes);
}

Status RawServer::SendBytes(const std::vector<std::uint8_t>& bytes) {
  return SendOn(socket_, bytes);
}

StatusOr<proto::Message> RawServer::Receive(double timeout_s) {
  return ReceiveOn(io_, socket_, parser_, timeout_s);
}

void RawServer::Close() {
  boost::system::error_code ec;
  socket_.close(ec);
}

proto::Welcome PlausibleWelcome() {
  proto::Welcome w;
  w.session_id = 1;
  w.server_info = "hostile test server";
  w.width = 320, w.height = 240, w.fx = w.fy = 262.5f, w.cx = 159.5f, w.cy = 119.5f;
  w.condition = "F2";
  w.stream_count = 0;
  return w;
}

std::size_t ResidentBytes() {
  std::ifstream statm("/proc/self/statm");
  std::size_t pages_total = 0, pages_resident = 0;
  statm >> pages_total >> pages_resident;
  return pages_resident * static_cast<std::size_t>(sysconf(_SC_PAGESIZE));
}

std::optional<std::string> NonLoopbackLocalAddress() {
  ifaddrs* list = nullptr;
  if (getifaddrs(&list) != 0) return std::nullopt;
  std::optional<std::string> found;
  for (ifaddrs* i = list; i != nullptr && !found; i = i->ifa_next) {
    if (i->ifa_addr == nullptr || i->ifa_addr->sa_family != AF_INET) continue;
    const auto* in = reinterpret_cast<const sockaddr_in*>(i->ifa_addr);
    const boost::asio::ip::address_v4 a(ntohl(in->sin_addr.s_addr));
    if (!a.is_loopback()) found = a.to_string();
  }
  freeifaddrs(list);
  return found;
}

}  // namespace fr::testing
