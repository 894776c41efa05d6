// herdlab_enki: the model of docs/model.md (sections 1-5) simulated on Enki, the simulator
// of the published study, as an independent cross-check of herdlab's Box2D implementation.
// Nothing here is shared with simcore/: the bodies, contacts and friction are Enki's own
// (Debian's libenki-dev 1.6.99), the sensors, controllers and flight rule are written anew
// from the document, and the random numbers are std::mt19937_64's. Results agree with
// herdlab in distribution only, never bit for bit (bench/enki_compare.sh compares them).
//
//   herdlab_enki --controller A+P --shepherds 3 --active 0 --passive 10 --duration 1500
//                --trials 40 --seed 1 --mu 2.5 [--threads 2]
//     prints `trial,success,completion_time` per trial (completion empty if never)
//   herdlab_enki --push --mu 25
//     one robot at (0, 0) heading +x drives both wheels at full speed, without motor noise,
//     into a resting passive element at (2r + 0.6, 0); prints the element's mean speed over
//     t in [1 s, 5 s] (and the robot's)
//
// How Enki is used, and what it does:
// - World() without arguments has no walls: an unbounded plane.
// - World::step(dt, n) runs n physics substeps of dt/n and only then every object's
//   controlStep(dt), which is where a DifferentialWheeled turns leftSpeed/rightSpeed into the
//   velocity that its applyForces() sets before every substep (along the heading turned by
//   half a substep at the angular speed of the substep before). Called as is, new wheel
//   speeds would drive the physics one control period late; so each control tick sets the
//   speeds and calls the robot's controlStep() itself (public in DifferentialWheeled), then
//   World::step(0.1, 10). The controlStep that World::step makes at the end latches the
//   same speeds again (Enki's own motor noise is 0), which changes nothing.
// - A contact between two mobile bodies first moves both apart along the centre line by
//   the overlap in the inverse ratio of their masses (half each here), then applies the
//   impulse -(1 + 0.81) (v_ab . n) / (1/m_a + 1/m_b) whether they approach or not: two
//   overlapping bodies that already separate are pulled together again. Against the goal
//   (mass -1) the mobile body alone is moved out, and bounces with its own elasticity (0.9)
//   only if it approaches.
// - Passive friction is Enki's PhysicalObject::applyForces: the speed drops by
//   mu * 9.81 * dt per substep, to exactly zero rather than reversing, and is damped by
//   0.01 * speed; robots override applyForces, so nothing slows them but contacts.
// - Enki keeps global state (its FastRandom, which DifferentialWheeled::controlStep draws
//   from even with no noise, and the counter of object ids), so trials cannot run on
//   threads; --threads N forks N worker processes instead. Objects are collided in the
//   order of their addresses (a std::set of pointers): see Arena.
#include <enki/PhysicalEngine.h>
#include <enki/robots/DifferentialWheeled.h>

#include <poll.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <iostream>
#include <map>
#include <memory>
#include <new>
#include <stdexcept>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace {

// ---------------------------------------------------------------------------------------
// The model's constants (docs/model.md sections 1-4), in cm, s, g
struct Model {
  double physics_dt = 0.01;
  int substeps = 10;  // control_dt = substeps * physics_dt = 0.1 s
  double goal_radius = 12.5;
  double goal_height = 10.0;  // taller than the bodies (sensing only: nothing hides it)
  double region_radius = 50.0;
  double radius = 3.7, height = 4.7, mass = 152.0;
  double wheel_base = 5.1, max_speed = 12.8, motor_noise = 0.05;
  double sensor_half_angle_deg = 2.5;
  // active elements (section 3)
  double k_el = 100, k_sh = 500, d_el = 10, d_sh = 50, c1 = 2.0, c2 = 1.3;
  double walk_sigma = 12.8;  // cm/s (section 9.1)
  double active_speed = 0.5;  // of max_speed
  // passive elements
  double mu = 2.5, viscous = 0.01;
  // Enki multiplies the two bodies' elasticities: 0.9 * 0.9 = 0.81 between mobile bodies;
  // against a static body (the goal) it takes the mobile body's own, 0.9
  double elasticity = 0.9, goal_elasticity = 0.9;
  double init_side = 300.0;

  double controlDt() const { return physics_dt * substeps; }
};

using Controller = std::array<double, 8>;  // (vl, vr) for readings I = 0, 1, 2, 3

// section 5
std::optional<Controller> controllerByName(const std::string& name) {
  static const std::map<std::string, Controller> presets = {
      {"A", {0.459, 0.983, 0.995, 0.161, 0.738, -0.958, -0.163, 0.948}},
      {"P", {0.997, 0.632, 0.925, 1.000, -0.996, -1.000, 0.995, 0.703}},
      {"A+P", {0.592, 0.939, 1.000, 0.917, 0.729, -0.998, 0.794, 0.983}},
  };
  if (auto it = presets.find(name); it != presets.end()) return it->second;
  // eight comma-separated numbers in [-1, 1]
  Controller c{};
  std::stringstream ss(name);
  std::string item;
  std::size_t k = 0;
  while (std::getline(ss, item, ',')) {
    if (k == c.size()) return std::nullopt;
    try {
      std::size_t used = 0;
      c[k] = std::stod(item, &used);
      if (used != item.size() || !(c[k] >= -1.0 && c[k] <= 1.0)) return std::nullopt;
    } catch (...) {
      return std::nullopt;
    }
    ++k;
  }
  if (k != c.size()) return std::nullopt;
  return c;
}

// ---------------------------------------------------------------------------------------
// Bodies

// An e-puck: Enki's differential drive with its own motor noise off (ours is drawn per
// control step and applied before the speeds are handed over)
class Puck : public Enki::DifferentialWheeled {
 public:
  explicit Puck(const Model& m) : Enki::DifferentialWheeled(m.wheel_base, m.max_speed, 0.0) {
    setCylindric(m.radius, m.height, m.mass);
    collisionElasticity = m.elasticity;
  }
  // hand wheel speeds (cm/s) over now: they drive the very next physics substep
  void drive(double left, double right, double control_dt) {
    leftSpeed = left;
    rightSpeed = right;
    Enki::DifferentialWheeled::controlStep(control_dt);
  }
};

// Enki keeps a world's objects in a std::set of pointers and collides them in that order,
// so their addresses decide the order in which contacts are resolved. Objects allocated with
// `new` land wherever the heap has room after the trials before, and a trial would then
// depend on which trials the same process ran before it (and so on --threads). The arena
// puts one trial's objects at increasing addresses in the order they are created.
class Arena {
 public:
  static std::size_t slot(std::size_t bytes) {
    const std::size_t a = alignof(std::max_align_t);
    return (bytes + a - 1) / a * a;
  }
  Arena() = default;
  Arena(const Arena&) = delete;
  Arena& operator=(const Arena&) = delete;
  ~Arena() {
    for (auto it = objects_.rbegin(); it != objects_.rend(); ++it) (*it)->~PhysicalObject();
  }
  void reserve(std::size_t bytes) {
    size_ = bytes;
    storage_ = std::make_unique<std::max_align_t[]>(slot(bytes) / sizeof(std::max_align_t));
  }
  template <class T, class... Args>
  T* make(Args&&... args) {
    if (used_ + slot(sizeof(T)) > size_) throw std::logic_error("arena too small");
    T* o = new (reinterpret_cast<std::byte*>(storage_.get()) + used_) T(std::forward<Args>(args)...);
    used_ += slot(sizeof(T));
    objects_.push_back(o);
    return o;
  }

 private:
  std::unique_ptr<std::max_align_t[]> storage_;
  std::size_t size_ = 0, used_ = 0;
  std::vector<Enki::PhysicalObject*> objects_;
};

struct Vec {
  double x = 0, y = 0;
};

enum class Kind { kShepherd, kActive, kPassive, kGoal };

struct Disk {
  Vec c;
  double r;
  Kind kind;
};

// ---------------------------------------------------------------------------------------
// Sensors (section 2): is the disk seen from p along the unit heading h, within +-a of it?
// Returns its distance (centre distance - radius; where an ideal ray enters it) if so.
struct Cone {
  bool ray;
  double cos_a, sin_a;
  explicit Cone(double half_angle_deg)
      : ray(half_angle_deg <= 0.0),
        cos_a(std::cos(half_angle_deg * M_PI / 180.0)),
        sin_a(std::sin(half_angle_deg * M_PI / 180.0)) {}

  std::optional<double> seen(Vec p, Vec h, const Disk& d) const {
    const double dx = d.c.x - p.x, dy = d.c.y - p.y;
    const double along = dx * h.x + dy * h.y;
    const double side = h.x * dy - h.y * dx;  // > 0: the centre lies to the left
    const double dist = std::hypot(dx, dy);
    if (ray) {
      if (along <= 0.0 || std::abs(side) > d.r) return std::nullopt;
      return along - std::sqrt(d.r * d.r - side * side);
    }
    // the centre inside the cone
    if (along > 0.0 && std::abs(side) * cos_a <= along * sin_a) return dist - d.r;
    // else the disk must reach the boundary ray on its side (the other one is farther)
    const double s = side >= 0.0 ? 1.0 : -1.0;
    const double bx = h.x * cos_a - s * h.y * sin_a, by = h.y * cos_a + s * h.x * sin_a;
    const double t = dx * bx + dy * by;
    const double off = t > 0.0 ? std::abs(bx * dy - by * dx) : dist;
    if (off <= d.r) return dist - d.r;
    return std::nullopt;
  }
};

// ---------------------------------------------------------------------------------------
// One trial

struct TrialOutcome {
  double success = 0;
  std::optional<double> completion_time;
  bool diverged = false;
};

class Trial {
 public:
  Trial(const Model& m, const Controller& ctl, int shepherds, int active, int passive, std::uint64_t seed,
        std::uint64_t trial)
      : m_(m), ctl_(ctl), cone_(m.sensor_half_angle_deg) {
    std::seed_seq seq{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32),
                      static_cast<std::uint32_t>(trial), static_cast<std::uint32_t>(trial >> 32)};
    rng_.seed(seq);
    world_ = std::make_unique<Enki::World>();  // no walls
    world_->takeObjectOwnership = false;       // the arena holds them
    const auto count = static_cast<std::size_t>(shepherds + active), plain = static_cast<std::size_t>(passive + 1);
    arena_.reserve(count * Arena::slot(sizeof(Puck)) + plain * Arena::slot(sizeof(Enki::PhysicalObject)));
    goal_ = arena_.make<Enki::PhysicalObject>();
    goal_->setCylindric(m.goal_radius, m.goal_height, -1.0);  // static: infinite mass
    goal_->collisionElasticity = m.goal_elasticity;
    goal_->pos = Enki::Point(0.0, 0.0);
    world_->addObject(goal_);
    for (int i = 0; i < shepherds; ++i) shepherds_.push_back(addPuck());
    for (int i = 0; i < active; ++i) active_.push_back(addPuck());
    for (int i = 0; i < passive; ++i) {
      auto* o = arena_.make<Enki::PhysicalObject>();
      o->setCylindric(m.radius, m.height, m.mass);
      o->collisionElasticity = m.elasticity;
      o->dryFrictionCoefficient = m.mu;  // Enki: deceleration mu * 9.81 (cm/s^2 here)
      o->viscousFrictionCoefficient = m.viscous;
      o->viscousMomentFrictionCoefficient = m.viscous;
      world_->addObject(o);
      passive_.push_back(o);
    }
    elements_.insert(elements_.end(), active_.begin(), active_.end());
    elements_.insert(elements_.end(), passive_.begin(), passive_.end());
    place();
  }

  TrialOutcome run(double duration) {
    const long ticks = std::lround(duration / m_.controlDt());
    TrialOutcome out;
    if (allInside()) out.completion_time = 0.0;
    for (long k = 0; k < ticks; ++k) {
      controlTick();
      world_->step(m_.controlDt(), static_cast<unsigned>(m_.substeps));
      const double t = std::round(static_cast<double>(k + 1) * m_.controlDt() * 1e6) / 1e6;
      if (!out.completion_time && allInside()) out.completion_time = t;
      if ((k + 1) % 10 == 0 && !finite()) {
        out.diverged = true;
        out.completion_time.reset();
        return out;
      }
    }
    int inside = 0;
    for (const Enki::PhysicalObject* e : elements_) inside += isInside(*e);
    out.success = static_cast<double>(inside) / static_cast<double>(elements_.size());
    return out;
  }

 private:
  Puck* addPuck() {
    auto* p = arena_.make<Puck>(m_);
    world_->addObject(p);
    return p;
  }

  double uniform(double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng_); }
  double normal(double sd) { return sd > 0 ? std::normal_distribution<double>(0.0, sd)(rng_) : 0.0; }

  // section 4: one body after another, uniformly in the square around the goal, by rejection
  void place() {
    std::vector<Enki::PhysicalObject*> order;
    order.insert(order.end(), shepherds_.begin(), shepherds_.end());
    order.insert(order.end(), elements_.begin(), elements_.end());
    std::vector<Vec> placed;
    const double min_goal = m_.goal_radius + m_.radius, min_body = 2 * m_.radius;
    for (Enki::PhysicalObject* o : order) {
      for (long attempt = 0;; ++attempt) {
        if (attempt == 1000000) throw std::runtime_error("could not place the bodies without overlap");
        const Vec p{uniform(-0.5, 0.5) * m_.init_side, uniform(-0.5, 0.5) * m_.init_side};
        if (std::hypot(p.x, p.y) < min_goal) continue;
        bool free = true;
        for (const Vec& q : placed)
          if (std::hypot(p.x - q.x, p.y - q.y) < min_body) {
            free = false;
            break;
          }
        if (!free) continue;
        placed.push_back(p);
        o->pos = Enki::Point(p.x, p.y);
        o->angle = uniform(-M_PI, M_PI);
        break;
      }
    }
  }

  bool isInside(const Enki::PhysicalObject& o) const {
    return std::hypot(o.pos.x, o.pos.y) <= m_.region_radius;
  }
  bool allInside() const {
    for (const Enki::PhysicalObject* e : elements_)
      if (!isInside(*e)) return false;
    return true;
  }
  bool finite() const {
    for (const Enki::PhysicalObject* o : world_->objects)
      if (!std::isfinite(o->pos.x) || !std::isfinite(o->pos.y)) return false;
    return true;
  }

  // sense, decide, actuate: every reading and force from the same positions
  void controlTick() {
    disks_.clear();
    for (const Puck* s : shepherds_) disks_.push_back({{s->pos.x, s->pos.y}, m_.radius, Kind::kShepherd});
    for (const Puck* a : active_) disks_.push_back({{a->pos.x, a->pos.y}, m_.radius, Kind::kActive});
    for (const Enki::PhysicalObject* p : passive_)
      disks_.push_back({{p->pos.x, p->pos.y}, m_.radius, Kind::kPassive});
    disks_.push_back({{goal_->pos.x, goal_->pos.y}, m_.goal_radius, Kind::kGoal});

    const double s = m_.max_speed;
    std::vector<std::array<double, 2>> wheels;
    wheels.reserve(shepherds_.size() + active_.size());
    for (std::size_t i = 0; i < shepherds_.size(); ++i) {
      const int reading = sense(i);
      double wl = ctl_[2 * static_cast<std::size_t>(reading)] * s;
      double wr = ctl_[2 * static_cast<std::size_t>(reading) + 1] * s;
      wl = std::clamp(wl * motorFactor(), -s, s);
      wr = std::clamp(wr * motorFactor(), -s, s);
      wheels.push_back({wl, wr});
    }
    const std::size_t first_active = shepherds_.size();
    const double limit = m_.active_speed * s;
    for (std::size_t i = 0; i < active_.size(); ++i) {
      const Disk& me = disks_[first_active + i];
      double fx = 0, fy = 0;  // the repulsion, world frame
      for (std::size_t j = 0; j + 1 < disks_.size(); ++j) {  // (the goal is last)
        if (j == first_active + i) continue;
        const bool shepherd = disks_[j].kind == Kind::kShepherd;
        const double dx = me.c.x - disks_[j].c.x, dy = me.c.y - disks_[j].c.y;  // from j to i
        const double d2 = dx * dx + dy * dy;
        const double range = shepherd ? m_.d_sh : m_.d_el;
        if (d2 >= range * range || d2 <= 0.0) continue;
        const double k = (shepherd ? m_.k_sh : m_.k_el) / (d2 * std::sqrt(d2));  // r^ / d^2
        fx += k * dx;
        fy += k * dy;
      }
      const double th = active_[i]->angle;
      const double hx = std::cos(th), hy = std::sin(th);
      const double fwd = fx * hx + fy * hy, left = -fx * hy + fy * hx;  // the element's frame
      // walk, motor noise, clamp (section 3, active.order walk-motor-clamp)
      double wl = m_.c1 * fwd - m_.c2 * left + normal(m_.walk_sigma);
      double wr = m_.c1 * fwd + m_.c2 * left + normal(m_.walk_sigma);
      wl = std::clamp(wl * motorFactor(), -limit, limit);
      wr = std::clamp(wr * motorFactor(), -limit, limit);
      wheels.push_back({wl, wr});
    }
    for (std::size_t i = 0; i < shepherds_.size(); ++i) shepherds_[i]->drive(wheels[i][0], wheels[i][1], m_.controlDt());
    for (std::size_t i = 0; i < active_.size(); ++i)
      active_[i]->drive(wheels[first_active + i][0], wheels[first_active + i][1], m_.controlDt());
  }

  double motorFactor() { return uniform(1.0 - m_.motor_noise, 1.0 + m_.motor_noise); }

  // shepherd i's reading I = e + 2g
  int sense(std::size_t i) {
    const Disk& me = disks_[i];
    const double th = shepherds_[i]->angle;
    const Vec h{std::cos(th), std::sin(th)};
    bool goal = false;
    double nearest = INFINITY;
    Kind nearest_kind = Kind::kShepherd;
    for (std::size_t j = 0; j < disks_.size(); ++j) {
      if (j == i) continue;
      const std::optional<double> d = cone_.seen(me.c, h, disks_[j]);
      if (!d) continue;
      if (disks_[j].kind == Kind::kGoal) goal = true;  // nothing hides the goal
      if (*d < nearest) {
        nearest = *d;
        nearest_kind = disks_[j].kind;
      }
    }
    const bool element = nearest < INFINITY && (nearest_kind == Kind::kActive || nearest_kind == Kind::kPassive);
    return (element ? 1 : 0) + (goal ? 2 : 0);
  }

  const Model& m_;
  Controller ctl_;
  Cone cone_;
  std::mt19937_64 rng_;
  Arena arena_;                         // every object of the world, in creation order
  std::unique_ptr<Enki::World> world_;  // (declared after the arena: destroyed before it)
  Enki::PhysicalObject* goal_ = nullptr;
  std::vector<Puck*> shepherds_, active_;
  std::vector<Enki::PhysicalObject*> passive_, elements_;
  std::vector<Disk> disks_;
};

// ---------------------------------------------------------------------------------------
// The push test: a robot driving at full speed into a resting passive element

void pushTest(const Model& m) {
  Enki::World world;  // no walls, no goal
  auto* robot = new Puck(m);
  robot->pos = Enki::Point(0.0, 0.0);
  robot->angle = 0.0;
  world.addObject(robot);
  auto* element = new Enki::PhysicalObject;
  element->setCylindric(m.radius, m.height, m.mass);
  element->collisionElasticity = m.elasticity;
  element->dryFrictionCoefficient = m.mu;
  element->viscousFrictionCoefficient = m.viscous;
  element->viscousMomentFrictionCoefficient = m.viscous;
  element->pos = Enki::Point(2 * m.radius + 0.6, 0.0);
  world.addObject(element);
  const long ticks = std::lround(5.0 / m.controlDt()), start = std::lround(1.0 / m.controlDt());
  double ex0 = 0, rx0 = 0;
  for (long k = 0; k < ticks; ++k) {
    if (k == start) {
      ex0 = element->pos.x;
      rx0 = robot->pos.x;
    }
    robot->drive(m.max_speed, m.max_speed, m.controlDt());
    world.step(m.controlDt(), static_cast<unsigned>(m.substeps));
  }
  const double span = static_cast<double>(ticks - start) * m.controlDt();
  std::printf("mu,element_speed,robot_speed\n%g,%.4f,%.4f\n", m.mu, (element->pos.x - ex0) / span,
              (robot->pos.x - rx0) / span);
}

// ---------------------------------------------------------------------------------------
// Trials, on worker processes

std::string formatOutcome(int trial, const TrialOutcome& o) {
  char line[96];
  if (o.completion_time)
    std::snprintf(line, sizeof line, "%d,%.6g,%.1f\n", trial, o.success, *o.completion_time);
  else
    std::snprintf(line, sizeof line, "%d,%.6g,\n", trial, o.success);
  return line;
}

struct Run {
  Controller controller;
  int shepherds, active, passive, trials;
  double duration;
  std::uint64_t seed;
};

std::string runTrials(const Model& m, const Run& r, int first, int stride) {
  std::string out;
  for (int i = first; i < r.trials; i += stride) {
    Trial trial(m, r.controller, r.shepherds, r.active, r.passive, r.seed, static_cast<std::uint64_t>(i));
    const TrialOutcome o = trial.run(r.duration);
    if (o.diverged) std::fprintf(stderr, "herdlab_enki: trial %d diverged (non-finite position)\n", i);
    out += formatOutcome(i, o);
  }
  return out;
}

int runAll(const Model& m, const Run& r, int workers) {
  workers = std::max(1, std::min(workers, r.trials));
  std::vector<std::string> chunks(static_cast<std::size_t>(workers));
  if (workers == 1) {
    chunks[0] = runTrials(m, r, 0, 1);
  } else {
    std::vector<pid_t> pids;
    std::vector<int> fds;
    std::cout.flush();
    std::fflush(nullptr);
    for (int w = 0; w < workers; ++w) {
      int fd[2];
      if (pipe(fd) != 0) throw std::runtime_error("pipe failed");
      const pid_t pid = fork();
      if (pid < 0) throw std::runtime_error("fork failed");
      if (pid == 0) {
        close(fd[0]);
        int status = 0;
        try {
          const std::string text = runTrials(m, r, w, workers);
          std::size_t done = 0;
          while (done < text.size()) {
            const ssize_t n = write(fd[1], text.data() + done, text.size() - done);
            if (n <= 0) break;
            done += static_cast<std::size_t>(n);
          }
        } catch (const std::exception& e) {
          std::fprintf(stderr, "herdlab_enki: %s\n", e.what());
          status = 1;
        }
        close(fd[1]);
        _exit(status);
      }
      close(fd[1]);
      pids.push_back(pid);
      fds.push_back(fd[0]);
    }
    // read every worker's pipe as it comes (so that none blocks on a full pipe)
    std::vector<pollfd> open;
    for (int fd : fds) open.push_back({fd, POLLIN, 0});
    std::size_t left = open.size();
    while (left > 0) {
      if (poll(open.data(), open.size(), -1) < 0) continue;
      for (std::size_t w = 0; w < open.size(); ++w) {
        if (open[w].fd < 0 || !(open[w].revents & (POLLIN | POLLHUP | POLLERR))) continue;
        char buf[4096];
        const ssize_t n = read(open[w].fd, buf, sizeof buf);
        if (n > 0) {
          chunks[w].append(buf, static_cast<std::size_t>(n));
        } else {
          close(open[w].fd);
          open[w].fd = -1;
          --left;
        }
      }
    }
    bool failed = false;
    for (pid_t pid : pids) {
      int status = 0;
      waitpid(pid, &status, 0);
      failed = failed || !WIFEXITED(status) || WEXITSTATUS(status) != 0;
    }
    if (failed) return 1;
  }
  // print in trial order
  std::vector<std::string> lines(static_cast<std::size_t>(r.trials));
  for (const std::string& chunk : chunks) {
    std::stringstream ss(chunk);
    std::string line;
    while (std::getline(ss, line)) lines[static_cast<std::size_t>(std::stoi(line))] = line;
  }
  std::cout << "trial,success,completion_time\n";
  for (const std::string& line : lines) std::cout << line << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"herdlab's model (docs/model.md) on Enki: one CSV line per trial, trial,success,completion_time"};
  Model m;
  std::string controller = "A+P";
  Run r{};
  r.shepherds = 3;
  r.active = 5;
  r.passive = 5;
  r.trials = 1;
  r.duration = 1500;
  r.seed = 1;
  int threads = 1;
  bool push = false;
  app.add_option("--controller", controller, "A, P, A+P or 8 comma-separated values vl0,vr0,...,vl3,vr3")
      ->capture_default_str();
  app.add_option("--shepherds", r.shepherds, "Number of shepherds m")->check(CLI::Range(1, 10000))->capture_default_str();
  app.add_option("--active", r.active, "Number of active elements n_a")->check(CLI::Range(0, 10000))->capture_default_str();
  app.add_option("--passive", r.passive, "Number of passive elements n_p")->check(CLI::Range(0, 10000))->capture_default_str();
  app.add_option("--duration", r.duration, "Simulated seconds per trial")->check(CLI::Range(0.1, 1e6))->capture_default_str();
  app.add_option("--trials", r.trials, "Number of trials")->check(CLI::Range(1, 1000000))->capture_default_str();
  app.add_option("--seed", r.seed, "Seed; trial i draws from std::mt19937_64 seeded by (seed, i)")->capture_default_str();
  app.add_option("--threads", threads, "Worker processes (Enki has global state, so not threads)")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  app.add_option("--mu", m.mu, "Passive elements' dry friction coefficient (Enki's, times 9.81)")
      ->check(CLI::Range(0.0, 1e4))
      ->capture_default_str();
  app.add_option("--walk-sigma", m.walk_sigma, "Active elements' random walk, cm/s per wheel")
      ->check(CLI::Range(0.0, 1e4))
      ->capture_default_str();
  app.add_option("--active-speed", m.active_speed, "Active elements' speed limit, fraction of 12.8 cm/s")
      ->check(CLI::Range(0.0, 100.0))
      ->capture_default_str();
  app.add_option("--sensor-half-angle", m.sensor_half_angle_deg, "Sensor half-width in degrees; 0 = ideal ray")
      ->check(CLI::Range(0.0, 45.0))
      ->capture_default_str();
  app.add_option("--init-side", m.init_side, "Side of the square initialisation region, cm")
      ->check(CLI::Range(1.0, 1e5))
      ->capture_default_str();
  app.add_flag("--push", push, "Push test instead of trials: prints the pushed element's mean speed over [1 s, 5 s]");
  CLI11_PARSE(app, argc, argv);

  if (push) {
    pushTest(m);
    return 0;
  }
  const std::optional<Controller> ctl = controllerByName(controller);
  if (!ctl) {
    std::cerr << "herdlab_enki: --controller must be A, P, A+P or 8 comma-separated values in [-1, 1]\n";
    return 2;
  }
  r.controller = *ctl;
  if (r.active + r.passive < 1) {
    std::cerr << "herdlab_enki: there must be at least one element (--active + --passive >= 1)\n";
    return 2;
  }
  const double ticks = std::round(r.duration / m.controlDt());
  if (std::abs(ticks * m.controlDt() - r.duration) > 1e-9 * std::max(1.0, r.duration)) {
    std::cerr << "herdlab_enki: --duration must be a whole number of control steps (0.1 s)\n";
    return 2;
  }
  // the same packing limit as herdlab (docs/model.md section 4)
  const double bodies = r.shepherds + r.active + r.passive;
  if (bodies * M_PI * m.radius * m.radius > 0.3 * m.init_side * m.init_side) {
    std::cerr << "herdlab_enki: the bodies cover more than 30 % of the initialisation region\n";
    return 2;
  }
  const auto t0 = std::chrono::steady_clock::now();
  int status = 0;
  try {
    status = runAll(m, r, threads);
  } catch (const std::exception& e) {
    std::cerr << "herdlab_enki: " << e.what() << "\n";
    return 1;
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::fprintf(stderr, "herdlab_enki: %d trials x %g s in %.1f s wall (%.2f s per trial, %d process%s)\n", r.trials,
               r.duration, wall, wall / r.trials, std::max(1, std::min(threads, r.trials)),
               std::min(threads, r.trials) > 1 ? "es" : "");
  return status;
}
