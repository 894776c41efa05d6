// The experiment kinds of docs/model.md §7, one row each in the table of kinds.cpp. A new
// kind is an enum value (spec.h), a function that reads its params, and a row.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "herdlab/jobs/spec/controllers.h"
#include "herdlab/jobs/spec/problems.h"
#include "herdlab/jobs/spec/spec.h"

namespace herdlab::jobs {

// Reads a kind's `params` into `spec` (its cells, or its evolution), recording every
// problem at its pointer; returns the params with every default filled in.
using ParseKindParams = nlohmann::json (*)(ExperimentSpec& spec, const nlohmann::json& params,
                                           const ControllerLookup& lookup, Problems& problems);

struct KindDef {
  Kind kind;
  const char* name;
  ParseKindParams parse;
};

// The row of kind `name`, or null for an unknown name.
const KindDef* findKind(const std::string& name);
// "evolution, generalization, ..., sweep", for messages.
std::string kindList();

}  // namespace herdlab::jobs
