#include "herdlab/simcore/cmaes.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>

namespace herdlab {

const char* stopReasonName(StopReason r) {
  switch (r) {
    case StopReason::kNone: return "none";
    case StopReason::kMaxGenerations: return "max_generations";
    case StopReason::kTargetReached: return "target_reached";
    case StopReason::kTolFun: return "tol_fun";
    case StopReason::kTolX: return "tol_x";
    case StopReason::kConditionCov: return "condition_cov";
    case StopReason::kNoEffectAxis: return "no_effect_axis";
    case StopReason::kNoEffectCoord: return "no_effect_coord";
  }
  return "?";
}

int CmaesParameters::defaultLambda(int n) {
  return 4 + static_cast<int>(std::floor(3.0 * std::log(static_cast<double>(n))));
}

CmaesParameters CmaesParameters::defaults(int n, int lambda) {
  if (n < 1) throw std::invalid_argument("CMA-ES: dimension must be >= 1");
  if (lambda < 2) throw std::invalid_argument("CMA-ES: lambda must be >= 2");
  CmaesParameters p;
  p.n = n;
  p.lambda = lambda;
  p.mu = lambda / 2;
  const double N = n;

  // preliminary weights w'_i = ln((lambda + 1) / 2) - ln i, i = 1 .. lambda
  Eigen::VectorXd wp(lambda);
  for (int i = 0; i < lambda; ++i) wp[i] = std::log((lambda + 1) / 2.0) - std::log(i + 1.0);
  const double sum_pos = wp.head(p.mu).sum();
  const double sum_neg = -wp.tail(lambda - p.mu).sum();  // sum of |w'_i| over the negative ones
  p.mu_eff = sum_pos * sum_pos / wp.head(p.mu).squaredNorm();
  const double neg_sq = wp.tail(lambda - p.mu).squaredNorm();
  p.mu_eff_minus = neg_sq > 0 ? sum_neg * sum_neg / neg_sq : 0;

  // step-size control
  p.c_sigma = (p.mu_eff + 2) / (N + p.mu_eff + 5);
  p.d_sigma = 1 + 2 * std::max(0.0, std::sqrt((p.mu_eff - 1) / (N + 1)) - 1) + p.c_sigma;
  // covariance matrix adaptation
  const double alpha_cov = 2;
  p.c_c = (4 + p.mu_eff / N) / (N + 4 + 2 * p.mu_eff / N);
  p.c_1 = alpha_cov / ((N + 1.3) * (N + 1.3) + p.mu_eff);
  p.c_mu = std::min(1 - p.c_1, alpha_cov * (p.mu_eff - 2 + 1 / p.mu_eff) /
                                   ((N + 2) * (N + 2) + alpha_cov * p.mu_eff / 2));

  // final weights: positive ones sum to 1; negative ones scaled by the smallest of
  // alpha_mu^-, alpha_mu_eff^- and alpha_posdef^- (tutorial eq. 50-53)
  const double alpha_mu_minus = 1 + p.c_1 / p.c_mu;
  const double alpha_mueff_minus = 1 + 2 * p.mu_eff_minus / (p.mu_eff + 2);
  const double alpha_posdef_minus = (1 - p.c_1 - p.c_mu) / (N * p.c_mu);
  const double neg_scale = std::min({alpha_mu_minus, alpha_mueff_minus, alpha_posdef_minus});
  p.weights.resize(lambda);
  for (int i = 0; i < lambda; ++i)
    p.weights[i] = wp[i] >= 0 ? wp[i] / sum_pos : neg_scale * wp[i] / sum_neg;

  p.chi_n = std::sqrt(N) * (1 - 1 / (4 * N) + 1 / (21 * N * N));
  return p;
}

Cmaes::Cmaes(const Eigen::VectorXd& mean0, double sigma0, int lambda, std::uint64_t seed, CmaesOptions options)
    : params_(CmaesParameters::defaults(static_cast<int>(mean0.size()), lambda)),
      options_(options),
      rng_(seed) {
  if (!(sigma0 > 0)) throw std::invalid_argument("CMA-ES: sigma0 must be > 0");
  const int n = params_.n;
  s_.mean = mean0;
  s_.sigma = sigma0;
  s_.sigma0 = sigma0;
  s_.C = Eigen::MatrixXd::Identity(n, n);
  s_.B = Eigen::MatrixXd::Identity(n, n);
  s_.D = Eigen::VectorXd::Ones(n);
  s_.p_sigma = Eigen::VectorXd::Zero(n);
  s_.p_c = Eigen::VectorXd::Zero(n);
  s_.best_f = std::numeric_limits<double>::infinity();
  s_.best_x = mean0;
  s_.rng = rng_.state();
}

Cmaes::Cmaes(const CmaesState& state, int lambda, CmaesOptions options)
    : params_(CmaesParameters::defaults(static_cast<int>(state.mean.size()), lambda)),
      options_(options),
      s_(state) {
  rng_.setState(state.rng);
}

const std::vector<Eigen::VectorXd>& Cmaes::ask() {
  const int n = params_.n;
  z_.assign(params_.lambda, Eigen::VectorXd(n));
  x_.assign(params_.lambda, Eigen::VectorXd(n));
  for (int k = 0; k < params_.lambda; ++k) {
    for (int i = 0; i < n; ++i) z_[k][i] = rng_.normal();
    // y_k = B D z_k ~ N(0, C); x_k = m + sigma y_k
    x_[k] = s_.mean + s_.sigma * (s_.B * s_.D.cwiseProduct(z_[k]));
  }
  asked_ = true;
  return x_;
}

void Cmaes::tell(const std::vector<double>& f) {
  if (!asked_) throw std::logic_error("CMA-ES: tell() without ask()");
  if (static_cast<int>(f.size()) != params_.lambda) throw std::invalid_argument("CMA-ES: tell() needs lambda values");
  const CmaesParameters& p = params_;
  const int n = p.n;
  const double N = n;

  // sort by fitness (stable: ties keep the order in which they were asked)
  std::vector<int> order(p.lambda);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return f[a] < f[b]; });
  s_.evaluations += p.lambda;
  if (f[order[0]] < s_.best_f) {
    s_.best_f = f[order[0]];
    s_.best_x = x_[order[0]];
  }

  // selection and recombination: <y>_w = sum_{i <= mu} w_i y_{i:lambda}
  std::vector<Eigen::VectorXd> y(p.lambda);
  for (int i = 0; i < p.lambda; ++i) y[i] = (x_[order[i]] - s_.mean) / s_.sigma;
  Eigen::VectorXd y_w = Eigen::VectorXd::Zero(n);
  for (int i = 0; i < p.mu; ++i) y_w += p.weights[i] * y[i];
  s_.mean += p.c_m * s_.sigma * y_w;

  // C^{-1/2} = B D^{-1} B^T
  const Eigen::MatrixXd inv_sqrt_C = s_.B * s_.D.cwiseInverse().asDiagonal() * s_.B.transpose();

  // step-size control: cumulation for sigma
  s_.p_sigma = (1 - p.c_sigma) * s_.p_sigma + std::sqrt(p.c_sigma * (2 - p.c_sigma) * p.mu_eff) * (inv_sqrt_C * y_w);

  // h_sigma: stall the update of p_c when ||p_sigma|| is large
  const double ps_norm = s_.p_sigma.norm();
  const double gen = s_.generation + 1;
  const bool h_sigma =
      ps_norm / std::sqrt(1 - std::pow(1 - p.c_sigma, 2 * gen)) < (1.4 + 2 / (N + 1)) * p.chi_n;

  // covariance matrix adaptation: cumulation for the rank-one update
  s_.p_c = (1 - p.c_c) * s_.p_c + (h_sigma ? std::sqrt(p.c_c * (2 - p.c_c) * p.mu_eff) : 0.0) * y_w;

  // rank-mu update with negative weights rescaled by n / ||C^{-1/2} y||^2 (w deg)
  Eigen::MatrixXd rank_mu = Eigen::MatrixXd::Zero(n, n);
  for (int i = 0; i < p.lambda; ++i) {
    double w = p.weights[i];
    if (w < 0) w *= N / (inv_sqrt_C * y[i]).squaredNorm();
    rank_mu.noalias() += w * y[i] * y[i].transpose();
  }
  const double delta_h = h_sigma ? 0.0 : p.c_c * (2 - p.c_c);
  const double sum_w = p.weights.sum();
  s_.C = (1 + p.c_1 * delta_h - p.c_1 - p.c_mu * sum_w) * s_.C + p.c_1 * s_.p_c * s_.p_c.transpose() +
         p.c_mu * rank_mu;
  // keep C exactly symmetric
  s_.C = 0.5 * (s_.C + s_.C.transpose()).eval();

  // step-size update (the exponent capped at 1 as in pycma, against a blow-up of sigma)
  s_.sigma *= std::exp(std::min(1.0, (p.c_sigma / p.d_sigma) * (ps_norm / p.chi_n - 1)));

  updateEigen();
  ++s_.generation;

  // book-keeping for TolFun
  s_.last_f_min = f[order.front()];
  s_.last_f_max = f[order.back()];
  s_.best_history.push_back(s_.last_f_min);
  const std::size_t keep = 10 + static_cast<std::size_t>(std::ceil(30.0 * N / p.lambda));
  while (s_.best_history.size() > keep) s_.best_history.pop_front();
  s_.rng = rng_.state();
  asked_ = false;
}

void Cmaes::updateEigen() {
  // n is small (8 for controllers): decompose every generation
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(s_.C);
  Eigen::VectorXd ev = es.eigenvalues();
  for (int i = 0; i < ev.size(); ++i) ev[i] = std::max(ev[i], 1e-300);
  s_.B = es.eigenvectors();
  s_.D = ev.cwiseSqrt();
}

StopReason Cmaes::stopReason() const {
  const CmaesParameters& p = params_;
  if (options_.f_target && s_.best_f <= *options_.f_target) return StopReason::kTargetReached;
  if (s_.generation >= options_.max_generations) return StopReason::kMaxGenerations;
  if (s_.generation == 0) return StopReason::kNone;
  // TolFun: the range of recent best values and of the last generation's values
  const std::size_t keep = 10 + static_cast<std::size_t>(std::ceil(30.0 * p.n / p.lambda));
  if (s_.best_history.size() >= keep) {
    const auto [lo, hi] = std::minmax_element(s_.best_history.begin(), s_.best_history.end());
    const double range = std::max(*hi, s_.last_f_max) - std::min(*lo, s_.last_f_min);
    if (range < options_.tol_fun) return StopReason::kTolFun;
  }
  // TolX: every standard deviation and the path are tiny
  const double tol_x = options_.tol_x_factor * s_.sigma0;
  if (s_.sigma * s_.C.diagonal().cwiseSqrt().maxCoeff() < tol_x && s_.sigma * s_.p_c.cwiseAbs().maxCoeff() < tol_x)
    return StopReason::kTolX;
  // ConditionCov
  const double dmax = s_.D.maxCoeff(), dmin = s_.D.minCoeff();
  if (dmin <= 0 || (dmax / dmin) * (dmax / dmin) > options_.max_condition) return StopReason::kConditionCov;
  // NoEffectAxis: the axis of this generation (cycled)
  const int axis = s_.generation % p.n;
  const Eigen::VectorXd shifted = s_.mean + 0.1 * s_.sigma * s_.D[axis] * s_.B.col(axis);
  if ((shifted.array() == s_.mean.array()).all()) return StopReason::kNoEffectAxis;
  // NoEffectCoord
  for (int i = 0; i < p.n; ++i)
    if (s_.mean[i] == s_.mean[i] + 0.2 * s_.sigma * std::sqrt(s_.C(i, i))) return StopReason::kNoEffectCoord;
  return StopReason::kNone;
}

}  // namespace herdlab
