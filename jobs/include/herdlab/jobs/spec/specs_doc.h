// docs/specs.md read as data: each section's table of fields ("| `name` | `JSON default` |
// meaning |", or "required"). A test reads the page against the code so that it cannot
// drift; GET /kinds serves its meanings as each field's help.
#pragma once

#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace herdlab::jobs {

struct SpecsDocRow {
  std::string name;
  std::optional<nlohmann::json> value;  // the documented default; nullopt: "required"
  std::string meaning;                  // as written (Markdown)
  int line = 0;
  std::string problem;  // what is wrong with the row's format, if anything
};

// Section title ("Top level", "`evaluation`", "World") -> its table's rows, in order.
std::map<std::string, std::vector<SpecsDocRow>> readSpecsDoc(std::string_view text);

// Markdown as plain text: [text](link) as text, `code` as code, **bold** as bold.
std::string plainText(std::string_view markdown);

}  // namespace herdlab::jobs
