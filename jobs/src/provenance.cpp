#include "herdlab/jobs/provenance.h"

#include "herdlab/simcore/box2d_version.h"
#include "herdlab_git_commit.h"  // generated at build time (cmake/git_commit.cmake)

// set by jobs/CMakeLists.txt
#ifndef HERDLAB_VERSION
#define HERDLAB_VERSION "unknown"
#endif
#ifndef HERDLAB_COMPILER
#define HERDLAB_COMPILER "unknown"
#endif

namespace herdlab::jobs {

const Provenance& thisBuild() {
  static const Provenance p{HERDLAB_VERSION, HERDLAB_GIT_COMMIT, box2dVersion(), HERDLAB_COMPILER};
  return p;
}

nlohmann::json provenanceToJson(const std::optional<Provenance>& p) {
  if (!p) return nullptr;
  return {{"herdlab_version", p->herdlab_version}, {"git_commit", p->git_commit},
          {"box2d_version", p->box2d_version}, {"compiler", p->compiler}};
}

std::optional<Provenance> provenanceFromJson(const nlohmann::json& j) {
  if (!j.is_object()) return std::nullopt;
  Provenance p;
  for (auto [key, out] : {std::pair{"herdlab_version", &p.herdlab_version}, std::pair{"git_commit", &p.git_commit},
                          std::pair{"box2d_version", &p.box2d_version}, std::pair{"compiler", &p.compiler}}) {
    const auto it = j.find(key);
    if (it == j.end() || !it->is_string()) return std::nullopt;
    *out = it->get<std::string>();
  }
  return p;
}

std::string describe(const Provenance& p) {
  return "herdlab " + p.herdlab_version + " (commit " + p.git_commit + ", Box2D " + p.box2d_version + ", " + p.compiler + ")";
}

}  // namespace herdlab::jobs
