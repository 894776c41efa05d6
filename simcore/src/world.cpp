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
[[maybe_unused]] const int kTimerLinked = detail::box2dTimerDisabled();

// One active element's wheel from its force term, random walk, motor factor and limit
// (SPEC 3), in the order the world asks for.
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
  world_->SetAllowSleeping(config.solver.allow_sleeping);

  // the goal object: static cylinder, restitution 0.9
  b2BodyDef goal_def;
  goal_def.type = b2_staticBody;
  goal_def.position.Set(static_cast<float>(config.goal.x_cm), static_cast<float>(config.goal.y_cm));
  b2Body* goal = world_->CreateBody(&goal_def);
  b2CircleShape goal_shape;
  goal_shape.m_radius = static_cast<float>(config.goal.radius_cm);
  b2FixtureDef goal_fix;
  goal_fix.shape = &goal_shape;
  goal_fix.friction = 0.0f;
  goal_fix.restitution = static_cast<float>(config.restitution.goal);
  goal_fix.restitutionThreshold = static_cast<float>(kRestitutionThresholdCmS);
  goal->CreateFixture(&goal_fix);

  // the ground that passive elements rub against
  b2BodyDef ground_def;
  ground_ = world_->CreateBody(&ground_def);

  const int n = shepherds + active + passive;
  bodies_.reserve(n);
  kinds_.reserve(n);
  for (int i = 0; i < n; ++i) {
    const BodyKind k = i < shepherds ? BodyKind::kShepherd
                       : i < shepherds + active ? BodyKind::kActive
                                                : BodyKind::kPassive;
    kinds_.push_back(k);
    bodies_.push_back(createBody(k));
  }
  drive_.assign(n, Drive{});
  readings_.assign(shepherds, Reading{});
  disks_.resize(n + 1);
  disks_[n] = Disk{config.goal.x_cm, config.goal.y_cm, config.goal.radius_cm, BodyKind::kGoal};
  // park the bodies far apart on a line until they are placed
  for (int i = 0; i < n; ++i)
    setPose(i, Pose{config.goal.x_cm + 1e4 + 10.0 * config.body.radius_cm * i, config.goal.y_cm, 0});
}

World::~World() = default;

b2Body* World::createBody(BodyKind kind) {
  const WorldConfig& c = config_;
  b2BodyDef def;
  def.type = b2_dynamicBody;
  if (kind == BodyKind::kPassive) {
    def.linearDamping = static_cast<float>(c.passive.viscous_per_s);
    def.angularDamping = static_cast<float>(c.passive.viscous_per_s);
  }
  b2Body* body = world_->CreateBody(&def);
  b2CircleShape shape;
  shape.m_radius = static_cast<float>(c.body.radius_cm);
  b2FixtureDef fix;
  fix.shape = &shape;
  fix.density = static_cast<float>(c.body.mass_g / (M_PI * c.body.radius_cm * c.body.radius_cm));
  fix.friction = 0.0f;  // no tangential friction between bodies (Enki)
  fix.restitution = static_cast<float>(c.restitution.mobile);
  fix.restitutionThreshold = static_cast<float>(kRestitutionThresholdCmS);
  body->CreateFixture(&fix);
  if (kind == BodyKind::kPassive && c.passive.mu > 0) {
    // Enki's ground friction: a capped impulse against the ground (SPEC 3)
    b2FrictionJointDef jd;
    jd.bodyA = ground_;
    jd.bodyB = body;
    jd.localAnchorA.SetZero();
    jd.localAnchorB.SetZero();
    jd.maxForce = static_cast<float>(c.passive.mu * kEnkiGravity * body->GetMass());
    jd.maxTorque = static_cast<float>(c.passive.mu * kEnkiGravity * body->GetInertia());
    world_->CreateJoint(&jd);
  }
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
  bodies_[body]->SetTransform(b2Vec2(static_cast<float>(p.x), static_cast<float>(p.y)),
                              static_cast<float>(p.heading));
  bodies_[body]->SetAwake(true);
}

void World::setVelocity(int body, double vx, double vy, double omega) {
  bodies_[body]->SetLinearVelocity(b2Vec2(static_cast<float>(vx), static_cast<float>(vy)));
  bodies_[body]->SetAngularVelocity(static_cast<float>(omega));
}

Pose World::pose(int body) const {
  const b2Transform& t = bodies_[body]->GetTransform();
  return Pose{t.p.x, t.p.y, bodies_[body]->GetAngle()};
}

Vec2d World::velocity(int body) const {
  const b2Vec2 v = bodies_[body]->GetLinearVelocity();
  return Vec2d{v.x, v.y};
}

double World::angularVelocity(int body) const { return bodies_[body]->GetAngularVelocity(); }

void World::elementPositions(std::vector<Vec2d>& out) const {
  out.resize(elementCount());
  for (int j = 0; j < elementCount(); ++j) {
    const b2Vec2& p = bodies_[shepherds_ + j]->GetPosition();
    out[j] = Vec2d{p.x, p.y};
  }
}

void World::refreshDisks() const {
  const double r = config_.body.radius_cm;
  for (int i = 0; i < bodyCount(); ++i) {
    const b2Vec2& p = bodies_[i]->GetPosition();
    disks_[i] = Disk{p.x, p.y, r, kinds_[i]};
  }
}

Reading World::trueReading(int shepherd) const {
  refreshDisks();
  const b2Rot& q = bodies_[shepherd]->GetTransform().q;
  const Disk& me = disks_[shepherd];
  return sensors_.sense(me.x, me.y, q.c, q.s, disks_, shepherd);
}

void World::setWheels(int body, double wl, double wr) {
  Drive& d = drive_[body];
  d.wheels = WheelSpeeds{wl, wr};
  // differential drive (SPEC 2): forward (wl + wr)/2, omega = (wr - wl)/L
  d.forward_cm_s = 0.5 * (wl + wr);
  d.omega_rad_s = (wr - wl) / config_.wheel_base_cm;
  const double half = 0.5 * d.omega_rad_s * config_.physics_dt_s;
  d.cos_half = std::cos(half);
  d.sin_half = std::sin(half);
}

void World::controlTick(const Controller& controller) {
  const WorldConfig& c = config_;
  const double s = c.max_wheel_speed_cm_s;
  const double mn = c.motor_noise;
  const bool noisy = c.sensor_noise.any();
  refreshDisks();

  // shepherds: sense, look up the controller, motor noise, clamp to [-s, s]
  for (int i = 0; i < shepherds_; ++i) {
    const b2Rot& q = bodies_[i]->GetTransform().q;
    Reading rd = sensors_.sense(disks_[i].x, disks_[i].y, q.c, q.s, disks_, i);
    if (noisy) rd = applySensorNoise(rd, c.sensor_noise, sensor_rng_);
    readings_[i] = rd;
    const int I = rd.value();
    double wl = controller[2 * I] * s * motor_rng_.uniform(1.0 - mn, 1.0 + mn);
    double wr = controller[2 * I + 1] * s * motor_rng_.uniform(1.0 - mn, 1.0 + mn);
    setWheels(i, std::clamp(wl, -s, s), std::clamp(wr, -s, s));
  }

  // active elements: flee (SPEC 3), in the element's own frame
  const double limit = c.active.speed * s;
  const double d_el2 = c.active.d_el_cm * c.active.d_el_cm;
  const double d_sh2 = c.active.d_sh_cm * c.active.d_sh_cm;
  const int n = bodyCount();
  for (int i = shepherds_; i < shepherds_ + active_; ++i) {
    const Disk& me = disks_[i];
    double fx = 0, fy = 0;
    for (int j = 0; j < n; ++j) {
      if (j == i) continue;
      const double dx = me.x - disks_[j].x, dy = me.y - disks_[j].y;  // from j to i
      const double d2 = dx * dx + dy * dy;
      const bool shepherd = j < shepherds_;
      if (d2 <= 0 || d2 > (shepherd ? d_sh2 : d_el2)) continue;
      // k * r_hat / d^2 = k * (x_i - x_j) / d^3
      const double w = (shepherd ? c.active.k_sh : c.active.k_el) / (d2 * std::sqrt(d2));
      fx += w * dx;
      fy += w * dy;
    }
    const b2Rot& q = bodies_[i]->GetTransform().q;
    const double f_fwd = fx * q.c + fy * q.s;    // along the heading
    const double f_left = -fx * q.s + fy * q.c;  // to the element's left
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
}

void World::physicsStep() {
  // robots do not slip: their velocity is set before every step, along the mid-step
  // heading theta + omega dt / 2 (Enki); contacts act on it within the step
  const int robots = shepherds_ + active_;
  for (int i = 0; i < robots; ++i) {
    const Drive& d = drive_[i];
    b2Body* b = bodies_[i];
    const b2Rot& q = b->GetTransform().q;
    const double hc = q.c * d.cos_half - q.s * d.sin_half;
    const double hs = q.s * d.cos_half + q.c * d.sin_half;
    b->SetLinearVelocity(b2Vec2(static_cast<float>(d.forward_cm_s * hc),
                                static_cast<float>(d.forward_cm_s * hs)));
    b->SetAngularVelocity(static_cast<float>(d.omega_rad_s));
  }
  world_->Step(static_cast<float>(config_.physics_dt_s), config_.solver.velocity_iterations,
               config_.solver.position_iterations);
}

}  // namespace herdlab
