#include "herdlab/jobs/storage/migrations.h"

namespace herdlab::jobs {

const std::vector<Migration>& migrations() {
  // NNN_name.sql, in file-name order (the embedding sorts them)
  static const std::vector<Migration> all = [] {
    std::vector<Migration> out;
    for (const EmbeddedFile& f : embeddedMigrations())
      out.push_back({std::stoi(std::string(f.path.substr(0, 3))), std::string(f.path), std::string(f.text)});
    return out;
  }();
  return all;
}

}  // namespace herdlab::jobs
