#include "cli_import.h"

#include <iostream>
#include <memory>

#include "cli_common.h"
#include "herdlab/jobs/results/archive.h"
#include "herdlab/jobs/storage/storage.h"

namespace herdlab::cli {
namespace {

struct ImportFlags {
  std::string file;
  std::string db = "data/herdlab.db";
};

// Says so when the archive was made by another build than this one (its numbers may then
// differ from what this build would compute for the same spec).
void noteOtherBuild(const std::string& file, const std::optional<jobs::Provenance>& made_by) {
  const jobs::Provenance& here = jobs::thisBuild();
  if (!made_by) {
    std::cerr << "herdlab import: note: " << file << " does not say which herdlab made it (before herdlab recorded that); this is "
              << jobs::describe(here) << "\n";
  } else if (*made_by != here) {
    std::cerr << "herdlab import: note: " << file << " was made by " << jobs::describe(*made_by) << "; this is "
              << jobs::describe(here) << "\n";
  }
}

int runImport(const ImportFlags& f) {
  const std::optional<nlohmann::json> read = readJsonFile("import", f.file);
  if (!read) return kExitUsage;
  // herdlab run --out writes the archive under "archive"; a bare archive is fine too
  const bool wrapped = read->is_object() && read->contains("archive");
  const nlohmann::json& doc = wrapped ? (*read)["archive"] : *read;
  std::optional<jobs::ExperimentArchive> archive;
  try {
    archive = jobs::archiveFromJson(doc, wrapped ? "/archive" : "");
  } catch (const jobs::ValidationError& e) {
    for (const auto& p : e.problems()) std::cerr << "herdlab import: " << f.file << ": " << (p.pointer.empty() ? "/" : p.pointer) << ": " << p.problem << "\n";
    return kExitUsage;
  }
  const jobs::ExperimentRow& e = archive->experiment;
  noteOtherBuild(f.file, e.provenance);
  jobs::Storage storage(f.db);
  // the same experiment, finished, is there already: importing twice changes nothing
  if (const std::optional<long> id = storage.findByHash(e.spec_hash)) {
    if (storage.experiment(*id)->status == jobs::Status::kDone) {
      std::cerr << "herdlab import: " << f.db << " holds this experiment already, finished, as experiment " << *id << "\n";
      std::cout << *id << "\n";
      return kExitOk;
    }
  }
  const std::string what = e.kind + ", \"" + e.name + "\", " + std::to_string(e.trials_total) + " trials";
  const long id = storage.importExperiment(std::move(*archive));
  std::cerr << "herdlab import: experiment " << id << " (" << what << ") into " << f.db << "\n";
  std::cout << id << "\n";
  return kExitOk;
}

}  // namespace

std::function<int()> addImportCommand(CLI::App& app) {
  auto f = std::make_shared<ImportFlags>();
  CLI::App* cmd = app.add_subcommand("import", "Load a finished experiment written by herdlab run --out (e.g. on a cluster) into a database");
  cmd->add_option("results", f->file, "The file herdlab run --out wrote")->required();
  cmd->add_option("--db", f->db, "SQLite database to load it into (created if missing; e.g. herdlab serve's)")->capture_default_str();
  return [f] { return runImport(*f); };
}

}  // namespace herdlab::cli
