// (mu/mu_w, lambda)-CMA-ES as in N. Hansen, "The CMA Evolution Strategy: A Tutorial"
// (arXiv:1604.00772, 2016 and later), with the current tutorial's negative recombination
// weights (active covariance update), cumulative step-size adaptation, rank-one and
// rank-mu updates and the h_sigma stall test. Ask/tell: no threads, no evaluation inside.
//
// CmaesParameters are computed once from (n, lambda); CmaesState is everything that
// changes. A state taken between generations and restored gives the same run, bit for bit.
#pragma once

#include <Eigen/Dense>
#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <vector>

#include "herdlab/simcore/rng.h"

namespace herdlab {

// The tutorial's default strategy parameters (its Table 1), for dimension n and lambda.
struct CmaesParameters {
  int n = 0;
  int lambda = 0;
  int mu = 0;
  Eigen::VectorXd weights;  // lambda weights: mu positive (sum 1), then negative
  double mu_eff = 0;
  double mu_eff_minus = 0;
  double c_sigma = 0, d_sigma = 0;  // step-size control
  double c_c = 0, c_1 = 0, c_mu = 0;  // covariance adaptation
  double c_m = 1.0;                 // learning rate of the mean
  double chi_n = 0;                 // E||N(0, I)||

  static CmaesParameters defaults(int n, int lambda);
  // lambda = 4 + floor(3 ln n)
  static int defaultLambda(int n);
};

struct CmaesOptions {
  int max_generations = 500;        // generation budget
  double tol_fun = 1e-12;           // TolFun: range of recent and current f below this
  double tol_x_factor = 1e-11;      // TolX: sigma * max(sqrt(diag C), |p_c|) < factor * sigma0
  double max_condition = 1e14;      // ConditionCov: cond(C) above this
  std::optional<double> f_target;   // stop once a value <= f_target was evaluated
};

enum class StopReason {
  kNone = 0,
  kMaxGenerations,  // the generation budget is spent
  kTargetReached,   // f <= f_target
  kTolFun,          // f values flat
  kTolX,            // the search distribution has collapsed
  kConditionCov,    // C is too ill-conditioned
  kNoEffectAxis,    // adding 0.1 sigma along a principal axis no longer changes the mean
  kNoEffectCoord,   // adding 0.2 sigma sqrt(C_ii) to a coordinate no longer changes it
};
const char* stopReasonName(StopReason r);

// Everything that changes from generation to generation.
struct CmaesState {
  Eigen::VectorXd mean;
  double sigma = 0;
  double sigma0 = 0;
  Eigen::MatrixXd C;       // covariance
  Eigen::MatrixXd B;       // eigenvectors of C (columns)
  Eigen::VectorXd D;       // square roots of the eigenvalues of C
  Eigen::VectorXd p_sigma;  // evolution path for sigma
  Eigen::VectorXd p_c;      // evolution path for C
  int generation = 0;       // completed generations
  long evaluations = 0;
  Rng::State rng{};
  std::deque<double> best_history;  // best f of recent generations (TolFun)
  double last_f_min = 0, last_f_max = 0;  // range of the last generation's values (TolFun)
  double best_f = 0;                // best f ever told (infinity before the first tell)
  Eigen::VectorXd best_x;           // where it was
};

class Cmaes {
 public:
  Cmaes(const Eigen::VectorXd& mean0, double sigma0, int lambda, std::uint64_t seed, CmaesOptions options = {});
  // Continue from a state taken with state() (parameters follow from its dimension).
  Cmaes(const CmaesState& state, int lambda, CmaesOptions options = {});

  // lambda candidates x_k = m + sigma * B D z_k, z_k ~ N(0, I). Call tell() next.
  const std::vector<Eigen::VectorXd>& ask();
  // f[k] is the value of candidate k of the last ask(); lower is better.
  void tell(const std::vector<double>& f);

  StopReason stopReason() const;
  bool stopped() const { return stopReason() != StopReason::kNone; }

  const CmaesParameters& parameters() const { return params_; }
  const CmaesState& state() const { return s_; }
  const CmaesOptions& options() const { return options_; }
  double sigma() const { return s_.sigma; }
  const Eigen::VectorXd& mean() const { return s_.mean; }

 private:
  void updateEigen();
  CmaesParameters params_;
  CmaesOptions options_;
  CmaesState s_;
  Rng rng_;
  std::vector<Eigen::VectorXd> z_, x_;  // the last ask()'s N(0, I) samples and candidates
  bool asked_ = false;
};

}  // namespace herdlab
