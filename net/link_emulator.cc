#include "net/link_emulator.h"

#include <fcntl.h>
#include <sched.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <deque>
#include <sstream>

#include <boost/asio.hpp>

#include "core/log.h"

extern char** environ;

namespace fr::net {
namespace asio = boost::asio;
using asio::ip::tcp;

namespace {

StatusOr<double> ParseQuantity(const std::string& text,
                               const std::vector<std::pair<std::string, double>>& units,
                               const std::string& what) {
  std::size_t end = 0;
  double v = 0.0;
  try {
    v = std::stod(text, &end);
  } catch (...) {
    return InvalidArgumentError("--link: " + what + " '" + text + "' is not a number with a unit");
  }
  const std::string unit = text.substr(end);
  for (const auto& [name, scale] : units) {
    if (unit == name) {
      if (!(v >= 0.0) || !std::isfinite(v)) break;
      return v * scale;
    }
  }
  std::string known;
  for (const auto& u : units) known += (known.empty() ? "" : ", ") + u.first;
  return InvalidArgumentError("--link: " + what + " '" + text + "': expected a number and one of " +
                              known);
}

const std::vector<std::pair<std::string, double>> kRateUnits = {
    {"bit", 1.0}, {"kbit", 1e3}, {"mbit", 1e6}, {"gbit", 1e9}};
const std::vector<std::pair<std::string, double>> kSizeUnits = {
    {"b", 1.0}, {"kb", 1024.0}, {"mb", 1024.0 * 1024.0}};
const std::vector<std::pair<std::string, double>> kTimeUnits = {{"s", 1.0}, {"ms", 1e-3}};

std::string Join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : " ") + x;
  return s;
}

std::string Num(double v) {
  char b[32];
  std::snprintf(b, sizeof(b), "%.0f", v);
  return b;
}

}  // namespace

StatusOr<LinkSpec> LinkSpec::Parse(const std::string& text) {
  LinkSpec spec;
  std::vector<std::string> items;
  {
    std::stringstream ss(text);
    for (std::string item; std::getline(ss, item, ',');) items.push_back(item);
  }
  // A rate list continues over commas: "rate=50mbit@0s,10mbit@10s" — items without '=' after
  // a rate item are further steps.
  bool in_rate = false;
  for (const std::string& raw : items) {
    if (raw.empty()) continue;
    const auto eq = raw.find('=');
    std::string key = eq == std::string::npos ? "" : raw.substr(0, eq);
    std::string value = eq == std::string::npos ? raw : raw.substr(eq + 1);
    if (key.empty() && !in_rate) {
      if (raw == "both") {
        spec.shape_both_directions = true;
        continue;
      }
      return InvalidArgumentError("--link: '" + raw + "' is not key=value");
    }
    if (key.empty() || key == "rate") {
      in_rate = true;
      Step step;
      const auto at = value.find('@');
      FR_ASSIGN_OR_RETURN(step.rate_bits_per_s,
                          ParseQuantity(value.substr(0, at), kRateUnits, "rate"));
      if (at != std::string::npos) {
        FR_ASSIGN_OR_RETURN(step.at_s,
                            ParseQuantity(value.substr(at + 1), kTimeUnits, "step time"));
      } else if (!spec.schedule.empty()) {
        return InvalidArgumentError("--link: rate step '" + value +
                                    "' needs @<time> after the first");
      }
      if (!spec.schedule.empty() && !(step.at_s > spec.schedule.back().at_s)) {
        return InvalidArgumentError("--link: rate steps must be in increasing time order");
      }
      if (step.rate_bits_per_s < 8000.0) {
        return InvalidArgumentError("--link: rate '" + value + "' is below 8 kbit/s");
      }
      spec.schedule.push_back(step);
      continue;
    }
    in_rate = false;
    if (key == "delay") {
      FR_ASSIGN_OR_RETURN(spec.one_way_delay_s, ParseQuantity(value, kTimeUnits, "delay"));
      if (spec.one_way_delay_s > 5.0) return InvalidArgumentError("--link: delay above 5 s");
    } else if (key == "burst") {
      FR_ASSIGN_OR_RETURN(const double b, ParseQuantity(value, kSizeUnits, "burst"));
      if (b < 2048) return InvalidArgumentError("--link: burst below 2 KiB");
      spec.burst_bytes = static_cast<std::size_t>(b);
    } else if (key == "latency") {
      FR_ASSIGN_OR_RETURN(spec.queue_latency_s, ParseQuantity(value, kTimeUnits, "latency"));
    } else if (key == "mtu") {
      spec.mtu = std::atoi(value.c_str());
      if (spec.mtu < 576 || spec.mtu > 65536)
        return InvalidArgumentError("--link: mtu in 576..65536");
    } else {
      return InvalidArgumentError("--link: unknown key '" + key +
                                  "' (rate, delay, burst, latency, mtu, both)");
    }
  }
  return spec;
}

std::string LinkSpec::ToString() const {
  std::string s;
  for (std::size_t i = 0; i < schedule.size(); ++i) {
    char b[64];
    std::snprintf(b, sizeof(b), "%s%gmbit@%gs", i == 0 ? "rate=" : ",",
                  schedule[i].rate_bits_per_s / 1e6, schedule[i].at_s);
    s += b;
  }
  if (one_way_delay_s > 0) {
    char b[32];
    std::snprintf(b, sizeof(b), "%sdelay=%gms", s.empty() ? "" : ",", one_way_delay_s * 1e3);
    s += b;
  }
  return s.empty() ? "unshaped" : s;
}

double LinkSpec::RateAt(double t_s) const {
  double rate = 0.0;
  for (const auto& step : schedule) {
    if (t_s >= step.at_s) rate = step.rate_bits_per_s;
  }
  return rate;
}

Status RunCommand(const std::vector<std::string>& argv) {
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  int pipe_fd[2];
  if (pipe(pipe_fd) != 0) return IoError("pipe: " + std::string(std::strerror(errno)));
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, pipe_fd[1], 2);
  posix_spawn_file_actions_adddup2(&actions, pipe_fd[1], 1);
  posix_spawn_file_actions_addclose(&actions, pipe_fd[0]);
  pid_t pid;
  const int rc = posix_spawnp(&pid, args[0], &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  close(pipe_fd[1]);
  std::string output;
  if (rc == 0) {
    char buf[512];
    for (ssize_t n; (n = read(pipe_fd[0], buf, sizeof(buf))) > 0;) output.append(buf, n);
  }
  close(pipe_fd[0]);
  if (rc != 0) {
    return UnavailableError("cannot run '" + argv[0] + "': " + std::strerror(rc) +
                            " (install iproute2)");
  }
  int status = 0;
  waitpid(pid, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    while (!output.empty() && (output.back() == '\n' || output.back() == '\r')) output.pop_back();
    return UnavailableError("'" + Join(argv) + "' failed: " + output);
  }
  return Status::Ok();
}

// The delay relay: accepts clients on a loopback port, connects each to the server, and holds
// every chunk read in either direction for the one-way delay before writing it on. Reading
// stops while a direction holds `kMaxHeldBytes` (back-pressure), so it never buffers without
// bound.
class EmulatedLink::Relay {
 public:
  Relay(std::uint16_t server_port, double delay_s)
      : server_port_(server_port),
        delay_(std::chrono::microseconds(static_cast<std::int64_t>(delay_s * 1e6))),
        acceptor_(io_, tcp::endpoint(asio::ip::make_address("127.0.0.1"), 0)) {
    port_ = acceptor_.local_endpoint().port();
    Accept();
    thread_ = std::thread([this] { io_.run(); });
  }
  ~Relay() {
    io_.stop();
    if (thread_.joinable()) thread_.join();
  }
  std::uint16_t port() const { return port_; }

 private:
  static constexpr std::size_t kMaxHeldBytes = 4u << 20;
  struct Pipe;
  struct Pair {
    explicit Pair(asio::io_context& io) : client(io), server(io) {}
    tcp::socket client, server;
    bool closed = false;
    void Close() {
      if (closed) return;
      closed = true;
      boost::system::error_code ec;
      client.close(ec);
      server.close(ec);
    }
  };
  struct Pipe : std::enable_shared_from_this<Pipe> {
    Pipe(std::shared_ptr<Pair> p, tcp::socket* f, tcp::socket* t, std::chrono::microseconds d)
        : pair(std::move(p)), from(f), to(t), delay(d), timer(f->get_executor()) {}
    std::shared_ptr<Pair> pair;
    tcp::socket* from;
    tcp::socket* to;
    std::chrono::microseconds delay;
    asio::steady_timer timer;
    struct Held {
      std::chrono::steady_clock::time_point release;
      std::vector<char> bytes;
    };
    std::deque<Held> held;
    std::size_t held_bytes = 0;
    bool reading = false, writing = false, eof = false;
    std::array<char, 64 * 1024> buf{};

    void Read() {
      if (reading || eof || pair->closed || held_bytes >= kMaxHeldBytes) return;
      reading = true;
      auto self = shared_from_this();
      from->async_read_some(asio::buffer(buf), [self](boost::system::error_code ec, std::size_t n) {
        self->reading = false;
        if (ec) {
          self->eof = true;
          if (self->held.empty()) self->Finish();
          return;
        }
        self->held.push_back({std::chrono::steady_clock::now() + self->delay,
                              std::vector<char>(self->buf.begin(), self->buf.begin() + n)});
        self->held_bytes += n;
        self->Write();
        self->Read();
      });
    }
    void Write() {
      if (writing || held.empty() || pair->closed) return;
      writing = true;
      auto self = shared_from_this();
      timer.expires_at(held.front().release);
      timer.async_wait([self](boost::system::error_code) {
        if (self->pair->closed) return;
        asio::async_write(*self->to, asio::buffer(self->held.front().bytes),
                          [self](boost::system::error_code ec, std::size_t) {
                            self->writing = false;
                            if (ec) return self->pair->Close();
                            self->held_bytes -= self->held.front().bytes.size();
                            self->held.pop_front();
                            if (self->eof && self->held.empty()) return self->Finish();
                            self->Write();
                            self->Read();
                          });
      });
    }
    void Finish() {
      boost::system::error_code ec;
      to->shutdown(tcp::socket::shutdown_send, ec);
      if (ec) pair->Close();
    }
  };

  void Accept() {
    auto pair = std::make_shared<Pair>(io_);
    acceptor_.async_accept(pair->client, [this, pair](boost::system::error_code ec) {
      if (ec) return;
      boost::system::error_code e;
      pair->client.set_option(tcp::no_delay(true), e);
      pair->server.async_connect(
          tcp::endpoint(asio::ip::make_address("127.0.0.1"), server_port_),
          [this, pair](boost::system::error_code ec2) {
            if (ec2) return pair->Close();
            boost::system::error_code e2;
            pair->server.set_option(tcp::no_delay(true), e2);
            auto down = std::make_shared<Pipe>(pair, &pair->server, &pair->client, delay_);
            auto up = std::make_shared<Pipe>(pair, &pair->client, &pair->server, delay_);
            down->Read();
            up->Read();
          });
      Accept();
    });
  }

  std::uint16_t server_port_;
  std::chrono::microseconds delay_;
  asio::io_context io_;
  tcp::acceptor acceptor_;
  std::uint16_t port_ = 0;
  std::thread thread_;
};

EmulatedLink::EmulatedLink(const LinkSpec& spec) : spec_(spec) {}

StatusOr<std::unique_ptr<EmulatedLink>> EmulatedLink::Create(const LinkSpec& spec) {
  auto link = std::unique_ptr<EmulatedLink>(new EmulatedLink(spec));
  link->original_ns_fd_ = open("/proc/thread-self/ns/net", O_RDONLY | O_CLOEXEC);
  if (link->original_ns_fd_ < 0) {
    return UnavailableError("network namespaces unavailable: /proc/thread-self/ns/net: " +
                            std::string(std::strerror(errno)));
  }
  if (unshare(CLONE_NEWNET) != 0) {
    return UnavailableError("cannot create a network namespace: " +
                            std::string(std::strerror(errno)) + " (needs root or CAP_SYS_ADMIN)");
  }
  const std::string mtu = std::to_string(spec.mtu);
  FR_RETURN_IF_ERROR(RunCommand({"ip", "link", "set", "lo", "up"}));
  FR_RETURN_IF_ERROR(RunCommand({"ip", "link", "set", "lo", "mtu", mtu}));
  // Offloads: without a cap, TCP hands the qdisc 64 KiB segments and tbf releases them whole.
  (void)RunCommand({"ip", "link", "set", "lo", "gso_max_size", mtu});
  // netem, where the kernel has it, delays inside the kernel (TCP then sees the delay too).
  if (spec.one_way_delay_s > 0.0) {
    link->netem_ =
        RunCommand({"tc", "qdisc", "add", "dev", "lo", "root", "netem", "delay", "1ms"}).ok();
    if (link->netem_) (void)RunCommand({"tc", "qdisc", "del", "dev", "lo", "root"});
  }
  return link;
}

void EmulatedLink::Detach() {
  stop_ = true;
  if (scheduler_.joinable()) scheduler_.join();
  stop_ = false;
  relay_.reset();
  if (shaped_port_ != 0 || netem_) (void)RunCommand({"tc", "qdisc", "del", "dev", "lo", "root"});
  shaped_port_ = 0;
}

EmulatedLink::~EmulatedLink() {
  Detach();
  if (original_ns_fd_ >= 0) {
    (void)setns(original_ns_fd_, CLONE_NEWNET);
    close(original_ns_fd_);
  }
}

Status EmulatedLink::ApplyRate(double rate_bits_per_s, bool first) {
  const std::string verb = first ? "add" : "change";
  const std::vector<std::string> tbf = {"tbf",
                                        "rate",
                                        Num(rate_bits_per_s) + "bit",
                                        "burst",
                                        std::to_string(spec_.burst_bytes) + "b",
                                        "latency",
                                        Num(spec_.queue_latency_s * 1e3) + "ms"};
  std::vector<std::string> cmd = {"tc", "qdisc", verb, "dev", "lo"};
  if (spec_.shape_both_directions) {
    cmd.insert(cmd.end(), {"root", "handle", "10:"});
  } else {
    cmd.insert(cmd.end(), {"parent", "1:10", "handle", "10:"});
  }
  cmd.insert(cmd.end(), tbf.begin(), tbf.end());
  return RunCommand(cmd);
}

StatusOr<std::uint16_t> EmulatedLink::Attach(std::uint16_t server_port) {
  Detach();
  shaped_port_ = server_port;
  const double delay_ms = spec_.one_way_delay_s * 1e3;
  if (spec_.shaped()) {
    if (!spec_.shape_both_directions) {
      // htb only classifies (its classes are far above any rate tested); tbf shapes.
      FR_RETURN_IF_ERROR(RunCommand({"tc", "qdisc", "add", "dev", "lo", "root", "handle",
                                     "1:", "htb", "default", "20", "r2q", "100000"}));
      FR_RETURN_IF_ERROR(RunCommand({"tc", "class", "add", "dev", "lo", "parent", "1:", "classid",
                                     "1:10", "htb", "rate", "100gbit"}));
      FR_RETURN_IF_ERROR(RunCommand({"tc", "class", "add", "dev", "lo", "parent", "1:", "classid",
                                     "1:20", "htb", "rate", "100gbit"}));
      FR_RETURN_IF_ERROR(RunCommand({"tc", "filter", "add", "dev", "lo", "parent", "1:", "protocol",
                                     "ip", "prio", "1", "u32", "match", "ip", "sport",
                                     std::to_string(server_port), "0xffff", "flowid", "1:10"}));
    }
    FR_RETURN_IF_ERROR(ApplyRate(spec_.schedule.front().rate_bits_per_s, true));
    if (netem_ && delay_ms > 0) {
      FR_RETURN_IF_ERROR(RunCommand({"tc", "qdisc", "add", "dev", "lo", "parent", "10:1", "handle",
                                     "11:", "netem", "delay", Num(delay_ms) + "ms"}));
      if (!spec_.shape_both_directions) {
        FR_RETURN_IF_ERROR(RunCommand({"tc", "qdisc", "add", "dev", "lo", "parent", "1:20",
                                       "handle", "20:", "netem", "delay", Num(delay_ms) + "ms"}));
      }
    }
  } else if (netem_ && delay_ms > 0) {
    FR_RETURN_IF_ERROR(RunCommand(
        {"tc", "qdisc", "add", "dev", "lo", "root", "netem", "delay", Num(delay_ms) + "ms"}));
  }
  if (spec_.one_way_delay_s > 0 && !netem_) {
    relay_ = std::make_unique<Relay>(server_port, spec_.one_way_delay_s);
    return relay_->port();
  }
  return server_port;
}

void EmulatedLink::StartSchedule() {
  if (spec_.schedule.size() < 2 || scheduler_.joinable()) return;
  // A thread made here is inside the namespace too: its `tc` runs there.
  scheduler_ = std::thread([this] {
    const auto start = std::chrono::steady_clock::now();
    for (std::size_t i = 1; i < spec_.schedule.size() && !stop_; ++i) {
      const auto at = start + std::chrono::microseconds(
                                  static_cast<std::int64_t>(spec_.schedule[i].at_s * 1e6));
      while (!stop_ && std::chrono::steady_clock::now() < at) {
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
      }
      if (stop_) break;
      const Status s = ApplyRate(spec_.schedule[i].rate_bits_per_s, false);
      if (!s.ok()) log::Warn("link emulator: {}", s.message());
    }
  });
}

std::string EmulatedLink::Describe() const {
  char b[256];
  std::string rate = "unshaped";
  if (spec_.shaped()) {
    rate = "";
    for (const auto& s : spec_.schedule) {
      char r[48];
      std::snprintf(r, sizeof(r), "%s%g Mbit/s@%gs", rate.empty() ? "" : ", ",
                    s.rate_bits_per_s / 1e6, s.at_s);
      rate += r;
    }
    rate = "tbf " + rate + " burst " + std::to_string(spec_.burst_bytes / 1024) + " KiB" +
           (spec_.shape_both_directions ? " (both directions)" : " (server to client)");
  }
  std::snprintf(b, sizeof(b), "%s, MTU %d", rate.c_str(), spec_.mtu);
  std::string out = b;
  if (spec_.one_way_delay_s > 0) {
    std::snprintf(b, sizeof(b), ", one-way delay %g ms (%s)", spec_.one_way_delay_s * 1e3,
                  netem_ ? "netem" : "in-process relay");
    out += b;
  }
  return out;
}

}  // namespace fr::net
