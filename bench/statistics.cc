#include "bench/statistics.h"

#include <algorithm>
#include <cmath>

namespace fr::bench {

Describe Summarise(std::vector<double> v) {
  Describe d;
  d.n = v.size();
  if (v.empty()) return d;
  double sum = 0;
  for (double x : v) sum += x;
  d.mean = sum / v.size();
  double ss = 0;
  for (double x : v) ss += (x - d.mean) * (x - d.mean);
  d.sd = v.size() > 1 ? std::sqrt(ss / (v.size() - 1)) : 0.0;
  std::sort(v.begin(), v.end());
  auto at = [&](double q) {
    const double pos = q * (v.size() - 1);
    const std::size_t i = static_cast<std::size_t>(pos);
    return i + 1 < v.size() ? v[i] + (pos - i) * (v[i + 1] - v[i]) : v[i];
  };
  d.median = at(0.5);
  d.p95 = at(0.95);
  return d;
}

namespace {

double BetaContinuedFraction(double a, double b, double x) {
  constexpr int kMaxIterations = 300;
  constexpr double kEps = 1e-15, kTiny = 1e-300;
  const double qab = a + b, qap = a + 1, qam = a - 1;
  double c = 1, d = 1 - qab * x / qap;
  if (std::abs(d) < kTiny) d = kTiny;
  d = 1 / d;
  double h = d;
  for (int m = 1; m <= kMaxIterations; ++m) {
    const int m2 = 2 * m;
    double aa = m * (b - m) * x / ((qam + m2) * (a + m2));
    d = 1 + aa * d;
    if (std::abs(d) < kTiny) d = kTiny;
    c = 1 + aa / c;
    if (std::abs(c) < kTiny) c = kTiny;
    d = 1 / d;
    h *= d * c;
    aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
    d = 1 + aa * d;
    if (std::abs(d) < kTiny) d = kTiny;
    c = 1 + aa / c;
    if (std::abs(c) < kTiny) c = kTiny;
    d = 1 / d;
    const double delta = d * c;
    h *= delta;
    if (std::abs(delta - 1) < kEps) break;
  }
  return h;
}

}  // namespace

double RegularisedIncompleteBeta(double a, double b, double x) {
  if (x <= 0) return 0;
  if (x >= 1) return 1;
  const double front = std::exp(std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) +
                                a * std::log(x) + b * std::log(1 - x));
  // The continued fraction converges fast for x < (a + 1) / (a + b + 2); use symmetry otherwise.
  if (x < (a + 1) / (a + b + 2)) return front * BetaContinuedFraction(a, b, x) / a;
  return 1 - front * BetaContinuedFraction(b, a, 1 - x) / b;
}

double StudentTwoSidedP(double t, double df) {
  if (!std::isfinite(t)) return 0.0;
  if (df <= 0) return 1.0;
  return RegularisedIncompleteBeta(df / 2, 0.5, df / (df + t * t));
}

TTest WelchTTest(const std::vector<double>& a, const std::vector<double>& b) {
  TTest r;
  if (a.size() < 2 || b.size() < 2) return r;
  const Describe da = Summarise(a), db = Summarise(b);
  const double va = da.sd * da.sd / da.n, vb = db.sd * db.sd / db.n;
  if (va + vb <= 0) return r;
  r.t = (da.mean - db.mean) / std::sqrt(va + vb);
  r.df = (va + vb) * (va + vb) / (va * va / (da.n - 1) + vb * vb / (db.n - 1));
  r.p = StudentTwoSidedP(r.t, r.df);
  r.valid = true;
  return r;
}

}  // namespace fr::bench
