#include "herdlab/jobs/spec/spec.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <mutex>
#include <set>

#include "herdlab/jobs/spec/json_reader.h"
#include "herdlab/jobs/spec/world_json.h"
#include "herdlab/simcore/rng.h"
#include "herdlab/simcore/trial.h"

namespace herdlab::jobs {

using nlohmann::json;
using ojson = nlohmann::ordered_json;

namespace {

const std::vector<std::string> kKindNames = {"evolution", "generalization", "ratio", "speed",
                                             "noise",     "evaluation",     "sweep"};

// Reading typed lists out of `params`, every problem recorded at its pointer.
struct ParamReader {
  ObjectReader& r;
  const ControllerLookup& lookup;

  std::vector<ControllerRef> controllers(const char* key, std::vector<std::string> defaults) {
    std::vector<ControllerRef> out;
    const json* v = r.field(key);
    if (!v) {
      for (const auto& n : defaults) out.push_back({n, *findPreset(n)});
      return out;
    }
    if (!v->is_array() || v->empty()) {
      r.problem(r.pointerOf(key), "must be a non-empty array of controllers (names or 8-vectors)");
      return out;
    }
    for (std::size_t i = 0; i < v->size(); ++i) {
      Problems ps;
      if (auto c = resolveController((*v)[i], r.pointerOf(key) + "/" + std::to_string(i), ps, lookup))
        out.push_back(*c);
      for (auto& p : ps) r.problem(p.pointer, p.problem);
    }
    return out;
  }

  ControllerRef controller(const char* key, const std::string& fallback) {
    const json* v = r.field(key);
    if (!v) return {fallback, *findPreset(fallback)};
    Problems ps;
    auto c = resolveController(*v, r.pointerOf(key), ps, lookup);
    for (auto& p : ps) r.problem(p.pointer, p.problem);
    return c ? *c : ControllerRef{fallback, *findPreset(fallback)};
  }

  std::vector<std::string> scenarios(const char* key, std::vector<std::string> defaults) {
    const json* v = r.field(key);
    if (!v) return defaults;
    std::vector<std::string> out;
    if (!v->is_array() || v->empty()) {
      r.problem(r.pointerOf(key), "must be a non-empty array of \"active\", \"passive\", \"combined\"");
      return out;
    }
    for (std::size_t i = 0; i < v->size(); ++i) {
      const json& s = (*v)[i];
      int a, p;
      if (!s.is_string() || !applyScenario(s.get<std::string>(), 10, a, p))
        r.problem(r.pointerOf(key) + "/" + std::to_string(i), "must be \"active\", \"passive\" or \"combined\", got " + s.dump());
      else
        out.push_back(s.get<std::string>());
    }
    return out;
  }

  std::vector<int> ints(const char* key, std::vector<int> defaults, int lo, int hi) {
    const json* v = r.field(key);
    if (!v) return defaults;
    std::vector<int> out;
    if (!v->is_array() || v->empty()) {
      r.problem(r.pointerOf(key), "must be a non-empty array of integers in [" + std::to_string(lo) + ", " +
                                      std::to_string(hi) + "]");
      return out;
    }
    for (std::size_t i = 0; i < v->size(); ++i) {
      const json& x = (*v)[i];
      const bool integral = x.is_number_integer() || x.is_number_unsigned() ||
                            (x.is_number_float() && std::floor(x.get<double>()) == x.get<double>());
      if (!integral || x.get<double>() < lo || x.get<double>() > hi)
        r.problem(r.pointerOf(key) + "/" + std::to_string(i),
                  "must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + x.dump());
      else
        out.push_back(static_cast<int>(x.get<double>()));
    }
    return out;
  }

  std::vector<double> numbers(const char* key, std::vector<double> defaults, double lo, double hi) {
    const json* v = r.field(key);
    if (!v) return defaults;
    return numberList(*v, r.pointerOf(key), lo, hi);
  }

  std::vector<double> numberList(const json& v, const std::string& pointer, double lo, double hi) {
    std::vector<double> out;
    if (!v.is_array() || v.empty()) {
      r.problem(pointer, "must be a non-empty array of numbers");
      return out;
    }
    for (std::size_t i = 0; i < v.size(); ++i) {
      const json& x = v[i];
      if (!x.is_number() || !(x.get<double>() >= lo && x.get<double>() <= hi))
        r.problem(pointer + "/" + std::to_string(i), "must be a number in [" + json(lo).dump() + ", " +
                                                         json(hi).dump() + "], got " + x.dump());
      else
        out.push_back(x.get<double>());
    }
    return out;
  }

  // A list of names, each one of `choices`.
  std::vector<json> choiceList(const json& v, const std::string& pointer, const std::vector<std::string>& choices) {
    std::vector<json> out;
    std::string allowed;
    for (const auto& c : choices) allowed += (allowed.empty() ? "\"" : ", \"") + c + "\"";
    if (!v.is_array() || v.empty()) {
      r.problem(pointer, "must be a non-empty array of " + allowed);
      return out;
    }
    for (std::size_t i = 0; i < v.size(); ++i) {
      const json& x = v[i];
      if (!x.is_string() || std::find(choices.begin(), choices.end(), x.get<std::string>()) == choices.end())
        r.problem(pointer + "/" + std::to_string(i), "must be one of " + allowed + ", got " + x.dump());
      else
        out.push_back(x);
    }
    return out;
  }

  int integer(const char* key, int fallback, int lo, int hi) {
    int v = fallback;
    r.integer(key, v, lo, hi);
    return v;
  }
};

json controllersJson(const std::vector<ControllerRef>& cs) {
  json a = json::array();
  for (const auto& c : cs) a.push_back(controllerToJson(c));
  return a;
}

// Builds a cell and records where its counts came from (for packing problems).
struct CellBuilder {
  ExperimentSpec& spec;
  std::vector<std::string> count_pointers;  // per cell

  static constexpr std::size_t kMaxCells = 100000;
  bool full() const { return spec.cells.size() >= kMaxCells; }

  Cell& add(const ControllerRef& c, const std::string& scenario, int m, int na, int np, std::string count_pointer) {
    if (full()) return spec.cells.back();  // expansion stops; reported below
    Cell cell;
    cell.index = static_cast<int>(spec.cells.size());
    cell.controller = c;
    cell.scenario = scenario;
    cell.shepherds = m;
    cell.active = na;
    cell.passive = np;
    cell.world = spec.world;
    spec.cells.push_back(std::move(cell));
    count_pointers.push_back(std::move(count_pointer));
    return spec.cells.back();
  }
};

void countsFor(const std::string& scenario, int n, int& na, int& np) { applyScenario(scenario, n, na, np); }

// The product of list sizes, saturating above the cell limit (checked before expanding).
std::size_t product(std::initializer_list<std::size_t> sizes) {
  std::size_t p = 1;
  for (std::size_t n : sizes) p = n == 0 ? 0 : (p > 1000000 / n ? 1000001 : p * n);
  return p;
}

}  // namespace

const char* kindName(Kind k) { return kKindNames[static_cast<int>(k)].c_str(); }
const std::vector<std::string>& kindNames() { return kKindNames; }
std::optional<Kind> kindFromName(const std::string& name) {
  for (std::size_t i = 0; i < kKindNames.size(); ++i)
    if (kKindNames[i] == name) return static_cast<Kind>(i);
  return std::nullopt;
}

long ExperimentSpec::totalTrials() const {
  if (evolution) return evolution->config.totalTrials();
  return static_cast<long>(cells.size()) * trials;
}

double ExperimentSpec::simulatedSeconds() const {
  if (evolution) return evolution->config.simulatedSeconds();
  return static_cast<double>(totalTrials()) * duration_s;
}

ExperimentSpec parseSpec(const json& input, const ControllerLookup& lookup) {
  ExperimentSpec spec;
  Problems problems;
  json params_in = json::object();
  std::string kind_name;
  {
    ObjectReader top(input, "", problems);
    if (!top.ok()) throw ValidationError(std::move(problems));
    if (!top.string("kind", kind_name)) {
      if (!top.has("kind")) problems.push_back({"/kind", "is required: one of evolution, generalization, ratio, speed, noise, evaluation, sweep"});
    } else if (auto k = kindFromName(kind_name)) {
      spec.kind = *k;
    } else {
      problems.push_back({"/kind", "must be one of evolution, generalization, ratio, speed, noise, evaluation, sweep; got \"" + kind_name + "\""});
    }
    spec.name = kind_name;
    if (top.string("name", spec.name) && (spec.name.empty() || spec.name.size() > 200))
      problems.push_back({"/name", "must be a non-empty string of at most 200 characters"});
    top.uint64("seed", spec.seed);
    if (const json* w = top.field("world")) applyWorldJson(*w, spec.world, "/world", problems);
    if (const json* p = top.field("params")) params_in = *p;
  }
  validateWorld(spec.world, "/world", problems);
  if (!problems.empty() && kind_name.empty()) throw ValidationError(std::move(problems));

  json params_out;
  if (spec.kind == Kind::kEvolution && kindFromName(kind_name)) {
    json world_json = worldToJson(spec.world);
    try {
      spec.evolution = parseEvolutionParams(params_in, &world_json, spec.seed);
    } catch (const ValidationError& e) {
      for (const auto& p : e.problems())
        if (p.pointer.rfind("/world", 0) != 0) problems.push_back(p);  // world problems are reported above
    }
    if (spec.evolution) {
      params_out = evolutionSetupToJson(*spec.evolution);
      params_out.erase("world");
      params_out.erase("seed");
      // a scenario or explicit counts, as parseEvolutionParams accepts them back
      if (params_out["scenario"].is_null()) params_out.erase("scenario");
      else params_out.erase("active"), params_out.erase("passive");
      if (params_out["controller_name"].is_null()) params_out.erase("controller_name");
      spec.duration_s = spec.evolution->config.duration_s;
      spec.trials = spec.evolution->config.trials;
    }
  } else if (kindFromName(kind_name)) {
    ObjectReader r(params_in, "/params", problems);
    ParamReader pr{r, lookup};
    CellBuilder cb{spec, {}};
    const std::vector<std::string> all_presets = {"A", "P", "A+P"};
    const std::vector<std::string> all_scenarios = {"active", "passive", "combined"};
    spec.trials = pr.integer("trials", 100, 1, 1000000);
    r.number("duration", spec.duration_s);
    params_out = json::object();

    switch (spec.kind) {
      case Kind::kGeneralization: {
        auto controllers = pr.controllers("controllers", all_presets);
        auto scenarios = pr.scenarios("scenarios", all_scenarios);
        auto ms = pr.ints("shepherds", {5, 10, 15, 20, 25}, 1, 10000);
        auto ns = pr.ints("elements", {10, 20, 30, 40, 50, 60, 70, 80, 90, 100}, 1, 10000);
        if (product({controllers.size(), scenarios.size(), ms.size(), ns.size()}) > CellBuilder::kMaxCells) controllers.clear();
        for (const auto& c : controllers)
          for (const auto& s : scenarios)
            for (std::size_t i = 0; i < ms.size(); ++i)
              for (std::size_t j = 0; j < ns.size(); ++j) {
                int na, np;
                countsFor(s, ns[j], na, np);
                cb.add(c, s, ms[i], na, np, "/params/elements/" + std::to_string(j));
              }
        params_out = {{"controllers", controllersJson(controllers)}, {"scenarios", scenarios}, {"shepherds", ms}, {"elements", ns}};
        break;
      }
      case Kind::kRatio: {
        auto controllers = pr.controllers("controllers", all_presets);
        const int m = pr.integer("shepherds", 3, 1, 10000);
        const int n = pr.integer("elements", 10, 1, 10000);
        std::vector<int> def;
        for (int k = 0; k <= n; ++k) def.push_back(k);
        auto counts = pr.ints("active_counts", def, 0, 10000);
        for (std::size_t i = 0; i < counts.size(); ++i)
          if (counts[i] > n)
            r.problem("/params/active_counts/" + std::to_string(i),
                      "must be at most elements (" + std::to_string(n) + "), got " + std::to_string(counts[i]));
        if (product({controllers.size(), counts.size()}) > CellBuilder::kMaxCells) controllers.clear();
        for (const auto& c : controllers)
          for (int na : counts)
            if (na <= n) cb.add(c, "", m, na, n - na, "/params/elements");
        params_out = {{"controllers", controllersJson(controllers)}, {"shepherds", m}, {"elements", n}, {"active_counts", counts}};
        break;
      }
      case Kind::kSpeed: {
        auto controllers = pr.controllers("controllers", all_presets);
        const int m = pr.integer("shepherds", 3, 1, 10000);
        const int na = pr.integer("active", 10, 0, 10000);
        const int np = pr.integer("passive", 0, 0, 10000);
        auto speeds = pr.numbers("active_speeds", {0, 0.125, 0.25, 0.5, 1, 2}, 0, 10);
        if (product({controllers.size(), speeds.size()}) > CellBuilder::kMaxCells) controllers.clear();
        spec.var_columns = {"active_speed"};
        for (const auto& c : controllers)
          for (double v : speeds) {
            Cell& cell = cb.add(c, "", m, na, np, "/params/active");
            cell.world.active.speed = v;
            cell.vars["active_speed"] = v;
          }
        params_out = {{"controllers", controllersJson(controllers)}, {"shepherds", m}, {"active", na}, {"passive", np}, {"active_speeds", speeds}};
        break;
      }
      case Kind::kNoise: {
        auto controllers = pr.controllers("controllers", all_presets);
        auto scenarios = pr.scenarios("scenarios", all_scenarios);
        const int m = pr.integer("shepherds", 3, 1, 10000);
        const int n = pr.integer("elements", 10, 1, 10000);
        std::vector<std::pair<std::string, std::string>> conditions = {{"fp", "fp"}, {"fp", "fn"}, {"fn", "fp"}, {"fn", "fn"}};
        if (const json* cj = r.field("conditions")) {
          conditions.clear();
          if (!cj->is_array() || cj->empty()) r.problem("/params/conditions", "must be a non-empty array of {\"goal\", \"element\"}");
          else
            for (std::size_t i = 0; i < cj->size(); ++i) {
              std::string g = "none", e = "none";
              ObjectReader cr((*cj)[i], "/params/conditions/" + std::to_string(i), problems);
              for (auto [key, dst] : {std::pair<const char*, std::string*>{"goal", &g}, {"element", &e}})
                if (cr.string(key, *dst) && *dst != "fp" && *dst != "fn" && *dst != "none")
                  cr.problem(cr.pointerOf(key), "must be \"fp\", \"fn\" or \"none\", got \"" + *dst + "\"");
              conditions.emplace_back(g, e);
            }
        }
        auto levels = pr.numbers("levels", {0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0}, 0, 1);
        if (product({controllers.size(), scenarios.size(), conditions.size(), levels.size()}) > CellBuilder::kMaxCells) {
          r.problem("/params", "expands into more than 100000 cells; split it into several experiments");
          controllers.clear();
        }
        spec.var_columns = {"noise_goal", "noise_element", "p"};
        json conds = json::array();
        for (const auto& [g, e] : conditions) conds.push_back({{"goal", g}, {"element", e}});
        for (const auto& c : controllers)
          for (const auto& s : scenarios)
            for (const auto& [g, e] : conditions)
              for (double p : levels) {
                int na, np;
                countsFor(s, n, na, np);
                Cell& cell = cb.add(c, s, m, na, np, "/params/elements");
                SensorNoiseConfig& sn = cell.world.sensor_noise;
                if (g == "fp") sn.goal_fp = p;
                if (g == "fn") sn.goal_fn = p;
                if (e == "fp") sn.element_fp = p;
                if (e == "fn") sn.element_fn = p;
                cell.vars["noise_goal"] = g;
                cell.vars["noise_element"] = e;
                cell.vars["p"] = p;
              }
        params_out = {{"controllers", controllersJson(controllers)}, {"scenarios", scenarios}, {"shepherds", m},
                      {"elements", n}, {"conditions", conds}, {"levels", levels}};
        break;
      }
      case Kind::kEvaluation: {
        const ControllerRef c = pr.controller("controller", "A+P");
        const int m = pr.integer("shepherds", 3, 1, 10000);
        const int na = pr.integer("active", 5, 0, 10000);
        const int np = pr.integer("passive", 5, 0, 10000);
        cb.add(c, "", m, na, np, "/params/active");
        params_out = {{"controller", controllerToJson(c)}, {"shepherds", m}, {"active", na}, {"passive", np}};
        break;
      }
      case Kind::kSweep: {
        auto controllers = pr.controllers("controllers", all_presets);
        auto scenarios = pr.scenarios("scenarios", {"combined"});
        const int m = pr.integer("shepherds", 3, 1, 10000);
        const int n = pr.integer("elements", 10, 1, 10000);
        // parameters: world field path -> list of values (a grid over all of them); a
        // field with named values (init_region.shape, active.order) takes those names
        std::vector<std::pair<std::string, std::vector<json>>> grid;
        if (const json* pj = r.field("parameters")) {
          if (!pj->is_object() || pj->empty()) {
            r.problem("/params/parameters", "must be a non-empty object from a world field path to its list of values");
          } else {
            for (auto it = pj->begin(); it != pj->end(); ++it) {
              const std::string ptr = "/params/parameters/" + it.key();
              const std::optional<WorldField> field = worldField(it.key());
              if (!field) {
                r.problem(ptr, "is not a world field (e.g. \"sensor_half_angle\", \"init_region.side\", \"active.speed\", \"active.order\")");
                continue;
              }
              std::vector<json> values;
              if (field->numeric()) {
                for (double x : pr.numberList(it.value(), ptr, -1e12, 1e12)) values.emplace_back(x);
              } else {
                values = pr.choiceList(it.value(), ptr, field->choices);
              }
              grid.emplace_back(it.key(), std::move(values));
            }
          }
        } else {
          grid = {{"init_region.side", {100.0, 200.0, 300.0}}, {"sensor_half_angle", {0.0, 1.0, 2.5, 5.0}}};
        }
        for (const auto& [path, values] : grid) spec.var_columns.push_back(path);
        json params_grid = json::object();
        for (const auto& [path, values] : grid) params_grid[path] = values;
        // the grid in odometer order, the last parameter varying fastest
        std::size_t combos = 1;
        for (const auto& g : grid) combos = product({combos, std::max<std::size_t>(1, g.second.size())});
        if (product({controllers.size(), scenarios.size(), combos}) > CellBuilder::kMaxCells) controllers.clear();
        for (const auto& c : controllers)
          for (const auto& s : scenarios)
            for (std::size_t k = 0; k < combos && !grid.empty() && !cb.full(); ++k) {
              int na, np;
              countsFor(s, n, na, np);
              Cell& cell = cb.add(c, s, m, na, np, "/params/elements");
              std::size_t rest = k;
              std::vector<json> chosen(grid.size());
              for (std::size_t g = grid.size(); g-- > 0;) {
                const auto& vals = grid[g].second;
                if (vals.empty()) continue;
                chosen[g] = vals[rest % vals.size()];
                rest /= vals.size();
              }
              for (std::size_t g = 0; g < grid.size(); ++g) {
                if (chosen[g].is_null()) continue;
                setWorldValue(cell.world, grid[g].first, chosen[g]);
                cell.vars[grid[g].first] = chosen[g];
              }
            }
        params_out = {{"controllers", controllersJson(controllers)}, {"scenarios", scenarios}, {"shepherds", m},
                      {"elements", n}, {"parameters", params_grid}};
        break;
      }
      case Kind::kEvolution: break;
    }
    params_out["trials"] = spec.trials;
    params_out["duration"] = spec.duration_s;

    // every cell must be a valid trial in its world
    std::set<std::pair<std::string, std::string>> seen;
    for (std::size_t i = 0; i < spec.cells.size() && problems.size() < 50; ++i) {
      const Cell& cell = spec.cells[i];
      Problems local;
      if (spec.kind == Kind::kSweep) {
        for (const FieldError& e : cell.world.validate()) {
          const std::string path = e.field;
          local.push_back({"/params/parameters/" + path, e.problem});
        }
      }
      const TrialSetup setup{.shepherds = cell.shepherds, .active = cell.active, .passive = cell.passive,
                             .duration_s = spec.duration_s, .controller = cell.controller.values};
      for (const FieldError& e : setup.validate(cell.world)) {
        std::string ptr = e.field == "duration" ? "/params/duration" : cb.count_pointers[i];
        if (e.field == "shepherds" && e.problem.find("bodies") == std::string::npos) ptr = "/params/shepherds";
        local.push_back({ptr, e.problem});
      }
      for (auto& p : local)
        if (seen.insert({p.pointer, p.problem}).second) problems.push_back(std::move(p));
    }
    if (cb.full() || (spec.cells.empty() && problems.empty()))
      problems.push_back({"/params", "expands into more than 100000 cells (or none); split it into several experiments"});
  }

  if (!problems.empty()) throw ValidationError(std::move(problems));
  spec.resolved = {{"kind", kind_name}, {"name", spec.name}, {"seed", spec.seed}, {"world", worldToJson(spec.world)},
                   {"params", params_out}};
  return spec;
}

std::string specHash(const json& resolved) {
  // FNV-1a 64 over the canonical dump (nlohmann::json sorts object keys)
  const std::string text = resolved.dump();
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (unsigned char c : text) {
    h ^= c;
    h *= 0x100000001b3ULL;
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

json estimateToJson(const Estimate& e) {
  return {{"trials", e.trials}, {"simulated_seconds", e.simulated_s}, {"wall_seconds", e.wall_s}, {"workers", e.workers}};
}

}  // namespace herdlab::jobs
