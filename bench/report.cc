#include "bench/report.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "core/files.h"
#include "core/log.h"
#include "core/statistics.h"

namespace fr::bench {
namespace {

namespace fs = std::filesystem;

// A number for the JSON report: JSON has no NaN or infinity, so a non-finite value is written as
// null — visibly missing, never a plausible 0 (tests/bench/fr_bench_test.cc fails on null).
nlohmann::json JsonNumber(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json();
}

// Runs `gnuplot <script>` in `dir` (no shell: the names are passed as they are), its stderr to
// /dev/null; the exit code, or an error when gnuplot cannot be started (not installed).
StatusOr<int> RunGnuplot(const std::string& dir, const std::string& script) {
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addchdir_np(&actions, dir.c_str());
  posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, "/dev/null", O_WRONLY, 0);
  std::string program = "gnuplot", argument = script;
  char* argv[] = {program.data(), argument.data(), nullptr};
  pid_t pid = 0;
  const int rc = posix_spawnp(&pid, "gnuplot", &actions, nullptr, argv, environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) return NotFoundError(std::string("gnuplot not started: ") + std::strerror(rc));
  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR)
      return InternalError("waitpid on gnuplot: " + std::string(std::strerror(errno)));
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

std::string Fmt(double v, int digits = 1) {
  if (!std::isfinite(v)) return "-";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", digits, v);
  return buf;
}

std::string MeanSd(const Summary& d, int digits = 1) {
  if (d.n == 0) return "-";  // no sample (e.g. every sampled frame was empty)
  return Fmt(d.mean, digits) + " ± " + Fmt(d.sd, digits);
}

double Reduction(double value, double reference) {
  return reference > 0 ? 100.0 * (reference - value) / reference : 0.0;
}

struct Table {
  std::string name, title;
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::string Markdown() const {
    std::ostringstream os;
    os << "### " << title << "\n\n|";
    for (const auto& h : header) os << " " << h << " |";
    os << "\n|";
    for (std::size_t i = 0; i < header.size(); ++i) os << "---|";
    os << "\n";
    for (const auto& r : rows) {
      os << "|";
      for (const auto& c : r) os << " " << c << " |";
      os << "\n";
    }
    return os.str() + "\n";
  }
};

// Per condition: every frame of every position pooled, and per-position bandwidth.
struct ConditionData {
  std::vector<double> e2e, bytes, points, mbps;
  std::vector<double> gaze_to_photon, quality, rate_mbps, fps, send_queue_p95, rtt;
  std::size_t max_frames_held = 0;
  std::vector<double> frame_mbps;     // per frame: its bytes at the run's frame rate
  std::vector<double> objects_frame;  // per frame: objects received (object-level conditions)
  std::map<std::string, std::size_t> classes;  // semantic class -> frames it was received in
  std::map<std::string, std::vector<double>> stages;
  std::vector<double> vd_psnr, p2p, d1, d2, luma, foveal_d1, foveal_d2, weighted_d1, density,
      ref_density;
  std::size_t frames = 0, partial = 0, dropped = 0;
};

std::map<std::string, ConditionData> Collect(const ExperimentResult& r) {
  std::map<std::string, ConditionData> data;
  for (const auto& run : r.runs) {
    ConditionData& d = data[run.condition];
    d.mbps.push_back(run.summary.rx_bytes_per_s / 1e6);
    d.frames += run.summary.frames_rendered;
    d.partial += run.summary.frames_partial;
    d.dropped += run.summary.frames_dropped;
    const double fps =
        run.summary.wall_s > 0 ? run.summary.frames_rendered / run.summary.wall_s : 0;
    d.fps.push_back(fps);
    d.send_queue_p95.push_back(run.send_queue_ms_p95);
    d.rtt.push_back(run.summary.best_rtt_ms);
    d.max_frames_held = std::max(d.max_frames_held, run.max_frames_held);
    for (const auto& f : run.frames) {
      d.frame_mbps.push_back(static_cast<double>(f.payload_bytes) * fps / 1e6);
      if (!f.objects.empty()) {
        d.objects_frame.push_back(static_cast<double>(f.objects.size()));
        std::set<std::string> names;
        for (const auto& o : f.objects)
          if (o.kind == 1 && !o.class_name.empty()) names.insert(o.class_name);
        for (const auto& n : names) ++d.classes[n];
      }
      d.e2e.push_back(f.e2e_ms);
      if (f.gaze_to_photon_ms >= 0) d.gaze_to_photon.push_back(f.gaze_to_photon_ms);
      if (f.rate_estimate_bytes_per_s > 0) {
        d.quality.push_back(f.quality_scale);
        d.rate_mbps.push_back(f.rate_estimate_bytes_per_s * 8e-6);
      }
      d.bytes.push_back(static_cast<double>(f.payload_bytes));
      d.points.push_back(static_cast<double>(f.points));
      const double values[] = {f.log_read_ms, f.conversion_server_ms, f.partition_ms,
                               f.sampling_ms, f.encoding_ms,          f.transfer_ms,
                               f.decoding_ms, f.conversion_client_ms, f.rendering_ms};
      for (std::size_t i = 0; i < StageNames().size(); ++i)
        d.stages[StageNames()[i]].push_back(values[i]);
    }
  }
  for (const auto& q : r.quality) {
    ConditionData& d = data[q.condition];
    // An empty test cloud (SEMA on a frame without detections) has no quality to compare.
    if (q.points == 0) continue;
    d.vd_psnr.push_back(q.quality.vd_psnr_db);
    d.p2p.push_back(q.quality.point_to_point_db);
    d.d1.push_back(q.quality.mpeg.d1_db);
    d.d2.push_back(q.quality.mpeg.d2_db);
    d.luma.push_back(q.quality.mpeg.luma_db);
    d.weighted_d1.push_back(q.quality.weighted_d1_db);
    if (q.quality.foveal_mpeg) {
      d.foveal_d1.push_back(q.quality.foveal_mpeg->d1_db);
      d.foveal_d2.push_back(q.quality.foveal_mpeg->d2_db);
    }
    d.density.push_back(q.quality.mean_density_test);
    d.ref_density.push_back(q.quality.mean_density_reference);
  }
  return data;
}

nlohmann::json SummaryJson(const Summary& d) {
  return {{"mean", JsonNumber(d.mean)},
          {"sd", JsonNumber(d.sd)},
          {"median", JsonNumber(d.median)},
          {"p95", JsonNumber(d.p95)},
          {"n", d.n}};
}

// What every table reads: each condition's pooled samples and the reference of the reductions
// (FREF, or the object-level REF: the same untouched cloud).
struct ReportData {
  std::map<std::string, ConditionData> data;
  std::vector<std::string> conditions;
  std::string ref_name;
  const ConditionData* ref = nullptr;
  std::string link_description;
};

// Bandwidth and end-to-end latency per condition (thesis Tables 3.4, 3.5).
Table BandwidthLatencyTable(const ReportData& in) {
  const auto& data = in.data;
  const auto& conditions = in.conditions;
  const std::string& ref_name = in.ref_name;
  const ConditionData* ref = in.ref;
  Table t{"bandwidth_latency",
          "Bandwidth and end-to-end latency per condition (Table 3.4 / 3.5 shape)",
          {"condition", "MB/s (mean ± sd over positions)",
           "bandwidth reduction vs " + (ref_name.empty() ? std::string("FREF") : ref_name) + " %",
           "latency ms (mean ± sd)", "median ms", "p95 ms",
           "latency reduction vs " + (ref_name.empty() ? std::string("FREF") : ref_name) + " %",
           "frames", "partial", "dropped"},
          {}};
  for (const auto& c : conditions) {
    const ConditionData& d = data.at(c);
    const Summary bw = Summarise(d.mbps), lat = Summarise(d.e2e);
    t.rows.push_back(
        {c, MeanSd(bw, 3), ref ? Fmt(Reduction(bw.mean, Summarise(ref->mbps).mean)) : "-",
         MeanSd(lat), Fmt(lat.median), Fmt(lat.p95),
         ref ? Fmt(Reduction(lat.mean, Summarise(ref->e2e).mean)) : "-", std::to_string(d.frames),
         std::to_string(d.partial), std::to_string(d.dropped)});
  }
  return t;
}

// Frame rate, latency, gaze age and the rate controller per condition.
Table LinkTable(const ReportData& in) {
  const auto& data = in.data;
  const auto& conditions = in.conditions;
  // Over a constrained link (fr_bench --link), or any run: what the link did to each
  // condition — frame rate, latency, gaze age at display, and the rate controller's state.
  Table t{
      "link",
      "Link and latency per condition" + (in.link_description.empty()
                                              ? std::string(" (loopback)")
                                              : " over the emulated link: " + in.link_description),
      {"condition", "frames/s rendered", "e2e median ms", "e2e p95 ms", "gaze-to-photon median ms",
       "gaze-to-photon p95 ms", "Mbit/s received", "quality median (min)", "rate estimate Mbit/s",
       "server send queue p95 ms", "frames held (max)", "best RTT ms"},
      {}};
  for (const auto& c : conditions) {
    const ConditionData& d = data.at(c);
    const Summary lat = Summarise(d.e2e), g2p = Summarise(d.gaze_to_photon);
    const Summary q = Summarise(d.quality);
    double q_min = 1.0;
    for (double v : d.quality) q_min = std::min(q_min, v);
    t.rows.push_back({c, Fmt(Summarise(d.fps).mean), Fmt(lat.median), Fmt(lat.p95), Fmt(g2p.median),
                      Fmt(g2p.p95), Fmt(Summarise(d.mbps).mean * 8.0, 2),
                      d.quality.empty() ? "-" : Fmt(q.median, 2) + " (" + Fmt(q_min, 2) + ")",
                      d.rate_mbps.empty() ? "-" : Fmt(Summarise(d.rate_mbps).median, 1),
                      Fmt(Summarise(d.send_queue_p95).mean), std::to_string(d.max_frames_held),
                      Fmt(Summarise(d.rtt).mean, 2)});
  }
  return t;
}

// Stage latencies per condition (thesis Table 3.9).
Table StageLatencyTable(const ReportData& in) {
  const auto& data = in.data;
  const auto& conditions = in.conditions;
  Table t{"stage_latency",
          "Stage latencies in ms, mean ± sd over frames (Table 3.9 shape)",
          {"stage"},
          {}};
  for (const auto& c : conditions) t.header.push_back(c);
  for (const auto& stage : StageNames()) {
    std::vector<std::string> row = {stage};
    for (const auto& c : conditions)
      row.push_back(MeanSd(Summarise(data.at(c).stages.at(stage)), 2));
    t.rows.push_back(row);
  }
  std::vector<std::string> total = {"sum of stages"}, e2e = {"end to end"};
  for (const auto& c : conditions) {
    double sum = 0;
    for (const auto& stage : StageNames()) sum += Summarise(data.at(c).stages.at(stage)).mean;
    total.push_back(Fmt(sum, 2));
    e2e.push_back(MeanSd(Summarise(data.at(c).e2e), 2));
  }
  t.rows.push_back(total);
  t.rows.push_back(e2e);
  return t;
}

// Points per frame and volumetric density (thesis Tables 3.7, 3.8).
Table PointsDensityTable(const ReportData& in) {
  const auto& data = in.data;
  const auto& conditions = in.conditions;
  const std::string& ref_name = in.ref_name;
  const ConditionData* ref = in.ref;
  Table t{"points_density",
          "Points per frame and mean volumetric density (Tables 3.7, 3.8 shape)",
          {"condition", "points / frame (mean ± sd)",
           "points reduction vs " + (ref_name.empty() ? std::string("FREF") : ref_name) + " %",
           "bytes / frame (mean)", "density pts/m³ (mean)", "density of FREF at same R",
           "density reduction %"},
          {}};
  for (const auto& c : conditions) {
    const ConditionData& d = data.at(c);
    const Summary pts = Summarise(d.points), dens = Summarise(d.density),
                  rdens = Summarise(d.ref_density);
    t.rows.push_back({c, MeanSd(pts, 0),
                      ref ? Fmt(Reduction(pts.mean, Summarise(ref->points).mean)) : "-",
                      Fmt(Summarise(d.bytes).mean, 0), Fmt(dens.mean, 0), Fmt(rdens.mean, 0),
                      Fmt(Reduction(dens.mean, rdens.mean))});
  }
  return t;
}

// Quality against FREF of the same frame and position.
Table QualityTable(const ReportData& in) {
  const auto& data = in.data;
  const auto& conditions = in.conditions;
  Table t{"quality",
          "Quality against FREF of the same frame and position (dB, mean ± sd)",
          {"condition", "VD-PSNR (thesis)", "point-to-point PSNR", "MPEG D1", "MPEG D2", "luma",
           "foveal D1", "foveal D2", "acuity-weighted D1"},
          {}};
  for (const auto& c : conditions) {
    const ConditionData& d = data.at(c);
    t.rows.push_back({c, MeanSd(Summarise(d.vd_psnr)), MeanSd(Summarise(d.p2p)),
                      MeanSd(Summarise(d.d1)), MeanSd(Summarise(d.d2)), MeanSd(Summarise(d.luma)),
                      MeanSd(Summarise(d.foveal_d1)), MeanSd(Summarise(d.foveal_d2)),
                      MeanSd(Summarise(d.weighted_d1))});
  }
  return t;
}

// Welch's t-tests between every pair of conditions.
Table TTestTable(const ReportData& in) {
  const auto& data = in.data;
  const auto& conditions = in.conditions;
  Table t{"t_tests",
          "Welch's t-tests between conditions (per-frame samples; two-sided p)",
          {"pair", "latency t", "latency df", "latency p", "bytes/frame t", "bytes/frame p"},
          {}};
  for (std::size_t i = 0; i < conditions.size(); ++i) {
    for (std::size_t j = i + 1; j < conditions.size(); ++j) {
      const ConditionData& a = data.at(conditions[i]);
      const ConditionData& b = data.at(conditions[j]);
      const WelchTTestResult lat = WelchTTest(a.e2e, b.e2e), bytes = WelchTTest(a.bytes, b.bytes);
      auto p = [](const WelchTTestResult& tt) {
        if (!tt.valid) return std::string("-");
        char buf[32];
        std::snprintf(buf, sizeof(buf), "%.3g", tt.p);
        return std::string(buf);
      };
      t.rows.push_back({conditions[i] + " vs " + conditions[j], Fmt(lat.t, 2), Fmt(lat.df, 1),
                        p(lat), Fmt(bytes.t, 2), p(bytes)});
    }
  }
  return t;
}

// Object level (thesis Tables 4.1–4.8): each condition set against its reference, pairwise
// Welch t-tests on per-frame bandwidth and latency, as the thesis' two-way t-test tables.
std::vector<Table> ObjectTTestTables(const ReportData& in) {
  const auto& data = in.data;
  std::vector<Table> tables;
  const std::vector<std::vector<std::string>> sets = {{"REF", "SEMA", "GEOM", "MERG"},
                                                      {"FOV", "SEMA_FOV", "GEOM_FOV", "MERG_FOV"}};
  for (std::size_t si = 0; si < sets.size(); ++si) {
    std::vector<std::string> present;
    for (const auto& c : sets[si])
      if (data.count(c)) present.push_back(c);
    if (present.size() < 2) continue;
    const std::string set_name = si == 0 ? "set one (no foveation)" : "set two (foveated)";
    for (int metric = 0; metric < 2; ++metric) {
      const bool bw = metric == 0;
      Table t{
          std::string(bw ? "object_bandwidth_" : "object_latency_") + (si == 0 ? "set1" : "set2"),
          std::string(bw ? "Bandwidth (MB/s per frame)" : "End-to-end latency (ms)") +
              ", object conditions " + set_name + ": two-way Welch t-tests (Tables 4.1–4.8 shape)",
          {"P1", "P2", "mean P1", "mean P2", "diff", "reduction %", "t", "df", "p"},
          {}};
      for (std::size_t i = 0; i < present.size(); ++i) {
        for (std::size_t j = i + 1; j < present.size(); ++j) {
          const auto& a = bw ? data.at(present[i]).frame_mbps : data.at(present[i]).e2e;
          const auto& b = bw ? data.at(present[j]).frame_mbps : data.at(present[j]).e2e;
          const double ma = Summarise(a).mean, mb = Summarise(b).mean;
          const WelchTTestResult tt = WelchTTest(a, b);
          char p[32];
          std::snprintf(p, sizeof(p), "%.3g", tt.p);
          t.rows.push_back({present[i], present[j], Fmt(ma, bw ? 3 : 2), Fmt(mb, bw ? 3 : 2),
                            Fmt(ma - mb, bw ? 3 : 2), Fmt(Reduction(mb, ma)),
                            tt.valid ? Fmt(tt.t, 2) : "-", tt.valid ? Fmt(tt.df, 1) : "-",
                            tt.valid ? std::string(p) : "-"});
        }
      }
      tables.push_back(t);
    }
  }
  return tables;
}

// Objects received per frame and the semantic classes seen (no rows without object conditions).
Table ObjectsTable(const ReportData& in) {
  const auto& data = in.data;
  const auto& conditions = in.conditions;
  Table t{"objects",
          "Objects received per frame and the semantic classes seen (frames)",
          {"condition", "objects / frame (mean ± sd)", "semantic classes (frames received)"},
          {}};
  for (const auto& c : conditions) {
    const ConditionData& d = data.at(c);
    if (d.objects_frame.empty()) continue;
    std::string classes;
    for (const auto& [name, frames] : d.classes) {
      classes += (classes.empty() ? "" : ", ") + name + " (" + std::to_string(frames) + ")";
    }
    t.rows.push_back({c, MeanSd(Summarise(d.objects_frame), 1), classes.empty() ? "-" : classes});
  }
  return t;
}

// Every condition's figures and every table, for scripts.
nlohmann::json ReportJson(const ExperimentResult& r, const ReportData& in,
                          const std::vector<Table>& tables) {
  const auto& data = in.data;
  const auto& conditions = in.conditions;
  const ConditionData* ref = in.ref;
  nlohmann::json j;
  j["source"] = r.options.source;
  j["mode"] = SceneModeToString(r.options.mode);
  j["streams"] = proto::StreamModeToString(r.options.streams);
  j["positions"] = r.options.positions;
  j["frames"] = r.options.frames;
  j["seed"] = r.options.seed;
  j["machine"] = r.machine;
  j["link"] = r.link_description.empty() ? "loopback" : r.link_description;
  j["conditions"] = nlohmann::json::object();
  for (const auto& c : conditions) {
    const ConditionData& d = data.at(c);
    nlohmann::json cj;
    cj["bandwidth_mb_s"] = SummaryJson(Summarise(d.mbps));
    cj["e2e_ms"] = SummaryJson(Summarise(d.e2e));
    cj["gaze_to_photon_ms"] = SummaryJson(Summarise(d.gaze_to_photon));
    cj["frames_per_s"] = SummaryJson(Summarise(d.fps));
    cj["server_send_queue_p95_ms"] = SummaryJson(Summarise(d.send_queue_p95));
    cj["max_frames_held"] = d.max_frames_held;
    if (!d.quality.empty()) {
      cj["quality_scale"] = SummaryJson(Summarise(d.quality));
      cj["rate_estimate_mbps"] = SummaryJson(Summarise(d.rate_mbps));
    }
    cj["points_per_frame"] = SummaryJson(Summarise(d.points));
    cj["bytes_per_frame"] = SummaryJson(Summarise(d.bytes));
    cj["frames_rendered"] = d.frames;
    cj["frames_partial"] = d.partial;
    cj["frames_dropped"] = d.dropped;
    for (const auto& stage : StageNames())
      cj["stage_ms"][stage] = SummaryJson(Summarise(d.stages.at(stage)));
    cj["quality_db"] = {{"vd_psnr", SummaryJson(Summarise(d.vd_psnr))},
                        {"point_to_point", SummaryJson(Summarise(d.p2p))},
                        {"d1", SummaryJson(Summarise(d.d1))},
                        {"d2", SummaryJson(Summarise(d.d2))},
                        {"luma", SummaryJson(Summarise(d.luma))},
                        {"foveal_d1", SummaryJson(Summarise(d.foveal_d1))},
                        {"foveal_d2", SummaryJson(Summarise(d.foveal_d2))},
                        {"weighted_d1", SummaryJson(Summarise(d.weighted_d1))}};
    cj["density"] = {{"test", SummaryJson(Summarise(d.density))},
                     {"reference", SummaryJson(Summarise(d.ref_density))}};
    if (ref) {
      cj["reduction_vs_fref_percent"] = {
          {"bandwidth", JsonNumber(Reduction(Summarise(d.mbps).mean, Summarise(ref->mbps).mean))},
          {"latency", JsonNumber(Reduction(Summarise(d.e2e).mean, Summarise(ref->e2e).mean))},
          {"points", JsonNumber(Reduction(Summarise(d.points).mean, Summarise(ref->points).mean))}};
    }
    j["conditions"][c] = cj;
  }
  j["tables"] = nlohmann::json::object();
  for (const auto& t : tables)
    j["tables"][t.name] = {{"title", t.title}, {"header", t.header}, {"rows", t.rows}};
  return j;
}

}  // namespace

Report BuildReport(const ExperimentResult& r) {
  ReportData in;
  in.data = Collect(r);
  in.conditions = r.options.conditions;
  in.ref_name = in.data.count("FREF") ? "FREF" : in.data.count("REF") ? "REF" : "";
  in.ref = in.ref_name.empty() ? nullptr : &in.data.at(in.ref_name);
  in.link_description = r.link_description;
  std::vector<Table> tables = {BandwidthLatencyTable(in), LinkTable(in),    StageLatencyTable(in),
                               PointsDensityTable(in),    QualityTable(in), TTestTable(in)};
  for (Table& t : ObjectTTestTables(in)) tables.push_back(std::move(t));
  if (Table t = ObjectsTable(in); !t.rows.empty()) tables.push_back(std::move(t));

  Report report;
  std::ostringstream md;
  md << "## fr_bench: " << r.options.source << " (" << SceneModeToString(r.options.mode) << ", "
     << proto::StreamModeToString(r.options.streams) << " streams, " << r.options.positions
     << " positions x " << r.options.frames << " frames, seed " << r.options.seed
     << ")\n\nMachine: " << r.machine << "\n\n";
  for (const auto& t : tables) md << t.Markdown();
  report.markdown = md.str();
  report.json = ReportJson(r, in, tables);
  return report;
}

Status WriteReport(const ExperimentResult& r, const Report& report, const std::string& dir,
                   bool plots) {
  FR_RETURN_IF_ERROR(MakeDirectories(dir, "report directory"));
  auto write = [&](const std::string& name, const std::string& text) -> Status {
    std::ofstream out(fs::path(dir) / name);
    out << text;
    if (!out) return IoError((fs::path(dir) / name).string() + ": cannot write");
    return Status::Ok();
  };
  FR_RETURN_IF_ERROR(write("report.md", report.markdown));
  FR_RETURN_IF_ERROR(write("report.json", report.json.dump(2) + "\n"));
  // One CSV per table (RFC 4180: every cell quoted, quotes doubled).
  const auto csv_line = [](const nlohmann::json& cells) {
    std::string line;
    for (std::size_t i = 0; i < cells.size(); ++i) {
      std::string cell = cells[i].get<std::string>();
      for (std::size_t q = cell.find('"'); q != std::string::npos; q = cell.find('"', q + 2))
        cell.insert(q, 1, '"');
      line += (i ? ",\"" : "\"") + cell + "\"";
    }
    return line + "\n";
  };
  for (const auto& [name, t] : report.json["tables"].items()) {
    std::string csv = csv_line(t["header"]);
    for (const auto& row : t["rows"]) csv += csv_line(row);
    FR_RETURN_IF_ERROR(write(name + ".csv", csv));
  }
  if (!plots) return Status::Ok();

  // Data files for the plots (position 0 for the time series).
  const auto& conditions = r.options.conditions;
  std::ostringstream series_gp, latency_gp;
  for (const auto& c : conditions) {
    std::ostringstream dat;
    dat << "# t_s mb_per_s e2e_ms frame\n";
    for (const auto& run : r.runs) {
      if (run.condition != c || run.position != 0) continue;
      // Bandwidth over a sliding second of received payload.
      for (std::size_t i = 0; i < run.frames.size(); ++i) {
        double bytes = 0;
        const double t = run.frames[i].rendered_at_s;
        for (std::size_t k = i + 1; k-- > 0 && run.frames[k].rendered_at_s > t - 1.0;)
          bytes += run.frames[k].payload_bytes;
        dat << t << " " << bytes / 1e6 << " " << run.frames[i].e2e_ms << " " << i << "\n";
      }
    }
    FR_RETURN_IF_ERROR(write("series_" + c + ".dat", dat.str()));
  }
  std::ostringstream stages_dat, rq_dat;
  stages_dat << "condition";
  for (const auto& s : StageNames()) stages_dat << " " << s;
  stages_dat << "\n";
  for (const auto& c : conditions) {
    const auto& cj = report.json["conditions"][c];
    stages_dat << c;
    for (const auto& s : StageNames()) stages_dat << " " << cj["stage_ms"][s]["mean"].get<double>();
    stages_dat << "\n";
    rq_dat << c << " " << cj["bandwidth_mb_s"]["mean"].get<double>() << " "
           << cj["quality_db"]["d1"]["mean"].get<double>() << " "
           << cj["quality_db"]["vd_psnr"]["mean"].get<double>() << "\n";
  }
  FR_RETURN_IF_ERROR(write("stages.dat", stages_dat.str()));
  // Per-frame latency and received bit rate over time with the link's rate drawn in
  // (position 0): how each condition rides the link, and how `auto` follows its steps.
  std::vector<std::string> timeline_plots;
  for (const auto& c : conditions) {
    for (const auto& run : r.runs) {
      if (run.condition != c || run.position != 0 || run.frames.empty()) continue;
      std::ostringstream dat;
      dat << "# t_s e2e_ms mbit_received_0.5s link_mbit quality\n";
      const double t0 = run.frames.front().rendered_at_s;
      for (std::size_t i = 0; i < run.frames.size(); ++i) {
        const double t = run.frames[i].rendered_at_s;
        double bytes = 0;
        for (std::size_t k = i + 1; k-- > 0 && run.frames[k].rendered_at_s > t - 0.5;)
          bytes += run.frames[k].payload_bytes;
        double link = 0;
        for (const auto& [at, bits] : r.link_schedule)
          if (t - t0 >= at) link = bits;
        dat << t - t0 << " " << run.frames[i].e2e_ms << " " << bytes * 8e-6 / 0.5 << " "
            << link * 1e-6 << " " << run.frames[i].quality_scale << "\n";
      }
      FR_RETURN_IF_ERROR(write("timeline_" + c + ".dat", dat.str()));
      const std::string gp = "timeline_" + c + ".gp";
      std::ostringstream g;
      g << "set terminal pngcairo size 1100,700 font ',11'\nset output 'timeline_" << c
        << ".png'\nset termoption noenhanced\nset multiplot layout 2,1 title '" << c
        << ": per-frame latency and received "
        << "bit rate" << (r.link_description.empty() ? "" : " (" + r.link_description + ")")
        << "' font ',10'\nset grid\nset xlabel 'time (s)'\nset ylabel 'end to end (ms)'\n"
        << "plot '"
        << "timeline_" << c << ".dat' using 1:2 with lines lw 1.5 title 'e2e'\n"
        << "set ylabel 'Mbit/s'\nplot 'timeline_" << c << ".dat' using 1:3 with lines lw 1.5 "
        << "title 'received (0.5 s window)'"
        << (r.link_schedule.empty() ? "" : ", '' using 1:4 with steps lw 2 dt 2 title 'link rate'")
        << "\nunset multiplot\n";
      FR_RETURN_IF_ERROR(write(gp, g.str()));
      timeline_plots.push_back(gp);
    }
  }
  FR_RETURN_IF_ERROR(write("rate_quality.dat", rq_dat.str()));
  auto plot_lines = [&](int column, const std::string& ylabel) {
    std::ostringstream p;
    for (std::size_t i = 0; i < conditions.size(); ++i) {
      p << (i ? ", " : "plot ") << "'series_" << conditions[i] << ".dat' using 1:" << column
        << " with lines lw 2 title '" << conditions[i] << "'";
    }
    return "set xlabel 'time (s)'\nset ylabel '" + ylabel + "'\nset grid\n" + p.str() + "\n";
  };
  const std::string head =
      "set terminal pngcairo size 1000,600 font ',11'\nset key outside right\n";
  FR_RETURN_IF_ERROR(write(
      "bandwidth.gp",
      head +
          "set output 'bandwidth.png'\nset title 'Bandwidth over time (1 s window, position 1)'\n" +
          plot_lines(2, "MB/s received")));
  FR_RETURN_IF_ERROR(write(
      "latency.gp",
      head + "set output 'latency.png'\nset title 'End-to-end latency per frame (position 1)'\n" +
          plot_lines(3, "end to end (ms)")));
  std::ostringstream stages_gp;
  stages_gp << head << "set output 'stages.png'\nset title 'Stage latencies per condition (mean)'\n"
            << "set style data histograms\nset style histogram rowstacked\nset style fill solid "
               "0.8 border -1\n"
            << "set boxwidth 0.7\nset ylabel 'ms'\nset grid y\nplot ";
  for (std::size_t s = 0; s < StageNames().size(); ++s) {
    stages_gp << (s ? ", " : "") << "'stages.dat' using " << s + 2 << (s == 0 ? ":xtic(1)" : "")
              << " title columnheader(" << s + 2 << ")";
  }
  stages_gp << "\n";
  FR_RETURN_IF_ERROR(write("stages.gp", stages_gp.str()));
  FR_RETURN_IF_ERROR(
      write("rate_quality.gp", head + "set output 'rate_quality.png'\nset title 'Rate-quality per "
                                      "condition'\nset xlabel 'MB/s received'\n"
                                      "set ylabel 'MPEG D1 PSNR vs FREF (dB)'\nset grid\nplot "
                                      "'rate_quality.dat' using 2:3 with points pt 7 ps 2 notitle, "
                                      "'' using 2:3:1 with labels offset 1.5,1 notitle\n"));
  std::vector<std::string> scripts = {"bandwidth.gp", "latency.gp", "stages.gp", "rate_quality.gp"};
  scripts.insert(scripts.end(), timeline_plots.begin(), timeline_plots.end());
  for (const std::string& gp : scripts) {
    const StatusOr<int> exit_code = RunGnuplot(dir, gp);
    if (!exit_code.ok()) {
      log::Warn("fr_bench: {}; plot scripts left in {}", exit_code.status().message(), dir);
      return Status::Ok();
    }
    if (*exit_code != 0) log::Warn("fr_bench: gnuplot failed on {} (exit {})", gp, *exit_code);
  }
  return Status::Ok();
}

}  // namespace fr::bench
