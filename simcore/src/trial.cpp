#include "herdlab/simcore/trial.h"

#include <charconv>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "herdlab/simcore/world.h"

namespace herdlab {

namespace {
// a number as it was given: the shortest text that reads back as it (0.1, not 0.100000)
std::string shortNumber(double v) {
  char text[32];
  const auto end = std::to_chars(text, text + sizeof text, v).ptr;
  return std::string(text, end);
}
}  // namespace

FieldErrors TrialSetup::validate(const WorldConfig& world) const {
  FieldErrors e;
  if (shepherds < 1 || shepherds > 10000) e.push_back({"shepherds", "must be an integer in [1, 10000]"});
  if (active < 0 || active > 10000) e.push_back({"active", "must be an integer in [0, 10000]"});
  if (passive < 0 || passive > 10000) e.push_back({"passive", "must be an integer in [0, 10000]"});
  if (active >= 0 && passive >= 0 && active + passive < 1)
    e.push_back({"active", "there must be at least one element (active + passive >= 1)"});
  if (!(duration_s > 0 && duration_s <= 1e6)) {
    e.push_back({"duration", "must be a number of seconds in (0, 1e6]"});
  } else if (world.control_dt_s > 0) {
    const double k = std::round(duration_s / world.control_dt_s);
    if (k < 1)  // 1e-300 is a whole number of steps too: none
      e.push_back({"duration", "must be at least one control step (control_dt = " + shortNumber(world.control_dt_s) + " s)"});
    else if (std::abs(k * world.control_dt_s - duration_s) > 1e-9 * std::max(1.0, duration_s))
      e.push_back({"duration", "must be a whole number of control steps (control_dt = " + shortNumber(world.control_dt_s) + " s)"});
  }
  if (!controllerInRange(controller)) e.push_back({"controller", "every value must lie in [-1, 1]"});
  if (trajectory_every < 0) e.push_back({"trajectory_every", "must be >= 0"});
  // the bodies must fit into the initialisation region
  const double bodies = std::max(0, shepherds) + std::max(0, active) + std::max(0, passive);
  const double disc = M_PI * world.body.radius_cm * world.body.radius_cm;
  const double area = world.init_region.area_cm2();
  if (area > 0 && bodies * disc > kMaxPackingFraction * area)
    e.push_back({"shepherds", std::to_string(static_cast<long>(bodies)) +
                                  " bodies cover more than " +
                                  std::to_string(static_cast<int>(kMaxPackingFraction * 100)) +
                                  "% of the initialisation region; enlarge init_region or use fewer bodies"});
  return e;
}

namespace {

void recordFrame(const World& w, double t, Trajectory& traj) {
  Frame f;
  f.t_s = t;
  f.poses.reserve(3 * w.bodyCount());
  for (int i = 0; i < w.bodyCount(); ++i) {
    const Pose p = w.pose(i);
    f.poses.push_back(static_cast<float>(p.x));
    f.poses.push_back(static_cast<float>(p.y));
    f.poses.push_back(static_cast<float>(p.heading));
  }
  for (const Reading& r : w.readings()) f.readings.push_back(static_cast<std::uint8_t>(r.value()));
  traj.frames.push_back(std::move(f));
}

// The time of control step k, rounded to a microsecond so that 3092 * 0.1 reads 309.2.
double tickTime(long k, double control_dt) {
  return std::round(static_cast<double>(k) * control_dt * 1e6) / 1e6;
}

bool allFinite(const std::vector<Vec2d>& ps) {
  for (const Vec2d& p : ps)
    if (!std::isfinite(p.x) || !std::isfinite(p.y)) return false;
  return true;
}

}  // namespace

TrialResult runTrial(const WorldConfig& config, const TrialSetup& setup,
                     const StopPredicate& should_stop) {
  if (FieldErrors e = config.validate(); !e.empty())
    throw std::invalid_argument("invalid world: " + e.front().field + " " + e.front().problem);
  if (FieldErrors e = setup.validate(config); !e.empty())
    throw std::invalid_argument("invalid trial: " + e.front().field + " " + e.front().problem);

  TrialResult result;
  result.seed = setup.seed;
  World world(config, setup.shepherds, setup.active, setup.passive, setup.seed);
  if (!world.placeRandomly())
    throw std::runtime_error("could not place every body in the initialisation region without overlap");

  const int steps_per_control = config.stepsPerControl();
  const long ticks = std::lround(setup.duration_s / config.control_dt_s);
  const int per_second = std::max(1, static_cast<int>(std::lround(1.0 / config.control_dt_s)));
  MetricsRecorder metrics(config, setup.duration_s);
  std::vector<Vec2d> elements;
  if (setup.trajectory_every > 0) {
    result.trajectory.emplace();
    result.trajectory->every = setup.trajectory_every;
    for (int i = 0; i < world.bodyCount(); ++i) result.trajectory->kinds.push_back(world.kind(i));
  }

  world.elementPositions(elements);
  metrics.observe(0.0, elements);
  for (long k = 0; k < ticks; ++k) {
    const double t = tickTime(k, config.control_dt_s);
    // sense, decide, actuate; then the physics steps of this control period
    world.controlTick(setup.controller);
    if (result.trajectory && k % setup.trajectory_every == 0) recordFrame(world, t, *result.trajectory);
    for (int s = 0; s < steps_per_control; ++s) world.physicsStep();

    world.elementPositions(elements);
    metrics.observe(tickTime(k + 1, config.control_dt_s), elements);
    if ((k + 1) % per_second == 0) {
      if (!allFinite(elements)) {
        result.warning = "simulation diverged (non-finite position) at t = " + std::to_string(t) + " s";
        break;
      }
      if (should_stop && should_stop()) {
        result.cancelled = true;
        break;
      }
    }
  }
  if (result.trajectory) recordFrame(world, setup.duration_s, *result.trajectory);
  world.elementPositions(elements);
  result.metrics = std::move(metrics).finish(elements);
  if (!result.warning.empty()) {
    result.metrics.fitness = std::numeric_limits<double>::max();
    result.metrics.success = 0;
  }
  return result;
}

}  // namespace herdlab
