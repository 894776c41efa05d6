#include "herdlab/simcore/config.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace herdlab {
namespace {

// Collects field errors with the JSON names of docs/model.md §7.
class Checker {
 public:
  explicit Checker(FieldErrors& out) : out_(out) {}

  void finite(const char* field, double v) {
    if (!std::isfinite(v)) add(field, "must be a finite number");
  }
  void positive(const char* field, double v) {
    if (!(std::isfinite(v) && v > 0)) add(field, "must be a finite number > 0, got " + num(v));
  }
  void nonNegative(const char* field, double v) {
    if (!(std::isfinite(v) && v >= 0)) add(field, "must be a finite number >= 0, got " + num(v));
  }
  void range(const char* field, double v, double lo, double hi) {
    if (!(v >= lo && v <= hi))
      add(field, "must lie in [" + num(lo) + ", " + num(hi) + "], got " + num(v));
  }
  void add(std::string field, std::string problem) {
    out_.push_back({std::move(field), std::move(problem)});
  }
  // the shortest form that reads back to v (-100000.5 was said as -100000)
  static std::string num(double v) {
    if (!std::isfinite(v)) return std::isnan(v) ? "nan" : v > 0 ? "inf" : "-inf";
    char buf[32];
    for (int digits = 6; digits <= 17; ++digits) {
      std::snprintf(buf, sizeof buf, "%.*g", digits, v);
      if (std::strtod(buf, nullptr) == v) break;
    }
    return buf;
  }

 private:
  FieldErrors& out_;
};

constexpr double kMaxPositionCm = 1e5;
constexpr double kMaxFlightTerm = 1e6;

// Whether x is an integer multiple of unit, to within rounding.
bool isMultiple(double x, double unit) {
  const double k = std::round(x / unit);
  return k >= 1 && std::abs(k * unit - x) <= 1e-9 * std::max(1.0, std::abs(x));
}

}  // namespace

double InitRegionConfig::area_cm2() const {
  if (shape == RegionShape::kSquare) return side_cm * side_cm;
  return M_PI * radius_cm * radius_cm;
}

int WorldConfig::stepsPerControl() const {
  return static_cast<int>(std::lround(control_dt_s / physics_dt_s));
}

FieldErrors WorldConfig::validate() const {
  FieldErrors errors;
  Checker c(errors);
  // time steps: a body moves at most 2 cm per Box2D step (b2_maxTranslation)
  c.range("physics_dt", physics_dt_s, 1e-4, 0.05);
  c.range("control_dt", control_dt_s, 1e-3, 10.0);
  if (std::isfinite(physics_dt_s) && std::isfinite(control_dt_s) && physics_dt_s > 0 &&
      control_dt_s > 0 && !isMultiple(control_dt_s, physics_dt_s))
    c.add("control_dt", "must be a whole multiple of physics_dt (" + Checker::num(physics_dt_s) +
                            "), got " + Checker::num(control_dt_s));
  // positions: Box2D holds them in single precision, which at 1 km from the origin still
  // resolves 0.01 cm (and overflows to infinity past about 1e38)
  c.range("goal.x", goal.x_cm, -kMaxPositionCm, kMaxPositionCm);
  c.range("goal.y", goal.y_cm, -kMaxPositionCm, kMaxPositionCm);
  c.range("goal.radius", goal.radius_cm, 0.1, 1000.0);
  c.range("goal_region_radius", goal_region_radius_cm, 0.1, 1e5);
  c.range("body.radius", body.radius_cm, 0.5, 100.0);
  c.range("body.mass", body.mass_g, 1e-3, 1e6);
  c.range("wheel_base", wheel_base_cm, 0.1, 100.0);
  c.range("max_wheel_speed", max_wheel_speed_cm_s, 0.0, 100.0);
  c.range("motor_noise", motor_noise, 0.0, 1.0);
  c.range("sensor_half_angle", sensor_half_angle_deg, 0.0, 89.0);
  c.range("sensor_noise.goal_fp", sensor_noise.goal_fp, 0.0, 1.0);
  c.range("sensor_noise.goal_fn", sensor_noise.goal_fn, 0.0, 1.0);
  c.range("sensor_noise.element_fp", sensor_noise.element_fp, 0.0, 1.0);
  c.range("sensor_noise.element_fn", sensor_noise.element_fn, 0.0, 1.0);
  // the flight terms: far beyond any reading of the model, yet finite in every product
  // (c1 = c2 = 1e308 made positions infinite, and a diverged trial's worst F overflowed
  // its cell's mean)
  c.range("active.k_el", active.k_el, 0.0, kMaxFlightTerm);
  c.range("active.k_sh", active.k_sh, 0.0, kMaxFlightTerm);
  c.range("active.d_el", active.d_el_cm, 0.0, kMaxPositionCm);
  c.range("active.d_sh", active.d_sh_cm, 0.0, kMaxPositionCm);
  c.range("active.c1", active.c1, -kMaxFlightTerm, kMaxFlightTerm);
  c.range("active.c2", active.c2, -kMaxFlightTerm, kMaxFlightTerm);
  c.range("active.wheel_noise_std", active.wheel_noise_std_cm_s, 0.0, 100.0);
  c.range("active.speed", active.speed, 0.0, 10.0);
  c.range("passive.mu", passive.mu, 0.0, 100.0);
  c.range("passive.viscous", passive.viscous_per_s, 0.0, 100.0);
  c.range("restitution.mobile", restitution.mobile, 0.0, 1.0);
  c.range("restitution.goal", restitution.goal, 0.0, 1.0);
  if (init_region.shape == RegionShape::kSquare)
    c.range("init_region.side", init_region.side_cm, 1.0, 1e5);
  else
    c.range("init_region.radius", init_region.radius_cm, 0.5, 1e5);
  c.range("init_region.center.x", init_region.center_cm.x, -kMaxPositionCm, kMaxPositionCm);
  c.range("init_region.center.y", init_region.center_cm.y, -kMaxPositionCm, kMaxPositionCm);
  // the fastest body must not outrun Box2D's 2 cm per step translation limit
  const double fastest = max_wheel_speed_cm_s * std::max(1.0, active.speed) * (1.0 + motor_noise);
  if (std::isfinite(fastest) && std::isfinite(physics_dt_s) && fastest * physics_dt_s > 1.0)
    c.add("physics_dt", "too large for the wheel speeds: a body would move " +
                            Checker::num(std::round(fastest * physics_dt_s * 1000) / 1000) + " cm per step (at most 1)");
  if (solver.velocity_iterations < 1 || solver.position_iterations < 0)
    c.add("solver", "iterations must be positive");
  return errors;
}

}  // namespace herdlab
