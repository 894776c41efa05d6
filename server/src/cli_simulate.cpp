#include "cli_simulate.h"

#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <set>
#include <sstream>

#include "cli_common.h"
#include "herdlab/jobs/running/simulate.h"
#include "herdlab/jobs/spec/json_reader.h"

namespace herdlab::cli {
namespace {

struct SimulateFlags {
  std::string controller = "A+P";
  int shepherds = 3, active = 5, passive = 5, trials = 1, threads = 1, every = 10;
  double duration = 1500;
  std::uint64_t seed = 1;
  std::optional<double> active_speed, sensor_half_angle, init_side;
  std::string noise, trajectory, world;
};

// The flags that name a problem: the world's only if given, so that a bad
// --world '{"active": {"speed": "fast"}}' is not blamed on --active-speed.
FlagMap simulateFlags(const SimulateFlags& f) {
  FlagMap flags = {
      {"/controller", "--controller"}, {"/shepherds", "--shepherds"}, {"/active", "--active"},
      {"/passive", "--passive"},       {"/duration", "--duration"},   {"/seed", "--seed"},
      {"/trials", "--trials"},         {"/trajectory/every", "--every"}, {"/world", "--world"},
  };
  if (f.active_speed) flags["/world/active/speed"] = "--active-speed";
  if (f.sensor_half_angle) flags["/world/sensor_half_angle"] = "--sensor-half-angle";
  if (!f.noise.empty()) flags["/world/sensor_noise"] = "--noise";
  if (f.init_side) flags["/world/init_region"] = "--init-side";
  return flags;
}

// --world '{"active": {"wheel_noise_std": 1}}' or --world @FILE: overrides of any world
// field, as in a spec's "world"
bool parseWorldFlag(const std::string& text, nlohmann::json& out, jobs::Problems& problems) {
  std::string body = text;
  if (!text.empty() && text[0] == '@') {
    const std::string path = text.substr(1);
    // a regular file of at most 1 MiB, as a request body (a folder threw, /dev/zero hung)
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec) || std::filesystem::file_size(path, ec) > (1u << 20) || ec) {
      problems.push_back({"/world", "cannot read " + path + " (a JSON file of at most 1 MiB)"});
      return false;
    }
    std::ifstream in(path, std::ios::binary);
    if (!in) {
      problems.push_back({"/world", "cannot read " + path});
      return false;
    }
    body.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  nlohmann::json j;
  try {
    j = jobs::parseJsonDocument(body);
  } catch (const jobs::ValidationError& e) {
    for (const jobs::Problem& p : e.problems()) problems.push_back({"/world" + p.pointer, p.problem});
    return false;
  }
  if (j.is_discarded() || !j.is_object()) {
    problems.push_back({"/world", "must be a JSON object of world overrides, e.g. '{\"active\": {\"wheel_noise_std\": 1}}'"});
    return false;
  }
  out = std::move(j);
  return true;
}

// --noise goal-fp=P,goal-fn=P,element-fp=P,element-fn=P (any subset)
bool parseNoise(const std::string& text, nlohmann::json& out, jobs::Problems& problems) {
  std::stringstream ss(text);
  std::string item;
  bool ok = true;
  std::set<std::string> given;
  while (std::getline(ss, item, ',')) {
    const auto eq = item.find('=');
    const std::string key = item.substr(0, eq);
    std::string field;
    if (key == "goal-fp") field = "goal_fp";
    else if (key == "goal-fn") field = "goal_fn";
    else if (key == "element-fp") field = "element_fp";
    else if (key == "element-fn") field = "element_fn";
    if (field.empty() || eq == std::string::npos) {
      problems.push_back({"/world/sensor_noise", "expected goal-fp=P, goal-fn=P, element-fp=P or element-fn=P, got \"" + item + "\""});
      ok = false;
      continue;
    }
    if (!given.insert(field).second) {
      problems.push_back({"/world/sensor_noise/" + field, key + " is given twice"});
      ok = false;
      continue;
    }
    try {
      std::size_t used = 0;
      const std::string value = item.substr(eq + 1);
      const double p = std::stod(value, &used);
      if (used != value.size()) throw std::invalid_argument(value);
      out[field] = p;
    } catch (...) {
      problems.push_back({"/world/sensor_noise/" + field, "expected a probability, got \"" + item.substr(eq + 1) + "\""});
      ok = false;
    }
  }
  return ok;
}

int runSimulate(const SimulateFlags& f) {
  jobs::Problems problems;
  nlohmann::json req = {
      {"controller", f.controller}, {"shepherds", f.shepherds}, {"active", f.active},
      {"passive", f.passive},       {"duration", f.duration},   {"seed", f.seed},
      {"trials", f.trials},
  };
  nlohmann::json world = nlohmann::json::object();
  if (!f.world.empty()) parseWorldFlag(f.world, world, problems);
  // a flag's value goes into its group unless --world gave the group a wrong type (the
  // request parser then reports that)
  auto setIn = [&](const char* group, const char* key, double v) {
    if (world[group].is_null() || world[group].is_object()) world[group][key] = v;
  };
  if (f.active_speed) setIn("active", "speed", *f.active_speed);
  if (f.sensor_half_angle) world["sensor_half_angle"] = *f.sensor_half_angle;
  if (f.init_side) setIn("init_region", "side", *f.init_side);
  if (!f.noise.empty()) {
    nlohmann::json noise = world.contains("sensor_noise") && world["sensor_noise"].is_object()
                               ? world["sensor_noise"] : nlohmann::json::object();
    parseNoise(f.noise, noise, problems);
    world["sensor_noise"] = noise;
  }
  req["world"] = world;
  if (!f.trajectory.empty()) req["trajectory"] = {{"every", f.every}};
  if (f.threads < 1 || f.threads > 1024) problems.push_back({"--threads", "must be an integer in [1, 1024]"});

  std::optional<jobs::SimulateRequest> parsed;
  try {
    parsed = jobs::parseSimulateRequest(req);
  } catch (const jobs::ValidationError& e) {
    problems.insert(problems.end(), e.problems().begin(), e.problems().end());
  }
  if (!problems.empty()) {
    printProblems("simulate", problems, simulateFlags(f));
    return kExitUsage;
  }
  jobs::SimulateResult result;
  try {
    result = jobs::simulate(*parsed, f.threads);
  } catch (const std::exception& e) {
    std::cerr << "herdlab simulate: " << e.what() << "\n";
    return kExitFailure;
  }
  if (!f.trajectory.empty() && result.trajectory) {
    std::ofstream out(f.trajectory, std::ios::binary);
    out << jobs::trajectoryToJson(*result.trajectory, parsed->world).dump() << "\n";
    if (!out) {
      std::cerr << "herdlab simulate: --trajectory: cannot write " << f.trajectory << "\n";
      return kExitFailure;
    }
  }
  std::cout << result.summary.dump(2) << "\n";
  return kExitOk;
}

}  // namespace

std::function<int()> addSimulateCommand(CLI::App& app) {
  auto f = std::make_shared<SimulateFlags>();
  CLI::App* cmd = app.add_subcommand("simulate", "Run trials of one setup and print their outcomes as JSON");
  cmd->add_option("--controller", f->controller, "Preset name (A, P, A+P) or 8 comma-separated values vl0,vr0,...,vl3,vr3")
      ->capture_default_str();
  cmd->add_option("--shepherds", f->shepherds, "Number of shepherds m")->capture_default_str();
  cmd->add_option("--active", f->active, "Number of active elements n_a")->capture_default_str();
  cmd->add_option("--passive", f->passive, "Number of passive elements n_p")->capture_default_str();
  cmd->add_option("--duration", f->duration, "Simulated seconds per trial")->capture_default_str();
  cmd->add_option("--seed", f->seed, "Seed; trial i uses a seed derived from (seed, 0, i)")
      ->check(wholeNumber(0))
      ->capture_default_str();
  cmd->add_option("--trials", f->trials, "Number of trials")->capture_default_str();
  cmd->add_option("--threads", f->threads, "Threads to run trials on (same output for any count)")->capture_default_str();
  cmd->add_option("--active-speed", f->active_speed, "Active elements' speed limit as a fraction of a shepherd's (default 0.5)");
  cmd->add_option("--sensor-half-angle", f->sensor_half_angle, "Sensor half-width in degrees; 0 = ideal ray (default 2.5)");
  cmd->add_option("--noise", f->noise, "Sensor noise: goal-fp=P,goal-fn=P,element-fp=P,element-fn=P (any subset)");
  cmd->add_option("--init-side", f->init_side, "Side of the square initialisation region in cm (default 300)");
  cmd->add_option("--world", f->world,
                  "World overrides as a JSON object (or @FILE), e.g. '{\"active\": {\"wheel_noise_std\": 1}}'; "
                  "the flags above win over it");
  cmd->add_option("--trajectory", f->trajectory, "Write trial 0's trajectory (JSON) to this file");
  cmd->add_option("--every", f->every, "Control steps between trajectory frames")->capture_default_str();
  return [f] { return runSimulate(*f); };
}

}  // namespace herdlab::cli
