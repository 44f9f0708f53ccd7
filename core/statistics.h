// Descriptive statistics and Welch's unequal-variance t-test: the one place every table, summary
// and report of the project (client summaries, fr_bench, rgbd_log, the reconstruction run)
// takes its medians, percentiles and p-values from.
//
// Quantiles: linear interpolation between order statistics, h = (n - 1) q, Q(q) = x_⌊h⌋ +
// (h - ⌊h⌋)(x_⌊h⌋+1 - x_⌊h⌋) — Hyndman & Fan's type 7, the default of R, NumPy and Excel.
// The median of an even count is the mean of the two middle values.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/splitmix64.h"

namespace fr {

// Q(q) of `sorted` (ascending), q in [0, 1]; 0 when empty.
double QuantileOfSorted(const std::vector<double>& sorted, double q);
double Quantile(std::vector<double> values, double q);
double Median(std::vector<double> values);

struct Summary {
  std::size_t n = 0;
  double mean = 0, sd = 0;  // sd: sample standard deviation (n - 1), 0 below two values
  double median = 0, p95 = 0, min = 0, max = 0;
};
// All zero when `values` is empty.
Summary Summarise(std::vector<double> values);

// A Summary kept as the values arrive, in bounded memory: n, mean, sd, min and max exactly
// (Welford's update); median and p95 exactly while at most `capacity` values came, then from a
// uniform sample of `capacity` of them (Vitter's Algorithm R, a fixed seed: deterministic).
// A client streaming for hours at 90 Hz keeps its summaries in `capacity` doubles each.
class RunningSummary {
 public:
  explicit RunningSummary(std::size_t capacity = 65536) : capacity_(capacity), random_(capacity) {}
  void Add(double value);
  std::size_t count() const { return n_; }
  bool exact() const { return n_ <= capacity_; }  // the quantiles are of every value
  Summary summary() const;

 private:
  std::size_t capacity_;
  std::size_t n_ = 0;
  double mean_ = 0, m2_ = 0, min_ = 0, max_ = 0;
  std::vector<double> sample_;
  SplitMix64 random_;
};

struct WelchTTestResult {
  double t = 0;        // (mean_a - mean_b) / standard error
  double df = 0;       // Welch–Satterthwaite degrees of freedom
  double p = 1;        // two-sided
  bool valid = false;  // false when either sample has < 2 values or both have zero variance
};
WelchTTestResult WelchTTest(const std::vector<double>& a, const std::vector<double>& b);

// Two-sided p-value of Student's t with `df` degrees of freedom (Boost.Math).
double StudentTwoSidedP(double t, double df);

}  // namespace fr
