#include "herdlab/jobs/estimate/reference.h"

#include "axis.h"

#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <iterator>
#include <mutex>
#include <stdexcept>
#include <thread>

#include "herdlab/jobs/spec/evolution_params.h"
#include "herdlab/jobs/stats/stats.h"
#include "herdlab/jobs/spec/spec.h"
#include "herdlab/simcore/controller.h"
#include "herdlab/simcore/rng.h"

namespace herdlab::jobs {
namespace {

using estimate_detail::segment;

using nlohmann::json;

// kReference[profile][m][n][share][checkpoint]: reference CPU seconds of one trial after
// that many simulated seconds, the mean of ReferenceAxes::trialsPerPoint(m, n) trials;
// kNoiseReference[controller][share][0: no noise, 1 + condition x levels + level - 1]
// [checkpoint] and kSpeedReference[controller][speed share][speed][checkpoint] at
// m = 3, n = 10 (ReferenceAxes::kWorldTrialsPerPoint trials each)
#include "cost_reference.inc"

constexpr std::uint64_t kReferenceSeed = 20261216;

double atDuration(const double (&profile)[kCheckpoints], double duration) {
  const std::vector<int>& cps = ReferenceAxes::checkpoints();
  if (duration <= cps.front()) return profile[0] * duration / cps.front();
  const auto [i, w] = segment(cps, duration);
  return profile[i] + w * (profile[i + 1] - profile[i]);
}

}  // namespace

double threadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

const std::vector<int>& ReferenceAxes::shepherds() {
  static const std::vector<int> v{3, 5, 10, 15, 25};
  return v;
}
const std::vector<int>& ReferenceAxes::elements() {
  static const std::vector<int> v{10, 20, 50, 100};
  return v;
}
const std::vector<double>& ReferenceAxes::activeShares() {
  static const std::vector<double> v{0.0, 0.5, 1.0};
  return v;
}
const std::vector<int>& ReferenceAxes::checkpoints() {
  static const std::vector<int> v{25, 50, 100, 200, 300, 450, 600, 900, 1200, 1500};
  return v;
}
int ReferenceAxes::trialsPerPoint(int shepherds, int elements) { return std::clamp(320 / (shepherds + elements), 2, 24); }

const std::vector<CostProfile>& ReferenceAxes::worldControllers() {
  static const std::vector<CostProfile> v{CostProfile::kAP, CostProfile::kA, CostProfile::kP};
  return v;
}
const std::vector<double>& ReferenceAxes::noiseLevels() {
  static const std::vector<double> v{0.0, 0.1, 0.2, 0.4, 0.6, 0.8, 1.0};
  return v;
}
const std::vector<double>& ReferenceAxes::speeds() {
  static const std::vector<double> v{0.0, 0.125, 0.25, 0.5, 1.0, 2.0};
  return v;
}
const std::vector<double>& ReferenceAxes::speedShares() {
  static const std::vector<double> v{0.5, 1.0};
  return v;
}

namespace {
// noise condition c: (goal mode, element mode), each 0 none, 1 false positives, 2 false
// negatives; c = 3 * goal + element - 1 (none/none is not a condition)
int noiseConditionOf(int goal, int element) { return 3 * goal + element - 1; }
}  // namespace

SensorNoiseConfig ReferenceAxes::noiseCondition(int c, double p) {
  SensorNoiseConfig sn;
  const int goal = (c + 1) / 3, element = (c + 1) % 3;
  (goal == 1 ? sn.goal_fp : sn.goal_fn) = goal ? p : 0.0;
  (element == 1 ? sn.element_fp : sn.element_fn) = element ? p : 0.0;
  return sn;
}

CostProfile costProfileOf(const Controller& c) {
  if (c == *findPreset("A")) return CostProfile::kA;
  if (c == *findPreset("P")) return CostProfile::kP;
  return CostProfile::kAP;
}

TrialSetup referenceSetup(int shepherds, int elements, double active_share, CostProfile profile, int trial) {
  TrialSetup s;
  s.shepherds = shepherds;
  s.active = static_cast<int>(std::lround(active_share * elements));
  s.passive = elements - s.active;
  s.seed = trialSeed(kReferenceSeed, 0, static_cast<std::uint64_t>(trial));
  switch (profile) {
    case CostProfile::kAP: s.controller = *findPreset("A+P"); break;
    case CostProfile::kA: s.controller = *findPreset("A"); break;
    case CostProfile::kP: s.controller = *findPreset("P"); break;
    case CostProfile::kCandidates: {
      // a candidate of a first generation: z ~ N(0, sigma0^2) (EvolutionConfig's defaults)
      Rng rng(trialSeed(kReferenceSeed, 1, static_cast<std::uint64_t>(trial)));
      std::array<double, 8> z{};
      for (double& v : z) v = EvolutionConfig{}.sigma0 * rng.normal();
      s.controller = controllerFromGenotype(z);
      break;
    }
  }
  return s;
}

std::vector<double> trialCostProfile(const WorldConfig& world, TrialSetup setup, const std::vector<int>& checkpoints_s) {
  std::vector<double> out;
  if (checkpoints_s.empty()) return out;
  setup.duration_s = checkpoints_s.back();
  const double t0 = threadCpuSeconds();
  int second = 0;
  std::size_t next = 0;
  // the stop predicate is asked once per simulated second
  runTrial(world, setup, [&] {
    ++second;
    while (next < checkpoints_s.size() && second >= checkpoints_s[next]) {
      out.push_back(threadCpuSeconds() - t0);
      ++next;
    }
    return false;
  });
  while (out.size() < checkpoints_s.size()) out.push_back(threadCpuSeconds() - t0);
  return out;
}

namespace {
// Which row of the world tables a shape's controller reads (candidates: A+P's).
std::size_t worldControllerRow(const TrialShape& shape) {
  const CostProfile p = shape.evolving ? CostProfile::kAP : shape.controller;
  const auto& rows = ReferenceAxes::worldControllers();
  const auto it = std::find(rows.begin(), rows.end(), p);
  return it == rows.end() ? 0 : static_cast<std::size_t>(it - rows.begin());
}

// A factor measured at a few active shares, linear between them and flat beyond.
template <typename At>
double acrossShares(const std::vector<double>& shares, double share, At at) {
  if (share <= shares.front()) return at(0);
  if (share >= shares.back()) return at(shares.size() - 1);
  const auto [i, w] = segment(shares, share);
  return (1 - w) * at(i) + w * at(i + 1);
}

// How much sensor noise at (goal mode, element mode, level p) changes the cost of
// controller row c at active share `share` after `duration` simulated seconds.
double noiseFactor(std::size_t c, double share, int goal, int element, double p, double duration) {
  if (p <= 0 || (goal == 0 && element == 0)) return 1.0;
  const std::vector<double>& levels = ReferenceAxes::noiseLevels();
  const int cond = noiseConditionOf(goal, element);
  const std::size_t per = levels.size() - 1;
  return acrossShares(ReferenceAxes::activeShares(), share, [&](std::size_t s) {
    const auto& rows = kNoiseReference[c][s];
    const double none = atDuration(rows[0], duration);
    auto level = [&](std::size_t l) { return l == 0 ? none : atDuration(rows[1 + static_cast<std::size_t>(cond) * per + l - 1], duration); };
    const auto [l, w] = segment(levels, std::min(p, levels.back()));
    const double cost = (1 - w) * level(l) + w * level(l + 1);
    return none > 0 ? std::max(0.05, cost / none) : 1.0;
  });
}

// Each sensor's noise as (mode, level): the larger of its false-positive and
// false-negative rates (the tables hold one of them per sensor).
std::pair<int, double> sensorNoise(double fp, double fn) {
  if (fp <= 0 && fn <= 0) return {0, 0.0};
  return fp >= fn ? std::pair<int, double>{1, fp} : std::pair<int, double>{2, fn};
}

double speedFactor(std::size_t c, double share, double speed, double duration) {
  const std::vector<double>& speeds = ReferenceAxes::speeds();
  const double standard = WorldConfig{}.active.speed;
  if (share <= 0 || speed == standard) return 1.0;
  auto at = [&](std::size_t s) {
    const auto& rows = kSpeedReference[c][s];
    auto cost = [&](double v) {
      const auto [i, w] = segment(speeds, std::clamp(v, speeds.front(), speeds.back()));
      return (1 - w) * atDuration(rows[i], duration) + w * atDuration(rows[i + 1], duration);
    };
    const double none = cost(standard);
    return none > 0 ? std::max(0.05, cost(speed) / none) : 1.0;
  };
  const std::vector<double>& shares = ReferenceAxes::speedShares();
  // below the first share, towards 1 at share 0 (no active element, no speed)
  if (share < shares.front()) return 1 + (at(0) - 1) * share / shares.front();
  return acrossShares(shares, share, at);
}
}  // namespace

double CostModel::worldFactor(const TrialShape& shape) {
  const int n = std::max(1, shape.active + shape.passive);
  const double share = static_cast<double>(shape.active) / n;
  const std::size_t c = worldControllerRow(shape);
  const SensorNoiseConfig& sn = shape.world.sensor_noise;
  const auto [goal, pg] = sensorNoise(sn.goal_fp, sn.goal_fn);
  const auto [element, pe] = sensorNoise(sn.element_fp, sn.element_fn);
  double f = 1.0;
  if (goal == 0 || element == 0 || pg == pe)
    f = noiseFactor(c, share, goal, element, std::max(pg, pe), shape.duration_s);
  else  // different levels per sensor (not a noise analysis's condition): one at a time
    f = noiseFactor(c, share, goal, 0, pg, shape.duration_s) * noiseFactor(c, share, 0, element, pe, shape.duration_s);
  return f * speedFactor(c, share, shape.world.active.speed, shape.duration_s);
}

namespace {
// one of the table's profiles, in the default world
double profileSeconds(const TrialShape& shape, CostProfile profile) {
  const auto e = static_cast<std::size_t>(profile);
  const int n = std::max(1, shape.active + shape.passive);
  const double share = static_cast<double>(shape.active) / n;
  const auto [mi, mw] = segment(ReferenceAxes::shepherds(), shape.shepherds);
  const auto [ni, nw] = segment(ReferenceAxes::elements(), n);
  const auto [si, sw] = segment(ReferenceAxes::activeShares(), share);
  double c = 0;
  for (std::size_t dm = 0; dm < 2; ++dm)
    for (std::size_t dn = 0; dn < 2; ++dn)
      for (std::size_t ds = 0; ds < 2; ++ds) {
        const double w = (dm ? mw : 1 - mw) * (dn ? nw : 1 - nw) * (ds ? sw : 1 - sw);
        if (w == 0) continue;
        c += w * atDuration(kReference[e][mi + dm][ni + dn][si + ds], shape.duration_s);
      }
  // extrapolation past the table may undershoot: never below a tenth of the nearest corner
  const double floor = 0.1 * atDuration(kReference[e][mi][ni][si], shape.duration_s);
  return std::max(c, floor);
}
}  // namespace

double CostModel::referenceSeconds(const TrialShape& shape) {
  return profileSeconds(shape, shape.evolving ? CostProfile::kCandidates : shape.controller) * worldFactor(shape);
}

const std::vector<double>& calibrationReferenceSeconds() {
  static const std::vector<double> v(std::begin(kCalibrationReference), std::end(kCalibrationReference));
  return v;
}

}  // namespace herdlab::jobs
