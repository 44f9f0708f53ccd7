#include "remote_server/streaming/connection.h"

#include <sys/socket.h>
#include <sys/time.h>

#include <chrono>
#include <future>
#include <memory>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <boost/asio.hpp>

#include "proto/messages.h"

namespace fr {
namespace {

namespace asio = boost::asio;
using asio::ip::tcp;

std::uint8_t PatternByte(int message, std::size_t i) {
  return static_cast<std::uint8_t>(message * 7 + static_cast<int>(i));
}

// A delta frame is hundreds of small chunks queued at once: they go out in a few writes, each
// arriving whole and in order, the large bodies among them sent from where they are.
TEST(ConnectionTest, ABurstOfSmallMessagesGoesOutInFewWritesIntactAndInOrder) {
  asio::io_context io;
  tcp::acceptor acceptor(io, tcp::endpoint(asio::ip::address_v4::loopback(), 0));
  tcp::socket client(io);
  client.connect(acceptor.local_endpoint());
  tcp::socket accepted = acceptor.accept();
  timeval timeout{10, 0};  // a lost message fails the test instead of hanging it
  ASSERT_EQ(setsockopt(client.native_handle(), SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof(timeout)),
            0);
  auto connection =
      std::make_shared<Connection>(net::ByteStream(std::move(accepted)), ConnectionLimits{});
  connection->Start([](proto::Message) {}, [](const std::string&) {});

  constexpr int kMessages = 600;
  constexpr std::size_t kLargeBody = 20000;
  auto large = std::make_shared<std::vector<std::uint8_t>>(kLargeBody);
  std::vector<int> sent;
  std::promise<void> all_sent;
  for (int i = 0; i < kMessages; ++i) {
    proto::RegionChunk chunk;
    chunk.frame_id = 1;
    chunk.region_count = kMessages;
    chunk.region_index = static_cast<std::uint16_t>(i);
    OutgoingMessage m;
    if (i % 50 == 49) {  // referenced in place, not copied
      for (std::size_t k = 0; k < kLargeBody; ++k) (*large)[k] = PatternByte(49, k);
      proto::EncodeRegionChunkPrefix(chunk, kLargeBody, &m.head);
      m.body = large->data();
      m.body_size = kLargeBody;
      m.keep_alive = large;
    } else {
      chunk.payload.resize(static_cast<std::size_t>(i % 300));
      for (std::size_t k = 0; k < chunk.payload.size(); ++k) chunk.payload[k] = PatternByte(i, k);
      proto::EncodeMessage(chunk, &m.head);
    }
    m.send_class = SendClass::kFrame;
    m.on_sent = [&sent, &all_sent, i] {
      sent.push_back(i);
      if (i == kMessages - 1) all_sent.set_value();
    };
    ASSERT_TRUE(connection->Send(std::move(m)));
  }
  std::thread io_thread([&io] { io.run(); });

  proto::MessageParser parser;
  int received = 0;
  std::uint64_t bytes_read = 0;
  while (received < kMessages) {
    const proto::MessageParser::Space space = parser.FreeSpace();
    boost::system::error_code ec;
    const std::size_t n = client.read_some(asio::buffer(space.data, space.size), ec);
    if (ec) {
      ADD_FAILURE() << "after " << received << " messages: " << ec.message();
      break;
    }
    parser.Commit(n);
    bytes_read += n;
    for (auto m = parser.Next(); m.ok(); m = parser.Next()) {
      const auto* chunk = std::get_if<proto::RegionChunk>(&*m);
      ASSERT_NE(chunk, nullptr);
      ASSERT_EQ(chunk->region_index, received) << "out of order";
      const int pattern = received % 50 == 49 ? 49 : received;
      const std::size_t size = received % 50 == 49 ? kLargeBody : received % 300;
      ASSERT_EQ(chunk->payload.size(), size) << "message " << received;
      for (std::size_t k = 0; k < size; ++k) {
        ASSERT_EQ(chunk->payload[k], PatternByte(pattern, k)) << "message " << received;
      }
      ++received;
    }
  }
  EXPECT_EQ(received, kMessages);
  const bool done =
      all_sent.get_future().wait_for(std::chrono::seconds(10)) == std::future_status::ready;
  asio::post(io, [&] {
    connection->Abort("test over");
    io.stop();
  });
  io_thread.join();
  ASSERT_TRUE(done) << "not every message was reported sent";
  ASSERT_EQ(sent.size(), static_cast<std::size_t>(kMessages));
  for (int i = 0; i < kMessages; ++i) EXPECT_EQ(sent[static_cast<std::size_t>(i)], i);
  // One write per message before; now at most 64 messages (or 256 KiB) per write.
  EXPECT_LE(connection->writes(), static_cast<std::uint64_t>(kMessages / 8))
      << "messages should share writes";
  EXPECT_EQ(connection->tx_bytes(), bytes_read);
}

}  // namespace
}  // namespace fr
