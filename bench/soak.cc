#include "bench/soak.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <mutex>
#include <random>
#include <sstream>
#include <thread>

#include "codec/region_codec.h"
#include "core/files.h"
#include "proto/messages.h"

extern char** environ;

namespace fr::bench {
namespace {

using Clock = std::chrono::steady_clock;

double Since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

std::vector<std::uint8_t> Encode(const proto::Message& m) {
  std::vector<std::uint8_t> b;
  proto::EncodeMessage(m, &b);
  return b;
}

int ConnectLoopback(std::uint16_t port, int rcvbuf = 0) {
  const int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return -1;
  if (rcvbuf > 0) setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof(rcvbuf));
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) != 0) {
    close(fd);
    return -1;
  }
  return fd;
}

bool SendAll(int fd, const std::vector<std::uint8_t>& b) {
  std::size_t sent = 0;
  while (sent < b.size()) {
    const ssize_t n = send(fd, b.data() + sent, b.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) return false;
    sent += static_cast<std::size_t>(n);
  }
  return true;
}

// Reads and discards; true once the peer closed (EOF or error).
bool DrainClosed(int fd) {
  char buf[4096];
  while (true) {
    const ssize_t n = recv(fd, buf, sizeof(buf), MSG_DONTWAIT);
    if (n == 0) return true;
    if (n < 0) return errno != EAGAIN && errno != EWOULDBLOCK;
  }
}

// Waits until every fd is closed by the peer or `until`; returns each fd's lifetime (or -1).
std::vector<double> WatchUntilClosed(const std::vector<int>& fds, Clock::time_point opened,
                                     Clock::time_point until) {
  std::vector<double> life(fds.size(), -1.0);
  std::size_t open = fds.size();
  while (open > 0 && Clock::now() < until) {
    std::vector<pollfd> p;
    std::vector<std::size_t> index;
    for (std::size_t i = 0; i < fds.size(); ++i) {
      if (life[i] >= 0 || fds[i] < 0) continue;
      p.push_back({fds[i], POLLIN, 0});
      index.push_back(i);
    }
    if (p.empty()) break;
    if (poll(p.data(), p.size(), 50) <= 0) continue;
    for (std::size_t k = 0; k < p.size(); ++k) {
      if (p[k].revents == 0) continue;
      if (DrainClosed(p[k].fd)) {
        life[index[k]] = Since(opened);
        --open;
      }
    }
  }
  return life;
}

AttackResult Summarise(const std::string& name, const std::vector<double>& lives, double deadline) {
  AttackResult r;
  r.name = name;
  r.deadline_s = deadline;
  r.connections = static_cast<int>(lives.size());
  for (double l : lives) {
    if (l < 0) {
      r.max_lifetime_s = std::numeric_limits<double>::infinity();
      continue;
    }
    ++r.closed_by_server;
    r.max_lifetime_s = std::max(r.max_lifetime_s, l);
  }
  return r;
}

pid_t Spawn(const std::vector<std::string>& args, const std::string& out, const std::string& err) {
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&fa, 2, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid = -1;
  if (posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ) != 0) pid = -1;
  posix_spawn_file_actions_destroy(&fa);
  return pid;
}

// Waits for `pid` (killing it after `timeout_s`); exit code and peak RSS (MB).
int Wait(pid_t pid, double timeout_s, double* max_rss_mb) {
  const auto start = Clock::now();
  int status = 0;
  rusage usage{};
  while (true) {
    const pid_t r = wait4(pid, &status, WNOHANG, &usage);
    if (r == pid) break;
    if (Since(start) > timeout_s) {
      kill(pid, SIGKILL);
      wait4(pid, &status, 0, &usage);
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (max_rss_mb != nullptr) *max_rss_mb = usage.ru_maxrss / 1024.0;
  return WIFEXITED(status) ? WEXITSTATUS(status)
                           : 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
}

double RssMb(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::atof(line.c_str() + 6) / 1024.0;
  }
  return 0.0;
}

std::string LastLine(const std::string& file) {
  std::ifstream in(file);
  std::string line, last;
  while (std::getline(in, line)) {
    if (!line.empty()) last = line;
  }
  return last;
}

proto::Hello SoakHello(const std::string& name) {
  proto::Hello h;
  h.client_name = name;
  h.condition = "F2";
  return h;
}

}  // namespace

Status SoakOptions::Validate() const {
  if (!(duration_s >= 5.0)) return InvalidArgumentError("--duration must be >= 5 s");
  for (int n : {idle_connections, dribblers, ping_flooders, forged_joins, oversized_headers,
                random_byte_peers, churn_connections}) {
    if (n < 0 || n > 100000) return InvalidArgumentError("attack counts must be in 0..100000");
  }
  for (const auto& b : {server_binary, client_binary}) {
    if (access(b.c_str(), X_OK) != 0) return NotFoundError(b + ": not an executable (build first)");
  }
  return Status::Ok();
}

StatusOr<SoakResult> RunSoak(const SoakOptions& o) {
  FR_RETURN_IF_ERROR(o.Validate());
  const auto dir = std::filesystem::temp_directory_path() / ("fr_soak_" + std::to_string(getpid()));
  FR_RETURN_IF_ERROR(MakeDirectories(dir.string(), "soak scratch directory"));
  const std::string port_file = (dir / "port").string();
  char hello_timeout[32], write_timeout[32];
  std::snprintf(hello_timeout, sizeof(hello_timeout), "%g", o.hello_timeout_s);
  std::snprintf(write_timeout, sizeof(write_timeout), "%g", o.write_timeout_s);
  const pid_t server =
      // The synthetic camera at the server's own priority: the soak measures what hostile peers
      // cost the client, and a camera rendered beneath them (the default, --synthetic-nice)
      // would slow with every busy neighbour on the machine, which a real camera does not.
      Spawn({o.server_binary, "--source", o.source, "--port", "0", "--port-file", port_file,
             "--hello-timeout", hello_timeout, "--write-timeout", write_timeout, "--synthetic-nice",
             "0"},
            (dir / "server.out").string(), (dir / "server.err").string());
  if (server < 0) return UnavailableError(o.server_binary + ": cannot start");
  std::uint16_t port = 0;
  for (int i = 0; i < 400 && port == 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(25));
    std::ifstream in(port_file);
    int p = 0;
    if (in >> p) port = static_cast<std::uint16_t>(p);
  }
  if (port == 0) {
    kill(server, SIGKILL);
    Wait(server, 5, nullptr);
    return UnavailableError("remote_server did not start: " +
                            LastLine((dir / "server.err").string()));
  }
  SoakResult result;
  result.server_rss_start_mb = RssMb(server);
  const std::string stats = (dir / "client.json").string();
  char run_s[32];
  std::snprintf(run_s, sizeof(run_s), "%g", o.duration_s);
  const pid_t client =
      Spawn({o.client_binary, "--connect", "127.0.0.1:" + std::to_string(port), "--condition", "F2",
             "--no-render", "--max-run", run_s, "--stats-json", stats, "--gaze", "scanpath:3",
             "--connect-timeout", "30"},
            (dir / "client.out").string(), (dir / "client.err").string());
  if (client < 0) return UnavailableError(o.client_binary + ": cannot start");
  // The attacks start once the real client has its session (the server logs it): its
  // connections come from the same address as the attackers', whose per-address quota it must
  // not have to compete for. At most 30 s (a slow, sanitized build), then the attacks start
  // anyway and the client's result says what happened.
  for (int i = 0; i < 300; ++i) {
    std::ifstream log(dir / "server.err");
    const std::string text((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
    if (text.find("session 1 from") != std::string::npos) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // the client streams first

  std::atomic<bool> done{false};
  double rss_max = result.server_rss_start_mb;
  std::thread sampler([&] {
    while (!done) {
      rss_max = std::max(rss_max, RssMb(server));
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  });
  const auto end =
      Clock::now() + std::chrono::milliseconds(static_cast<int>((o.duration_s - 2.0) * 1000));
  std::mutex results_mutex;
  auto add = [&](AttackResult r) {
    std::lock_guard<std::mutex> lock(results_mutex);
    result.attacks.push_back(std::move(r));
  };
  std::vector<std::thread> attackers;
  const double immediate = 1.0 + o.slack_s;
  // Dribblers: a Hello one byte every half second; the Hello deadline closes them.
  attackers.emplace_back([&] {
    const auto hello = Encode(SoakHello("dribbler"));
    std::vector<int> fds;
    const auto opened = Clock::now();
    for (int i = 0; i < o.dribblers; ++i) fds.push_back(ConnectLoopback(port));
    std::vector<double> life(fds.size(), -1.0);
    for (std::size_t byte = 0; byte + 1 < hello.size() && Clock::now() < end; ++byte) {
      for (std::size_t i = 0; i < fds.size(); ++i) {
        if (life[i] >= 0 || fds[i] < 0) continue;
        if (send(fds[i], &hello[byte], 1, MSG_NOSIGNAL) != 1 || DrainClosed(fds[i]))
          life[i] = Since(opened);
      }
      if (std::all_of(life.begin(), life.end(), [](double l) { return l >= 0; })) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
    }
    auto rest = WatchUntilClosed(fds, opened, end);
    for (std::size_t i = 0; i < life.size(); ++i)
      if (life[i] < 0) life[i] = rest[i];
    for (int fd : fds)
      if (fd >= 0) close(fd);
    add(Summarise("slow dribbler (a Hello byte per 0.5 s)", life, o.hello_timeout_s + o.slack_s));
  });
  // Ping floods that never read: the write-progress deadline closes them.
  attackers.emplace_back([&] {
    std::vector<int> fds;
    const auto opened = Clock::now();
    std::vector<std::uint8_t> pings;
    for (int i = 0; i < 256; ++i) {
      const auto b = Encode(proto::Ping{i, static_cast<std::uint32_t>(i)});
      pings.insert(pings.end(), b.begin(), b.end());
    }
    for (int i = 0; i < o.ping_flooders; ++i) {
      const int fd = ConnectLoopback(port, 4096);
      if (fd >= 0) SendAll(fd, Encode(SoakHello("ping flood")));
      if (fd >= 0) fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK);
      fds.push_back(fd);
    }
    std::vector<double> life(fds.size(), -1.0);
    while (Clock::now() < end &&
           std::any_of(life.begin(), life.end(), [](double l) { return l < 0; })) {
      for (std::size_t i = 0; i < fds.size(); ++i) {
        if (life[i] >= 0 || fds[i] < 0) continue;
        // The server's FIN shows as RDHUP even with our receive queue full (we never read).
        pollfd p{fds[i], POLLRDHUP, 0};
        const ssize_t n = send(fds[i], pings.data(), pings.size(), MSG_NOSIGNAL);
        if ((n < 0 && errno != EAGAIN && errno != EWOULDBLOCK) ||
            (poll(&p, 1, 0) > 0 && (p.revents & (POLLRDHUP | POLLHUP | POLLERR)))) {
          life[i] = Since(opened);
        }
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    for (int fd : fds)
      if (fd >= 0) close(fd);
    add(Summarise("ping flood, never reading", life, o.write_timeout_s + 3.0 + o.slack_s));
  });
  // One-shot misbehaviour: forged joins, oversized headers, random bytes.
  attackers.emplace_back([&] {
    std::mt19937 rng(7);
    auto one_shot = [&](const std::string& name, int count, auto make_bytes) {
      std::vector<int> fds;
      std::vector<Clock::time_point> opened;
      std::vector<double> life;
      for (int i = 0; i < count && Clock::now() < end; ++i) {
        const auto t = Clock::now();
        const int fd = ConnectLoopback(port);
        if (fd < 0) continue;
        SendAll(fd, make_bytes());
        const auto l = WatchUntilClosed({fd}, t, std::min(end, t + std::chrono::seconds(10)));
        life.push_back(l[0]);
        close(fd);
      }
      add(Summarise(name, life, immediate));
    };
    one_shot("forged StreamJoin", o.forged_joins, [&] {
      proto::StreamJoin j;
      j.session_id = 1 + rng() % 4;
      j.stream_index = 1;
      for (auto& b : j.join_secret) b = static_cast<std::uint8_t>(rng());
      return Encode(j);
    });
    one_shot("oversized header (64 MiB Hello)", o.oversized_headers, [&] {
      auto b = Encode(SoakHello("big"));
      const std::uint32_t huge = proto::kMaxPayloadBytes;
      std::memcpy(b.data() + 8, &huge, 4);
      return b;
    });
    one_shot("random bytes (1 KiB)", o.random_byte_peers, [&] {
      std::vector<std::uint8_t> b(1024);
      for (auto& x : b) x = static_cast<std::uint8_t>(rng());
      return b;
    });
  });
  // Idle connections that never speak: the Hello deadline (or the pending cap) closes them.
  attackers.emplace_back([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    std::vector<int> fds;
    const auto opened = Clock::now();
    for (int i = 0; i < o.idle_connections; ++i) fds.push_back(ConnectLoopback(port));
    const auto life = WatchUntilClosed(fds, opened, end);
    for (int fd : fds)
      if (fd >= 0) close(fd);
    add(Summarise("idle connection (never speaks)", life, o.hello_timeout_s + o.slack_s));
  });
  // Churn: connect and close at once.
  attackers.emplace_back([&] {
    int n = 0;
    for (int i = 0; i < o.churn_connections && Clock::now() < end; ++i) {
      const int fd = ConnectLoopback(port);
      if (fd >= 0) close(fd), ++n;
    }
    AttackResult r;
    r.name = "connect/disconnect churn";
    r.connections = n;
    r.closed_by_server = n;
    r.deadline_s = 0;
    add(r);
  });
  for (auto& t : attackers) t.join();
  result.client_exit = Wait(client, o.duration_s + 20.0, nullptr);
  done = true;
  sampler.join();
  result.server_rss_max_mb = rss_max;
  kill(server, SIGINT);
  Wait(server, 10.0, nullptr);
  std::ifstream in(stats);
  if (in) {
    const auto j = nlohmann::json::parse(in, nullptr, false);
    if (!j.is_discarded()) {
      const auto& frames = j.value("frames", nlohmann::json::array());
      if (frames.size() > 2) {
        const double t0 = frames.front().value("rendered_at_s", 0.0);
        const double t1 = frames.back().value("rendered_at_s", 0.0);
        result.client_fps = (frames.size() - 1) / std::max(t1 - t0, 1e-9);
      }
      result.client_e2e_median_ms = j["e2e_ms"].value("median", 0.0);
      result.client_e2e_p95_ms = j["e2e_ms"].value("p95", 0.0);
    }
  }
  const std::string client_message = LastLine((dir / "client.err").string());
  if (std::getenv("FR_SOAK_KEEP") == nullptr) std::filesystem::remove_all(dir);
  // The verdict.
  if (result.client_exit != 0) {
    result.failures.push_back("the real client exited " + std::to_string(result.client_exit) +
                              ": " + client_message);
  }
  if (result.client_fps < o.min_client_fps) {
    result.failures.push_back("the real client rendered " + std::to_string(result.client_fps) +
                              " frames/s");
  }
  if (result.server_rss_max_mb > o.server_rss_bound_mb) {
    result.failures.push_back("server RSS reached " + std::to_string(result.server_rss_max_mb) +
                              " MB");
  }
  for (const auto& a : result.attacks) {
    if (a.deadline_s > 0 && !a.within_deadline()) {
      result.failures.push_back(a.name + ": a connection lived " +
                                std::to_string(a.max_lifetime_s) + " s");
    }
  }
  result.passed = result.failures.empty();
  return result;
}

StatusOr<std::vector<HostileServerCase>> RunHostileServers(const SoakOptions& o) {
  FR_RETURN_IF_ERROR(o.Validate());
  const auto dir =
      std::filesystem::temp_directory_path() / ("fr_soak_m_" + std::to_string(getpid()));
  FR_RETURN_IF_ERROR(MakeDirectories(dir.string(), "soak scratch directory"));
  proto::Welcome welcome;
  welcome.session_id = 1;
  welcome.server_info = "hostile";
  welcome.width = 320, welcome.height = 240, welcome.fx = welcome.fy = 262.5f;
  welcome.cx = 159.5f, welcome.cy = 119.5f;
  welcome.condition = "F2";
  using Play = std::function<void(int)>;
  auto read_hello = [](int fd) {
    char buf[4096];
    (void)recv(fd, buf, sizeof(buf), 0);
  };
  const std::vector<std::pair<std::string, Play>> cases = {
      {"no Welcome",
       [&](int fd) {
         read_hello(fd);
         std::this_thread::sleep_for(std::chrono::seconds(6));
       }},
      {"255 data streams",
       [&](int fd) {
         read_hello(fd);
         auto w = welcome;
         w.stream_count = 255;
         SendAll(fd, Encode(w));
         std::this_thread::sleep_for(std::chrono::seconds(2));
       }},
      {"64 MiB header",
       [&](int fd) {
         read_hello(fd);
         SendAll(fd, Encode(welcome));
         std::vector<std::uint8_t> h = Encode(proto::Bye{});
         const std::uint16_t type = 5;
         const std::uint32_t len = proto::kMaxPayloadBytes;
         std::memcpy(h.data() + 6, &type, 2);
         std::memcpy(h.data() + 8, &len, 4);
         h.resize(proto::kHeaderBytes);
         SendAll(fd, h);
         SendAll(fd, std::vector<std::uint8_t>(proto::kMaxPayloadBytes, 0x5a));
         std::this_thread::sleep_for(std::chrono::seconds(2));
       }},
      {"frame-id jump",
       [&](int fd) {
         read_hello(fd);
         SendAll(fd, Encode(welcome));
         proto::RegionChunk c;
         c.frame_id = 1, c.region_count = 1, c.codec = 2;
         SendAll(fd, Encode(c));
         c.frame_id = ~std::uint64_t{0};
         SendAll(fd, Encode(c));
         std::this_thread::sleep_for(std::chrono::seconds(2));
       }},
      {"crafted Draco (400 M points)",
       [&](int fd) {
         read_hello(fd);
         SendAll(fd, Encode(welcome));
         auto codec = codec::MakeCodec(codec::CodecId::kDraco);
         PointCloud cloud;
         cloud.positions = {{0, 0, 1}, {0.1f, 0, 1}};
         cloud.colours_rgb = {{1, 2, 3}, {4, 5, 6}};
         proto::RegionChunk c;
         c.frame_id = 1, c.region_count = 1, c.codec = 2, c.point_count = 400'000'000;
         if (codec.ok()) (void)(*codec)->Encode(cloud, 0.01, &c.payload);
         const std::int32_t n = 400'000'000;
         if (c.payload.size() > 15) std::memcpy(c.payload.data() + 11, &n, 4);
         SendAll(fd, Encode(c));
         std::this_thread::sleep_for(std::chrono::seconds(2));
       }},
  };
  std::vector<HostileServerCase> out;
  for (const auto& [name, play] : cases) {
    const int listener = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t len = sizeof(a);
    if (listener < 0 || bind(listener, reinterpret_cast<sockaddr*>(&a), sizeof(a)) != 0 ||
        listen(listener, 4) != 0 ||
        getsockname(listener, reinterpret_cast<sockaddr*>(&a), &len) != 0) {
      return IoError("hostile server: cannot listen on loopback");
    }
    const std::uint16_t port = ntohs(a.sin_port);
    std::thread server([&, listener] {
      const int fd = accept(listener, nullptr, nullptr);
      if (fd >= 0) {
        play(fd);
        close(fd);
      }
    });
    const std::string err = (dir / "client.err").string();
    const pid_t client = Spawn({o.client_binary, "--connect", "127.0.0.1:" + std::to_string(port),
                                "--no-render", "--max-run", "10", "--connect-timeout", "3"},
                               (dir / "client.out").string(), err);
    HostileServerCase c;
    c.name = name;
    c.client_exit = client < 0 ? -1 : Wait(client, 30.0, &c.client_max_rss_mb);
    c.client_message = LastLine(err);
    server.join();
    close(listener);
    c.passed = c.client_exit != 0 && c.client_exit < 128 && !c.client_message.empty() &&
               c.client_max_rss_mb < o.client_rss_bound_mb;
    out.push_back(c);
  }
  std::filesystem::remove_all(dir);
  return out;
}

nlohmann::json SoakToJson(const SoakResult& s, const std::vector<HostileServerCase>& mirror) {
  nlohmann::json j;
  j["client"] = {{"frames_per_s", s.client_fps},
                 {"e2e_median_ms", s.client_e2e_median_ms},
                 {"e2e_p95_ms", s.client_e2e_p95_ms},
                 {"exit", s.client_exit}};
  j["server_rss_mb"] = {{"start", s.server_rss_start_mb}, {"max", s.server_rss_max_mb}};
  for (const auto& a : s.attacks) {
    j["attacks"].push_back(
        {{"name", a.name},
         {"connections", a.connections},
         {"closed_by_server", a.closed_by_server},
         {"max_lifetime_s", std::isfinite(a.max_lifetime_s) ? a.max_lifetime_s : -1.0},
         {"deadline_s", a.deadline_s}});
  }
  for (const auto& c : mirror) {
    j["hostile_servers"].push_back({{"name", c.name},
                                    {"client_exit", c.client_exit},
                                    {"client_message", c.client_message},
                                    {"client_max_rss_mb", c.client_max_rss_mb},
                                    {"passed", c.passed}});
  }
  j["passed"] =
      s.passed && std::all_of(mirror.begin(), mirror.end(), [](const auto& c) { return c.passed; });
  j["failures"] = s.failures;
  return j;
}

std::string SoakTable(const SoakResult& s, const std::vector<HostileServerCase>& mirror) {
  std::ostringstream os;
  char line[512];
  std::snprintf(line, sizeof(line),
                "real F2 client: %.1f frames/s, e2e median %.1f ms, p95 %.1f ms, exit %d\n"
                "server RSS: %.0f MB at the start, %.0f MB at most\n\n",
                s.client_fps, s.client_e2e_median_ms, s.client_e2e_p95_ms, s.client_exit,
                s.server_rss_start_mb, s.server_rss_max_mb);
  os << line << "| attack | connections | closed by the server | longest lived s | deadline s |\n"
     << "|---|---|---|---|---|\n";
  for (const auto& a : s.attacks) {
    std::snprintf(line, sizeof(line), "| %s | %d | %d | %.2f | %s |\n", a.name.c_str(),
                  a.connections, a.closed_by_server, a.max_lifetime_s,
                  a.deadline_s > 0 ? std::to_string(a.deadline_s).substr(0, 4).c_str() : "-");
    os << line;
  }
  if (!mirror.empty()) {
    os << "\n| hostile server | client exit | client peak RSS MB | client's message "
          "|\n|---|---|---|---|\n";
    for (const auto& c : mirror) {
      std::snprintf(line, sizeof(line), "| %s | %d | %.0f | %s |\n", c.name.c_str(), c.client_exit,
                    c.client_max_rss_mb, c.client_message.substr(0, 200).c_str());
      os << line;
    }
  }
  for (const auto& f : s.failures) os << "FAILED: " << f << "\n";
  return os.str();
}

}  // namespace fr::bench
