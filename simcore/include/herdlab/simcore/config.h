// World and trial configuration: every parameter of docs/model.md §1–4, with the
// published default and its unit. Units everywhere: centimetres, seconds, grams.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace herdlab {

// One problem found by a validate(): `field` is a dotted path relative to the struct
// validated ("active.speed", "sensor_noise.goal_fp"), `problem` says what is allowed.
struct FieldError {
  std::string field;
  std::string problem;
};
using FieldErrors = std::vector<FieldError>;

struct Vec2d {
  double x = 0.0;
  double y = 0.0;
};

// docs/model.md §1: the static goal cylinder.
struct GoalConfig {
  double x_cm = 0.0;         // centre x
  double y_cm = 0.0;         // centre y
  double radius_cm = 12.5;   // radius of the goal object
};

// docs/model.md §2: every mobile body is the same cylinder (an e-puck).
struct BodyConfig {
  double radius_cm = 3.7;  // r
  double mass_g = 152.0;   // mass
};

// docs/model.md §2: sensor noise, each bit separately, independently at every control step.
struct SensorNoiseConfig {
  double goal_fp = 0.0;     // P(goal bit reads 1 | true 0)
  double goal_fn = 0.0;     // P(goal bit reads 0 | true 1)
  double element_fp = 0.0;  // P(element bit reads 1 | true 0)
  double element_fn = 0.0;  // P(element bit reads 0 | true 1)
  bool any() const { return goal_fp > 0 || goal_fn > 0 || element_fp > 0 || element_fn > 0; }
};

// The order in which an active element's wheel speed gets its random walk (W), the motor
// noise factor (M) and the clamp to +-speed*s (C). The published text adds the walk
// "before truncating"; where the motor noise goes it does not say (docs: readings).
enum class WalkOrder {
  kWalkMotorClamp,  // "walk-motor-clamp": clamp(M * (C1 f + eta)), the default
  kMotorWalkClamp,  // "motor-walk-clamp": clamp(M * C1 f + eta)
  kWalkClampMotor,  // "walk-clamp-motor": M * clamp(C1 f + eta), up to 5 % over the limit
  kWalkClamp,       // "walk-clamp": clamp(C1 f + eta), no motor noise on elements
};

// docs/model.md §3: active elements' flight rule.
struct ActiveConfig {
  double k_el = 100.0;               // repulsion gain from other elements (cm^2 units)
  double k_sh = 500.0;               // repulsion gain from shepherds
  double d_el_cm = 10.0;             // element neighbourhood radius (centre distance)
  double d_sh_cm = 50.0;             // shepherd neighbourhood radius (centre distance)
  double c1 = 2.0;                   // forward gain: cm/s per unit of force
  double c2 = 1.3;                   // turning gain: cm/s per unit of force
  // std of the N(0, sigma^2) random walk on each wheel: the published N(0, 1) read in
  // normalised wheel units (1 = max_wheel_speed, 12.8 cm/s); 1.0 is the cm/s reading
  double wheel_noise_std_cm_s = 12.8;
  double speed = 0.5;                // wheel speed limit as a fraction of max_wheel_speed
  WalkOrder order = WalkOrder::kWalkMotorClamp;  // random walk, motor noise and clamp
};

// docs/model.md §3: passive elements' ground friction (Enki's model).
struct PassiveConfig {
  double mu = 2.5;               // friction coefficient; deceleration mu * 9.81 cm/s^2
  double viscous_per_s = 0.01;   // viscous damping, linear and angular, 1/s
};

// docs/model.md §2: contact restitution (Box2D combines with max()).
struct RestitutionConfig {
  double mobile = 0.81;  // mobile fixtures
  double goal = 0.9;     // the goal object
};

enum class RegionShape { kSquare, kDisk };

// docs/model.md §10: what resolves the contacts of a physics step, once every body has moved.
enum class ContactSolver {
  // herdlab, in Enki's way: one pass over the pairs that overlap, each pair moved apart
  // by half its overlap and then given the collision impulse -(1 + e)(v_ab . n) / (1/m_a +
  // 1/m_b), whether the two approach or not; then the bodies that overlap the goal object,
  // moved out of it and bounced (e = restitution.goal) if they approach it
  kEnki,
  // Box2D's contact solver (one velocity iteration), then the same moving apart: what
  // herdlab did from contacts in Enki's order (7599f8c) to 4ac8b3b; crowds of shepherds
  // complete sooner than in Enki (docs/model.md §10)
  kBox2d,
};

// docs/model.md §4: where bodies start.
struct InitRegionConfig {
  RegionShape shape = RegionShape::kSquare;
  double side_cm = 300.0;    // side of the square (shape = square)
  double radius_cm = 150.0;  // radius of the disk (shape = disk)
  Vec2d center_cm{};         // centre of the region
  double area_cm2() const;
};

// Box2D solver settings. Not part of the published model: they only control how exactly
// Box2D resolves contacts. Not exposed in specs.
struct SolverConfig {
  // Box2D computes the collision impulses of a step (docs/model.md §10); as Enki, it goes
  // once over the contacts, from the speeds the bodies have (no warm starting). More
  // iterations solve every contact of a crowd at once, which kicks a gathered herd apart.
  int velocity_iterations = 1;
  bool warm_starting = false;
  // Box2D's own position correction is not used (Enki's deinterlace is); it stays on
  // because Box2D lets bodies sleep only after it
  int position_iterations = 3;
  bool allow_sleeping = true;  // sleeping leaves results unchanged (bodies at rest)
  // bodies that cannot touch anything within a step move outside Box2D (World), and only
  // the pairs that can touch within a control period are looked at; false keeps every
  // body in Box2D at every step and looks at every pair, to check that this changes nothing
  bool free_flight = true;
};

// docs/model.md §1–3: the whole world. Read-only during a trial.
struct WorldConfig {
  double physics_dt_s = 0.01;          // physics step
  double control_dt_s = 0.1;           // sensing / control / actuation period
  GoalConfig goal{};
  double goal_region_radius_cm = 50.0; // evaluation-only disk around the goal
  BodyConfig body{};
  double wheel_base_cm = 5.1;          // L
  double max_wheel_speed_cm_s = 12.8;  // s
  double motor_noise = 0.05;           // wheel factor ~ U[1 - x, 1 + x] per control step
  double sensor_half_angle_deg = 2.5;  // angular half-width of both sensors
  SensorNoiseConfig sensor_noise{};
  ActiveConfig active{};
  PassiveConfig passive{};
  RestitutionConfig restitution{};
  InitRegionConfig init_region{};
  ContactSolver contacts = ContactSolver::kEnki;  // world field `contacts`: "enki" or "box2d"
  SolverConfig solver{};

  // Physics steps per control step (control_dt / physics_dt, an integer when valid).
  int stepsPerControl() const;
  FieldErrors validate() const;
};

// Earth's gravity in Enki's own length unit (docs/model.md §3: mu * 9.81 with lengths in cm).
inline constexpr double kEnkiGravity = 9.81;
// Box2D restitution threshold: 0.01 cm/s, so that slow contacts bounce too (docs/model.md §2).
inline constexpr double kRestitutionThresholdCmS = 0.01;

}  // namespace herdlab
