// ClientSession: the user_client's network side. Connects (control connection, plus the data
// streams in parallel mode, each joined with the session's secret), optionally over TLS, says
// Hello and reads Welcome — all within `connect_timeout_s` — then on its own io thread: reads
// region chunks into a FrameAssembler and reports each received frame (FrameReceipt), sends
// Gaze at `gaze_rate_hz` from a GazeSource, and exchanges Ping/Pong to estimate the server
// clock offset (NTP-style, minimum-RTT sample).
//
// The server is not trusted: a message over `max_incoming_bytes` ends the session before its
// payload is read; payloads are read as their bytes arrive (never allocated from the header
// alone) within `max_buffered_bytes` across all streams; a Welcome asking for more data streams
// than requested (or than `max_data_streams`) is refused.
#pragma once

#include <atomic>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <boost/asio.hpp>
#include <boost/asio/ssl/context.hpp>

#include "gaze/gaze_predictor.h"
#include "gaze/gaze_source.h"
#include "proto/messages.h"
#include "user_client/frame_assembler.h"

namespace fr {

struct ClientSessionOptions {
  std::string host = "127.0.0.1";
  std::uint16_t port = 7878;
  proto::Hello hello;
  double gaze_rate_hz = 120.0;  // >= 100 Hz, as the thesis' ROS bridge
  // Each Gaze carries the eye-in-head direction predicted for its display time (now + the
  // measured gaze-to-photon latency, set_prediction_horizon_s) and its uncertainty.
  gaze::PredictionMethod gaze_prediction = gaze::PredictionMethod::kSaccade;
  // Added to every Gaze's uncertainty, so the server's fovea is always this much wider
  // (gaze::PredictorOptions::fovea_margin_deg; with any method, `none` too).
  double fovea_margin_deg = 0.0;
  // A margin that follows the measured gaze-to-photon time instead (the p95 fixation drift over
  // it; gaze::PredictorOptions::latency_margin); the larger of the two applies.
  bool latency_margin = false;
  double ping_interval_s = 0.25;
  double connect_timeout_s = 5.0;  // connect + TLS + Hello/Welcome + joins
  std::uint32_t max_incoming_bytes = proto::kMaxPayloadBytes;  // per message (sent in Hello)
  std::size_t max_buffered_bytes = std::size_t{256} << 20;     // partly read payloads
  std::uint8_t max_data_streams = 16;
  // TLS when set (net/tls.h MakeClientTlsContext); the server's certificate is checked
  // against the host name.
  std::shared_ptr<boost::asio::ssl::context> tls;
  Status Validate() const;
};

// How a session ended.
struct SessionEnd {
  bool by_server = false;  // the server sent Bye
  proto::ByeCode code = proto::ByeCode::kClientFinished;
  std::string reason;
};

class ClientSession {
 public:
  // `assembler` (not owned) receives every chunk; it must outlive the session.
  ClientSession(const ClientSessionOptions& options, FrameAssembler* assembler);
  ~ClientSession();

  // Connect, Hello -> Welcome, join the data streams (blocking, within connect_timeout_s).
  // Then starts the io thread.
  Status Connect();
  // Starts sending gaze from `gaze` (not owned, must outlive the session), t = 0 now.
  void StartGaze(const GazeSource* gaze);
  // Switches the condition / object filter at run time (thread-safe).
  void SetCondition(const std::string& condition);
  void SetObjectFilter(const proto::ObjectFilter& filter);
  // Asks the server to send the whole block map again (the client lost a delta map frame).
  void RequestMapResync(std::uint32_t last_sequence);
  // Sends Bye and closes every connection (thread-safe, idempotent).
  void Close();

  const proto::Welcome& welcome() const { return welcome_; }
  bool closed() const { return closed_; }
  std::string close_reason() const;
  SessionEnd end() const;
  // server_clock ≈ client_clock + offset; valid once a Pong arrived (has_clock_offset()).
  std::int64_t clock_offset_us() const { return clock_offset_us_; }
  bool has_clock_offset() const { return best_rtt_us_ != INT64_MAX; }
  double best_rtt_ms() const;
  std::uint64_t rx_bytes() const { return rx_bytes_; }
  std::uint64_t tx_bytes() const { return tx_bytes_; }
  std::uint64_t gaze_sent() const { return gaze_sent_; }
  std::uint64_t receipts_sent() const { return receipts_sent_; }
  // The client's processing time per frame (decode + conversion + rendering), reported to the
  // server with each FrameReceipt (thread-safe).
  void set_processing_ms(double ms) { processing_ms_ = static_cast<float>(ms); }
  // What the gaze message with `sequence` carried; nothing if unknown (too old).
  struct SentGaze {
    std::uint32_t sequence = 0;
    std::int64_t send_us = 0;                              // client clock
    Eigen::Vector3f direction = Eigen::Vector3f::UnitZ();  // world frame, as sent
    float uncertainty_deg = 0.0f;
  };
  std::optional<SentGaze> GazeSent(std::uint32_t sequence) const;
  // The gaze source's time origin (client clock): Sample(t) is the gaze at gaze_start_us + t.
  std::int64_t gaze_start_us() const { return gaze_start_us_; }
  // How far ahead the gaze is predicted: the client's measured gaze-to-photon latency
  // (thread-safe; until it is set, the round trip plus one frame at 30 Hz).
  void set_prediction_horizon_s(double s) { prediction_horizon_s_ = s; }

 private:
  struct Stream;
  struct FrameArrival {
    std::int64_t first_rx_us = 0, last_rx_us = 0;
    std::uint32_t bytes = 0;
    std::uint16_t chunks = 0, count = 0;
  };
  enum class WriteClass { kAlways, kGaze, kPing, kReceipt };

  Status ConnectStream(const std::shared_ptr<Stream>& stream,
                       const boost::asio::ip::tcp::resolver::results_type& endpoints,
                       std::chrono::steady_clock::time_point deadline);
  Status ReadHandshakeMessage(const std::shared_ptr<Stream>& stream,
                              std::chrono::steady_clock::time_point deadline, proto::Message* out);
  Status WriteHandshakeMessage(const std::shared_ptr<Stream>& stream, const proto::Message& m,
                               std::chrono::steady_clock::time_point deadline);
  // Runs io_ until `done` holds or the deadline passes (then closes every stream).
  Status RunUntil(const std::function<bool()>& done, std::chrono::steady_clock::time_point deadline,
                  const std::string& what);
  // Reads what the stream holds and hands on every complete message in it.
  void ReadSome(std::shared_ptr<Stream> stream);
  void OnMessage(proto::Message message, std::int64_t header_rx_us, std::size_t wire_bytes);
  void NoteArrival(const proto::RegionChunk& chunk, std::int64_t first_rx_us,
                   std::int64_t last_rx_us, std::size_t wire_bytes);
  void SendReceipt(std::uint64_t frame_id, const FrameArrival& a);
  void SendOnControl(const proto::Message& message, WriteClass cls);
  void WriteNext();
  void GazeTick();
  void PingTick();
  void OnWriteFailed(const std::string& error);
  void Fail(const std::string& reason);

  ClientSessionOptions options_;
  FrameAssembler* assembler_;
  boost::asio::io_context io_;
  std::vector<std::shared_ptr<Stream>> streams_;  // [0] control
  boost::asio::steady_timer gaze_timer_, ping_timer_, write_grace_timer_;
  std::thread io_thread_;
  proto::Welcome welcome_;
  const GazeSource* gaze_ = nullptr;
  std::atomic<std::int64_t> gaze_start_us_{0};
  gaze::GazePredictor predictor_;               // io thread
  std::optional<Eigen::Isometry3f> last_head_;  // io thread: for the head's extrapolation
  double last_head_t_s_ = 0.0;
  std::atomic<double> prediction_horizon_s_{-1.0};
  std::uint32_t gaze_sequence_ = 0, ping_sequence_ = 0;
  std::atomic<bool> closed_{false};
  mutable std::mutex reason_mutex_;
  SessionEnd end_;
  std::atomic<std::int64_t> clock_offset_us_{0};
  std::atomic<std::int64_t> best_rtt_us_{INT64_MAX};
  std::atomic<std::uint64_t> rx_bytes_{0}, tx_bytes_{0}, gaze_sent_{0}, receipts_sent_{0};
  std::atomic<float> processing_ms_{0.0f};
  std::size_t buffered_bytes_ = 0;  // io thread: receive buffers across streams
  // Control-connection writes: one in flight, the rest queued by class.
  struct Queued {
    std::vector<std::uint8_t> bytes;
    WriteClass cls;
  };
  std::deque<Queued> write_queue_;
  bool writing_ = false;
  bool write_failed_ = false;  // io thread: a write failed; the reader decides the end
  bool closing_ = false;
  std::map<std::uint64_t, FrameArrival> arrivals_;  // frames being received (bounded)
  // Recent gaze messages, by sequence (ring): gaze-to-photon latency and gaze error.
  mutable std::mutex gaze_sent_mutex_;
  std::vector<SentGaze> gaze_ring_;
};

}  // namespace fr
