// Each experiment kind's params (docs/model.md §7): the evolution reads its own
// (evolution_params.h); every other kind expands its lists into cells, which are then
// checked as trials. The table at the bottom names them all.
#include "kinds.h"

#include <algorithm>
#include <iterator>
#include <optional>
#include <set>
#include <utility>
#include <vector>

#include "herdlab/jobs/spec/evolution_params.h"
#include "herdlab/jobs/spec/json_reader.h"
#include "herdlab/jobs/spec/scenario.h"
#include "herdlab/jobs/spec/world_json.h"
#include "herdlab/simcore/trial.h"
#include "param_reader.h"

namespace herdlab::jobs {

using nlohmann::json;

namespace {

const std::vector<std::string> kAllPresets = {"A", "P", "A+P"};
const std::vector<std::string> kAllScenarios = {"active", "passive", "combined"};

// What a cell kind's expansion reads (`params`, at /params) and writes (the spec's cells).
struct CellKind {
  ExperimentSpec& spec;
  ObjectReader& r;
  ParamReader pr;
  CellBuilder cells;
  Problems& problems;  // where r records, for the readers of nested objects
};

// One kind's lists expanded into cells; returns the kind's resolved params.
using ExpandCells = json (*)(CellKind& k);

void countsFor(const std::string& scenario, int n, int& na, int& np) { applyScenario(scenario, n, na, np); }

// --- the evolution -----------------------------------------------------------------

json evolutionParams(ExperimentSpec& spec, const json& params, const ControllerLookup&, Problems& problems) {
  json world_json = worldToJson(spec.world);
  try {
    spec.evolution = parseEvolutionParams(params, &world_json, spec.seed);
  } catch (const ValidationError& e) {
    for (const auto& p : e.problems())
      if (p.pointer.rfind("/world", 0) != 0) problems.push_back(p);  // world problems are reported by parseSpec
  }
  if (!spec.evolution) return json();
  json out = evolutionSetupToJson(*spec.evolution);
  out.erase("world");
  out.erase("seed");
  // a scenario or explicit counts, as parseEvolutionParams accepts them back
  if (out["scenario"].is_null()) out.erase("scenario");
  else out.erase("active"), out.erase("passive");
  if (out["controller_name"].is_null()) out.erase("controller_name");
  spec.duration_s = spec.evolution->config.duration_s;
  spec.trials = spec.evolution->config.trials;
  return out;
}

// --- the cell kinds ----------------------------------------------------------------

json expandGeneralization(CellKind& k) {
  auto controllers = k.pr.controllers("controllers", kAllPresets);
  auto scenarios = k.pr.scenarios("scenarios", kAllScenarios);
  auto ms = k.pr.ints("shepherds", {5, 10, 15, 20, 25}, 1, 10000);
  auto ns = k.pr.ints("elements", {10, 20, 30, 40, 50, 60, 70, 80, 90, 100}, 1, 10000);
  if (product({controllers.size(), scenarios.size(), ms.size(), ns.size()}) > CellBuilder::kMaxCells) controllers.clear();
  for (const auto& c : controllers)
    for (const auto& s : scenarios)
      for (std::size_t i = 0; i < ms.size(); ++i)
        for (std::size_t j = 0; j < ns.size(); ++j) {
          int na, np;
          countsFor(s, ns[j], na, np);
          k.cells.add(c, s, ms[i], na, np, "/params/elements/" + std::to_string(j));
        }
  return {{"controllers", controllersJson(controllers)}, {"scenarios", scenarios}, {"shepherds", ms}, {"elements", ns}};
}

json expandRatio(CellKind& k) {
  auto controllers = k.pr.controllers("controllers", kAllPresets);
  const int m = k.pr.integer("shepherds", 3, 1, 10000);
  const int n = k.pr.integer("elements", 10, 1, 10000);
  std::vector<int> def;
  for (int a = 0; a <= n; ++a) def.push_back(a);
  auto counts = k.pr.ints("active_counts", def, 0, 10000);
  for (std::size_t i = 0; i < counts.size(); ++i)
    if (counts[i] > n) {
      std::string what = "must be at most elements (";
      what += std::to_string(n) + "), got " + std::to_string(counts[i]);
      k.r.problem("/params/active_counts/" + std::to_string(i), what);
    }
  if (product({controllers.size(), counts.size()}) > CellBuilder::kMaxCells) controllers.clear();
  for (const auto& c : controllers)
    for (int na : counts)
      if (na <= n) k.cells.add(c, "", m, na, n - na, "/params/elements");
  return {{"controllers", controllersJson(controllers)}, {"shepherds", m}, {"elements", n}, {"active_counts", counts}};
}

json expandSpeed(CellKind& k) {
  auto controllers = k.pr.controllers("controllers", kAllPresets);
  const int m = k.pr.integer("shepherds", 3, 1, 10000);
  const int na = k.pr.integer("active", 10, 0, 10000);
  const int np = k.pr.integer("passive", 0, 0, 10000);
  auto speeds = k.pr.numbers("active_speeds", {0, 0.125, 0.25, 0.5, 1, 2}, 0, 10);
  if (product({controllers.size(), speeds.size()}) > CellBuilder::kMaxCells) controllers.clear();
  k.spec.var_columns = {"active_speed"};
  for (const auto& c : controllers)
    for (double v : speeds) {
      Cell& cell = k.cells.add(c, "", m, na, np, "/params/active");
      cell.world.active.speed = v;
      cell.vars["active_speed"] = v;
    }
  return {{"controllers", controllersJson(controllers)}, {"shepherds", m}, {"active", na}, {"passive", np}, {"active_speeds", speeds}};
}

// noise: which sensor reading each condition corrupts, and how ("fp", "fn" or "none")
struct NoiseCondition {
  std::string goal, element;
};

std::vector<NoiseCondition> noiseConditions(CellKind& k) {
  const nlohmann::ordered_json mode = {{"enum", {"fp", "fn", "none"}}};
  const nlohmann::ordered_json condition = {{"type", "object"}, {"properties", {{"goal", mode}, {"element", mode}}}};
  FieldShapes::note("/params/conditions", {{"type", "array"}, {"minItems", 1}, {"items", condition}});
  const json* cj = k.r.field("conditions");
  if (!cj) return {{"fp", "fp"}, {"fp", "fn"}, {"fn", "fp"}, {"fn", "fn"}};
  std::vector<NoiseCondition> conditions;
  if (!cj->is_array() || cj->empty()) {
    k.r.problem("/params/conditions", "must be a non-empty array of {\"goal\", \"element\"}");
    return conditions;
  }
  for (std::size_t i = 0; i < cj->size(); ++i) {
    NoiseCondition nc{"none", "none"};
    ObjectReader cr((*cj)[i], "/params/conditions/" + std::to_string(i), k.problems);
    for (auto [key, dst] : {std::pair<const char*, std::string*>{"goal", &nc.goal}, {"element", &nc.element}})
      if (cr.string(key, *dst) && *dst != "fp" && *dst != "fn" && *dst != "none")
        cr.problem(cr.pointerOf(key), "must be \"fp\", \"fn\" or \"none\", got \"" + *dst + "\"");
    cr.finish();
    conditions.push_back(std::move(nc));
  }
  return conditions;
}

void applyNoise(SensorNoiseConfig& sn, const NoiseCondition& nc, double p) {
  if (nc.goal == "fp") sn.goal_fp = p;
  if (nc.goal == "fn") sn.goal_fn = p;
  if (nc.element == "fp") sn.element_fp = p;
  if (nc.element == "fn") sn.element_fn = p;
}

json expandNoise(CellKind& k) {
  auto controllers = k.pr.controllers("controllers", kAllPresets);
  auto scenarios = k.pr.scenarios("scenarios", kAllScenarios);
  const int m = k.pr.integer("shepherds", 3, 1, 10000);
  const int n = k.pr.integer("elements", 10, 1, 10000);
  const std::vector<NoiseCondition> conditions = noiseConditions(k);
  auto levels = k.pr.numbers("levels", {0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0}, 0, 1);
  if (product({controllers.size(), scenarios.size(), conditions.size(), levels.size()}) > CellBuilder::kMaxCells) {
    k.r.problem("/params", "expands into more than 100000 cells; split it into several experiments");
    controllers.clear();
  }
  k.spec.var_columns = {"noise_goal", "noise_element", "p"};
  json conds = json::array();
  for (const auto& nc : conditions) conds.push_back({{"goal", nc.goal}, {"element", nc.element}});
  for (const auto& c : controllers)
    for (const auto& s : scenarios)
      for (const auto& nc : conditions)
        for (double p : levels) {
          int na, np;
          countsFor(s, n, na, np);
          Cell& cell = k.cells.add(c, s, m, na, np, "/params/elements");
          applyNoise(cell.world.sensor_noise, nc, p);
          cell.vars["noise_goal"] = nc.goal;
          cell.vars["noise_element"] = nc.element;
          cell.vars["p"] = p;
        }
  return {{"controllers", controllersJson(controllers)}, {"scenarios", scenarios}, {"shepherds", m},
          {"elements", n}, {"conditions", conds}, {"levels", levels}};
}

json expandEvaluation(CellKind& k) {
  const ControllerRef c = k.pr.controller("controller", "A+P");
  const int m = k.pr.integer("shepherds", 3, 1, 10000);
  const int na = k.pr.integer("active", 5, 0, 10000);
  const int np = k.pr.integer("passive", 5, 0, 10000);
  k.cells.add(c, "", m, na, np, "/params/active");
  return {{"controller", controllerToJson(c)}, {"shepherds", m}, {"active", na}, {"passive", np}};
}

// sweep: world field path -> its list of values (a grid over all of them); a field with
// named values (init_region.shape, active.order) takes those names
using Grid = std::vector<std::pair<std::string, std::vector<json>>>;

Grid sweepGrid(CellKind& k) {
  FieldShapes::note("/params/parameters", {{"type", "object"}, {"minProperties", 1},
                                           {"additionalProperties", {{"type", "array"}, {"minItems", 1}}}});
  const json* pj = k.r.field("parameters");
  if (!pj) return {{"init_region.side", {100.0, 200.0, 300.0}}, {"sensor_half_angle", {0.0, 1.0, 2.5, 5.0}}};
  Grid grid;
  if (!pj->is_object() || pj->empty()) {
    k.r.problem("/params/parameters", "must be a non-empty object from a world field path to its list of values");
    return grid;
  }
  for (auto it = pj->begin(); it != pj->end(); ++it) {
    const std::string ptr = "/params/parameters/" + it.key();
    const std::optional<WorldField> field = worldField(it.key());
    if (!field) {
      k.r.problem(ptr, "is not a world field (e.g. \"sensor_half_angle\", \"init_region.side\", \"active.speed\", \"active.order\")");
      continue;
    }
    std::vector<json> values;
    if (field->numeric()) {
      for (double x : k.pr.numberList(it.value(), ptr, -1e12, 1e12)) values.emplace_back(x);
    } else {
      values = k.pr.choiceList(it.value(), ptr, field->choices);
    }
    grid.emplace_back(it.key(), std::move(values));
  }
  return grid;
}

// Grid point `index` in odometer order (the last parameter varying fastest) set in `cell`.
void setGridPoint(Cell& cell, const Grid& grid, std::size_t index) {
  std::size_t rest = index;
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

json expandSweep(CellKind& k) {
  auto controllers = k.pr.controllers("controllers", kAllPresets);
  auto scenarios = k.pr.scenarios("scenarios", {"combined"});
  const int m = k.pr.integer("shepherds", 3, 1, 10000);
  const int n = k.pr.integer("elements", 10, 1, 10000);
  const Grid grid = sweepGrid(k);
  for (const auto& [path, values] : grid) k.spec.var_columns.push_back(path);
  json params_grid = json::object();
  for (const auto& [path, values] : grid) params_grid[path] = values;
  std::size_t combos = 1;
  for (const auto& g : grid) combos = product({combos, std::max<std::size_t>(1, g.second.size())});
  if (product({controllers.size(), scenarios.size(), combos}) > CellBuilder::kMaxCells) controllers.clear();
  for (const auto& c : controllers)
    for (const auto& s : scenarios)
      for (std::size_t i = 0; i < combos && !grid.empty() && !k.cells.full(); ++i) {
        int na, np;
        countsFor(s, n, na, np);
        setGridPoint(k.cells.add(c, s, m, na, np, "/params/elements"), grid, i);
      }
  return {{"controllers", controllersJson(controllers)}, {"scenarios", scenarios}, {"shepherds", m},
          {"elements", n}, {"parameters", params_grid}};
}

// Every cell must be a valid trial in its world; each problem once, at most about 50.
void validateCells(const ExperimentSpec& spec, const std::vector<std::string>& count_pointers, Problems& problems) {
  std::set<std::pair<std::string, std::string>> seen;
  for (std::size_t i = 0; i < spec.cells.size() && problems.size() < 50; ++i) {
    const Cell& cell = spec.cells[i];
    Problems local;
    if (spec.kind == Kind::kSweep)
      for (const FieldError& e : cell.world.validate()) local.push_back({"/params/parameters/" + e.field, e.problem});
    const TrialSetup setup{.shepherds = cell.shepherds, .active = cell.active, .passive = cell.passive,
                           .duration_s = spec.duration_s, .controller = cell.controller.values};
    for (const FieldError& e : setup.validate(cell.world)) {
      std::string ptr = e.field == "duration" ? "/params/duration" : count_pointers[i];
      if (e.field == "shepherds" && e.problem.find("bodies") == std::string::npos) ptr = "/params/shepherds";
      local.push_back({ptr, e.problem});
    }
    for (auto& p : local)
      if (seen.insert({p.pointer, p.problem}).second) problems.push_back(std::move(p));
  }
}

// A cell kind: trials and duration, the kind's own lists expanded into cells, the cells
// checked, then the fields nothing read reported.
template <ExpandCells expand>
json cellParams(ExperimentSpec& spec, const json& params, const ControllerLookup& lookup, Problems& problems) {
  ObjectReader r(params, "/params", problems);
  CellKind k{spec, r, ParamReader{r, lookup}, CellBuilder{spec, {}}, problems};
  spec.trials = k.pr.integer("trials", 100, 1, 1000000);
  r.number("duration", spec.duration_s);
  json out = expand(k);
  out["trials"] = spec.trials;
  out["duration"] = spec.duration_s;
  validateCells(spec, k.cells.count_pointers, problems);
  if (k.cells.full() || (spec.cells.empty() && problems.empty()))
    problems.push_back({"/params", "expands into more than 100000 cells (or none); split it into several experiments"});
  r.finish();
  return out;
}

// The table of kinds, in the order of enum Kind.
constexpr KindDef kKinds[] = {
    {Kind::kEvolution, "evolution", evolutionParams},
    {Kind::kGeneralization, "generalization", cellParams<expandGeneralization>},
    {Kind::kRatio, "ratio", cellParams<expandRatio>},
    {Kind::kSpeed, "speed", cellParams<expandSpeed>},
    {Kind::kNoise, "noise", cellParams<expandNoise>},
    {Kind::kEvaluation, "evaluation", cellParams<expandEvaluation>},
    {Kind::kSweep, "sweep", cellParams<expandSweep>},
};

constexpr bool inEnumOrder() {
  for (std::size_t i = 0; i < std::size(kKinds); ++i)
    if (static_cast<std::size_t>(kKinds[i].kind) != i) return false;
  return true;
}
static_assert(inEnumOrder(), "kKinds must list the kinds in the order of enum Kind");

}  // namespace

const KindDef* findKind(const std::string& name) {
  for (const KindDef& k : kKinds)
    if (name == k.name) return &k;
  return nullptr;
}

std::string kindList() {
  std::string list;
  for (const KindDef& k : kKinds) {
    if (!list.empty()) list += ", ";
    list += k.name;
  }
  return list;
}

const char* kindName(Kind k) { return kKinds[static_cast<std::size_t>(k)].name; }

const std::vector<std::string>& kindNames() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> v;
    for (const KindDef& k : kKinds) v.emplace_back(k.name);
    return v;
  }();
  return names;
}

std::optional<Kind> kindFromName(const std::string& name) {
  if (const KindDef* k = findKind(name)) return k->kind;
  return std::nullopt;
}

}  // namespace herdlab::jobs
