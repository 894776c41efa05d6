// A file compiled into the binary by schema/embed.cmake (migrations, the OpenAPI
// document, presets), so that herdlab needs no data files at run time.
#pragma once

#include <string_view>
#include <vector>

namespace herdlab::jobs {

struct EmbeddedFile {
  std::string_view path;  // relative to the folder it was embedded from
  std::string_view text;
};

}  // namespace herdlab::jobs
