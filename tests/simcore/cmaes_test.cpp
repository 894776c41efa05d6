// CMA-ES against the tutorial's reference behaviour on 8-dimensional benchmark functions:
// lambda = 20, sigma0 = 0.72, mean0 = 0, target f < 1e-8, 25 seeds. The reference
// implementation of the same tutorial needs a median of about 1,580 (sphere), 3,240
// (ellipsoid, condition 1e6) and 4,700 (Rosenbrock) evaluations; ours must lie within 10 %.
#include "herdlab/simcore/cmaes.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>

namespace herdlab {
namespace {

using Fn = std::function<double(const Eigen::VectorXd&)>;

double sphere(const Eigen::VectorXd& x) { return (x.array() - 0.5).square().sum(); }
double ellipsoid(const Eigen::VectorXd& x) {
  const int n = static_cast<int>(x.size());
  double s = 0;
  for (int i = 0; i < n; ++i) s += std::pow(10.0, 6.0 * i / (n - 1)) * (x[i] - 0.5) * (x[i] - 0.5);
  return s;
}
double rosenbrock(const Eigen::VectorXd& x) {
  double s = 0;
  for (int i = 0; i + 1 < x.size(); ++i)
    s += 100 * std::pow(x[i + 1] - x[i] * x[i], 2) + std::pow(1 - x[i], 2);
  return s;
}

struct Runs {
  int successes = 0;
  long median_evaluations = 0;
  std::vector<double> failures;  // best f of the runs that missed the target
};

Runs optimise(const Fn& f) {
  std::vector<long> evals;
  Runs out;
  for (std::uint64_t seed = 1; seed <= 25; ++seed) {
    CmaesOptions o;
    o.max_generations = 5000;
    o.f_target = 1e-8;
    Cmaes es(Eigen::VectorXd::Zero(8), 0.72, 20, seed, o);
    while (!es.stopped()) {
      std::vector<double> values;
      for (const Eigen::VectorXd& x : es.ask()) values.push_back(f(x));
      es.tell(values);
    }
    if (es.stopReason() == StopReason::kTargetReached) {
      ++out.successes;
      evals.push_back(es.state().evaluations);
    } else {
      out.failures.push_back(es.state().best_f);
    }
  }
  std::sort(evals.begin(), evals.end());
  if (!evals.empty()) out.median_evaluations = evals[evals.size() / 2];
  return out;
}

TEST(CmaesBenchmark, SphereMatchesReference) {
  const Runs r = optimise(sphere);
  EXPECT_EQ(r.successes, 25);
  EXPECT_NEAR(static_cast<double>(r.median_evaluations), 1580, 158);
}

TEST(CmaesBenchmark, EllipsoidMatchesReference) {
  const Runs r = optimise(ellipsoid);
  EXPECT_EQ(r.successes, 25);
  EXPECT_NEAR(static_cast<double>(r.median_evaluations), 3240, 324);
}

TEST(CmaesBenchmark, RosenbrockMatchesReference) {
  const Runs r = optimise(rosenbrock);
  EXPECT_GE(r.successes, 22);
  EXPECT_NEAR(static_cast<double>(r.median_evaluations), 4700, 470);
  for (double f : r.failures) EXPECT_NEAR(f, 3.99, 0.1);  // the local minimum
}

TEST(CmaesParameters, TutorialDefaults) {
  const CmaesParameters p = CmaesParameters::defaults(8, 20);
  EXPECT_EQ(p.mu, 10);
  EXPECT_NEAR(p.weights.head(10).sum(), 1.0, 1e-12);
  for (int i = 1; i < 20; ++i) EXPECT_LT(p.weights[i], p.weights[i - 1]);
  EXPECT_LT(p.weights[10], 0);  // negative weights for the worse half (active update)
  // mu_eff = (sum w')^2 / sum w'^2 over the positive half; lies in [1, mu]
  EXPECT_GT(p.mu_eff, 5);
  EXPECT_LT(p.mu_eff, 10);
  EXPECT_LE(p.c_1 + p.c_mu, 1.0);
  // the negative weights sum to -min(alpha_mu^-, alpha_mueff^-, alpha_posdef^-)
  const double neg = -p.weights.tail(10).sum();
  const double alpha_posdef = (1 - p.c_1 - p.c_mu) / (8 * p.c_mu);
  EXPECT_NEAR(neg, std::min({1 + p.c_1 / p.c_mu, 1 + 2 * p.mu_eff_minus / (p.mu_eff + 2), alpha_posdef}), 1e-12);
  EXPECT_NEAR(p.chi_n, std::sqrt(8.0) * (1 - 1 / 32.0 + 1 / (21.0 * 64)), 1e-12);
  EXPECT_EQ(CmaesParameters::defaultLambda(8), 10);
}

TEST(CmaesStop, ReportsWhyItStopped) {
  CmaesOptions budget;
  budget.max_generations = 7;
  Cmaes a(Eigen::VectorXd::Zero(8), 0.72, 20, 1, budget);
  while (!a.stopped()) {
    std::vector<double> v;
    for (const auto& x : a.ask()) v.push_back(sphere(x));
    a.tell(v);
  }
  EXPECT_EQ(a.stopReason(), StopReason::kMaxGenerations);
  EXPECT_EQ(a.state().generation, 7);

  // no target: sphere converges until the distribution or the values stop changing
  CmaesOptions open;
  open.max_generations = 100000;
  Cmaes b(Eigen::VectorXd::Zero(8), 0.72, 20, 2, open);
  while (!b.stopped()) {
    std::vector<double> v;
    for (const auto& x : b.ask()) v.push_back(sphere(x));
    b.tell(v);
  }
  EXPECT_TRUE(b.stopReason() == StopReason::kTolFun || b.stopReason() == StopReason::kTolX ||
              b.stopReason() == StopReason::kNoEffectCoord || b.stopReason() == StopReason::kNoEffectAxis)
      << stopReasonName(b.stopReason());
  EXPECT_LT(b.state().generation, 100000);
  EXPECT_LT(b.state().best_f, 1e-12);

  // a flat function: TolFun
  Cmaes c(Eigen::VectorXd::Zero(8), 0.72, 20, 3, open);
  while (!c.stopped()) c.tell(std::vector<double>((c.ask(), 20), 1.0));
  EXPECT_EQ(c.stopReason(), StopReason::kTolFun);
}

TEST(Cmaes, RestoredStateContinuesIdentically) {
  Cmaes a(Eigen::VectorXd::Zero(8), 0.72, 20, 9);
  for (int g = 0; g < 10; ++g) {
    std::vector<double> v;
    for (const auto& x : a.ask()) v.push_back(rosenbrock(x));
    a.tell(v);
  }
  Cmaes b(a.state(), 20);
  for (int g = 0; g < 20; ++g) {
    const std::vector<Eigen::VectorXd> xa = a.ask(), xb = b.ask();
    std::vector<double> v;
    for (std::size_t k = 0; k < xa.size(); ++k) {
      ASSERT_TRUE((xa[k].array() == xb[k].array()).all());
      v.push_back(rosenbrock(xa[k]));
    }
    a.tell(v);
    b.tell(v);
  }
  EXPECT_TRUE((a.state().C.array() == b.state().C.array()).all());
  EXPECT_EQ(a.sigma(), b.sigma());
}

TEST(Cmaes, MisuseThrows) {
  Cmaes a(Eigen::VectorXd::Zero(3), 1.0, 6, 1);
  EXPECT_THROW(a.tell(std::vector<double>(6, 0.0)), std::logic_error);
  a.ask();
  EXPECT_THROW(a.tell(std::vector<double>(5, 0.0)), std::invalid_argument);
  EXPECT_THROW(Cmaes(Eigen::VectorXd::Zero(3), 0.0, 6, 1), std::invalid_argument);
}

}  // namespace
}  // namespace herdlab
