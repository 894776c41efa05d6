#include "herdlab/jobs/running/cost_model.h"

#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <fstream>
#include <iterator>
#include <mutex>
#include <stdexcept>
#include <thread>

#include "herdlab/jobs/evolution/evolution.h"
#include "herdlab/jobs/spec/spec.h"
#include "herdlab/jobs/storage/storage.h"
#include "herdlab/simcore/controller.h"
#include "herdlab/simcore/rng.h"

namespace herdlab::jobs {
namespace {

using nlohmann::json;

// kReference[evolving][m][n][share][checkpoint]: reference CPU seconds of one trial after
// that many simulated seconds, the mean of ReferenceAxes::kTrialsPerPoint trials
#include "cost_reference.inc"

constexpr std::uint64_t kReferenceSeed = 20261216;
constexpr double kEvolvingHerdingWeight = 0.3;

double threadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// Where x falls on an ascending axis: the segment [i, i + 1] and the weight of i + 1,
// extrapolating linearly past either end.
std::pair<std::size_t, double> segment(const std::vector<double>& axis, double x) {
  if (axis.size() < 2) return {0, 0.0};
  std::size_t i = 0;
  while (i + 2 < axis.size() && x > axis[i + 1]) ++i;
  return {i, (x - axis[i]) / (axis[i + 1] - axis[i])};
}

template <typename T>
std::vector<double> asDoubles(const std::vector<T>& v) {
  return std::vector<double>(v.begin(), v.end());
}

// The reference cost of one table point after `duration` simulated seconds: linear
// between checkpoints, proportional below the first, at the last segment's rate beyond.
double atDuration(const double (&profile)[kCheckpoints], double duration) {
  const std::vector<int>& cps = ReferenceAxes::checkpoints();
  if (duration <= cps.front()) return profile[0] * duration / cps.front();
  const auto [i, w] = segment(asDoubles(cps), duration);
  return profile[i] + w * (profile[i + 1] - profile[i]);
}

// One thing run on `threads` threads: fn(k) for k in [0, count).
template <typename Fn>
void onThreads(int threads, int count, Fn fn) {
  std::atomic<int> next{0};
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t)
    pool.emplace_back([&] {
      for (int k; (k = next.fetch_add(1)) < count;) fn(k);
    });
  for (std::thread& t : pool) t.join();
}

}  // namespace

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

TrialSetup referenceSetup(int shepherds, int elements, double active_share, bool evolving, int trial) {
  TrialSetup s;
  s.shepherds = shepherds;
  s.active = static_cast<int>(std::lround(active_share * elements));
  s.passive = elements - s.active;
  s.seed = trialSeed(kReferenceSeed, 0, static_cast<std::uint64_t>(trial));
  s.controller = *findPreset("A+P");
  if (evolving) {
    // a candidate of a first generation: z ~ N(0, sigma0^2) (EvolutionConfig's defaults)
    Rng rng(trialSeed(kReferenceSeed, 1, static_cast<std::uint64_t>(trial)));
    std::array<double, 8> z{};
    for (double& v : z) v = EvolutionConfig{}.sigma0 * rng.normal();
    s.controller = controllerFromGenotype(z);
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

double CostModel::referenceSeconds(const TrialShape& shape) {
  if (shape.evolving) {
    // a population is neither: CMA-ES soon finds controllers that herd somewhat. The
    // weight is fitted to the quick evolution presets (bench/estimate_accuracy.sh).
    TrialShape herding = shape;
    herding.evolving = false;
    return kEvolvingHerdingWeight * referenceSeconds(herding) + (1 - kEvolvingHerdingWeight) * profileSeconds(shape, 1);
  }
  return profileSeconds(shape, 0);
}

double CostModel::profileSeconds(const TrialShape& shape, int e) {
  const int n = std::max(1, shape.active + shape.passive);
  const double share = static_cast<double>(shape.active) / n;
  const auto [mi, mw] = segment(asDoubles(ReferenceAxes::shepherds()), shape.shepherds);
  const auto [ni, nw] = segment(asDoubles(ReferenceAxes::elements()), n);
  const auto [si, sw] = segment(ReferenceAxes::activeShares(), share);
  double c = 0;
  for (int dm = 0; dm < 2; ++dm)
    for (int dn = 0; dn < 2; ++dn)
      for (int ds = 0; ds < 2; ++ds) {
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
  const auto [i, w] = segment(asDoubles(c.bodies), bodies);
  return c.factors[i] + w * (c.factors[i + 1] - c.factors[i]);
}

double CostModel::trialSeconds(const TrialShape& shape) const {
  return referenceSeconds(shape) * factor(shape.shepherds + shape.active + shape.passive);
}

json Calibration::toJson() const {
  return {{"machine", machine}, {"binary", binary}, {"measured_at", measured_at}, {"bodies", bodies},
          {"factors", factors}, {"two_worker_efficiency", two_worker_efficiency}};
}

Calibration Calibration::fromJson(const json& j) {
  Calibration c;
  c.machine = j.at("machine").get<std::string>();
  c.binary = j.at("binary").get<std::string>();
  c.measured_at = j.at("measured_at").get<std::string>();
  c.bodies = j.at("bodies").get<std::vector<int>>();
  c.factors = j.at("factors").get<std::vector<double>>();
  c.two_worker_efficiency = j.at("two_worker_efficiency").get<double>();
  if (c.bodies.size() != c.factors.size() || !std::is_sorted(c.bodies.begin(), c.bodies.end()))
    throw std::invalid_argument("a calibration's bodies and factors do not match");
  for (double f : c.factors)
    if (!(f > 0) || !std::isfinite(f)) throw std::invalid_argument("a calibration factor is not positive");
  return c;
}

std::string machineId() {
  char host[256] = {};
  gethostname(host, sizeof host - 1);
  std::string cpu = "unknown CPU";
  std::ifstream info("/proc/cpuinfo");
  for (std::string line; std::getline(info, line);)
    if (line.rfind("model name", 0) == 0) {
      cpu = line.substr(line.find(':') + 2);
      break;
    }
  return std::string(host) + ", " + cpu + ", " + std::to_string(std::thread::hardware_concurrency()) + " cores";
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
  // about a third of a second of CPU in all: a small, a middling and a crowded world
  static const std::vector<CalibrationPoint> v{{3, 10, 300}, {10, 50, 150}, {25, 100, 60}};
  return v;
}

double calibrationTrialSeconds(const CalibrationPoint& p) {
  return trialCostProfile(WorldConfig{}, referenceSetup(p.shepherds, p.elements, 0.5, false, 0), {p.checkpoint}).back();
}

Calibration calibrate() {
  Calibration c;
  c.machine = machineId();
  c.binary = binaryId();
  c.measured_at = Storage::now();
  const std::vector<CalibrationPoint>& points = calibrationPoints();
  std::vector<double> seconds(points.size());
  // the same trials as the reference's, so the same work: only the machine differs
  onThreads(2, static_cast<int>(points.size()),
            [&](int k) { seconds[static_cast<std::size_t>(k)] = calibrationTrialSeconds(points[static_cast<std::size_t>(k)]); });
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

Estimate estimate(const ExperimentSpec& spec, int workers, const CostModel& model) {
  Estimate e;
  e.workers = std::max(1, workers);
  e.trials = spec.totalTrials();
  e.simulated_s = spec.simulatedSeconds();
  const double speed = e.workers == 1 ? 1.0 : model.calibration().two_worker_efficiency * e.workers;
  double wall = 0;
  if (spec.evolution) {
    const EvolutionConfig& c = spec.evolution->config;
    const TrialShape evaluation{c.shepherds, c.active, c.passive, c.duration_s, true};
    const TrialShape post{c.shepherds, c.active, c.passive, c.duration_s, false};
    // a generation ends when its last trial does: never sooner than one trial
    const double trial = model.trialSeconds(evaluation);
    const double generation = std::max(trial, c.population * c.trials * trial / speed);
    wall = c.runs * (c.generations * generation + c.post_evaluations * model.trialSeconds(post) / speed);
  } else {
    for (const Cell& cell : spec.cells)
      wall += spec.trials * model.trialSeconds({cell.shepherds, cell.active, cell.passive, spec.duration_s, false});
    wall /= speed;
  }
  e.wall_s = wall;
  return e;
}

}  // namespace herdlab::jobs
