// docs/specs.md against the code: every kind's parameters and every world field with the
// default the resolved spec gives, so that the page cannot drift from kinds.cpp. Each
// table row is "| `name` | `JSON default` | meaning |" (or "required"); readSpecsDoc reads
// them, as GET /kinds does for each field's help.
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "herdlab/jobs/spec/problems.h"
#include "herdlab/jobs/spec/spec.h"
#include "herdlab/jobs/spec/specs_doc.h"

namespace herdlab::jobs {
namespace {

using nlohmann::json;

using Row = SpecsDocRow;

// Section title ("Top level", "`evaluation`", "World") -> its table's rows; a row whose
// format is wrong fails the test.
std::map<std::string, std::vector<Row>> readTables(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in) << path;
  std::ostringstream text;
  text << in.rdbuf();
  auto tables = readSpecsDoc(text.str());
  for (const auto& [section, rows] : tables)
    for (const Row& row : rows) EXPECT_EQ(row.problem, "") << path << ":" << row.line;
  return tables;
}

// A documented default against the resolved one: numbers as numbers, a controller by its name.
bool same(const json& doc, const json& resolved) {
  if (doc.is_number() && resolved.is_number()) return doc.get<double>() == resolved.get<double>();
  if (doc.is_string() && resolved.is_object() && resolved.contains("name")) return doc == resolved["name"];
  if (doc.is_array() && resolved.is_array()) {
    if (doc.size() != resolved.size()) return false;
    for (std::size_t i = 0; i < doc.size(); ++i)
      if (!same(doc[i], resolved[i])) return false;
    return true;
  }
  if (doc.is_object() && resolved.is_object()) {
    if (doc.size() != resolved.size()) return false;
    for (auto it = doc.begin(); it != doc.end(); ++it)
      if (!resolved.contains(it.key()) || !same(it.value(), resolved[it.key()])) return false;
    return true;
  }
  return doc == resolved;
}

void flatten(const json& j, const std::string& prefix, std::map<std::string, json>& out) {
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string path = prefix.empty() ? it.key() : prefix + "." + it.key();
    if (it.value().is_object()) flatten(it.value(), path, out);
    else out[path] = it.value();
  }
}

const std::string kSpecs = std::string(HERDLAB_DOCS_DIR) + "/specs.md";

TEST(SpecsDoc, EveryKindsParametersWithTheirDefaults) {
  const auto tables = readTables(kSpecs);
  for (const std::string& kind : kindNames()) {
    SCOPED_TRACE(kind);
    const auto table = tables.find("`" + kind + "`");
    ASSERT_NE(table, tables.end()) << "docs/specs.md has no section ## `" << kind << "`";
    const json params = parseSpec({{"kind", kind}}).resolved.at("params");
    std::map<std::string, const Row*> documented;
    for (const Row& row : table->second) documented[row.name] = &row;
    for (auto it = params.begin(); it != params.end(); ++it) {
      const auto doc = documented.find(it.key());
      ASSERT_NE(doc, documented.end()) << "docs/specs.md does not document " << kind << "'s parameter " << it.key();
      ASSERT_TRUE(doc->second->value) << it.key() << " has a default, " << it.value().dump();
      EXPECT_TRUE(same(*doc->second->value, it.value()))
          << "docs/specs.md:" << doc->second->line << ": " << kind << "'s " << it.key() << " defaults to " << it.value().dump()
          << ", not " << doc->second->value->dump();
    }
    // a parameter the resolved spec leaves out (given only instead of another) is one
    // the kind takes, with the documented value
    for (const Row& row : table->second) {
      if (params.contains(row.name) || !row.value || row.value->is_null()) continue;
      json spec = {{"kind", kind}, {"params", {{row.name, *row.value}}}};
      EXPECT_NO_THROW(parseSpec(spec)) << "docs/specs.md:" << row.line << ": " << kind << " does not take " << spec.dump();
    }
  }
}

TEST(SpecsDoc, TheTopLevelAndEveryWorldFieldWithTheirDefaults) {
  const auto tables = readTables(kSpecs);
  const json resolved = parseSpec({{"kind", "evaluation"}}).resolved;
  ASSERT_TRUE(tables.count("Top level"));
  bool seed = false;
  for (const Row& row : tables.at("Top level"))
    if (row.name == "seed") {
      seed = true;
      EXPECT_TRUE(row.value && same(*row.value, resolved.at("seed"))) << "docs/specs.md:" << row.line;
    }
  EXPECT_TRUE(seed) << "docs/specs.md does not document the seed";

  ASSERT_TRUE(tables.count("World"));
  std::map<std::string, json> world;
  flatten(resolved.at("world"), "", world);
  std::map<std::string, const Row*> documented;
  for (const Row& row : tables.at("World")) documented[row.name] = &row;
  for (const auto& [path, value] : world) {
    const auto doc = documented.find(path);
    ASSERT_NE(doc, documented.end()) << "docs/specs.md does not document the world field " << path;
    EXPECT_TRUE(doc->second->value && same(*doc->second->value, value))
        << "docs/specs.md:" << doc->second->line << ": " << path << " defaults to " << value.dump();
  }
  for (const auto& [path, row] : documented) EXPECT_TRUE(world.count(path)) << "docs/specs.md:" << row->line << ": no world field " << path;
}

}  // namespace
}  // namespace herdlab::jobs
