// A finished experiment as one JSON document, for moving results between databases:
// `herdlab run --out FILE` writes it under "archive" (e.g. on a cluster's scratch disk),
// `herdlab import FILE --db DB` loads it (e.g. into the database herdlab serve uses).
// Every double is written so that it reads back to the same bits, so the imported
// experiment's CSV files equal the original's byte for byte.
#pragma once

#include <nlohmann/json.hpp>

#include "herdlab/jobs/storage/storage.h"

namespace herdlab::jobs {

inline constexpr const char* kArchiveFormat = "herdlab-experiment";
inline constexpr int kArchiveVersion = 1;

// format, version, experiment, trials, cells, generations (with the CMA-ES states), runs
// and the evolved controller.
nlohmann::json archiveToJson(Storage& storage, const ExperimentRow& e);

// Reads an archive and checks it against its own resolved spec: the kind, the spec's
// hash, a done status, and exactly the trials, cells, generations and runs that spec
// makes. Throws ValidationError with every problem at its pointer under `pointer`.
ExperimentArchive archiveFromJson(const nlohmann::json& j, const std::string& pointer = "");

}  // namespace herdlab::jobs
