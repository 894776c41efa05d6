// Two experiments, or two controllers of one, compared cell by cell: cells matched on the
// variables both have, per cell each side's success with a Wilson 95 % interval, median
// completion with a bootstrap 95 % interval, and a Mann-Whitney U test of completion
// times (a trial that never completed ranks after every one that did), its p-value also
// Holm-adjusted over the cells compared. GET /compare serves it as JSON and CSV.
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "herdlab/jobs/refusal.h"
#include "herdlab/jobs/spec/controllers.h"
#include "herdlab/jobs/storage/storage.h"

namespace herdlab::jobs {

struct CompareRequest {
  // two experiments; or one, with two of its controllers
  std::vector<long> ids;
  std::vector<std::string> controllers;
};

struct Comparison {
  nlohmann::json experiments = nlohmann::json::array();  // each side: id, name, kind, status, controller, label
  bool comparable = true;
  std::vector<std::string> matched_on;
  nlohmann::json notes = nlohmann::json::array();
  nlohmann::json cells = nlohmann::json::array();  // vars, a, b, mann_whitney_u, _p, _p_holm, _method
  long first = 0, second = 0;                      // the two experiments' ids
};

// The comparison `request` asks for (its ids and controllers already checked for count).
// `abandoned` is asked between pages of trials: true stops it (Refusal kStopped). Refused
// kNotFound for an experiment that is not there (or was deleted meanwhile), kConflict for
// a stored spec that no longer resolves, kInvalid (field "controllers") for a controller
// the experiment has no cell of. DatabaseBusy passes through.
Outcome<Comparison> compareExperiments(Storage& storage, const ControllerLookup& lookup, const CompareRequest& request,
                                       const std::function<bool()>& abandoned);

nlohmann::json comparisonToJson(const Comparison& c);
// One row per cell: the matched variables, each side's figures (a_..., b_...), the test.
std::string comparisonCsv(const Comparison& c);

}  // namespace herdlab::jobs
