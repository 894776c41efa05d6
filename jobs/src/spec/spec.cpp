#include "herdlab/jobs/spec/spec.h"

#include <cstdio>

#include "herdlab/jobs/spec/json_reader.h"
#include "herdlab/jobs/spec/world_json.h"
#include "kinds.h"

namespace herdlab::jobs {

using nlohmann::json;

namespace {

// What the top level gives the kind: its name ("" when missing or not a string) and params.
struct TopLevel {
  std::string kind_name;
  json params = json::object();
};

// Reads kind, name, seed, world and params into `spec`; throws if `input` is no object.
TopLevel readTopLevel(const json& input, ExperimentSpec& spec, Problems& problems) {
  TopLevel t;
  ObjectReader top(input, "", problems);
  if (!top.ok()) throw ValidationError(std::move(problems));
  if (!top.string("kind", t.kind_name)) {
    if (!top.has("kind")) problems.push_back({"/kind", "is required: one of " + kindList()});
  } else if (auto k = kindFromName(t.kind_name)) {
    spec.kind = *k;
  } else {
    std::string what = "must be one of ";
    what += kindList() + "; got \"" + t.kind_name + "\"";
    problems.push_back({"/kind", std::move(what)});
  }
  spec.name = t.kind_name;
  // a name is a title (lists, CSV cells, file names): one line of text
  if (top.string("name", spec.name))
    if (const std::string why = textProblem(spec.name, kMaxTitleChars); !why.empty()) problems.push_back({"/name", why});
  top.uint64("seed", spec.seed);
  if (const json* w = top.field("world")) applyWorldJson(*w, spec.world, "/world", problems);
  if (const json* p = top.field("params")) t.params = *p;
  top.finish();
  return t;
}

// The whole spec with every default filled in: what identifies the experiment.
json resolvedSpec(const std::string& kind_name, const ExperimentSpec& spec, json params) {
  return {{"kind", kind_name}, {"name", spec.name}, {"seed", spec.seed}, {"world", worldToJson(spec.world)},
          {"params", std::move(params)}};
}

}  // namespace

long ExperimentSpec::totalTrials() const {
  if (evolution) return evolution->config.totalTrials();
  return static_cast<long>(cells.size()) * trials;
}

double ExperimentSpec::simulatedSeconds() const {
  if (evolution) return evolution->config.simulatedSeconds();
  return static_cast<double>(totalTrials()) * duration_s;
}

double ExperimentSpec::bodySeconds() const {
  if (evolution) {
    const EvolutionConfig& c = evolution->config;
    return c.simulatedSeconds() * (c.shepherds + c.active + c.passive);
  }
  double bodies = 0;  // summed over cells (they differ in their counts)
  for (const Cell& c : cells) bodies += c.shepherds + c.active + c.passive;
  return bodies * trials * duration_s;
}

Problems sizeProblems(const ExperimentSpec& spec, const SpecLimits& limits) {
  Problems out;
  const std::string trials_at = spec.evolution ? "/params/generations" : "/params/trials";
  const long trials = spec.totalTrials();
  const std::string made_of = spec.evolution ? "" : " (" + thousands(static_cast<double>(spec.cells.size())) + " cells x " + thousands(spec.trials) + " trials)";
  if (limits.trials > 0 && trials > limits.trials)
    out.push_back({trials_at, "the experiment has " + thousands(static_cast<double>(trials)) + " trials in all" + made_of +
                                  ", more than this server takes in one experiment (" + thousands(static_cast<double>(limits.trials)) +
                                  "; its operator sets that with --max-spec-trials): split it, or run it with herdlab run"});
  const double body_seconds = spec.bodySeconds();
  if (limits.body_seconds > 0 && body_seconds > limits.body_seconds)
    out.push_back({"/params/duration", "the experiment simulates " + thousands(body_seconds) + " body-seconds (trials x duration x bodies), more than this server takes in one experiment (" +
                                           thousands(limits.body_seconds) + "; its operator sets that with --max-spec-body-seconds)"});
  return out;
}

ExperimentSpec parseSpec(const json& input, const ControllerLookup& lookup) {
  ExperimentSpec spec;
  Problems problems;
  const TopLevel top = readTopLevel(input, spec, problems);
  validateWorld(spec.world, "/world", problems);
  if (!problems.empty() && top.kind_name.empty()) throw ValidationError(std::move(problems));
  json params;
  if (const KindDef* kind = findKind(top.kind_name)) params = kind->parse(spec, top.params, lookup, problems);
  if (!problems.empty()) throw ValidationError(std::move(problems));
  spec.resolved = resolvedSpec(top.kind_name, spec, std::move(params));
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
  return {{"trials", e.trials},         {"simulated_seconds", e.simulated_s}, {"wall_seconds", e.wall_s},
          {"workers", e.workers},       {"correction", e.correction},         {"correction_from", e.correction_from}};
}

}  // namespace herdlab::jobs
