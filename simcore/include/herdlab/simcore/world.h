// docs/model.md §1–3: the shepherding world in Box2D 2.4, in centimetres.
//
// Bodies are indexed shepherds first, then active elements, then passive elements. The
// world owns one Box2D world and the per-trial random streams (docs/model.md §8); it reads its
// WorldConfig and never changes it.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "herdlab/simcore/config.h"
#include "herdlab/simcore/controller.h"
#include "herdlab/simcore/rng.h"
#include "herdlab/simcore/sensors.h"

class b2World;
class b2Body;

namespace herdlab {

struct Pose {
  double x = 0, y = 0;   // cm
  double heading = 0;    // rad, counter-clockwise from +x
};

struct WheelSpeeds {
  double left_cm_s = 0, right_cm_s = 0;
};

class World {
 public:
  // The goal object, and m + n_a + n_p bodies parked far apart (call placeRandomly() or
  // setPose()). `trial_seed` seeds the four streams of docs/model.md §8.
  World(const WorldConfig& config, int shepherds, int active, int passive,
        std::uint64_t trial_seed);
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  // docs/model.md §4: every body uniformly at random in the initialisation region, overlapping
  // nothing, with a uniform heading; from the initial-state stream. False if some body
  // could not be placed (the region is too crowded).
  bool placeRandomly();
  void setPose(int body, Pose p);
  // Sets a body's velocity (a passive element's, to test friction; a robot's is
  // overwritten at every physics step).
  void setVelocity(int body, double vx_cm_s, double vy_cm_s, double omega_rad_s = 0);

  // One control tick, in the order of docs/model.md §2: read the sensors, pick the wheel speeds, draw
  // the motor noise. The new speeds drive the very next physics step.
  void controlTick(const Controller& controller);
  // One physics step in Enki's order (docs/model.md §10): robots' velocities set from their
  // wheels (no slip) and the passive elements slowed by the ground, every body moved, Box2D's
  // collision impulses on the speeds, overlapping bodies moved apart.
  void physicsStep();

  int bodyCount() const { return static_cast<int>(kinds_.size()); }
  int shepherdCount() const { return shepherds_; }
  int activeCount() const { return active_; }
  int passiveCount() const { return passive_; }
  int elementCount() const { return active_ + passive_; }
  BodyKind kind(int body) const { return kinds_[body]; }
  const WorldConfig& config() const { return config_; }

  Pose pose(int body) const;
  Vec2d velocity(int body) const;
  double angularVelocity(int body) const;
  // Element positions, in body order (active then passive).
  void elementPositions(std::vector<Vec2d>& out) const;
  // The true reading of a shepherd's sensors in the current state.
  Reading trueReading(int shepherd) const;
  // The (noisy) readings of the last control tick, one per shepherd.
  const std::vector<Reading>& readings() const { return readings_; }
  // The wheel speeds chosen at the last control tick (robots only; cm/s).
  WheelSpeeds wheels(int body) const { return drive_[body].wheels; }

 private:
  struct Drive {
    WheelSpeeds wheels;
    double forward_cm_s = 0, omega_rad_s = 0;
    double cos_half = 1, sin_half = 0;  // rotation by omega * dt / 2 (mid-step heading)
  };
  // Every body's state, kept here in double precision; Box2D holds a body only while it
  // is engaged, i.e. may touch another body or the goal within the next physics step.
  // Every body moves here (x += v dt, with the passive elements' friction and damping);
  // Box2D computes the collision impulses of the engaged ones only, so that a body that
  // cannot touch anything costs a fraction of one in Box2D (docs: performance). Box2D's bodies have a fixed rotation: circles without
  // friction never exert torque on each other, so each heading is integrated here.
  struct BodyState {
    double x = 0, y = 0;            // cm
    double heading = 0;             // rad
    double cos_h = 1, sin_h = 0;    // the heading as a unit vector (robots; others lazily)
    double vx = 0, vy = 0;          // cm/s
    double omega = 0;               // rad/s
    bool engaged = false;           // in Box2D this step
  };
  void refreshDisks() const;
  void setWheels(int body, double wl, double wr);
  b2Body* createBody();
  // The pairs that can touch within the control period (found at its first step, and
  // again when a body outruns the speed they were found for). Returns the fastest body's speed.
  double updateCandidates();
  // Which bodies Box2D must hold for the next step (ContactSolver::kBox2d), given the
  // fastest body's speed; moves bodies in and out of Box2D.
  void updateEngagement(double fastest);
  // the pieces of physicsStep, in order (Box2D steps after moveBodies)
  void setRobotVelocities();
  void applyPassiveFriction(double dt);
  void moveBodies(double dt);
  void takeCollisionSpeeds();
  void deinterlace();
  // ContactSolver::kEnki: every overlapping pair, then the goal object (see config.h)
  void resolveContactsAsEnki();
  void refreshCandidates(double fastest);
  void engage(int body);
  // order_: the bodies sorted by x; shepherd_order_ and element_order_ the same split by
  // kind, element_rank_[i - m]: where element i is in element_order_
  void sortByX();
  void release(int body);
  double fastestSpeed() const;

  const WorldConfig& config_;
  int shepherds_, active_, passive_;
  std::unique_ptr<b2World> world_;
  std::vector<b2Body*> bodies_;
  std::vector<BodyKind> kinds_;
  std::vector<Drive> drive_;
  std::vector<BodyState> state_;
  std::vector<Reading> readings_;
  mutable std::vector<Disk> disks_;  // bodies then the goal, as the sensors see them
  SensorGeometry sensors_;
  Rng init_rng_, motor_rng_, element_rng_, sensor_rng_;
  // pairs of bodies that may come within reach of each other in this control period,
  // and bodies that may reach the goal; rebuilt every control period
  std::vector<std::pair<int, int>> candidates_;  // kEnki: in Enki's order, the first body made first
  std::vector<int> goal_candidates_;
  int steps_since_candidates_ = -1;  // -1: rebuild before the next step
  bool candidates_jumped_ = true;    // a pose or speed was set: rebuild, and do not
                                     // count pairs that jumped into reach as missed
  double robot_speed_bound_ = 0;     // the fastest wheel of this control period, cm/s
  double candidate_speed_bound_ = 0; // the speed the candidates were found for, cm/s
  int engaged_count_ = 0;
  // How near a body is to something (another body or the goal) at the start of a step,
  // ordered so that the nearest of several wins (std::max)
  enum Reach : std::uint8_t {
    kApart = 0,        // farther than the release gap: it leaves Box2D
    kWithinRelease,    // within the release gap: it stays as it is
    kWithinEngage,     // within the engage gap: Box2D takes it
  };
  std::vector<Reach> near_;          // scratch: per body, this step
  std::vector<int> order_, shepherd_order_, element_order_, element_rank_;
 public:
  // Pairs of bodies that touched while both moved freely: 0 unless the engagement bounds
  // are wrong (tests check it).
  long missedContacts() const { return missed_contacts_; }
  // Times a body got faster than the candidates of its period were found for (they were
  // found again at once).
  long speedRebuilds() const { return speed_rebuilds_; }
  // How many body-steps Box2D held, and how many there were (for the benchmarks).
  long engagedBodySteps() const { return engaged_body_steps_; }
  long bodySteps() const { return body_steps_; }

 private:
  long missed_contacts_ = 0, speed_rebuilds_ = 0;
  long engaged_body_steps_ = 0, body_steps_ = 0;
};

}  // namespace herdlab
