// schema/openapi.json documents exactly the route table (methods, paths, query
// parameters), every status code a request can get, and real schemas for what they carry.
#include <gtest/gtest.h>

#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <map>
#include <set>
#include <sstream>

#include "api.h"
#include "target.h"

namespace herdlab::server {
namespace {

using nlohmann::json;

json document() {
  std::ifstream in(HERDLAB_OPENAPI);
  std::stringstream ss;
  ss << in.rdbuf();
  return json::parse(ss.str());
}

std::string upper(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

TEST(OpenApi, DocumentsEveryRouteAndNoOther) {
  const json doc = document();
  EXPECT_EQ(doc["openapi"].get<std::string>().substr(0, 2), "3.");
  std::set<std::pair<std::string, std::string>> documented, served;
  for (auto& [path, item] : doc["paths"].items())
    for (auto& [method, op] : item.items()) {
      documented.insert({upper(method), path});
      EXPECT_TRUE(op.contains("responses")) << method << " " << path;
    }
  for (const Route& r : Api::routes()) served.insert({r.method, r.pattern});
  EXPECT_EQ(documented, served);
}

// the query parameters of each route are those its row takes (anything else is a 400),
// each of the type and range the row checks it against
TEST(OpenApi, DocumentsEachRoutesQueryParameters) {
  const json doc = document();
  auto resolve = [&](const json& schema) {
    if (!schema.contains("$ref")) return schema;
    const std::string ref = schema["$ref"];  // #/components/schemas/NAME
    return doc["components"]["schemas"][ref.substr(ref.rfind('/') + 1)];
  };
  for (const Route& r : Api::routes()) {
    std::string method = r.method;
    for (auto& c : method) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    const json& op = doc["paths"][r.pattern][method];
    std::map<std::string, json> documented;
    for (const json& p : op.value("parameters", json::array()))
      if (p["in"] == "query") documented[p["name"].get<std::string>()] = resolve(p["schema"]);
    std::set<std::string> taken, listed;
    for (const QueryParam& q : r.query) taken.insert(q.name);
    for (const auto& [name, schema] : documented) listed.insert(name);
    EXPECT_EQ(listed, taken) << r.method << " " << r.pattern;
    for (const QueryParam& q : r.query) {
      if (!documented.count(q.name)) continue;
      const json& schema = documented[q.name];
      const std::string at = r.method + " " + r.pattern + " ?" + q.name;
      switch (q.type) {
        case QueryParam::Type::kInteger:
          EXPECT_EQ(schema.value("type", ""), "integer") << at;
          EXPECT_EQ(schema.value("minimum", -1L), q.min) << at;
          if (q.max < 1000000000) {
            EXPECT_EQ(schema.value("maximum", -1L), q.max) << at;
          }
          break;
        case QueryParam::Type::kFlag: EXPECT_EQ(schema.value("type", ""), "boolean") << at; break;
        case QueryParam::Type::kChoice:
          EXPECT_EQ(schema.value("enum", json::array()), json(q.choices)) << at;
          break;
        case QueryParam::Type::kText: EXPECT_EQ(schema.value("type", ""), "string") << at; break;
        case QueryParam::Type::kNumber:
          EXPECT_EQ(schema.value("type", ""), "number") << at;
          EXPECT_EQ(schema.value("minimum", -1.0), q.low) << at;
          EXPECT_EQ(schema.value("maximum", -1.0), q.high) << at;
          break;
      }
    }
  }
}

// 405, 408, 413, 414, 421, 431 and 503 were missing.
TEST(OpenApi, EveryOperationListsTheCodesAnyRequestCanGet) {
  const json doc = document();
  for (auto& [path, item] : doc["paths"].items())
    for (auto& [method, op] : item.items()) {
      std::set<std::string> codes = {"400", "405", "408", "413", "414", "417", "421", "431", "500", "501", "503", "505"};
      if (method == "post" || method == "delete") codes.insert({"401", "403", "415", "507"});
      if (path.find('{') != std::string::npos) codes.insert("404");
      for (const std::string& code : codes) EXPECT_TRUE(op["responses"].contains(code)) << method << " " << path << " lacks " << code;
      for (auto& [code, r] : op["responses"].items())
        if (r.contains("$ref")) {
          const std::string name = r["$ref"].get<std::string>().substr(std::string("#/components/responses/").size());
          EXPECT_TRUE(doc["components"]["responses"].contains(name)) << r["$ref"];
        }
    }
  EXPECT_TRUE(doc["components"]["responses"]["Unavailable"]["headers"].contains("Retry-After"));
  EXPECT_TRUE(doc["components"]["responses"]["MethodNotAllowed"]["headers"].contains("Allow"));
}

// ... and `submitted`, and params, world, results and presets were a bare {"type": "object"}
TEST(OpenApi, SchemasSayWhatTheyHold) {
  const json doc = document();
  const json& schemas = doc["components"]["schemas"];
  EXPECT_TRUE(schemas["Experiment"]["properties"].contains("submitted"));
  for (const char* name : {"World", "Params", "Results", "PresetList", "Spec", "TrialResult"}) EXPECT_TRUE(schemas.contains(name)) << name;
  EXPECT_EQ(schemas["Spec"]["properties"]["world"]["$ref"], "#/components/schemas/World");
  EXPECT_EQ(schemas["Spec"]["properties"]["params"]["$ref"], "#/components/schemas/Params");
  EXPECT_TRUE(schemas["World"]["properties"]["init_region"]["properties"].contains("side"));
  // no object anywhere without a word of what it holds
  std::vector<std::string> bare;
  std::function<void(const json&, const std::string&)> walk = [&](const json& j, const std::string& at) {
    if (j.is_object()) {
      // (a property may be named "type" itself: its value is then a schema, not a type name)
      const bool object = j.contains("type") && j["type"].is_string() && j["type"] == "object";
      if (object && !j.contains("properties") && !j.contains("additionalProperties") && !j.contains("anyOf") &&
          !j.contains("oneOf") && !j.contains("allOf"))
        bare.push_back(at);
      for (auto& [k, v] : j.items()) walk(v, at + "/" + k);
    } else if (j.is_array()) {
      for (std::size_t i = 0; i < j.size(); ++i) walk(j[i], at + "/" + std::to_string(i));
    }
  };
  walk(doc, "");
  EXPECT_TRUE(bare.empty()) << bare.front();
  // every $ref resolves
  std::function<void(const json&)> refs = [&](const json& j) {
    if (j.is_object()) {
      if (j.contains("$ref")) {
        const std::string r = j["$ref"];
        EXPECT_TRUE(doc.contains(json::json_pointer(r.substr(1)))) << r;
      }
      for (auto& [k, v] : j.items()) refs(v);
    } else if (j.is_array()) {
      for (const json& v : j) refs(v);
    }
  };
  refs(doc);
}

TEST(Percent, DecodesAndRejectsMalformed) {
  std::string out;
  EXPECT_TRUE(percentDecode("/a%2Fb%41", out, false));
  EXPECT_EQ(out, "/a/bA");
  EXPECT_TRUE(percentDecode("a+b", out, true));
  EXPECT_EQ(out, "a b");
  EXPECT_TRUE(percentDecode("A+P", out, false));
  EXPECT_EQ(out, "A+P");
  EXPECT_FALSE(percentDecode("%4", out, false));
  EXPECT_FALSE(percentDecode("%zz", out, false));
  EXPECT_FALSE(percentDecode("%00", out, false));
  EXPECT_TRUE(isValidUtf8("r\xc3\xa9sum\xc3\xa9 \xce\xa9"));
  for (const char* bad : {"\xff", "\xc0\xae", "\xed\xa0\x80", "\xc3", "\xf4\x90\x80\x80"}) EXPECT_FALSE(isValidUtf8(bad)) << bad;
}

}  // namespace
}  // namespace herdlab::server
