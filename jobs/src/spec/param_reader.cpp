#include "param_reader.h"

#include <algorithm>
#include <cmath>

#include "herdlab/jobs/spec/scenario.h"

namespace herdlab::jobs {

using nlohmann::json;

namespace {
using ordered = nlohmann::ordered_json;
ordered listOf(ordered items) { return {{"type", "array"}, {"minItems", 1}, {"items", std::move(items)}}; }
const ordered kController = {{"type", "controller"}};
}  // namespace

std::vector<ControllerRef> ParamReader::controllers(const char* key, const std::vector<std::string>& defaults) {
  FieldShapes::note(r.pointerOf(key), listOf(kController));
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

ControllerRef ParamReader::controller(const char* key, const std::string& fallback) {
  FieldShapes::note(r.pointerOf(key), kController);
  const json* v = r.field(key);
  if (!v) return {fallback, *findPreset(fallback)};
  Problems ps;
  auto c = resolveController(*v, r.pointerOf(key), ps, lookup);
  for (auto& p : ps) r.problem(p.pointer, p.problem);
  return c ? *c : ControllerRef{fallback, *findPreset(fallback)};
}

std::vector<std::string> ParamReader::scenarios(const char* key, const std::vector<std::string>& defaults) {
  FieldShapes::note(r.pointerOf(key), listOf({{"type", "string"}, {"enum", {"active", "passive", "combined"}}}));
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

std::vector<int> ParamReader::ints(const char* key, const std::vector<int>& defaults, int lo, int hi) {
  FieldShapes::note(r.pointerOf(key), listOf({{"type", "integer"}, {"minimum", lo}, {"maximum", hi}}));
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

std::vector<double> ParamReader::numbers(const char* key, const std::vector<double>& defaults, double lo, double hi) {
  FieldShapes::note(r.pointerOf(key), listOf({{"type", "number"}, {"minimum", lo}, {"maximum", hi}}));
  const json* v = r.field(key);
  if (!v) return defaults;
  return numberList(*v, r.pointerOf(key), lo, hi);
}

std::vector<double> ParamReader::numberList(const json& v, const std::string& pointer, double lo, double hi) {
  FieldShapes::note(pointer, listOf({{"type", "number"}, {"minimum", lo}, {"maximum", hi}}));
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

std::vector<json> ParamReader::choiceList(const json& v, const std::string& pointer, const std::vector<std::string>& choices) {
  FieldShapes::note(pointer, listOf({{"type", "string"}, {"enum", choices}}));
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

int ParamReader::integer(const char* key, int fallback, int lo, int hi) {
  int v = fallback;
  r.integer(key, v, lo, hi);
  return v;
}

Cell& CellBuilder::add(const ControllerRef& c, const std::string& scenario, int m, int na, int np, std::string count_pointer) {
  if (full()) return spec.cells.back();  // expansion stops; reported by the caller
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

std::size_t product(std::initializer_list<std::size_t> sizes) {
  std::size_t p = 1;
  for (std::size_t n : sizes) p = n == 0 ? 0 : (p > 1000000 / n ? 1000001 : p * n);
  return p;
}

json controllersJson(const std::vector<ControllerRef>& cs) {
  json a = json::array();
  for (const auto& c : cs) a.push_back(controllerToJson(c));
  return a;
}

}  // namespace herdlab::jobs
