// /controllers: the named controllers (presets, stored, evolved).
#include <algorithm>
#include <cctype>

#include "api.h"
#include "herdlab/jobs/running/simulate.h"
#include "herdlab/jobs/spec/controllers.h"
#include "herdlab/jobs/spec/json_reader.h"
#include "responses.h"

namespace herdlab::server {

using nlohmann::json;

namespace {
json controllerJson(const jobs::ControllerRow& c) {
  json j = {{"name", c.name}, {"values", c.values}, {"source", c.source}, {"description", c.description}, {"created_at", c.created_at}};
  j["experiment_id"] = c.experiment_id ? json(*c.experiment_id) : json(nullptr);
  return j;
}
}  // namespace

Response Api::listControllers(const Call&) {
  json items = json::array();
  for (const jobs::ControllerRow& c : storage_.controllers()) items.push_back(controllerJson(c));
  return jsonResponse(200, {{"controllers", items}});
}

Response Api::getController(const Call& c) {
  const std::string& name = c.params.at("name");
  const auto row = storage_.controller(name);
  if (!row) return errorResponse(404, "no controller '" + name + "'");
  return jsonResponse(200, controllerJson(*row));
}

Response Api::createController(const Call& c) {
  const json body = jobs::parseJsonDocument(c.request.body);
  if (body.is_discarded()) return errorResponse(400, "the body is not valid JSON");
  jobs::Problems problems;
  std::string name, description;
  std::optional<jobs::ControllerRef> values;
  {
    jobs::ObjectReader r(body, "", problems);
    if (!r.string("name", name) && !r.has("name")) problems.push_back({"/name", "is required"});
    if (r.string("description", description) && !description.empty())
      if (const std::string why = jobs::textProblem(description, 2000, true); !why.empty()) problems.push_back({"/description", why});
    if (const json* v = r.field("values")) {
      if (!v->is_array()) problems.push_back({"/values", "must be an array of 8 numbers in [-1, 1]"});
      else values = jobs::resolveController(*v, "/values", problems);
    } else {
      problems.push_back({"/values", "is required: 8 numbers in [-1, 1]"});
    }
    r.finish();
  }
  if (body.is_object() && body.contains("name") && body["name"].is_string())
    if (const std::string why = jobs::controllerNameProblem(name); !why.empty()) problems.push_back({"/name", why});
  if (!problems.empty()) return errorResponse(400, "invalid controller", problems);
  jobs::ControllerRow row{name, values->values, "stored", std::nullopt, description, ""};
  if (!storage_.addController(row)) return errorResponse(409, "a controller named '" + name + "' exists already");
  const auto stored = storage_.controller(name);
  Response r = jsonResponse(201, controllerJson(*stored));
  r.headers.emplace_back("Location", "/controllers/" + name);
  return r;
}

}  // namespace herdlab::server
