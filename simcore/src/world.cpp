#include "herdlab/simcore/world.h"

#include <box2d/box2d.h>

#include <algorithm>
#include <cmath>

namespace herdlab {
namespace detail {
int box2dTimerDisabled();  // box2d_timer.cpp
}
namespace {
constexpr int kPlacementAttempts = 100000;

// Box2D's length unit is the decimetre (velocities in dm/s), converted here at the
// boundary: configs, state and outputs stay in cm. Box2D 2.4 is tuned for bodies of
// 0.1-10 units; in cm an e-puck (3.7) moves 0.128 units a step, more than the 0.1 units
// by which the broad phase pads each box, so every body was re-inserted into the tree
// every step. In dm (radius 0.37, 0.0128 units a step) a box lasts about ten steps.
constexpr double kUnitsPerCm = 0.1;
constexpr double kCmPerUnit = 10.0;
b2Vec2 toBox2d(double x_cm, double y_cm) {
  return b2Vec2(static_cast<float>(x_cm * kUnitsPerCm), static_cast<float>(y_cm * kUnitsPerCm));
}
float toBox2d(double cm) { return static_cast<float>(cm * kUnitsPerCm); }
[[maybe_unused]] const int kTimerLinked = detail::box2dTimerDisabled();

// One active element's wheel from its force term, random walk, motor factor and limit
// (docs/model.md §3), in the order the world asks for.
double activeWheel(WalkOrder order, double base, double eta, double motor, double limit) {
  switch (order) {
    case WalkOrder::kMotorWalkClamp: return std::clamp(base * motor + eta, -limit, limit);
    case WalkOrder::kWalkClampMotor: return std::clamp(base + eta, -limit, limit) * motor;
    case WalkOrder::kWalkClamp: return std::clamp(base + eta, -limit, limit);
    case WalkOrder::kWalkMotorClamp: break;
  }
  return std::clamp((base + eta) * motor, -limit, limit);
}
}

World::World(const WorldConfig& config, int shepherds, int active, int passive,
             std::uint64_t trial_seed)
    : config_(config),
      shepherds_(shepherds),
      active_(active),
      passive_(passive),
      world_(std::make_unique<b2World>(b2Vec2(0.0f, 0.0f))),  // top-down: no gravity
      sensors_(config.sensor_half_angle_deg),
      init_rng_(Rng::forStream(trial_seed, Stream::kInitialState)),
      motor_rng_(Rng::forStream(trial_seed, Stream::kMotorNoise)),
      element_rng_(Rng::forStream(trial_seed, Stream::kElementNoise)),
      sensor_rng_(Rng::forStream(trial_seed, Stream::kSensorNoise)) {
  // a body moves at most 0.26 cm per step against a 3.7 cm radius: no continuous collision
  world_->SetContinuousPhysics(false);
  // Enki resolves each contact once per step, one pair after the other, from the speeds
  // the bodies have; the nearest Box2D comes (an approximation: Box2D computes every
  // contact's bounce from the speeds before the step's first impulse) is one velocity
  // iteration with no impulses carried over from the last step
  world_->SetWarmStarting(config.solver.warm_starting);
  world_->SetAllowSleeping(config.solver.allow_sleeping);

  // the goal object: static cylinder, restitution 0.9
  b2BodyDef goal_def;
  goal_def.type = b2_staticBody;
  goal_def.position = toBox2d(config.goal.x_cm, config.goal.y_cm);
  b2Body* goal = world_->CreateBody(&goal_def);
  b2CircleShape goal_shape;
  goal_shape.m_radius = toBox2d(config.goal.radius_cm);
  b2FixtureDef goal_fix;
  goal_fix.shape = &goal_shape;
  goal_fix.friction = 0.0f;
  goal_fix.restitution = static_cast<float>(config.restitution.goal);
  goal_fix.restitutionThreshold = toBox2d(kRestitutionThresholdCmS);
  goal->CreateFixture(&goal_fix);

  const int n = shepherds + active + passive;
  bodies_.reserve(n);
  kinds_.reserve(n);
  for (int i = 0; i < n; ++i) {
    const BodyKind k = i < shepherds ? BodyKind::kShepherd
                       : i < shepherds + active ? BodyKind::kActive
                                                : BodyKind::kPassive;
    kinds_.push_back(k);
    bodies_.push_back(createBody());
  }
  drive_.assign(n, Drive{});
  state_.assign(n, BodyState{});
  near_.assign(n, kApart);
  readings_.assign(shepherds, Reading{});
  disks_.resize(n + 1);
  disks_[n] = Disk{config.goal.x_cm, config.goal.y_cm, config.goal.radius_cm, BodyKind::kGoal};
  // park the bodies far apart on a line until they are placed
  for (int i = 0; i < n; ++i)
    setPose(i, Pose{config.goal.x_cm + 1e4 + 10.0 * config.body.radius_cm * i, config.goal.y_cm, 0});
}

World::~World() = default;

b2Body* World::createBody() {
  const WorldConfig& c = config_;
  b2BodyDef def;
  def.type = b2_dynamicBody;
  def.fixedRotation = true;  // headings are integrated here (see BodyState)
  def.enabled = false;       // free until it comes within reach of something
  // no damping in Box2D: the passive elements' friction and damping act on their speeds
  // before they move (applyPassiveFriction), as in Enki
  b2Body* body = world_->CreateBody(&def);
  b2CircleShape shape;
  shape.m_radius = toBox2d(c.body.radius_cm);
  b2FixtureDef fix;
  fix.shape = &shape;
  const double radius_units = c.body.radius_cm * kUnitsPerCm;
  fix.density = static_cast<float>(c.body.mass_g / (M_PI * radius_units * radius_units));
  fix.friction = 0.0f;  // no tangential friction between bodies (Enki)
  fix.restitution = static_cast<float>(c.restitution.mobile);
  fix.restitutionThreshold = toBox2d(kRestitutionThresholdCmS);
  body->CreateFixture(&fix);
  return body;
}

bool World::placeRandomly() {
  const WorldConfig& c = config_;
  const InitRegionConfig& reg = c.init_region;
  const double r = c.body.radius_cm;
  const double min_goal = c.goal.radius_cm + r;
  std::vector<Vec2d> placed;
  placed.reserve(bodies_.size());
  for (int i = 0; i < bodyCount(); ++i) {
    bool ok = false;
    for (int attempt = 0; attempt < kPlacementAttempts && !ok; ++attempt) {
      Vec2d p;
      if (reg.shape == RegionShape::kSquare) {
        p.x = reg.center_cm.x + init_rng_.uniform(-0.5, 0.5) * reg.side_cm;
        p.y = reg.center_cm.y + init_rng_.uniform(-0.5, 0.5) * reg.side_cm;
      } else {
        const double rad = reg.radius_cm * std::sqrt(init_rng_.uniform());
        const double ang = init_rng_.uniform(-M_PI, M_PI);
        p.x = reg.center_cm.x + rad * std::cos(ang);
        p.y = reg.center_cm.y + rad * std::sin(ang);
      }
      // no overlap with the goal object or any body placed before
      const double gx = p.x - c.goal.x_cm, gy = p.y - c.goal.y_cm;
      if (gx * gx + gy * gy < min_goal * min_goal) continue;
      ok = true;
      for (const Vec2d& q : placed) {
        const double dx = p.x - q.x, dy = p.y - q.y;
        if (dx * dx + dy * dy < 4 * r * r) {
          ok = false;
          break;
        }
      }
      if (ok) {
        placed.push_back(p);
        setPose(i, Pose{p.x, p.y, init_rng_.uniform(-M_PI, M_PI)});
      }
    }
    if (!ok) return false;
  }
  return true;
}

void World::setPose(int body, Pose p) {
  BodyState& b = state_[body];
  b.x = p.x;
  b.y = p.y;
  b.heading = p.heading;
  b.cos_h = std::cos(p.heading);
  b.sin_h = std::sin(p.heading);
  if (b.engaged) {
    bodies_[body]->SetTransform(toBox2d(p.x, p.y), 0.0f);
    bodies_[body]->SetAwake(true);
  }
  candidates_jumped_ = true;  // positions jumped: find the candidates again
}

void World::setVelocity(int body, double vx, double vy, double omega) {
  BodyState& b = state_[body];
  b.vx = vx;
  b.vy = vy;
  b.omega = omega;
  if (b.engaged) bodies_[body]->SetLinearVelocity(toBox2d(vx, vy));
  candidates_jumped_ = true;  // speeds jumped
}

Pose World::pose(int body) const {
  const BodyState& b = state_[body];
  return Pose{b.x, b.y, b.heading};
}

Vec2d World::velocity(int body) const { return Vec2d{state_[body].vx, state_[body].vy}; }

double World::angularVelocity(int body) const { return state_[body].omega; }

void World::elementPositions(std::vector<Vec2d>& out) const {
  out.resize(elementCount());
  for (int j = 0; j < elementCount(); ++j) out[j] = Vec2d{state_[shepherds_ + j].x, state_[shepherds_ + j].y};
}

void World::refreshDisks() const {
  const double r = config_.body.radius_cm;
  for (int i = 0; i < bodyCount(); ++i) disks_[i] = Disk{state_[i].x, state_[i].y, r, kinds_[i]};
}

Reading World::trueReading(int shepherd) const {
  refreshDisks();
  const BodyState& b = state_[shepherd];
  return sensors_.sense(b.x, b.y, b.cos_h, b.sin_h, disks_, shepherd);
}

void World::setWheels(int body, double wl, double wr) {
  Drive& d = drive_[body];
  d.wheels = WheelSpeeds{wl, wr};
  // differential drive (docs/model.md §2): forward (wl + wr)/2, omega = (wr - wl)/L
  d.forward_cm_s = 0.5 * (wl + wr);
  d.omega_rad_s = (wr - wl) / config_.wheel_base_cm;
  const double half = 0.5 * d.omega_rad_s * config_.physics_dt_s;
  d.cos_half = std::cos(half);
  d.sin_half = std::sin(half);
  state_[body].omega = d.omega_rad_s;
}

void World::controlTick(const Controller& controller) {
  const WorldConfig& c = config_;
  const double s = c.max_wheel_speed_cm_s;
  const double mn = c.motor_noise;
  const bool noisy = c.sensor_noise.any();
  refreshDisks();
  // the heading's unit vector, turned step by step since the last tick, anew from it
  for (int i = 0; i < shepherds_ + active_; ++i) {
    state_[i].cos_h = std::cos(state_[i].heading);
    state_[i].sin_h = std::sin(state_[i].heading);
  }

  // shepherds: sense, look up the controller, motor noise, clamp to [-s, s]
  for (int i = 0; i < shepherds_; ++i) {
    const BodyState& b = state_[i];
    Reading rd = sensors_.sense(b.x, b.y, b.cos_h, b.sin_h, disks_, i);
    if (noisy) rd = applySensorNoise(rd, c.sensor_noise, sensor_rng_);
    readings_[i] = rd;
    const int I = rd.value();
    double wl = controller[2 * I] * s * motor_rng_.uniform(1.0 - mn, 1.0 + mn);
    double wr = controller[2 * I + 1] * s * motor_rng_.uniform(1.0 - mn, 1.0 + mn);
    setWheels(i, std::clamp(wl, -s, s), std::clamp(wr, -s, s));
  }

  // active elements: flee (docs/model.md §3), in the element's own frame
  const double limit = c.active.speed * s;
  const double d_el2 = c.active.d_el_cm * c.active.d_el_cm;
  const double d_sh2 = c.active.d_sh_cm * c.active.d_sh_cm;
  if (active_ > 0) sortByX();
  for (int i = shepherds_; i < shepherds_ + active_; ++i) {
    const Disk& me = disks_[i];
    double fx = 0, fy = 0;
    // k * r_hat / d^2 = k * (x_i - x_j) / d^3 for the bodies j within d of i
    auto add = [&](int j, double k, double d_max2) {
      const double dx = me.x - disks_[j].x, dy = me.y - disks_[j].y;  // from j to i
      const double d2 = dx * dx + dy * dy;
      if (d2 <= 0 || d2 > d_max2) return;
      const double w = k / (d2 * std::sqrt(d2));
      fx += w * dx;
      fy += w * dy;
    };
    // other elements within d_el, then shepherds within d_sh, each list sorted by x and
    // scanned outwards from i's place until the x distance alone is too far
    const int at = element_rank_[i - shepherds_];
    const int ne = static_cast<int>(element_order_.size());
    for (int k = at - 1; k >= 0 && me.x - disks_[element_order_[k]].x <= c.active.d_el_cm; --k)
      add(element_order_[k], c.active.k_el, d_el2);
    for (int k = at + 1; k < ne && disks_[element_order_[k]].x - me.x <= c.active.d_el_cm; ++k)
      add(element_order_[k], c.active.k_el, d_el2);
    const auto first = std::lower_bound(shepherd_order_.begin(), shepherd_order_.end(), me.x - c.active.d_sh_cm,
                                        [&](int j, double x) { return disks_[j].x < x; });
    for (auto it = first; it != shepherd_order_.end() && disks_[*it].x - me.x <= c.active.d_sh_cm; ++it)
      add(*it, c.active.k_sh, d_sh2);
    const BodyState& b = state_[i];
    const double f_fwd = fx * b.cos_h + fy * b.sin_h;    // along the heading
    const double f_left = -fx * b.sin_h + fy * b.cos_h;  // to the element's left
    // the random walk and the motor noise are drawn in the same order whatever the
    // order they are applied in, so every order sees the same random numbers
    const double eta_l = c.active.wheel_noise_std_cm_s * element_rng_.normal();
    const double eta_r = c.active.wheel_noise_std_cm_s * element_rng_.normal();
    const double m_l = motor_rng_.uniform(1.0 - mn, 1.0 + mn);
    const double m_r = motor_rng_.uniform(1.0 - mn, 1.0 + mn);
    const double base_l = c.active.c1 * f_fwd - c.active.c2 * f_left;
    const double base_r = c.active.c1 * f_fwd + c.active.c2 * f_left;
    setWheels(i, activeWheel(c.active.order, base_l, eta_l, m_l, limit),
              activeWheel(c.active.order, base_r, eta_r, m_r, limit));
  }

  // the fastest wheel of this period bounds every robot's speed until the next tick
  robot_speed_bound_ = 0;
  for (int i = 0; i < shepherds_ + active_; ++i)
    robot_speed_bound_ = std::max({robot_speed_bound_, std::abs(drive_[i].wheels.left_cm_s),
                                   std::abs(drive_[i].wheels.right_cm_s)});
  steps_since_candidates_ = -1;  // a new period: new candidates at its first step
}

// The fastest any body moves now: the robots' fastest wheel of this control period (a
// robot's speed is set from its wheels before every step) and every body's present speed.
double World::fastestSpeed() const {
  double v2 = 0;
  for (const BodyState& b : state_) v2 = std::max(v2, b.vx * b.vx + b.vy * b.vy);
  return std::max(robot_speed_bound_, std::sqrt(v2));
}

namespace {
// How close, beyond touching, a body must come to something before Box2D takes it: the
// most that two bodies can close in one step, and half a centimetre more. Within one step
// no body becomes faster than twice the fastest now: a velocity-driven robot shoots an
// element off at most at (1 + restitution) times its own speed, and collisions between
// equal masses make nothing faster than that; the factor 2 and the half centimetre also
// cover the deinterlace, which moves a body by half an overlap, a step's closing at most
// (the missed-contact count of the tests would show a body it moved into an unseen one).
// A body leaves Box2D only once it is
// kReleaseCm farther than that from everything.
double engageGap(double fastest, double dt) { return 2.0 * (2.0 * fastest) * dt + 0.5; }
constexpr double kReleaseCm = 1.5;
// Candidates are found for bodies up to this much faster than the fastest now; a body
// that gets faster than that (kicked by a collision) makes them be found again at once.
constexpr double kCandidateHeadroom = 1.25;
}  // namespace

void World::refreshCandidates(double fastest) {
  // every pair that can come within reach (touching + engage gap + release) before the
  // period ends, while no body is faster than `bound`, and a centimetre to spare
  const WorldConfig& c = config_;
  const int n = bodyCount();
  const double bound = kCandidateHeadroom * fastest;
  const double period = config_.stepsPerControl() * c.physics_dt_s;
  const double reach = engageGap(bound, c.physics_dt_s) + kReleaseCm + 2.0 * bound * period + 1.0;
  // (without free flight, every pair: to check that the ones found hold every contact)
  const double pair = c.solver.free_flight ? 2.0 * c.body.radius_cm + reach : HUGE_VAL;
  const double goal = c.solver.free_flight ? c.goal.radius_cm + c.body.radius_cm + reach : HUGE_VAL;
  candidates_.clear();
  goal_candidates_.clear();
  // sweep along x: only bodies closer than `pair` in x can be closer than it at all
  sortByX();
  for (int k = 0; k < n; ++k) {
    const int i = order_[k];
    const BodyState& a = state_[i];
    const double gx = a.x - c.goal.x_cm, gy = a.y - c.goal.y_cm;
    if (gx * gx + gy * gy < goal * goal) goal_candidates_.push_back(i);
    for (int l = k + 1; l < n && state_[order_[l]].x - a.x < pair; ++l) {
      const int j = order_[l];
      const double dx = a.x - state_[j].x, dy = a.y - state_[j].y;
      if (dx * dx + dy * dy < pair * pair) candidates_.emplace_back(i, j);
    }
  }
  if (c.contacts == ContactSolver::kEnki) {
    // Enki's order of the pairs: by the first body made, then the second
    for (auto& [i, j] : candidates_)
      if (j < i) std::swap(i, j);
    std::sort(candidates_.begin(), candidates_.end());
    std::sort(goal_candidates_.begin(), goal_candidates_.end());
  }
  candidate_speed_bound_ = bound;
  steps_since_candidates_ = 0;
  candidates_jumped_ = false;
}

void World::sortByX() {
  // insertion sort: between control periods the order barely changes
  const int n = bodyCount();
  if (static_cast<int>(order_.size()) != n) {
    order_.resize(n);
    for (int i = 0; i < n; ++i) order_[i] = i;
  }
  for (int k = 1; k < n; ++k) {
    const int i = order_[k];
    const double x = state_[i].x;
    int l = k - 1;
    for (; l >= 0 && state_[order_[l]].x > x; --l) order_[l + 1] = order_[l];
    order_[l + 1] = i;
  }
  // the same order split into shepherds and elements, and where each element is
  shepherd_order_.clear();
  element_order_.clear();
  element_rank_.resize(static_cast<std::size_t>(n - shepherds_));
  for (int i : order_) {
    if (i < shepherds_) {
      shepherd_order_.push_back(i);
    } else {
      element_rank_[static_cast<std::size_t>(i - shepherds_)] = static_cast<int>(element_order_.size());
      element_order_.push_back(i);
    }
  }
}

void World::engage(int body) {
  BodyState& s = state_[body];
  b2Body* b = bodies_[body];
  b->SetTransform(toBox2d(s.x, s.y), 0.0f);
  b->SetEnabled(true);
  b->SetLinearVelocity(toBox2d(s.vx, s.vy));
  b->SetAwake(true);
  s.engaged = true;
  ++engaged_count_;
}

void World::release(int body) {
  bodies_[body]->SetEnabled(false);
  state_[body].engaged = false;
  --engaged_count_;
}

double World::updateCandidates() {
  const double fastest = fastestSpeed();
  // a new control period, a jump, or a body faster than the candidates were found for
  if (candidates_jumped_ || steps_since_candidates_ < 0 || steps_since_candidates_ >= config_.stepsPerControl() ||
      fastest > candidate_speed_bound_) {
    if (!candidates_jumped_ && steps_since_candidates_ > 0 && fastest > candidate_speed_bound_) ++speed_rebuilds_;
    refreshCandidates(fastest);
  }
  ++steps_since_candidates_;
  return fastest;
}

void World::updateEngagement(double fastest) {
  const WorldConfig& c = config_;
  const double gap = engageGap(fastest, c.physics_dt_s);
  const double touch = 2.0 * c.body.radius_cm;
  const double in_pair = touch + gap, out_pair = in_pair + kReleaseCm;
  const double in_goal = c.goal.radius_cm + c.body.radius_cm + gap, out_goal = in_goal + kReleaseCm;
  std::fill(near_.begin(), near_.end(), kApart);
  const double in_goal2 = in_goal * in_goal, out_goal2 = out_goal * out_goal;
  for (int i : goal_candidates_) {
    const double gx = state_[i].x - c.goal.x_cm, gy = state_[i].y - c.goal.y_cm;
    const double d2 = gx * gx + gy * gy;
    if (d2 < out_goal2) near_[i] = d2 < in_goal2 ? kWithinEngage : kWithinRelease;
  }
  const double in2 = in_pair * in_pair, out2 = out_pair * out_pair, touch2 = touch * touch;
  for (const auto& [i, j] : candidates_) {
    const BodyState& a = state_[i];
    const BodyState& b = state_[j];
    const double dx = a.x - b.x, dy = a.y - b.y;
    const double d2 = dx * dx + dy * dy;
    if (d2 >= out2) continue;  // most candidates, most of the time
    const Reach level = d2 < in2 ? kWithinEngage : kWithinRelease;
    near_[i] = std::max(near_[i], level);
    near_[j] = std::max(near_[j], level);
    if (d2 < touch2 && (!a.engaged || !b.engaged)) ++missed_contacts_;  // overlapping, one unseen
  }
  const int n = bodyCount();
  if (!c.solver.free_flight)
    for (Reach& level : near_) level = std::max(level, kWithinEngage);
  for (int i = 0; i < n; ++i) {
    if (!state_[i].engaged && near_[i] >= kWithinEngage) engage(i);
    else if (state_[i].engaged && near_[i] == kApart) release(i);
  }
}

// One physics step, in Enki's order (docs/model.md §10): the robots' speeds are set from
// their wheels and the ground slows the passive elements; every body moves with the speed
// it has; then the contacts are resolved on the moved positions. kEnki: pair after pair,
// each moved apart and given its impulse at once, then the goal object. kBox2d: Box2D,
// given the moved positions, finds the contacts and resolves their collision impulses on
// the speeds (its own position update is not used); then bodies that overlap are moved
// apart by their mass ratio, and out of the goal object.
void World::physicsStep() {
  const WorldConfig& c = config_;
  const double dt = c.physics_dt_s;
  const double fastest = updateCandidates();
  const bool box2d = c.contacts == ContactSolver::kBox2d;
  if (box2d) updateEngagement(fastest);
  const int n = bodyCount();
  body_steps_ += n;
  engaged_body_steps_ += engaged_count_;
  setRobotVelocities();
  applyPassiveFriction(dt);
  moveBodies(dt);
  if (!box2d) {
    resolveContactsAsEnki();
  } else if (engaged_count_ > 0) {
    for (int i = 0; i < n; ++i) {
      const BodyState& s = state_[i];
      if (!s.engaged) continue;
      b2Body* b = bodies_[i];
      b->SetTransform(toBox2d(s.x, s.y), 0.0f);
      b->SetLinearVelocity(toBox2d(s.vx, s.vy));
    }
    world_->Step(static_cast<float>(dt), c.solver.velocity_iterations, c.solver.position_iterations);
    takeCollisionSpeeds();
    deinterlace();
  }
}

void World::setRobotVelocities() {
  // robots do not slip: their velocity is set before every step, along the mid-step
  // heading theta + omega dt / 2 (Enki); a collision's impulse on it is dropped
  const int robots = shepherds_ + active_;
  for (int i = 0; i < robots; ++i) {
    const Drive& d = drive_[i];
    BodyState& s = state_[i];
    const double hc = s.cos_h * d.cos_half - s.sin_h * d.sin_half;
    const double hs = s.sin_h * d.cos_half + s.cos_h * d.sin_half;
    s.vx = d.forward_cm_s * hc;
    s.vy = d.forward_cm_s * hs;
  }
}

void World::applyPassiveFriction(double dt) {
  const WorldConfig& c = config_;
  const int robots = shepherds_ + active_;
  const int n = bodyCount();
  // passive elements: Enki's ground friction, a capped impulse each step (docs/model.md §3)
  // that stops a body rather than reversing it, then the viscous damping
  const double dv = c.passive.mu * kEnkiGravity * dt;
  const double damp = 1.0 / (1.0 + dt * c.passive.viscous_per_s);
  for (int i = robots; i < n; ++i) {
    BodyState& s = state_[i];
    if (s.omega != 0) s.omega = std::abs(s.omega) <= dv ? 0.0 : s.omega - std::copysign(dv, s.omega);
    s.omega *= damp;
    const double speed2 = s.vx * s.vx + s.vy * s.vy;
    if (speed2 > 0) {
      const double speed = std::sqrt(speed2);
      const double keep = speed <= dv ? 0.0 : damp * (speed - dv) / speed;
      s.vx *= keep;
      s.vy *= keep;
    }
  }
}

void World::moveBodies(double dt) {
  const int robots = shepherds_ + active_;
  const int n = bodyCount();
  // every body moves with the speed it has now, in Box2D or not (Enki: pos += speed dt)
  for (int i = 0; i < n; ++i) {
    BodyState& s = state_[i];
    s.x += dt * s.vx;
    s.y += dt * s.vy;
    if (s.omega != 0) {
      // the heading turns by omega dt; robots keep its unit vector exactly by rotation
      s.heading += dt * s.omega;
      if (i >= robots) {
        s.cos_h = std::cos(s.heading);
        s.sin_h = std::sin(s.heading);
      } else {
        const Drive& d = drive_[i];
        const double c2 = d.cos_half * d.cos_half - d.sin_half * d.sin_half;  // cos(omega dt)
        const double s2 = 2.0 * d.sin_half * d.cos_half;                      // sin(omega dt)
        const double hc = s.cos_h * c2 - s.sin_h * s2;
        s.sin_h = s.sin_h * c2 + s.cos_h * s2;
        s.cos_h = hc;
      }
    }
  }
}

void World::takeCollisionSpeeds() {
  // the passive elements in Box2D leave the step with the speeds its collision impulses
  // gave them; a robot's speed is set from its wheels again before the next step, so the
  // impulse on it is dropped, as in Enki
  // (only the change Box2D made is taken, so that a body that touched nothing keeps its
  // speed in double precision, in Box2D or not)
  const int n = bodyCount();
  for (int i = shepherds_ + active_; i < n; ++i) {
    BodyState& s = state_[i];
    if (!s.engaged) continue;
    const b2Vec2 v = bodies_[i]->GetLinearVelocity();
    const b2Vec2 sent = toBox2d(s.vx, s.vy);
    s.vx += (v.x - sent.x) * kCmPerUnit;
    s.vy += (v.y - sent.y) * kCmPerUnit;
  }
}

namespace {
// Enki's deinterlace of two mobile bodies: if they overlap, moved apart along the line of
// their centres, half the overlap each (equal masses), and true with the unit normal from
// b to a; false if they do not overlap.
template <class Body>
bool moveApart(Body& a, Body& b, double touch, double& nx, double& ny) {
  const double dx = a.x - b.x, dy = a.y - b.y;
  const double d2 = dx * dx + dy * dy;
  if (d2 >= touch * touch || d2 <= 0) return false;
  const double d = std::sqrt(d2);
  const double half = 0.5 * (touch - d) / d;
  a.x += half * dx;
  a.y += half * dy;
  b.x -= half * dx;
  b.y -= half * dy;
  nx = dx / d;
  ny = dy / d;
  return true;
}

// A body that overlaps the goal object is moved out of it along the line of their centres
// (`out`: the two radii); true with the outward unit normal, false if it does not overlap.
template <class Body>
bool moveOutOfGoal(Body& a, const GoalConfig& goal, double out, double& nx, double& ny) {
  const double dx = a.x - goal.x_cm, dy = a.y - goal.y_cm;
  const double d2 = dx * dx + dy * dy;
  if (d2 >= out * out || d2 <= 0) return false;
  const double d = std::sqrt(d2);
  a.x = goal.x_cm + dx * out / d;
  a.y = goal.y_cm + dy * out / d;
  nx = dx / d;
  ny = dy / d;
  return true;
}
}  // namespace

void World::resolveContactsAsEnki() {
  // Enki's PhysicalObject::collideWithObject for circles without friction: the contact is
  // on the line of centres, so no torque. Equal masses (body.mass): each body takes half
  // the overlap and half the impulse. A robot's speed is set from its wheels again before
  // the next step, but within this pass its kick counts for the pairs after it, as in Enki.
  const WorldConfig& c = config_;
  const double touch = 2.0 * c.body.radius_cm;
  const double bounce = 1.0 + c.restitution.mobile;
  const double out = c.goal.radius_cm + c.body.radius_cm;
  const double goal_bounce = 1.0 + c.restitution.goal;
  double nx = 0, ny = 0;
  // Enki's order: the goal object first (it was made first), then the pairs in the order
  // the bodies were made (shepherds, active, passive), (i, j) for i < j
  for (int i : goal_candidates_) {
    BodyState& a = state_[i];
    if (!moveOutOfGoal(a, c.goal, out, nx, ny)) continue;
    // the goal object does not move (Enki: mass -1): the body alone bounces, if it approaches
    const double vn = a.vx * nx + a.vy * ny;
    if (vn < 0) {
      a.vx -= goal_bounce * vn * nx;
      a.vy -= goal_bounce * vn * ny;
    }
  }
  for (const auto& [i, j] : candidates_) {  // in Enki's order (refreshCandidates)
    BodyState& a = state_[i];
    BodyState& b = state_[j];
    if (!moveApart(a, b, touch, nx, ny)) continue;
    // v_ab . n < 0 when they approach; the impulse is applied either way (Enki)
    const double kick = -0.5 * bounce * ((a.vx - b.vx) * nx + (a.vy - b.vy) * ny);
    a.vx += kick * nx;
    a.vy += kick * ny;
    b.vx -= kick * nx;
    b.vy -= kick * ny;
  }
}

void World::deinterlace() {
  // Enki's deinterlace: two mobile bodies that overlap are moved apart along the line of
  // their centres by their mass ratio (equal masses: half the overlap each), one pair after
  // the other; then a body that overlaps the goal object is moved out of it
  const WorldConfig& c = config_;
  const double touch = 2.0 * c.body.radius_cm;
  // (a body it moves is woken: Box2D does not look again at contacts between sleeping bodies)
  auto wake = [&](int i) {
    if (state_[i].engaged) bodies_[i]->SetAwake(true);
  };
  double nx = 0, ny = 0;
  for (const auto& [i, j] : candidates_) {
    if (!moveApart(state_[i], state_[j], touch, nx, ny)) continue;
    wake(i);
    wake(j);
  }
  const double out = c.goal.radius_cm + c.body.radius_cm;
  for (int i : goal_candidates_)
    if (moveOutOfGoal(state_[i], c.goal, out, nx, ny)) wake(i);
}

}  // namespace herdlab
