// Descriptive statistics and Welch's unequal-variance t-test (the thesis reports
// independent-samples t-tests between conditions).
#pragma once

#include <vector>

namespace fr::bench {

struct Describe {
  double mean = 0, sd = 0, median = 0, p95 = 0;
  std::size_t n = 0;
};
Describe Summarise(std::vector<double> values);

struct TTest {
  double t = 0;        // (mean_a - mean_b) / standard error
  double df = 0;       // Welch–Satterthwaite degrees of freedom
  double p = 1;        // two-sided
  bool valid = false;  // false when either sample has < 2 values or both have zero variance
};
TTest WelchTTest(const std::vector<double>& a, const std::vector<double>& b);

// Two-sided p-value of Student's t with `df` degrees of freedom.
double StudentTwoSidedP(double t, double df);
// Regularised incomplete beta function I_x(a, b) (continued fraction, Lentz's method).
double RegularisedIncompleteBeta(double a, double b, double x);

}  // namespace fr::bench
