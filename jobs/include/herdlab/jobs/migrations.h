#pragma once
#include <string>
#include <vector>

namespace herdlab::jobs {
struct Migration {
  int version;       // NNN of schema/NNN_name.sql
  const char* name;
  const char* sql;
};
// Every migration of schema/, in version order (embedded at build time).
const std::vector<Migration>& migrations();
}  // namespace herdlab::jobs
