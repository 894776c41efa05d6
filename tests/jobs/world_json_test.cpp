#include "herdlab/jobs/spec/world_json.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "herdlab/jobs/spec/spec.h"
#include "herdlab/simcore/trial.h"

namespace herdlab::jobs {
namespace {

using nlohmann::json;

bool hasPointer(const Problems& ps, const std::string& p) {
  for (const auto& x : ps)
    if (x.pointer == p) return true;
  return false;
}

TEST(WorldJson, RoundTripOfEveryField) {
  WorldConfig w;
  w.active.speed = 1.25;
  w.init_region.shape = RegionShape::kDisk;
  w.init_region.center_cm = {3, -4};
  const json j = worldToJson(w);
  WorldConfig back;
  Problems ps;
  applyWorldJson(j, back, "/world", ps);
  EXPECT_TRUE(ps.empty());
  EXPECT_EQ(worldToJson(back), j);
  EXPECT_EQ(j["init_region"]["center"]["y"], -4.0);
  EXPECT_EQ(j["active"]["speed"], 1.25);
  EXPECT_EQ(j["active"]["order"], "walk-motor-clamp");
  EXPECT_EQ(j["init_region"]["shape"], "disk");
}

// the random walk in normalised wheel units (docs/model.md §3): 12.8 cm/s, and 1 cm/s one override away
TEST(WorldJson, TheRandomWalkDefaultsTo12Point8AndOneIsAnOverride) {
  EXPECT_EQ(worldToJson(WorldConfig{})["active"]["wheel_noise_std"], 12.8);
  WorldConfig w;
  Problems ps;
  applyWorldJson(json{{"active", {{"wheel_noise_std", 1}, {"order", "walk-clamp"}}}}, w, "/world", ps);
  EXPECT_TRUE(ps.empty());
  EXPECT_EQ(w.active.wheel_noise_std_cm_s, 1.0);
  EXPECT_EQ(w.active.order, WalkOrder::kWalkClamp);
  applyWorldJson(json{{"active", {{"order", "clamp-first"}}}}, w, "/world", ps);
  ASSERT_EQ(ps.size(), 1u);
  EXPECT_EQ(ps[0].pointer, "/world/active/order");
  EXPECT_NE(ps[0].problem.find("\"walk-clamp-motor\""), std::string::npos) << ps[0].problem;
}

// an older resolved world (no "order") reads as the order it ran with
TEST(WorldJson, AWorldWithoutNewerFieldsKeepsTheirOldMeaning) {
  json older = worldToJson(WorldConfig{});
  older["active"].erase("order");
  older["active"]["wheel_noise_std"] = 1.0;
  WorldConfig w;
  Problems ps;
  applyWorldJson(older, w, "/world", ps);
  EXPECT_TRUE(ps.empty());
  EXPECT_EQ(w.active.order, WalkOrder::kWalkMotorClamp);
  EXPECT_EQ(w.active.wheel_noise_std_cm_s, 1.0);
}

// `contacts` names what resolves a step's contacts (docs/model.md §10): enki by default,
// box2d one override away; a sweep can vary it; a bad name is a problem at its pointer.
TEST(WorldJson, ContactsAreEnkisByDefaultAndBox2dsOneOverrideAway) {
  EXPECT_EQ(worldToJson(WorldConfig{})["contacts"], "enki");
  WorldConfig w;
  Problems ps;
  applyWorldJson(json{{"contacts", "box2d"}}, w, "/world", ps);
  EXPECT_TRUE(ps.empty());
  EXPECT_EQ(w.contacts, ContactSolver::kBox2d);
  applyWorldJson(json{{"contacts", "bullet"}}, w, "/world", ps);
  EXPECT_TRUE(hasPointer(ps, "/world/contacts"));
  WorldConfig v;
  EXPECT_TRUE(setWorldValue(v, "contacts", "box2d"));
  EXPECT_EQ(v.contacts, ContactSolver::kBox2d);
  EXPECT_FALSE(setWorldValue(v, "contacts", 1.0));
  // the two simulate different trials from the same seed
  TrialSetup setup;
  setup.shepherds = 5;
  setup.active = 0;
  setup.passive = 20;
  setup.duration_s = 120;
  setup.seed = 7;
  setup.controller = *findPreset("A+P");
  WorldConfig enki, box2d;
  box2d.contacts = ContactSolver::kBox2d;
  EXPECT_NE(runTrial(enki, setup).metrics.fitness, runTrial(box2d, setup).metrics.fitness);
}

// What MPI ranks receive: each cell's world as JSON. Every cell of every quick preset
// (noise levels, speeds, counts, the sweep's parameters) must simulate the same after the
// round trip, so that no field the trial reads is left out of the JSON.
TEST(WorldJson, EveryPresetCellSimulatesTheSameAfterTheRoundTrip) {
  int cells = 0;
  for (const auto& entry : std::filesystem::directory_iterator(HERDLAB_PRESETS_DIR "/quick")) {
    std::ifstream in(entry.path());
    const ExperimentSpec spec = parseSpec(json::parse(in));
    for (const Cell& c : spec.cells) {
      WorldConfig back;
      Problems ps;
      applyWorldJson(worldToJson(c.world), back, "/world", ps);
      ASSERT_TRUE(ps.empty()) << entry.path();
      const TrialSetup setup{.shepherds = c.shepherds, .active = c.active, .passive = c.passive, .duration_s = 5,
                             .controller = c.controller.values, .seed = 99};
      const TrialResult a = runTrial(c.world, setup), b = runTrial(back, setup);
      EXPECT_EQ(a.metrics.fitness, b.metrics.fitness) << entry.path() << " cell " << c.index;
      EXPECT_EQ(a.metrics.success, b.metrics.success) << entry.path() << " cell " << c.index;
      ++cells;
    }
  }
  EXPECT_GT(cells, 200);
}

TEST(WorldJson, PartialOverridesKeepDefaults) {
  WorldConfig w;
  Problems ps;
  applyWorldJson(json{{"sensor_noise", {{"goal_fp", 0.2}}}}, w, "/world", ps);
  EXPECT_TRUE(ps.empty());
  EXPECT_EQ(w.sensor_noise.goal_fp, 0.2);
  EXPECT_EQ(w.sensor_noise.goal_fn, 0.0);
  EXPECT_EQ(w.motor_noise, 0.05);
}

TEST(WorldJson, UnknownFieldsWrongTypesAndRangesAllReported) {
  WorldConfig w;
  Problems ps;
  applyWorldJson(json{{"gravity", 1}, {"active", {{"speed", "fast"}, {"spead", 1}}},
                      {"init_region", {{"shape", "hexagon"}}}, {"motor_noise", 3}},
                 w, "/world", ps);
  validateWorld(w, "/world", ps);
  EXPECT_TRUE(hasPointer(ps, "/world/gravity"));
  EXPECT_TRUE(hasPointer(ps, "/world/active/speed"));
  EXPECT_TRUE(hasPointer(ps, "/world/active/spead"));
  EXPECT_TRUE(hasPointer(ps, "/world/init_region/shape"));
  EXPECT_TRUE(hasPointer(ps, "/world/motor_noise"));
  EXPECT_EQ(ps.size(), 5u);
}

TEST(WorldJson, SetByPath) {
  WorldConfig w;
  EXPECT_TRUE(setWorldNumber(w, "init_region.side", 100));
  EXPECT_TRUE(setWorldNumber(w, "sensor_half_angle", 1));
  EXPECT_FALSE(setWorldNumber(w, "init_region.shape", 1));
  EXPECT_FALSE(setWorldNumber(w, "nope", 1));
  EXPECT_EQ(w.init_region.side_cm, 100);
  EXPECT_EQ(w.sensor_half_angle_deg, 1);
  EXPECT_TRUE(setWorldValue(w, "init_region.shape", "disk"));
  EXPECT_EQ(w.init_region.shape, RegionShape::kDisk);
  EXPECT_TRUE(setWorldValue(w, "active.order", "motor-walk-clamp"));
  EXPECT_EQ(w.active.order, WalkOrder::kMotorWalkClamp);
  EXPECT_FALSE(setWorldValue(w, "active.order", "sideways"));
  EXPECT_FALSE(setWorldValue(w, "active.order", 2));
  ASSERT_TRUE(worldField("active.order"));
  EXPECT_EQ(worldField("active.order")->choices.size(), 4u);
  EXPECT_TRUE(worldField("active.speed")->numeric());
  EXPECT_FALSE(worldField("active"));
}

}  // namespace
}  // namespace herdlab::jobs
