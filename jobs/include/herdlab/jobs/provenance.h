// What produced an experiment: the herdlab version and the git commit it was built from,
// the Box2D version and the compiler. Recorded with each experiment when it is created
// (an imported one keeps its archive's), shown by GET /experiments/{id}, the JSON
// results, the archive, GET /health and `herdlab --version`. Experiments stored before
// herdlab recorded it have none (null).
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string>

namespace herdlab::jobs {

struct Provenance {
  std::string herdlab_version;  // e.g. "0.1.0"
  std::string git_commit;       // 12 hex digits, "-dirty" if the tree had changes, or "unknown"
  std::string box2d_version;    // e.g. "2.4.1"
  std::string compiler;         // e.g. "GNU 12.2.0"
  bool operator==(const Provenance&) const = default;
};

// This build's.
const Provenance& thisBuild();

// {"herdlab_version", "git_commit", "box2d_version", "compiler"}, or null when unknown.
nlohmann::json provenanceToJson(const std::optional<Provenance>& p);
// The object above (every field a string); nullopt for null or anything else.
std::optional<Provenance> provenanceFromJson(const nlohmann::json& j);
// "herdlab 0.1.0 (commit 0123456789ab, Box2D 2.4.1, GNU 12.2.0)"
std::string describe(const Provenance& p);

}  // namespace herdlab::jobs
