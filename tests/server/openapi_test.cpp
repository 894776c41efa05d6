// schema/openapi.json documents exactly the routes the server answers.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "api.h"
#include "target.h"

namespace herdlab::server {
namespace {

TEST(OpenApi, DocumentsEveryRouteAndNoOther) {
  std::ifstream in(HERDLAB_OPENAPI);
  std::stringstream ss;
  ss << in.rdbuf();
  const nlohmann::json doc = nlohmann::json::parse(ss.str());
  EXPECT_EQ(doc["openapi"].get<std::string>().substr(0, 2), "3.");
  std::set<std::pair<std::string, std::string>> documented, served;
  for (auto& [path, item] : doc["paths"].items())
    for (auto& [method, op] : item.items()) {
      std::string m = method;
      for (auto& c : m) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
      documented.insert({m, path});
      EXPECT_TRUE(op.contains("responses")) << method << " " << path;
    }
  for (const Route& r : Api::routes()) served.insert({r.method, r.pattern});
  EXPECT_EQ(documented, served);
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
}

}  // namespace
}  // namespace herdlab::server
