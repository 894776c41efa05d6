// The published study's analyses as ready specs (presets/ and presets/quick/), embedded.
#pragma once
#include <vector>

namespace herdlab::server {
struct EmbeddedPreset {
  const char* name;  // file name without .json, e.g. "evolution-A"
  bool quick;        // presets/quick/: few trials and short runs, minutes on a laptop
  const char* spec;  // the JSON text
};
const std::vector<EmbeddedPreset>& embeddedPresets();
extern const char* const kPresetTitles;  // presets/titles.json: name -> title
}  // namespace herdlab::server
