#include "herdlab/jobs/spec/specs_doc.h"

namespace herdlab::jobs {

using nlohmann::json;

std::map<std::string, std::vector<SpecsDocRow>> readSpecsDoc(std::string_view text) {
  std::map<std::string, std::vector<SpecsDocRow>> tables;
  std::string section;
  int n = 0;
  std::size_t at = 0;
  while (at <= text.size()) {
    const std::size_t end = std::min(text.find('\n', at), text.size());
    const std::string line(text.substr(at, end - at));
    at = end + 1;
    ++n;
    if (line.rfind("## ", 0) == 0) {
      section = line.substr(3);
      continue;
    }
    if (line.rfind("| `", 0) != 0) continue;
    // | `name` | `default` | meaning |
    const std::size_t name_end = line.find("` |", 3);
    if (name_end == std::string::npos) continue;
    SpecsDocRow row{line.substr(3, name_end - 3), std::nullopt, "", n, ""};
    std::string rest = line.substr(name_end + 3);
    rest = rest.substr(std::min(rest.size(), rest.find_first_not_of(' ')));
    std::size_t meaning_at = std::string::npos;
    if (rest.rfind("required", 0) == 0) {
      meaning_at = rest.find('|');
    } else if (rest.empty() || rest.front() != '`') {
      row.problem = "a default in backticks";
    } else {
      const std::size_t close = rest.find("` |");
      if (close == std::string::npos) {
        row.problem = "a default in backticks";
      } else {
        row.value = json::parse(rest.substr(1, close - 1), nullptr, false);
        if (row.value->is_discarded()) row.problem = "not JSON: " + rest.substr(1, close - 1);
        meaning_at = close + 2;
      }
    }
    if (meaning_at != std::string::npos) {
      std::string meaning = rest.substr(meaning_at + 1);
      if (!meaning.empty() && meaning.back() == '|') meaning.pop_back();
      const std::size_t first = meaning.find_first_not_of(' '), last = meaning.find_last_not_of(' ');
      row.meaning = first == std::string::npos ? "" : meaning.substr(first, last - first + 1);
    }
    tables[section].push_back(std::move(row));
  }
  return tables;
}

std::string plainText(std::string_view md) {
  std::string out;
  for (std::size_t i = 0; i < md.size(); ++i) {
    const char c = md[i];
    if (c == '`') continue;
    if (c == '*' && i + 1 < md.size() && md[i + 1] == '*') {
      ++i;
      continue;
    }
    if (c == '[') {
      const std::size_t close = md.find("](", i);
      const std::size_t paren = close == std::string_view::npos ? close : md.find(')', close);
      if (paren != std::string_view::npos && md.substr(i + 1, close - i - 1).find('[') == std::string_view::npos) {
        out += plainText(md.substr(i + 1, close - i - 1));
        i = paren;
        continue;
      }
    }
    out += c;
  }
  return out;
}

}  // namespace herdlab::jobs
