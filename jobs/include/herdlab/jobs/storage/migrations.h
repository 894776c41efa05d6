#pragma once
#include <string>
#include <vector>

#include "herdlab/jobs/embedded.h"

namespace herdlab::jobs {
struct Migration {
  int version;       // NNN of schema/NNN_name.sql
  std::string name;
  std::string sql;
};
// schema/NNN_*.sql as compiled in (schema/embed.cmake)
const std::vector<EmbeddedFile>& embeddedMigrations();
// Every migration of schema/, in version order (embedded at build time).
const std::vector<Migration>& migrations();
}  // namespace herdlab::jobs
