#include "core/statistics.h"

#include <algorithm>
#include <cmath>

#include <boost/math/distributions/students_t.hpp>

namespace fr {

double QuantileOfSorted(const std::vector<double>& v, double q) {
  if (v.empty()) return 0.0;
  const double h = std::clamp(q, 0.0, 1.0) * static_cast<double>(v.size() - 1);
  const std::size_t i = static_cast<std::size_t>(h);
  if (i + 1 >= v.size()) return v.back();
  return v[i] + (h - static_cast<double>(i)) * (v[i + 1] - v[i]);
}

double Quantile(std::vector<double> values, double q) {
  std::sort(values.begin(), values.end());
  return QuantileOfSorted(values, q);
}

double Median(std::vector<double> values) { return Quantile(std::move(values), 0.5); }

Summary Summarise(std::vector<double> v) {
  Summary d;
  d.n = v.size();
  if (v.empty()) return d;
  double sum = 0;
  for (double x : v) sum += x;
  d.mean = sum / static_cast<double>(v.size());
  double ss = 0;
  for (double x : v) ss += (x - d.mean) * (x - d.mean);
  d.sd = v.size() > 1 ? std::sqrt(ss / static_cast<double>(v.size() - 1)) : 0.0;
  std::sort(v.begin(), v.end());
  d.median = QuantileOfSorted(v, 0.5);
  d.p95 = QuantileOfSorted(v, 0.95);
  d.min = v.front();
  d.max = v.back();
  return d;
}

double StudentTwoSidedP(double t, double df) {
  if (std::isnan(t)) return 1.0;
  if (!std::isfinite(t)) return 0.0;
  if (!(df > 0)) return 1.0;
  const boost::math::students_t distribution(df);
  return 2.0 * boost::math::cdf(boost::math::complement(distribution, std::fabs(t)));
}

WelchTTestResult WelchTTest(const std::vector<double>& a, const std::vector<double>& b) {
  WelchTTestResult r;
  if (a.size() < 2 || b.size() < 2) return r;
  const Summary da = Summarise(a), db = Summarise(b);
  const double na = static_cast<double>(da.n), nb = static_cast<double>(db.n);
  const double va = da.sd * da.sd / na, vb = db.sd * db.sd / nb;
  if (va + vb <= 0) return r;
  r.t = (da.mean - db.mean) / std::sqrt(va + vb);
  r.df = (va + vb) * (va + vb) / (va * va / (na - 1) + vb * vb / (nb - 1));
  r.p = StudentTwoSidedP(r.t, r.df);
  r.valid = true;
  return r;
}

void RunningSummary::Add(double value) {
  ++n_;
  if (n_ == 1) {
    min_ = max_ = value;
  } else {
    min_ = std::min(min_, value);
    max_ = std::max(max_, value);
  }
  const double delta = value - mean_;
  mean_ += delta / static_cast<double>(n_);
  m2_ += delta * (value - mean_);
  if (sample_.size() < capacity_) {
    sample_.push_back(value);
    return;
  }
  // Algorithm R: the n-th value replaces a random one of the sample with probability capacity/n.
  const std::uint64_t slot = random_() % n_;
  if (slot < capacity_) sample_[slot] = value;
}

Summary RunningSummary::summary() const {
  if (n_ == 0) return Summary{};
  Summary s = Summarise(sample_);
  if (exact()) return s;  // every value: the same figures as Summarise over them
  s.n = n_;
  s.mean = mean_;
  s.sd = n_ > 1 ? std::sqrt(m2_ / static_cast<double>(n_ - 1)) : 0.0;
  s.min = min_;
  s.max = max_;
  return s;
}

}  // namespace fr
