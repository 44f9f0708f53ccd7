// Tables (Markdown, CSV, JSON) and plots (gnuplot PNG) of an experiment, in the shapes of the
// thesis' Tables 3.4/3.5 (bandwidth, latency), 3.7/3.8 (points, density), 3.9 (stage latencies),
// the PSNR tables, Welch t-tests between every pair of conditions, and Fig. 3.17/3.20-style plots.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "bench/experiment.h"

namespace fr::bench {

struct Report {
  std::string markdown;  // every table, ready to print
  nlohmann::json json;   // every table and condition, finite numbers only
};

Report BuildReport(const ExperimentResult& result);
// Writes report.md, report.json, one CSV per table and the plots (when gnuplot is installed;
// otherwise the .gp scripts and data files stay for later) into `dir`.
Status WriteReport(const ExperimentResult& result, const Report& report, const std::string& dir,
                   bool plots = true);

}  // namespace fr::bench
