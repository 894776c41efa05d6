#include "herdlab/jobs/estimate/calibration.h"

#include <time.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <iostream>
#include <iterator>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <thread>

#include "herdlab/jobs/estimate/reference.h"
#include "herdlab/jobs/stats/stats.h"
#include "herdlab/jobs/storage/storage.h"

namespace herdlab::jobs {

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
  const std::vector<double>& ref = calibrationReferenceSeconds();
  if (points.size() != ref.size())
    throw std::logic_error("the calibration's reference is for other points: run build/bench/cost_table --calibration-only");
  const std::vector<double> seconds = reference ? ref : calibrationSeconds();
  for (std::size_t i = 0; i < points.size(); ++i) {
    c.bodies.push_back(points[i].shepherds + points[i].elements);
    c.factors.push_back(seconds[i] > 0 ? seconds[i] / ref[i] : 1.0);
  }
  return c;
}

CostModel costModelHere() {
  static std::once_flag once;
  static std::optional<Calibration> here;
  std::call_once(once, [] { here = calibrate(); });
  return CostModel(*here);
}

CostModel costModelFor(Storage& storage, bool recalibrate, const Calibrator& calibrator) {
  // one calibration per process and database path at a time
  static std::mutex mutex;
  std::lock_guard<std::mutex> lock(mutex);
  const std::string machine = machineId(), binary = binaryId();
  if (!recalibrate)
    if (std::optional<Calibration> stored = storage.calibration(machine, binary)) return CostModel(*stored);
  Calibration c = calibrator ? calibrator() : recalibrate ? calibrate() : costModelHere().calibration();
  storage.saveCalibration(c);
  return CostModel(std::move(c));
}

}  // namespace herdlab::jobs
