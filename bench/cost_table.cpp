// Measures the cost model's reference tables (jobs/estimate/cost_model.h) on this machine and
// writes them as jobs/src/estimate/cost_reference.inc:
// - kReference: for every point of ReferenceAxes (shepherds x elements x active share),
//   with A+P, first-generation CMA-ES candidates, A and P, the mean CPU seconds of
//   ReferenceAxes::trialsPerPoint(m, n) trials after each checkpoint;
// - kNoiseReference and kSpeedReference, the world factors' tables: the same at m = 3,
//   n = 10 for A+P, A and P at each active share with each noise condition and level, and
//   at each active speed.
//   build/bench/cost_table [THREADS] > jobs/src/estimate/cost_reference.inc
//   build/bench/cost_table --calibration-only   (the last line alone, tied to the table
//                                                compiled in: about 3 min)
// About 50 min of CPU (26 min on two cores); measured on an otherwise idle machine (it times thread CPU, so a
// busy one inflates it less than wall time would).
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <functional>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "herdlab/jobs/estimate/calibration.h"
#include "herdlab/jobs/estimate/correction.h"
#include "herdlab/jobs/estimate/estimate.h"
#include "herdlab/jobs/estimate/reference.h"

using herdlab::WorldConfig;
using herdlab::jobs::CostProfile;
using herdlab::jobs::ReferenceAxes;

namespace {
// One table point: its world and setup, measured `trials` times (trial seeds 0, 1, ...).
struct Point {
  std::string what;
  WorldConfig world;
  int m, n;
  double share;
  CostProfile profile;
  int trials;
  std::vector<double> mean;  // CPU seconds at each checkpoint
};

const char* profileName(CostProfile p) {
  switch (p) {
    case CostProfile::kAP: return "A+P";
    case CostProfile::kA: return "A";
    case CostProfile::kP: return "P";
    case CostProfile::kCandidates: return "candidates";
  }
  return "?";
}

void measure(std::vector<Point>& points, int threads) {
  struct Job {
    std::size_t point;
    int trial;
  };
  std::vector<Job> jobs;
  for (std::size_t p = 0; p < points.size(); ++p)
    for (int t = 0; t < points[p].trials; ++t) jobs.push_back({p, t});
  // in a fixed random order (fixed for one standard library): a drift in a shared
  // machine's speed over the run then affects every point alike, rather than the points
  // run first (before, the largest) against those run last
  std::shuffle(jobs.begin(), jobs.end(), std::mt19937(20261217));
  const auto& cps = ReferenceAxes::checkpoints();
  for (Point& p : points) p.mean.assign(cps.size(), 0.0);
  std::atomic<std::size_t> next{0};
  std::mutex mutex;
  std::vector<std::thread> pool;
  for (int k = 0; k < threads; ++k)
    pool.emplace_back([&] {
      for (std::size_t i; (i = next.fetch_add(1)) < jobs.size();) {
        Point& p = points[jobs[i].point];
        const std::vector<double> profile = herdlab::jobs::trialCostProfile(
            p.world, herdlab::jobs::referenceSetup(p.m, p.n, p.share, p.profile, jobs[i].trial), cps);
        std::lock_guard<std::mutex> lock(mutex);
        for (std::size_t c = 0; c < cps.size(); ++c) p.mean[c] += profile[c] / p.trials;
        std::fprintf(stderr, "%zu/%zu %s m=%d n=%d share=%.1f %s: %.3f s\n", i + 1, jobs.size(), p.what.c_str(), p.m, p.n,
                     p.share, profileName(p.profile), profile.back());
      }
    });
  for (std::thread& t : pool) t.join();
}

void printRow(const Point& p) {
  std::printf("{");
  for (std::size_t c = 0; c < p.mean.size(); ++c) std::printf("%s%.4g", c ? ", " : "", p.mean[c]);
  std::printf("}");
}
// The calibration's reference, tied to the table: the calibration trials are timed as
// calibrate() times them, in rounds interleaved with a few of the table's own points run
// again (A+P, share 1/2, m 3..10 x n 10..50 and m 25 x n 100, all their trials), and each
// is scaled by how the table's figure for the bridge point of its m and n compares with
// that point's time now. A machine whose speed drifts (a shared one)
// then gives the same factor as the table was measured at, whenever the calibration is
// measured; and a drift that slows large worlds more than small ones (a shared cache)
// is taken out size by size. `table(m, n)` is the table's figure for such a point.
void printCalibrationReference(const std::function<double(int m, int n)>& table, int threads) {
  std::vector<Point> bridge;
  for (int m : {3, 5, 10})
    for (int n : {10, 20, 50})
      bridge.push_back({"bridge", WorldConfig{}, m, n, 0.5, CostProfile::kAP, ReferenceAxes::trialsPerPoint(m, n), {}});
  bridge.push_back({"bridge", WorldConfig{}, 25, 100, 0.5, CostProfile::kAP, ReferenceAxes::trialsPerPoint(25, 100), {}});
  const std::vector<herdlab::jobs::CalibrationPoint>& points = herdlab::jobs::calibrationPoints();
  // each calibration point's bridge point: the one of its size (m and n)
  std::vector<std::size_t> of(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    const auto it = std::find_if(bridge.begin(), bridge.end(), [&](const Point& b) {
      return b.m == points[i].shepherds && b.n == points[i].elements;
    });
    if (it == bridge.end()) {
      std::fprintf(stderr, "cost_table: no bridge point for the calibration point m=%d n=%d\n", points[i].shepherds,
                   points[i].elements);
      std::exit(1);
    }
    of[i] = static_cast<std::size_t>(it - bridge.begin());
  }
  constexpr int kRounds = 3;
  std::vector<double> calibration(points.size(), 0.0), now(bridge.size(), 0.0);
  for (int r = 0; r < kRounds; ++r) {
    const std::vector<double> c = herdlab::jobs::calibrationSeconds();
    for (std::size_t i = 0; i < c.size(); ++i) calibration[i] += c[i] / kRounds;
    measure(bridge, threads);
    for (std::size_t b = 0; b < bridge.size(); ++b) now[b] += bridge[b].mean.back() / kRounds;
  }
  std::vector<double> then(bridge.size());
  for (std::size_t b = 0; b < bridge.size(); ++b) {
    then[b] = table(bridge[b].m, bridge[b].n);
    if (!(then[b] > 0)) {
      std::fprintf(stderr, "cost_table: the table has no figure for the bridge point m=%d n=%d\n", bridge[b].m, bridge[b].n);
      std::exit(1);
    }
    std::fprintf(stderr, "bridge m=%d n=%d: the table's point takes %.3f of the time the table says\n", bridge[b].m,
                 bridge[b].n, now[b] / then[b]);
  }
  std::printf("// the calibration's trials (calibrationPoints()), as calibrate() runs them, tied to the table\n");
  std::printf("// (bench/cost_table.cpp: printCalibrationReference)\n");
  std::printf("constexpr double kCalibrationReference[] = {");
  for (std::size_t i = 0; i < calibration.size(); ++i)
    std::printf("%s%.5g", i ? ", " : "", calibration[i] * then[of[i]] / now[of[i]]);
  std::printf("};\n");
}
}  // namespace

int main(int argc, char** argv) {
  if (argc > 1 && std::string(argv[1]) == "--calibration-only") {
    // against the table compiled in
    printCalibrationReference(
        [](int m, int n) {
          return herdlab::jobs::CostModel::referenceSeconds({m, n / 2, n - n / 2, 1500, false, CostProfile::kAP});
        },
        2);
    return 0;
  }
  const int threads = argc > 1 ? std::max(1, std::atoi(argv[1])) : 2;
  const auto& ms = ReferenceAxes::shepherds();
  const auto& ns = ReferenceAxes::elements();
  const auto& shares = ReferenceAxes::activeShares();
  const auto& cps = ReferenceAxes::checkpoints();
  const auto& controllers = ReferenceAxes::worldControllers();
  const auto& levels = ReferenceAxes::noiseLevels();
  const auto& speeds = ReferenceAxes::speeds();
  const auto& speed_shares = ReferenceAxes::speedShares();
  const int wm = ReferenceAxes::kWorldShepherds, wn = ReferenceAxes::kWorldElements;
  const int wt = ReferenceAxes::kWorldTrialsPerPoint;

  // in the order printed: the main table, then noise, then speed
  std::vector<Point> points;
  for (int e = 0; e < herdlab::jobs::kCostProfiles; ++e)
    for (int m : ms)
      for (int n : ns)
        for (double s : shares)
          points.push_back({"", WorldConfig{}, m, n, s, static_cast<CostProfile>(e), ReferenceAxes::trialsPerPoint(m, n), {}});
  for (CostProfile c : controllers)
    for (double s : shares) {
      points.push_back({"noise none", WorldConfig{}, wm, wn, s, c, wt, {}});
      for (int cond = 0; cond < ReferenceAxes::kNoiseConditions; ++cond)
        for (std::size_t l = 1; l < levels.size(); ++l) {
          WorldConfig w;
          w.sensor_noise = ReferenceAxes::noiseCondition(cond, levels[l]);
          points.push_back({"noise " + std::to_string(cond) + "@" + std::to_string(levels[l]).substr(0, 4), w, wm, wn, s, c, wt, {}});
        }
    }
  for (CostProfile c : controllers)
    for (double s : speed_shares)
      for (double v : speeds) {
        WorldConfig w;
        w.active.speed = v;
        points.push_back({"speed " + std::to_string(v).substr(0, 5), w, wm, wn, s, c, wt, {}});
      }
  measure(points, threads);

  char date[32];
  const std::time_t now = std::time(nullptr);
  std::strftime(date, sizeof date, "%Y-%m-%d", std::gmtime(&now));
  std::size_t at = 0;
  std::printf("// generated by build/bench/cost_table on %s (bench/cost_table.cpp): CPU seconds of one\n", date);
  std::printf("// trial after each checkpoint, the mean of ReferenceAxes::trialsPerPoint(m, n) trials:\n");
  std::printf("// [profile][m][n][active share][checkpoint]\n");
  std::printf("constexpr int kCheckpoints = %zu;\n", cps.size());
  std::printf("constexpr double kReference[%d][%zu][%zu][%zu][kCheckpoints] = {\n", herdlab::jobs::kCostProfiles, ms.size(),
              ns.size(), shares.size());
  for (int e = 0; e < herdlab::jobs::kCostProfiles; ++e) {
    std::printf(" {  // %s\n", profileName(static_cast<CostProfile>(e)));
    for (std::size_t m = 0; m < ms.size(); ++m) {
      std::printf("  {  // m = %d\n", ms[m]);
      for (std::size_t n = 0; n < ns.size(); ++n) {
        std::printf("   {");
        for (std::size_t s = 0; s < shares.size(); ++s) {
          printRow(points[at++]);
          std::printf("%s", s + 1 < shares.size() ? ", " : "");
        }
        std::printf("}%s  // n = %d\n", n + 1 < ns.size() ? "," : "", ns[n]);
      }
      std::printf("  }%s\n", m + 1 < ms.size() ? "," : "");
    }
    std::printf(" }%s\n", e + 1 < herdlab::jobs::kCostProfiles ? "," : "");
  }
  std::printf("};\n");
  const std::size_t noise_rows = 1 + ReferenceAxes::kNoiseConditions * (levels.size() - 1);
  std::printf("// m = %d, n = %d, the mean of %d trials: [A+P, A, P][active share][no noise, then each\n", wm, wn, wt);
  std::printf("// condition's levels %g..%g][checkpoint]\n", levels[1], levels.back());
  std::printf("constexpr double kNoiseReference[%zu][%zu][%zu][kCheckpoints] = {\n", controllers.size(), shares.size(), noise_rows);
  for (std::size_t c = 0; c < controllers.size(); ++c) {
    std::printf(" {  // %s\n", profileName(controllers[c]));
    for (std::size_t s = 0; s < shares.size(); ++s) {
      std::printf("  {  // active share %g\n", shares[s]);
      for (std::size_t r = 0; r < noise_rows; ++r) {
        std::printf("   ");
        printRow(points[at++]);
        std::printf("%s\n", r + 1 < noise_rows ? "," : "");
      }
      std::printf("  }%s\n", s + 1 < shares.size() ? "," : "");
    }
    std::printf(" }%s\n", c + 1 < controllers.size() ? "," : "");
  }
  std::printf("};\n");
  std::printf("// m = %d, n = %d, the mean of %d trials: [A+P, A, P][active share 0.5, 1][active speed][checkpoint]\n", wm, wn, wt);
  std::printf("constexpr double kSpeedReference[%zu][%zu][%zu][kCheckpoints] = {\n", controllers.size(), speed_shares.size(),
              speeds.size());
  for (std::size_t c = 0; c < controllers.size(); ++c) {
    std::printf(" {  // %s\n", profileName(controllers[c]));
    for (std::size_t s = 0; s < speed_shares.size(); ++s) {
      std::printf("  {");
      for (std::size_t v = 0; v < speeds.size(); ++v) {
        printRow(points[at++]);
        std::printf("%s", v + 1 < speeds.size() ? ", " : "");
      }
      std::printf("}%s  // active share %g\n", s + 1 < speed_shares.size() ? "," : "", speed_shares[s]);
    }
    std::printf(" }%s\n", c + 1 < controllers.size() ? "," : "");
  }
  std::printf("};\n");
  // against the table just measured: its A+P points at share 1/2
  printCalibrationReference(
      [&](int m, int n) {
        for (const Point& p : points)
          if (p.what.empty() && p.profile == CostProfile::kAP && p.m == m && p.n == n && p.share == 0.5) return p.mean.back();
        return 0.0;
      },
      threads);
  return 0;
}
