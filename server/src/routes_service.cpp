// The service itself: /health, /metrics, /openapi.json, /presets.
#include <cmath>
#include <map>
#include <sstream>

#include "api.h"
#include "herdlab/jobs/estimate/estimate.h"
#include "herdlab/jobs/embedded.h"
#include "herdlab/jobs/provenance.h"
#include "herdlab/jobs/spec/json_reader.h"
#include "herdlab/jobs/spec/spec.h"
#include "herdlab/jobs/spec/specs_doc.h"
#include "herdlab/jobs/spec/world_json.h"
#include "responses.h"

namespace herdlab::server {

using nlohmann::json;
// compiled in by schema/embed.cmake: schema/openapi.json, and presets/ (with quick/)
const std::vector<jobs::EmbeddedFile>& embeddedOpenApi();
const std::vector<jobs::EmbeddedFile>& embeddedPresets();
const std::vector<jobs::EmbeddedFile>& embeddedSpecsDoc();

Response Api::health(const Call&) {
  const double up = std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count();
  return jsonResponse(200, {{"status", "ok"}, {"uptime_seconds", up}, {"schema_version", jobs::Storage::schemaVersion()},
                            {"workers", options_.workers}, {"provenance", jobs::provenanceToJson(jobs::thisBuild())}});
}

Response Api::metricsText(const Call&) {
  std::ostringstream o;
  o << "# HELP herdlab_experiments Experiments by status.\n# TYPE herdlab_experiments gauge\n";
  for (const auto& [status, n] : storage_.countByStatus()) o << "herdlab_experiments{status=\"" << status << "\"} " << n << "\n";
  const jobs::Pool::Stats s = pool_.stats();
  o << "# HELP herdlab_statuses_unstored Experiments whose status the database did not take (read-only, or a failing or "
       "full disk): held in memory, counted above by that status, and stored once the database takes writes.\n"
       "# TYPE herdlab_statuses_unstored gauge\nherdlab_statuses_unstored "
    << storage_.heldStatuses() << "\n";
  o << "# HELP herdlab_trials_done_total Trials finished by this server since it started.\n"
       "# TYPE herdlab_trials_done_total counter\nherdlab_trials_done_total "
    << s.trials_done << "\n";
  o << "# HELP herdlab_trials_per_second Trial throughput over the last minute.\n"
       "# TYPE herdlab_trials_per_second gauge\nherdlab_trials_per_second "
    << s.trials_per_second << "\n";
  o << "# HELP herdlab_queue_length Experiments waiting for a slot.\n# TYPE herdlab_queue_length gauge\nherdlab_queue_length "
    << s.queued << "\n";
  o << "# HELP herdlab_running_experiments Experiments running.\n# TYPE herdlab_running_experiments gauge\n"
       "herdlab_running_experiments "
    << s.running << "\n";
  o << "# HELP herdlab_workers Simulation worker threads.\n# TYPE herdlab_workers gauge\nherdlab_workers " << s.workers << "\n";
  o << "# HELP herdlab_trial_requests_running POST /trials requests running now.\n"
       "# TYPE herdlab_trial_requests_running gauge\nherdlab_trial_requests_running "
    << trial_requests_running_.load() << "\n";
  o << "# HELP herdlab_trial_requests_total POST /trials requests that ran, by how they ended: done, refused (too many "
       "at once), abandoned (the client left or the server stopped; their trials stopped).\n"
       "# TYPE herdlab_trial_requests_total counter\n"
    << "herdlab_trial_requests_total{outcome=\"done\"} " << trial_requests_done_.load() << "\n"
    << "herdlab_trial_requests_total{outcome=\"refused\"} " << trial_requests_refused_.load() << "\n"
    << "herdlab_trial_requests_total{outcome=\"abandoned\"} " << trial_requests_abandoned_.load() << "\n";
  // the cost model against what happened: the last 20 experiments that ran 1 s or more
  const std::vector<std::pair<double, double>> runs = storage_.estimatesAndActuals(20, 1.0);
  double sum = 0, sum_abs = 0;
  for (const auto& [estimated, actual] : runs) {
    sum += estimated / actual - 1;
    sum_abs += std::abs(estimated / actual - 1);
  }
  const double n = std::max<double>(1.0, static_cast<double>(runs.size()));
  o << "# HELP herdlab_estimate_error Estimated / actual wall time - 1 over the last finished experiments that ran 1 s "
       "or more (at most 20): mean (its sign: estimates too long or too short) and mean absolute.\n"
       "# TYPE herdlab_estimate_error gauge\n"
    << "herdlab_estimate_error{stat=\"mean\"} " << sum / n << "\n"
    << "herdlab_estimate_error{stat=\"mean_abs\"} " << sum_abs / n << "\n";
  o << "# HELP herdlab_estimate_experiments The experiments herdlab_estimate_error is over.\n"
       "# TYPE herdlab_estimate_experiments gauge\nherdlab_estimate_experiments "
    << runs.size() << "\n";
  o << metrics_.prometheus();
  Response r;
  r.content_type = "text/plain; version=0.0.4; charset=utf-8";
  r.body = o.str();
  return r;
}

Response Api::openapi(const Call&) {
  Response r;
  r.body = std::string(embeddedOpenApi().front().text);
  return r;
}

namespace {
// A field's shape as the readers recorded it (type, range, items), with its help from
// docs/specs.md (the meaning column, as plain text).
nlohmann::ordered_json describe(const nlohmann::ordered_json* shape, const jobs::SpecsDocRow* doc) {
  nlohmann::ordered_json f = shape ? *shape : nlohmann::ordered_json::object();
  if (doc) f["help"] = jobs::plainText(doc->meaning);
  return f;
}

void flattenWorld(const json& j, const std::string& prefix, std::vector<std::string>& out) {
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string path = prefix.empty() ? it.key() : prefix + "." + it.key();
    if (it.value().is_object()) flattenWorld(it.value(), path, out);
    else out.push_back(path);
  }
}
}  // namespace

Response Api::kinds(const Call&) {
  // each kind's parameters with their defaults, as the spec of the kind alone resolves,
  // and per parameter its type and range as the spec's readers take it and its help as
  // docs/specs.md gives it (embedded; a test reads the page against the same defaults)
  static const std::map<std::string, std::vector<jobs::SpecsDocRow>> doc =
      jobs::readSpecsDoc(embeddedSpecsDoc().front().text);
  using ordered = nlohmann::ordered_json;
  auto rowsOf = [&](const std::string& section) -> const std::vector<jobs::SpecsDocRow>& {
    static const std::vector<jobs::SpecsDocRow> none;
    const auto it = doc.find(section);
    return it == doc.end() ? none : it->second;
  };
  // each field: its shape as recorded at `pointer`, with its help
  auto fieldOf = [](const jobs::FieldShapes& shapes, const std::string& pointer, const jobs::SpecsDocRow* row) {
    return describe(shapes.shapes().contains(pointer) ? &shapes.shapes()[pointer] : nullptr, row);
  };
  ordered items = ordered::array();
  for (const std::string& kind : jobs::kindNames()) {
    jobs::FieldShapes shapes;
    const json resolved = jobs::parseSpec({{"kind", kind}}).resolved;
    const json& params = resolved.at("params");
    // in the page's order (a documented one the resolved spec leaves out is given instead
    // of another), then any the page does not have
    ordered fields = ordered::object();
    for (const jobs::SpecsDocRow& row : rowsOf("`" + kind + "`")) fields[row.name] = fieldOf(shapes, "/params/" + row.name, &row);
    for (auto it = params.begin(); it != params.end(); ++it)
      if (!fields.contains(it.key())) fields[it.key()] = fieldOf(shapes, "/params/" + it.key(), nullptr);
    items.push_back({{"name", kind}, {"params", params}, {"fields", fields}});
  }
  const json world = jobs::parseSpec({{"kind", "evaluation"}}).resolved.at("world");
  std::vector<std::string> paths;
  flattenWorld(world, "", paths);
  std::map<std::string, const jobs::SpecsDocRow*> world_rows;
  for (const jobs::SpecsDocRow& row : rowsOf("World")) world_rows[row.name] = &row;
  ordered world_fields = ordered::object();
  for (const std::string& path : paths) {
    const std::optional<jobs::WorldField> w = jobs::worldField(path);
    ordered shape = {{"type", "number"}};
    if (w && !w->numeric()) shape = {{"type", "string"}, {"enum", w->choices}};
    const auto row = world_rows.find(path);
    world_fields[path] = describe(&shape, row == world_rows.end() ? nullptr : row->second);
  }
  return orderedJsonResponse(200, ordered{{"kinds", items}, {"world", world}, {"world_fields", world_fields},
                                          {"seed", jobs::parseSpec({{"kind", "evaluation"}}).resolved.at("seed")}});
}

Response Api::presets(const Call&) {
  // titles.json: a title per analysis; scale.json: what scale each preset is and how long
  // it took (or is estimated to take) on the development machine, {full, quick} per name
  json titles = json::object(), scales = json::object();
  for (const jobs::EmbeddedFile& f : embeddedPresets()) {
    if (f.path == "titles.json") titles = json::parse(f.text);
    if (f.path == "scale.json") scales = json::parse(f.text);
  }
  json items = json::array();
  // presets/NAME.json at the published scale, presets/quick/NAME.json reduced
  for (const bool quick : {false, true})
    for (const jobs::EmbeddedFile& f : embeddedPresets()) {
      const bool in_quick = f.path.rfind("quick/", 0) == 0;
      if (f.path == "titles.json" || f.path == "scale.json" || in_quick != quick) continue;
      const std::string file(f.path.substr(in_quick ? 6 : 0));
      const std::string name = file.substr(0, file.size() - 5);
      const json spec = json::parse(f.text);
      const jobs::ExperimentSpec parsed = jobs::parseSpec(spec);
      const std::string description = scales.contains(name) ? scales[name].value(quick ? "quick" : "full", "") : "";
      items.push_back({{"name", name}, {"quick", quick}, {"title", titles.value(name, name)}, {"description", description},
                       {"kind", spec["kind"]}, {"spec", spec},
                       {"estimate", jobs::estimateToJson(jobs::estimate(parsed, options_.workers, pool_.costModel()))}});
    }
  return jsonResponse(200, {{"presets", items}});
}

}  // namespace herdlab::server
