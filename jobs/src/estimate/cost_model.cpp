#include "herdlab/jobs/estimate/cost_model.h"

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
#include "herdlab/jobs/storage/storage.h"
#include "herdlab/simcore/controller.h"
#include "herdlab/simcore/rng.h"

namespace herdlab::jobs {
namespace {

using nlohmann::json;

// kReference[profile][m][n][share][checkpoint]: reference CPU seconds of one trial after
// that many simulated seconds, the mean of ReferenceAxes::trialsPerPoint(m, n) trials;
// kNoiseReference[controller][share][0: no noise, 1 + condition x levels + level - 1]
// [checkpoint] and kSpeedReference[controller][speed share][speed][checkpoint] at
// m = 3, n = 10 (ReferenceAxes::kWorldTrialsPerPoint trials each)
#include "cost_reference.inc"

constexpr std::uint64_t kReferenceSeed = 20261216;

// Where x falls on an ascending axis (of ints or doubles): the segment [i, i + 1] and the
// weight of i + 1, extrapolating linearly past either end.
template <typename T>
std::pair<std::size_t, double> segment(const std::vector<T>& axis, double x) {
  if (axis.size() < 2) return {0, 0.0};
  const auto at = [&](std::size_t k) { return static_cast<double>(axis[k]); };
  std::size_t i = 0;
  while (i + 2 < axis.size() && x > at(i + 1)) ++i;
  return {i, (x - at(i)) / (at(i + 1) - at(i))};
}

// The reference cost of one table point after `duration` simulated seconds: linear
// between checkpoints, proportional below the first, at the last segment's rate beyond.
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

double CostModel::referenceSeconds(const TrialShape& shape) {
  return profileSeconds(shape, shape.evolving ? CostProfile::kCandidates : shape.controller) * worldFactor(shape);
}

double CostModel::profileSeconds(const TrialShape& shape, CostProfile profile) {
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

double CostModel::factor(int bodies) const {
  const Calibration& c = calibration_;
  if (c.factors.empty()) return 1.0;
  if (bodies <= c.bodies.front()) return c.factors.front();
  if (bodies >= c.bodies.back()) return c.factors.back();
  const auto [i, w] = segment(c.bodies, bodies);
  return c.factors[i] + w * (c.factors[i + 1] - c.factors[i]);
}

double CostModel::trialSeconds(const TrialShape& shape) const {
  return referenceSeconds(shape) * factor(shape.shepherds + shape.active + shape.passive) * correction_.factor;
}

CostCorrection correctionFrom(const std::vector<double>& ratios) {
  std::vector<double> r;
  for (double x : ratios) {
    if (static_cast<int>(r.size()) == kCorrectionExperiments) break;
    if (x > 0 && std::isfinite(x)) r.push_back(x);
  }
  CostCorrection k;
  if (r.empty()) return k;
  k.factor = std::clamp(median(r), kCorrectionMin, kCorrectionMax);
  k.experiments = static_cast<int>(r.size());
  return k;
}


std::string machineId() {
  static const std::string id = [] {
    char host[256] = {};
    gethostname(host, sizeof host - 1);
    std::string cpu = "unknown CPU";
    std::ifstream info("/proc/cpuinfo");
    for (std::string line; std::getline(info, line);)
      if (line.rfind("model name", 0) == 0) {
        cpu = line.substr(line.find(':') + 2);
        break;
      }
    return std::string(host) + ", " + cpu + ", " + std::to_string(std::thread::hardware_concurrency()) + " cores" +
           (calibrationMode() == CalibrationMode::kReference ? " (reference)" : "");
  }();
  return id;
}

std::string binaryId() {
  static const std::string id = [] {
    std::ifstream exe("/proc/self/exe", std::ios::binary);
    std::uint64_t h = 0xcbf29ce484222325ULL;  // FNV-1a 64
    char buf[1 << 16];
    while (exe.read(buf, sizeof buf) || exe.gcount() > 0) {
      for (std::streamsize i = 0; i < exe.gcount(); ++i) {
        h ^= static_cast<unsigned char>(buf[i]);
        h *= 0x100000001b3ULL;
      }
      if (!exe) break;
    }
    char out[17];
    std::snprintf(out, sizeof out, "%016llx", static_cast<unsigned long long>(h));
    return std::string(out);
  }();
  return id;
}

const std::vector<CalibrationPoint>& calibrationPoints() {
  // a small world to the end of a long trial (0.4 s of CPU), a middling and a crowded one
  // well into theirs (0.3 and 0.2 s): long enough that their elements are gathered and
  // touch, as in the trials they stand for (short ones, with the elements still spread,
  // had followed the machine's speed differently from the runs they were to predict)
  static const std::vector<CalibrationPoint> v{{3, 10, 1500}, {10, 50, 300}, {25, 100, 100}};
  return v;
}

std::vector<double> calibrationSeconds() {
  const std::vector<CalibrationPoint>& points = calibrationPoints();
  // The same trials as the reference's, so the same work: only the machine differs. Each
  // runs on both threads at once, as a run's trials do, and counts as the mean of the two:
  // the two cores of a virtual machine need not be equally fast (on the development
  // machine, with both busy, the same trial takes 0.37 s on one and 0.44 s on the other,
  // whichever thread lands where), so one trial on one thread measured one core of the two.
  // Round after round, the median of the rounds is kept (with two, their mean).
  std::vector<double> seconds;
  const int shortening = calibrationShortening();
  for (const CalibrationPoint& p : points) {
    const TrialSetup setup = referenceSetup(p.shepherds, p.elements, 0.5, CostProfile::kAP, 0);
    const int to = std::max(1, p.checkpoint / shortening);
    std::vector<double> rounds;
    for (int r = 0; r < calibrationRounds(); ++r) {
      // one copy per thread, whenever each thread starts
      double both[2] = {0, 0};
      std::thread other([&] { both[1] = trialCostProfile(WorldConfig{}, setup, {to}).back(); });
      both[0] = trialCostProfile(WorldConfig{}, setup, {to}).back();
      other.join();
      rounds.push_back((both[0] + both[1]) / 2 * shortening);
    }
    seconds.push_back(median(rounds));
  }
  return seconds;
}

CalibrationMode calibrationMode() {
  const char* v = std::getenv("HERDLAB_CALIBRATION");
  const std::string mode = v ? v : "";
  if (mode.empty() || mode == "full") return CalibrationMode::kFull;
  if (mode == "quick") return CalibrationMode::kQuick;
  if (mode == "reference") return CalibrationMode::kReference;
  throw std::runtime_error("HERDLAB_CALIBRATION must be full, quick or reference, not '" + mode + "'");
}

int calibrationRounds() { return calibrationMode() == CalibrationMode::kQuick ? 1 : 2; }
int calibrationShortening() { return calibrationMode() == CalibrationMode::kQuick ? 5 : 1; }

Calibration calibrate() {
  Calibration c;
  const bool reference = calibrationMode() == CalibrationMode::kReference;
  c.machine = machineId();
  c.binary = binaryId();
  c.measured_at = Storage::now();
  const std::vector<CalibrationPoint>& points = calibrationPoints();
  if (points.size() != std::size(kCalibrationReference))
    throw std::logic_error("the calibration's reference is for other points: run build/bench/cost_table --calibration-only");
  const std::vector<double> seconds =
      reference ? std::vector<double>(std::begin(kCalibrationReference), std::end(kCalibrationReference)) : calibrationSeconds();
  for (std::size_t i = 0; i < points.size(); ++i) {
    c.bodies.push_back(points[i].shepherds + points[i].elements);
    c.factors.push_back(seconds[i] > 0 ? seconds[i] / kCalibrationReference[i] : 1.0);
  }
  return c;
}

CostModel costModelHere() {
  static std::once_flag once;
  static std::optional<Calibration> here;
  std::call_once(once, [] { here = calibrate(); });
  return CostModel(*here);
}

CostModel costModelFor(Storage& storage, bool recalibrate) {
  // one calibration per process and database path at a time
  static std::mutex mutex;
  std::lock_guard<std::mutex> lock(mutex);
  const std::string machine = machineId(), binary = binaryId();
  if (!recalibrate)
    if (std::optional<Calibration> stored = storage.calibration(machine, binary)) return CostModel(*stored);
  Calibration c = recalibrate ? calibrate() : costModelHere().calibration();
  storage.saveCalibration(c);
  return CostModel(std::move(c));
}

CostCorrection correctionFor(Storage& storage, const Calibration& c, int workers) {
  try {
    return correctionFrom(storage.costRatios(c.machine, c.binary, c.measured_at, workers, kCorrectionExperiments));
  } catch (const std::exception& e) {
    // the database cannot be read now: the calibration alone (said once per process)
    static std::once_flag said;
    std::call_once(said, [&] { std::cerr << "herdlab: estimates go without the correction from finished runs: " << e.what() << "\n"; });
    return {};
  }
}

CostModel correctedModelFor(Storage& storage, int workers) {
  const Calibration c = costModelFor(storage).calibration();
  return CostModel(c, correctionFor(storage, c, workers));
}

TrialShape sweepTrialShape(int shepherds, int active, int passive, double duration_s, const Controller& controller,
                           const WorldConfig& world) {
  return {shepherds, active, passive, duration_s, false, costProfileOf(controller), world};
}

double herdingGenerations(int trials_per_rating, double active_share) {
  const double k = std::max(1, trials_per_rating);
  const double scenario = 1 + 2 * std::max(0.0, active_share - 0.5) + 0.8 * std::max(0.0, 0.5 - active_share);
  return 17 * std::pow(20 / k, 0.4) * scenario;
}

Estimate estimate(const ExperimentSpec& spec, int workers, const CostModel& model) {
  Estimate e;
  e.workers = std::max(1, workers);
  e.trials = spec.totalTrials();
  e.simulated_s = spec.simulatedSeconds();
  e.correction = model.correction().factor;
  e.correction_from = model.correction().experiments;
  const double speed = e.workers == 1 ? 1.0 : model.calibration().two_worker_efficiency * e.workers;
  double wall = 0;
  if (spec.evolution) {
    const EvolutionConfig& c = spec.evolution->config;
    const TrialShape candidate{c.shepherds, c.active, c.passive, c.duration_s, true, CostProfile::kAP, c.world};
    const TrialShape herding{c.shepherds, c.active, c.passive, c.duration_s, false, CostProfile::kAP, c.world};
    const double first = model.trialSeconds(candidate), herds = model.trialSeconds(herding);
    // a batch of trials ends when its last trial does: never sooner than one trial
    auto batch = [&](long trials, double trial) { return std::max(trial, static_cast<double>(trials) * trial / speed); };
    const double learnt = herdingGenerations(c.trials, static_cast<double>(c.active) / std::max(1, c.active + c.passive));
    const long per_generation = static_cast<long>(c.population) * c.trials;
    // a trial's cost after `generations` generations: a share of them herds
    auto trialAfter = [&](double generations) {
      const double h = std::min(1.0, generations / learnt);
      return h * herds + (1 - h) * first;
    };
    double run = 0;
    for (int g = 1; g <= c.generations; ++g) {
      // generation g is costed at its middle
      const double trial = trialAfter(g - 0.5);
      run += batch(per_generation, trial);
      if (c.evaluatesMeanAfter(g)) run += batch(c.evaluate_trials, trial);
    }
    // the chosen candidates herd as much as the run had learnt to by its end
    const double chosen = trialAfter(c.generations);
    if (c.reevaluationTrials() > 0) run += batch(c.reevaluationTrials(), chosen);
    if (c.post_evaluations > 0) run += batch(c.post_evaluations, chosen);
    wall = c.runs * run;
  } else {
    for (const Cell& cell : spec.cells)
      wall += spec.trials * model.trialSeconds(
                                sweepTrialShape(cell.shepherds, cell.active, cell.passive, spec.duration_s, cell.controller.values, cell.world));
    wall /= speed;
  }
  e.wall_s = wall;
  return e;
}

}  // namespace herdlab::jobs
