// herdlab calibrate: measures this machine's speed for the cost model (jobs/estimate/cost_model.h)
// and stores it in the database, where estimates of herdlab run, serve and the dashboard
// find it. They measure it themselves the first time; this measures it again (e.g. after
// moving the database to another machine of the same name, or on a machine that was busy).
#include "cli_calibrate.h"

#include <iostream>
#include <memory>

#include "cli_common.h"
#include "herdlab/jobs/estimate/calibration.h"
#include "herdlab/jobs/storage/storage.h"

namespace herdlab::cli {
namespace {

struct CalibrateFlags {
  std::string db = "data/herdlab.db";
};

int runCalibrate(const CalibrateFlags& f) {
  jobs::Storage storage(f.db);
  const jobs::CostModel model = jobs::costModelFor(storage, /*recalibrate=*/true);
  nlohmann::json out = model.calibration().toJson();
  // what it means: one trial's CPU seconds here for a few common shapes
  nlohmann::json examples = nlohmann::json::array();
  for (const jobs::TrialShape& s : {jobs::TrialShape{3, 5, 5, 600, true}, jobs::TrialShape{3, 5, 5, 1500, false},
                                    jobs::TrialShape{5, 25, 25, 1500, false}, jobs::TrialShape{25, 50, 50, 1500, false}})
    examples.push_back({{"shepherds", s.shepherds}, {"active", s.active}, {"passive", s.passive}, {"duration", s.duration_s},
                        {"controller", s.evolving ? "first-generation candidates" : "A+P"}, {"trial_seconds", model.trialSeconds(s)}});
  out["examples"] = examples;
  std::cout << out.dump(2) << "\n";
  std::cerr << "herdlab calibrate: stored for this machine and binary in " << f.db << "\n";
  return kExitOk;
}

}  // namespace

std::function<int()> addCalibrateCommand(CLI::App& app) {
  auto f = std::make_shared<CalibrateFlags>();
  CLI::App* cmd = app.add_subcommand("calibrate", "Measure this machine's speed for estimates (about 2 s) and store it in the database");
  cmd->add_option("--db", f->db, "SQLite database to store it in (created if missing)")->capture_default_str();
  return [f] { return runCalibrate(*f); };
}

}  // namespace herdlab::cli
