// Session: one connected client of the StreamServer (see stream_server.h for the policy).
// Created on the io thread from a Hello; lives until Close(). Its pipeline thread foveates and
// encodes scenes for the client's latest gaze and condition and posts finished frames to the
// io thread, where Deliver() applies the one-in-flight, one-waiting policy.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <boost/asio.hpp>

#include "foveation/condition.h"
#include "foveation/gaze.h"
#include "remote_server/streaming/connection.h"
#include "remote_server/streaming/frame_encoder.h"

namespace fr {

class StreamServer;
struct StreamServerStats;

class Session : public std::enable_shared_from_this<Session> {
 public:
  Session(StreamServer* server, std::uint64_t id, std::shared_ptr<Connection> control,
          const proto::Hello& hello, foveation::Condition condition, std::uint8_t data_streams);
  ~Session();

  // Sends Welcome and starts the pipeline (io thread).
  void Start();
  // A parallel data stream joined (io thread). Invalid indices close the session.
  void AttachStream(std::uint8_t index, std::shared_ptr<Connection> connection);
  // Ends the session: Bye on every connection, pipeline stopped (io thread).
  void Close(const std::string& reason);

  std::uint64_t id() const { return id_; }
  StreamServerStats stats() const;
  std::size_t queued_bytes() const;

 private:
  void OnControlMessage(proto::Message message);
  void PipelineLoop();
  void Deliver(std::shared_ptr<EncodedFrame> frame);
  void Dispatch(std::shared_ptr<EncodedFrame> frame);
  void OnChunkSent();
  bool Ready() const;
  void MaybeFinish();

  StreamServer* server_;
  const std::uint64_t id_;
  proto::Hello hello_;
  std::vector<std::shared_ptr<Connection>> connections_;  // [0] control, [1..N] data streams
  std::uint8_t data_streams_;
  boost::asio::steady_timer join_timer_;

  // Shared with the pipeline thread.
  mutable std::mutex state_mutex_;
  std::optional<foveation::Gaze> gaze_;
  foveation::Condition condition_;
  proto::ObjectFilter object_filter_;
  std::atomic<bool> stop_{false};
  std::thread pipeline_;

  // io thread only.
  std::shared_ptr<EncodedFrame> inflight_, pending_;
  std::size_t inflight_remaining_ = 0;
  bool closed_ = false;
  bool end_of_stream_ = false;
  std::atomic<std::uint64_t> frames_sent_{0}, frames_dropped_{0};
  std::atomic<std::uint64_t> tx_closed_{0}, rx_closed_{0};  // bytes of connections already gone
};

}  // namespace fr
