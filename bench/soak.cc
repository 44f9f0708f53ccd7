#include "bench/soak.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/stat.h>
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
#include <limits>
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

// A connection to the server from `from` (a loopback address of this machine: 127.x.y.z is
// another /24 when x.y differs, so attackers can come from several networks).
int ConnectLoopback(std::uint16_t port, int rcvbuf = 0, const char* from = nullptr) {
  const int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return -1;
  if (rcvbuf > 0) setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof(rcvbuf));
  if (from != nullptr) {
    sockaddr_in local{};
    local.sin_family = AF_INET;
    if (inet_pton(AF_INET, from, &local.sin_addr) != 1 ||
        bind(fd, reinterpret_cast<sockaddr*>(&local), sizeof(local)) != 0) {
      close(fd);
      return -1;
    }
  }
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

// The soak's server accepts three tokens (net/auth_tokens.h): a shared one, which the attackers
// that hold a session use (insiders: a compromised client has the token; the guesser does not)
// and the login probe too; the real client's own, identity "viewer" (in $FR_AUTH_TOKEN for it);
// and an insider's own, identity "insider", which the token hog spends from many hosts.
constexpr const char* kSoakToken = "soak-token-0123456789abcdef0123456789";
constexpr const char* kViewerToken = "soak-viewer-0123456789abcdef012345";
constexpr const char* kInsiderToken = "soak-insider-0123456789abcdef01234";

proto::Hello SoakHello(const std::string& name, const std::string& token = kSoakToken) {
  proto::Hello h;
  h.client_name = name;
  h.condition = "F2";
  h.auth_token = token;
  return h;
}

}  // namespace

Status SoakOptions::Validate() const {
  if (!(duration_s >= 5.0)) return InvalidArgumentError("--duration must be >= 5 s");
  if (!(baseline_s >= 1.0 && baseline_s < duration_s - 3.0)) {
    return InvalidArgumentError("--baseline must be in [1, duration - 3) s");
  }
  if (!(min_fps_ratio >= 0.0 && min_fps_ratio <= 1.0))
    return InvalidArgumentError("--min-fps-ratio must be in [0, 1]");
  for (int n : {idle_connections, dribblers, ping_flooders, forged_joins, oversized_headers,
                random_byte_peers, churn_connections, holders_per_network, slow_sessions,
                token_hog_hosts, max_sessions_per_token}) {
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
  const std::string token_file = (dir / "tokens").string();
  {
    std::ofstream tokens(token_file);
    tokens << "# the soak's tokens\n"
           << kSoakToken << "\nviewer " << kViewerToken << "\ninsider " << kInsiderToken << "\n";
  }
  if (chmod(token_file.c_str(), 0600) != 0) return IoError(token_file + ": cannot chmod 600");
  setenv("FR_AUTH_TOKEN", kViewerToken, 1);  // the real client inherits it
  const std::string per_token = std::to_string(o.max_sessions_per_token);
  const pid_t server =
      // The synthetic camera at the server's own priority: the soak measures what hostile peers
      // cost the client, and a camera rendered beneath them (the default, --synthetic-nice)
      // would slow with every busy neighbour on the machine, which a real camera does not.
      Spawn({o.server_binary, "--source", o.source, "--port", "0", "--port-file", port_file,
             "--hello-timeout", hello_timeout, "--write-timeout", write_timeout, "--synthetic-nice",
             "0", "--read-rate-window", write_timeout, "--auth-token-file", token_file,
             "--max-sessions-per-token", per_token},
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
  const auto client_started = Clock::now();
  // The attacks start once the real client has its session (the server logs it). Each attack
  // comes from its own /24 (127.0.N.1), as attackers on other networks would: the per-prefix
  // limits (pending handshakes, accept rate) then meet each attack, not the sum of them. At most
  // 30 s (a slow, sanitized build), then the attacks start anyway and the client's result says
  // what happened.
  for (int i = 0; i < 300; ++i) {
    std::ifstream log(dir / "server.err");
    const std::string text((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
    if (text.find(" from 127.0.0.1:") != std::string::npos) break;  // "session <id> from ..."
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  // The client streams unattacked first: its frame rate then is the one the attacks may cost
  // at most (1 - min_fps_ratio) of.
  std::this_thread::sleep_for(std::chrono::milliseconds(static_cast<int>(o.baseline_s * 1000)));
  const double attacks_start_s = Since(client_started);

  std::atomic<bool> done{false};
  double rss_max = result.server_rss_start_mb;
  std::thread sampler([&] {
    while (!done) {
      rss_max = std::max(rss_max, RssMb(server));
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  });
  const auto end =
      client_started + std::chrono::milliseconds(static_cast<int>((o.duration_s - 1.0) * 1000));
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
    for (int i = 0; i < o.dribblers; ++i) fds.push_back(ConnectLoopback(port, 0, "127.0.21.1"));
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
      const int fd = ConnectLoopback(port, 4096, "127.0.22.1");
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
    auto one_shot = [&](const std::string& name, const char* from, int count, auto make_bytes) {
      std::vector<int> fds;
      std::vector<Clock::time_point> opened;
      std::vector<double> life;
      for (int i = 0; i < count && Clock::now() < end; ++i) {
        const auto t = Clock::now();
        const int fd = ConnectLoopback(port, 0, from);
        if (fd < 0) continue;
        SendAll(fd, make_bytes());
        const auto l = WatchUntilClosed({fd}, t, std::min(end, t + std::chrono::seconds(10)));
        life.push_back(l[0]);
        close(fd);
      }
      add(Summarise(name, life, immediate));
    };
    one_shot("forged StreamJoin", "127.0.23.1", o.forged_joins, [&] {
      proto::StreamJoin j;
      j.session_id = 1 + rng() % 4;
      j.stream_index = 1;
      for (auto& b : j.join_secret) b = static_cast<std::uint8_t>(rng());
      return Encode(j);
    });
    one_shot("oversized header (64 MiB Hello)", "127.0.24.1", o.oversized_headers, [&] {
      auto b = Encode(SoakHello("big"));
      const std::uint32_t huge = proto::kMaxPayloadBytes;
      std::memcpy(b.data() + 8, &huge, 4);
      return b;
    });
    one_shot("Hello with 818 auto: levels", "127.0.25.1", o.oversized_headers, [&] {
      proto::Hello h = SoakHello("auto");
      h.condition.clear();
      for (int i = 0; i < 818; ++i) h.condition += "auto:";
      h.condition += "F2";
      return Encode(h);
    });
    one_shot("wrong token", "127.0.29.1", o.random_byte_peers, [&] {
      char guess[40];
      std::snprintf(guess, sizeof(guess), "guess-%08x-0123456789abcdef",
                    static_cast<unsigned>(rng()));
      return Encode(SoakHello("guesser", guess));
    });
    one_shot("random bytes (1 KiB)", "127.0.26.1", o.random_byte_peers, [&] {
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
    for (int i = 0; i < o.idle_connections; ++i)
      fds.push_back(ConnectLoopback(port, 0, "127.0.27.1"));
    const auto life = WatchUntilClosed(fds, opened, end);
    for (int fd : fds)
      if (fd >= 0) close(fd);
    add(Summarise("idle connection (never speaks)", life, o.hello_timeout_s + o.slack_s));
  });
  // Handshake holders on four other networks (issue 37 M2): as many idle connections each as
  // the per-prefix cap lets wait; the global cap's eviction and the Hello deadline close them.
  attackers.emplace_back([&] {
    std::vector<int> fds;
    const auto opened = Clock::now();
    for (const char* from : {"127.0.11.1", "127.0.12.1", "127.0.13.1", "127.0.14.1"}) {
      for (int i = 0; i < o.holders_per_network; ++i) {
        const int fd = ConnectLoopback(port, 0, from);
        if (fd >= 0) fds.push_back(fd);
      }
    }
    const auto life = WatchUntilClosed(fds, opened, end);
    for (int fd : fds) close(fd);
    add(Summarise("handshake holders, 4 networks", life, o.hello_timeout_s + o.slack_s));
  });
  // Sessions that read ~2 kB/s and ping every 10 s, one from each of `from` (an address per
  // session); the minimum read rate drops those the session caps let in. Their lifetimes.
  auto slow_sessions = [&](const std::vector<std::string>& from, const proto::Hello& hello) {
    std::vector<int> fds;
    const auto opened = Clock::now();
    for (const auto& address : from) {
      const int fd = ConnectLoopback(port, 4096, address.c_str());
      if (fd < 0) continue;
      SendAll(fd, Encode(hello));
      fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK);
      fds.push_back(fd);
    }
    std::vector<double> life(fds.size(), -1.0);
    auto last_ping = Clock::now();
    while (Clock::now() < end &&
           std::any_of(life.begin(), life.end(), [](double l) { return l < 0; })) {
      const bool ping = Since(last_ping) > 10.0;
      if (ping) last_ping = Clock::now();
      for (std::size_t i = 0; i < fds.size(); ++i) {
        if (life[i] >= 0) continue;
        char buf[1024];
        const ssize_t n = recv(fds[i], buf, sizeof(buf), 0);
        if (n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK) ||
            (ping && !SendAll(fds[i], Encode(proto::Ping{1, 1})))) {
          life[i] = Since(opened);
        }
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
    }
    for (int fd : fds) close(fd);
    return life;
  };
  // The read-rate window (the soak passes the write timeout) is judged at the next write or
  // progress check: two windows, and the progress check's period.
  const double read_rate_deadline = 2 * o.write_timeout_s + o.write_timeout_s / 4 + o.slack_s;
  // Slow sessions from one host (M3): the per-host session cap refuses the surplus.
  attackers.emplace_back([&] {
    const auto life = slow_sessions(std::vector<std::string>(o.slow_sessions, "127.0.30.1"),
                                    SoakHello("slow session"));
    add(Summarise("slow sessions from one host (2 kB/s)", life, read_rate_deadline));
  });
  // One insider's own token from many hosts, one session each (per-token cap): the sessions
  // over the token's cap are refused at once, whatever host they come from.
  attackers.emplace_back([&] {
    std::vector<std::string> from;
    for (int i = 0; i < o.token_hog_hosts; ++i)
      from.push_back("127.0." + std::to_string(40 + i) + ".1");
    const auto life = slow_sessions(from, SoakHello("token hog", kInsiderToken));
    AttackResult r = Summarise("one token from " + std::to_string(o.token_hog_hosts) + " hosts",
                               life, read_rate_deadline);
    r.closed_at_once = static_cast<int>(std::count_if(
        life.begin(), life.end(), [&](double l) { return l >= 0 && l <= immediate; }));
    r.must_close_at_once = std::max(0, o.token_hog_hosts - o.max_sessions_per_token);
    add(r);
  });
  // A gaze flood (L2): a session that reads everything and sends Gaze at ~100 k/s; the server
  // acts on at most 1 k/s and goes on. It is not closed: what it may cost is the real client's.
  attackers.emplace_back([&] {
    AttackResult r;
    r.name = "gaze flood (~100 k/s, reading)";
    r.must_close = false;
    const int fd = ConnectLoopback(port, 0, "127.0.31.1");
    if (fd >= 0) {
      r.connections = 1;
      SendAll(fd, Encode(SoakHello("gaze flood")));
      fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK);
      proto::Gaze g;
      g.direction = {0.0f, 0.0f, 1.0f};
      g.head_pose = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
      std::vector<std::uint8_t> burst;
      for (int i = 0; i < 1000; ++i) {
        g.sequence = static_cast<std::uint32_t>(i + 1);
        const auto b = Encode(g);
        burst.insert(burst.end(), b.begin(), b.end());
      }
      const auto opened = Clock::now();
      while (Clock::now() < end) {
        char buf[65536];
        while (recv(fd, buf, sizeof(buf), 0) > 0) {
        }
        std::size_t sent = 0;
        while (sent < burst.size()) {
          const ssize_t n = send(fd, burst.data() + sent, burst.size() - sent, MSG_NOSIGNAL);
          if (n <= 0) break;
          sent += static_cast<std::size_t>(n);
        }
        if (sent < burst.size() && errno != EAGAIN && errno != EWOULDBLOCK) {
          r.closed_by_server = 1;
          break;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
      r.max_lifetime_s = Since(opened);
      close(fd);
    }
    add(r);
  });
  // Receipts and Pings with extreme times (L4) from an `auto` session, whose rate controller
  // reads them: served, nothing overflows (the sanitizer builds would abort on it).
  attackers.emplace_back([&] {
    AttackResult r;
    r.name = "receipts with extreme times (auto)";
    r.must_close = false;
    const int fd = ConnectLoopback(port, 0, "127.0.32.1");
    if (fd >= 0) {
      r.connections = 1;
      proto::Hello h = SoakHello("extreme times");
      h.condition = "auto:F2";
      SendAll(fd, Encode(h));
      fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK);
      constexpr std::int64_t kMin = std::numeric_limits<std::int64_t>::min();
      constexpr std::int64_t kMax = std::numeric_limits<std::int64_t>::max();
      const auto opened = Clock::now();
      std::uint64_t id = 1;
      while (Clock::now() < end) {
        char buf[65536];
        while (recv(fd, buf, sizeof(buf), 0) > 0) {
        }
        std::vector<std::uint8_t> b;
        for (const auto& t :
             {std::pair{kMin, kMax}, std::pair{kMin, kMin}, std::pair{std::int64_t{0}, kMax}}) {
          const auto m = Encode(proto::FrameReceipt{id++, 50'000, 1, 1, t.first, t.second, 5.0f});
          b.insert(b.end(), m.begin(), m.end());
        }
        const auto ping = Encode(proto::Ping{kMin, 1});
        b.insert(b.end(), ping.begin(), ping.end());
        if (send(fd, b.data(), b.size(), MSG_NOSIGNAL) < 0 && errno != EAGAIN &&
            errno != EWOULDBLOCK) {
          r.closed_by_server = 1;
          break;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
      }
      r.max_lifetime_s = Since(opened);
      close(fd);
    }
    add(r);
  });
  // Legitimate logins from another network throughout: each must get its Welcome.
  std::atomic<int> logins{0}, admitted{0};
  attackers.emplace_back([&] {
    while (Clock::now() < end - std::chrono::seconds(1)) {
      const int fd = ConnectLoopback(port, 0, "127.0.200.1");
      ++logins;
      if (fd >= 0) {
        SendAll(fd, Encode(SoakHello("legitimate login")));
        proto::MessageParser parser;
        const auto t = Clock::now();
        bool welcomed = false, answered = false;
        while (!answered && Since(t) < 3.0) {
          pollfd p{fd, POLLIN, 0};
          if (poll(&p, 1, 100) <= 0) continue;
          const auto space = parser.FreeSpace();
          const ssize_t n = recv(fd, space.data, space.size, 0);
          if (n <= 0) break;
          parser.Commit(static_cast<std::size_t>(n));
          auto m = parser.Next();
          if (m.ok()) {
            answered = true;
            welcomed = std::holds_alternative<proto::Welcome>(*m);
          }
        }
        if (welcomed) {
          ++admitted;
          SendAll(fd, Encode(proto::Bye{proto::ByeCode::kClientFinished, "login probe"}));
        }
        close(fd);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(250));
    }
  });
  // Churn: connect and close at once.
  attackers.emplace_back([&] {
    int n = 0;
    for (int i = 0; i < o.churn_connections && Clock::now() < end; ++i) {
      const int fd = ConnectLoopback(port, 0, "127.0.28.1");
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
      // Frames per second before the attacks (from the first second on: connecting and the
      // first frame are not streaming) and while they ran, a quarter second off each edge.
      const auto& frames = j.value("frames", nlohmann::json::array());
      std::vector<double> at;
      for (const auto& f : frames) at.push_back(f.value("rendered_at_s", 0.0));
      auto rate = [&at](double t0, double t1) {
        if (!(t1 > t0)) return 0.0;
        const auto n =
            std::count_if(at.begin(), at.end(), [&](double t) { return t >= t0 && t < t1; });
        return static_cast<double>(n) / (t1 - t0);
      };
      const double last = at.empty() ? 0.0 : at.back();
      result.client_fps_unattacked = rate(1.0, attacks_start_s - 0.25);
      result.client_fps = rate(attacks_start_s + 0.25, last);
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
  result.logins = logins;
  result.logins_admitted = admitted;
  if (result.logins_admitted < 0.9 * result.logins) {
    result.failures.push_back(std::to_string(result.logins_admitted) + " of " +
                              std::to_string(result.logins) +
                              " legitimate logins were admitted during the attacks");
  }
  if (result.client_fps < o.min_fps_ratio * result.client_fps_unattacked) {
    char text[160];
    std::snprintf(text, sizeof(text),
                  "the real client rendered %.1f frames/s under attack, %.1f unattacked (below "
                  "%.0f %%)",
                  result.client_fps, result.client_fps_unattacked, 100 * o.min_fps_ratio);
    result.failures.push_back(text);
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
    if (!a.must_close && a.closed_by_server > 0) {
      result.failures.push_back(a.name + ": the server closed a connection it should serve");
    }
    if (a.closed_at_once < a.must_close_at_once) {
      result.failures.push_back(a.name + ": " + std::to_string(a.closed_at_once) +
                                " closed at once, " + std::to_string(a.must_close_at_once) +
                                " should have been");
    }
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
      {"decompression bomb (40 x 200 k identical points)",
       [&](int fd) {
         read_hello(fd);
         SendAll(fd, Encode(welcome));
         auto codec = codec::MakeCodec(codec::CodecId::kDraco);
         PointCloud bomb;
         bomb.positions.assign(200'000, Eigen::Vector3f(0.0f, 0.0f, 1.0f));
         bomb.colours_rgb.assign(200'000, Rgb8{1, 2, 3});
         proto::RegionChunk c;
         c.frame_id = 1, c.region_count = 40, c.codec = 2, c.point_count = 200'000;
         if (codec.ok()) (void)(*codec)->Encode(bomb, 0.01, &c.payload);
         for (std::uint16_t i = 0; i < 40; ++i) {
           c.region_index = i;
           if (!SendAll(fd, Encode(c))) break;
         }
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
  j["legitimate_logins"] = {{"attempts", s.logins}, {"admitted", s.logins_admitted}};
  j["client"] = {{"frames_per_s", s.client_fps},
                 {"frames_per_s_unattacked", s.client_fps_unattacked},
                 {"e2e_median_ms", s.client_e2e_median_ms},
                 {"e2e_p95_ms", s.client_e2e_p95_ms},
                 {"exit", s.client_exit}};
  j["server_rss_mb"] = {{"start", s.server_rss_start_mb}, {"max", s.server_rss_max_mb}};
  for (const auto& a : s.attacks) {
    j["attacks"].push_back(
        {{"name", a.name},
         {"connections", a.connections},
         {"closed_by_server", a.closed_by_server},
         {"closed_at_once", a.closed_at_once},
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
                "real F2 client: %.1f frames/s under attack (%.1f unattacked, %.0f %%), e2e "
                "median %.1f ms, p95 %.1f ms, exit %d\n"
                "legitimate logins from another network during the attacks: %d of %d admitted\n"
                "server RSS: %.0f MB at the start, %.0f MB at most\n\n",
                s.client_fps, s.client_fps_unattacked,
                s.client_fps_unattacked > 0 ? 100 * s.client_fps / s.client_fps_unattacked : 0.0,
                s.client_e2e_median_ms, s.client_e2e_p95_ms, s.client_exit, s.logins_admitted,
                s.logins, s.server_rss_start_mb, s.server_rss_max_mb);
  os << line
     << "| attack | connections | closed by the server | refused at once (policy) | longest "
        "lived s | deadline s |\n"
     << "|---|---|---|---|---|---|\n";
  for (const auto& a : s.attacks) {
    const std::string at_once =
        a.must_close_at_once > 0
            ? std::to_string(a.closed_at_once) + " (" + std::to_string(a.must_close_at_once) + ")"
            : "-";
    std::snprintf(line, sizeof(line), "| %s | %d | %d | %s | %.2f | %s |\n", a.name.c_str(),
                  a.connections, a.closed_by_server, at_once.c_str(), a.max_lifetime_s,
                  a.deadline_s > 0 ? std::to_string(a.deadline_s).substr(0, 4).c_str()
                                   : (a.must_close ? "-" : "served"));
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
