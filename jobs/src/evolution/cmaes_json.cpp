#include "herdlab/jobs/evolution/cmaes_json.h"

#include <cmath>
#include <limits>
#include <stdexcept>

namespace herdlab::jobs {
namespace {

using nlohmann::json;

// JSON has no infinity: best_f is infinite before the first generation
json number(double x) { return std::isfinite(x) ? json(x) : json(nullptr); }
double numberOr(const json& j, double fallback) { return j.is_null() ? fallback : j.get<double>(); }

json vec(const Eigen::VectorXd& v) { return std::vector<double>(v.data(), v.data() + v.size()); }
Eigen::VectorXd vecFrom(const json& j, long n) {
  const auto values = j.get<std::vector<double>>();
  if (static_cast<long>(values.size()) != n) throw std::invalid_argument("CMA-ES state: vector of the wrong size");
  return Eigen::Map<const Eigen::VectorXd>(values.data(), n);
}
// matrices row by row
json mat(const Eigen::MatrixXd& m) {
  json rows = json::array();
  for (int i = 0; i < m.rows(); ++i) rows.push_back(vec(m.row(i).transpose()));
  return rows;
}
Eigen::MatrixXd matFrom(const json& j, long n) {
  if (!j.is_array() || static_cast<long>(j.size()) != n) throw std::invalid_argument("CMA-ES state: matrix of the wrong size");
  Eigen::MatrixXd m(n, n);
  for (long i = 0; i < n; ++i) m.row(i) = vecFrom(j[i], n).transpose();
  return m;
}

}  // namespace

json cmaesStateToJson(const CmaesState& s) {
  return {
      {"mean", vec(s.mean)},
      {"sigma", s.sigma},
      {"sigma0", s.sigma0},
      {"C", mat(s.C)},
      {"B", mat(s.B)},
      {"D", vec(s.D)},
      {"p_sigma", vec(s.p_sigma)},
      {"p_c", vec(s.p_c)},
      {"generation", s.generation},
      {"evaluations", s.evaluations},
      {"rng", {{"s", {s.rng.s[0], s.rng.s[1], s.rng.s[2], s.rng.s[3]}},
               {"has_spare", s.rng.has_spare},
               {"spare", s.rng.spare}}},
      {"best_history", std::vector<double>(s.best_history.begin(), s.best_history.end())},
      {"last_f_min", number(s.last_f_min)},
      {"last_f_max", number(s.last_f_max)},
      {"best_f", number(s.best_f)},
      {"best_x", vec(s.best_x)},
  };
}

CmaesState cmaesStateFromJson(const json& j) {
  try {
    CmaesState s;
    const long n = static_cast<long>(j.at("mean").size());
    if (n < 1) throw std::invalid_argument("CMA-ES state: empty mean");
    s.mean = vecFrom(j.at("mean"), n);
    s.sigma = j.at("sigma").get<double>();
    s.sigma0 = j.at("sigma0").get<double>();
    s.C = matFrom(j.at("C"), n);
    s.B = matFrom(j.at("B"), n);
    s.D = vecFrom(j.at("D"), n);
    s.p_sigma = vecFrom(j.at("p_sigma"), n);
    s.p_c = vecFrom(j.at("p_c"), n);
    s.generation = j.at("generation").get<int>();
    s.evaluations = j.at("evaluations").get<long>();
    const json& rng = j.at("rng");
    for (int i = 0; i < 4; ++i) s.rng.s[i] = rng.at("s").at(i).get<std::uint64_t>();
    s.rng.has_spare = rng.at("has_spare").get<bool>();
    s.rng.spare = rng.at("spare").get<double>();
    for (double f : j.at("best_history").get<std::vector<double>>()) s.best_history.push_back(f);
    s.last_f_min = numberOr(j.at("last_f_min"), 0);
    s.last_f_max = numberOr(j.at("last_f_max"), 0);
    s.best_f = numberOr(j.at("best_f"), std::numeric_limits<double>::infinity());
    s.best_x = vecFrom(j.at("best_x"), n);
    return s;
  } catch (const json::exception& e) {
    throw std::invalid_argument(std::string("CMA-ES state: ") + e.what());
  }
}

}  // namespace herdlab::jobs
