// Session: one connected client of the StreamServer (see stream_server.h for the policy).
//
// Created on the io thread from an admitted Hello; lives until Close(). Its pipeline thread
// foveates and encodes scenes for the client's latest gaze and condition (for `auto`, with the
// rate controller's budget) and posts finished frames to the io thread, where Deliver()
// applies the one-in-flight, one-waiting policy. The pipeline thread shares only `Inputs` with
// the session (never the Session itself), so the session can end on the io thread without
// waiting for an encode: its thread is handed to the server's reaper.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <variant>
#include <vector>

#include <boost/asio.hpp>

#include "foveation/condition.h"
#include "remote_server/streaming/admission.h"
#include "remote_server/streaming/connection.h"
#include "remote_server/streaming/delta_frame_builder.h"
#include "remote_server/streaming/frame_encoder.h"
#include "remote_server/streaming/rate_controller.h"

namespace fr {

class StreamServer;
struct StreamServerStats;

class Session : public std::enable_shared_from_this<Session> {
 public:
  Session(StreamServer* server, std::uint64_t id, std::shared_ptr<Connection> control,
          const proto::Hello& hello, NewSession plan, const proto::JoinSecret& secret);
  ~Session();

  // Sends Welcome and starts the pipeline (io thread).
  void Start();
  // A data stream asks to join (io thread). A bad join closes only `connection`.
  void AttachStream(const proto::StreamJoin& join, std::shared_ptr<Connection> connection);
  // Ends the session: Bye{code, reason} on every connection, pipeline stopped (io thread).
  void Close(proto::ByeCode code, const std::string& reason);

  std::uint64_t id() const { return id_; }
  StreamServerStats stats() const;
  std::size_t queued_bytes() const;
  const std::vector<double>& send_queue_samples_ms() const { return send_queue_ms_; }

  // A sent frame, as the rate controller hears of it.
  struct SentEvent {
    std::uint64_t frame_id = 0;
    std::size_t wire_bytes = 0;
    std::int64_t dispatch_us = 0, written_us = 0;
  };
  using LinkEvent = std::variant<SentEvent, proto::FrameReceipt, LinkSample>;

  // What the io thread hands the pipeline thread.
  struct Inputs {
    std::mutex mutex;
    std::condition_variable ready_cv;
    bool ready = false;  // every data stream joined
    std::atomic<bool> stop{false};
    std::optional<proto::Gaze> gaze;
    foveation::Condition condition;
    proto::ObjectFilter filter;
    std::deque<LinkEvent> link_events;  // bounded
    std::atomic<bool> adaptive{false};
    std::atomic<std::size_t> queued_frame_bytes{0};
    // Delta map frames are never dropped for a newer one (the client's map would miss their
    // changes): the pipeline starts the next only once every delta frame it posted was
    // dispatched (`undispatched`, under `mutex`, signalled on `dispatched_cv`).
    int undispatched = 0;
    std::condition_variable dispatched_cv;
    bool resync = false;  // the client asked for its block map again (MapResync)
  };

 private:
  void OnControlMessage(proto::Message message);
  void Deliver(std::shared_ptr<EncodedFrame> frame);
  void Dispatch(std::shared_ptr<EncodedFrame> frame);
  void OnChunkSent();
  void MaybeFinish();
  void SetReady();
  void PollLink();
  void PushLinkEvent(LinkEvent event);

  StreamServer* server_;
  const std::uint64_t id_;
  const proto::Hello hello_;
  const NewSession plan_;
  const proto::JoinSecret secret_;
  const std::string client_label_;                        // sanitised client name for logs
  std::vector<std::shared_ptr<Connection>> connections_;  // [0] control, [1..N] data streams
  boost::asio::steady_timer join_timer_, link_timer_, lifetime_timer_;
  std::shared_ptr<Inputs> inputs_;
  std::thread pipeline_;

  // io thread only.
  std::shared_ptr<EncodedFrame> inflight_, pending_;
  std::size_t inflight_remaining_ = 0;
  std::int64_t inflight_dispatch_us_ = 0;
  bool closed_ = false;
  RateWindow ping_rate_{kMaxPingsPerSecond}, gaze_rate_{kMaxGazePerSecond};
  std::atomic<std::uint64_t> gaze_received_{0}, gaze_dropped_{0};
  bool end_of_stream_ = false;
  std::int64_t started_us_ = 0;
  bool link_polling_ = false;
  std::vector<double> send_queue_ms_;  // per sent frame (bounded)
  std::atomic<std::uint64_t> frames_sent_{0}, frames_dropped_{0};
  std::uint64_t tx_closed_ = 0, rx_closed_ = 0;  // bytes of connections already gone
};

}  // namespace fr
