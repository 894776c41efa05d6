// What a web page in the researcher's browser, or a local
// user, could do to a running `herdlab serve`. Raw sockets where curl would tidy the
// request up (--path-as-is, bad bytes).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "fixture.h"

namespace herdlab::testing {
namespace {

using nlohmann::json;

std::string get(unsigned short port, const std::string& target, const std::string& host = "127.0.0.1") {
  return rawExchange(port, "GET " + target + " HTTP/1.1\r\nHost: " + host + "\r\nConnection: close\r\n\r\n");
}

std::string percentEncoded(const std::string& s) {
  std::string out;
  for (unsigned char c : s) {
    char buf[4];
    std::snprintf(buf, sizeof buf, "%%%02x", c);
    out += std::isalnum(c) ? std::string(1, static_cast<char>(c)) : std::string(buf);
  }
  return out;
}

// An absolute path replaced the web root, the check after it was a string prefix
// (web2 passed for web), links were followed, and every file of the folder was served.
TEST(Security, OnlyTheDashboardsOwnFilesAreServed) {
  Fixture f;
  namespace fs = std::filesystem;
  fs::create_directories(f.dir + "/web2");
  std::ofstream(f.dir + "/web2/secret.txt") << "web2 secret";
  fs::create_directories(f.web + "/css");
  fs::create_directories(f.web + "/vendor");
  std::ofstream(f.web + "/css/app.css") << "body{}";
  std::ofstream(f.web + "/vendor/plotly.min.js") << "var Plotly;";
  const std::vector<std::string> private_files = {"package.json", "package-lock.json", "node_modules/x/index.js",
                                                  "scripts/build.mjs", ".env", ".git/config", "js/.hidden.js", "css/notes.txt",
                                                  "js/index.html"};
  for (const std::string& p : private_files) {
    fs::create_directories(fs::path(f.web + "/" + p).parent_path());
    std::ofstream(f.web + "/" + p) << "private " << p;
  }
  fs::create_symlink(f.dir + "/secret.txt", f.web + "/js/leak.js");        // a link out of the folder
  fs::create_symlink("app.js", f.web + "/js/alias.js");                     // and one inside it
  fs::create_symlink(f.dir + "/web2", f.web + "/vendor/more");              // a folder link
  ServerProcess server(f.db, f.web);
  const unsigned short port = server.port();

  for (const std::string target : {"/", "/index.html", "/js/app.js", "/css/app.css", "/vendor/plotly.min.js"}) {
    const std::string reply = get(port, target);
    EXPECT_EQ(reply.substr(0, 12), "HTTP/1.1 200") << target << ": " << reply.substr(0, 80);
  }
  std::vector<std::string> refused = {
      "/" + f.dir + "/web2/secret.txt",  // "//tmp/.../web2/secret.txt"
      "/" + f.dir + "/secret.txt",
      "/%2f" + percentEncoded(f.dir.substr(1) + "/web2/secret.txt"),
      "/../web2/secret.txt", "/%2e%2e/web2/secret.txt", "/js/..%2f..%2fsecret.txt",
      "/js/leak.js", "/js/alias.js", "/vendor/more/secret.txt", "/js//app.js",
  };
  for (const std::string& p : private_files) refused.push_back("/" + p);
  for (const std::string& target : refused) {
    const std::string reply = get(port, target);
    EXPECT_EQ(reply.substr(0, 12), "HTTP/1.1 404") << target << ": " << reply.substr(0, 80);
    // (the 404 names the path asked for; none of the files' contents may come back)
    for (const std::string content : {"web2 secret", "not for the web", "private ", "export const"})
      EXPECT_EQ(reply.find(content), std::string::npos) << target << ": " << reply;
  }
}

// An HTML form on any site could cancel experiments, and a DNS-rebinding page
// (its own name, resolving to 127.0.0.1) could read everything and POST JSON.
TEST(Security, ChangesComeOnlyAsJsonFromThisServersOwnPages) {
  Fixture f;
  ServerProcess server(f.db, f.web);
  const unsigned short port = server.port();
  const std::string self = "127.0.0.1:" + std::to_string(port);
  const long id = submit(port, longSpec());
  ASSERT_TRUE(waitFor([&] { return body(httpGet(port, "/experiments/" + std::to_string(id)))["status"] == "running"; }));
  const std::string cancel = "/experiments/" + std::to_string(id) + "/cancel";
  auto post = [&](const std::string& target, const std::string& headers, const std::string& body) {
    return rawExchange(port, "POST " + target + " HTTP/1.1\r\nHost: " + self + "\r\n" + headers + "Content-Length: " +
                                 std::to_string(body.size()) + "\r\nConnection: close\r\n\r\n" + body);
  };
  // a form on another site: foreign Origin (403); a form or script without one: not JSON (415)
  EXPECT_EQ(post(cancel, "Origin: http://evil.example\r\nContent-Type: application/x-www-form-urlencoded\r\n", "x=1").substr(0, 12), "HTTP/1.1 403");
  EXPECT_EQ(post(cancel, "Origin: null\r\nContent-Type: application/json\r\n", "{}").substr(0, 12), "HTTP/1.1 403");
  EXPECT_EQ(post(cancel, "Origin: http://localhost:1\r\nContent-Type: application/json\r\n", "{}").substr(0, 12), "HTTP/1.1 403");
  EXPECT_EQ(post(cancel, "Content-Type: application/x-www-form-urlencoded\r\n", "x=1").substr(0, 12), "HTTP/1.1 415");
  EXPECT_EQ(post(cancel, "Content-Type: text/plain\r\n", "{}").substr(0, 12), "HTTP/1.1 415");
  EXPECT_EQ(post(cancel, "", "").substr(0, 12), "HTTP/1.1 415");
  EXPECT_EQ(post("/experiments", "Origin: http://evil.example\r\nContent-Type: application/json\r\n", longSpec().dump()).substr(0, 12),
            "HTTP/1.1 403");
  const std::string del = rawExchange(port, "DELETE /experiments/" + std::to_string(id) + " HTTP/1.1\r\nHost: " + self +
                                                "\r\nConnection: close\r\n\r\n");
  EXPECT_EQ(del.substr(0, 12), "HTTP/1.1 415");
  EXPECT_EQ(body(httpGet(port, "/experiments/" + std::to_string(id)))["status"], "running");
  EXPECT_EQ(body(httpGet(port, "/experiments"))["total"], 1);

  // another name for this address (DNS rebinding): 421 for reads and changes alike
  const std::string rebound = get(port, "/experiments", "evil.example:" + std::to_string(port));
  EXPECT_EQ(rebound.substr(0, 12), "HTTP/1.1 421") << rebound;
  EXPECT_EQ(rebound.find("\"experiments\""), std::string::npos);
  EXPECT_EQ(rawExchange(port, "POST /experiments HTTP/1.1\r\nHost: evil.example\r\nContent-Type: application/json\r\n"
                              "Content-Length: 2\r\nConnection: close\r\n\r\n{}")
                .substr(0, 12),
            "HTTP/1.1 421");
  for (const std::string& host : std::vector<std::string>{"localhost:" + std::to_string(port), "127.0.0.1", "[::1]:" + std::to_string(port)})
    EXPECT_EQ(get(port, "/health", host).substr(0, 12), "HTTP/1.1 200") << host;
  // five digits but no port
  EXPECT_EQ(get(port, "/health", "127.0.0.1:99999").substr(0, 12), "HTTP/1.1 400");
  EXPECT_EQ(get(port, "/health", "127.0.0.1:65535").substr(0, 12), "HTTP/1.1 200");

  // its own page: JSON from its own origin goes through
  const HttpReply ok = httpChange(port, "POST", cancel, "", {{"Origin", "http://" + self}});
  EXPECT_EQ(ok.status, 202) << ok.body;

  // --allow-host: a name given on purpose (a proxy, a hosts entry) is served
  Fixture g;
  ServerProcess named(g.db, g.web, {"--allow-host", "lab.example", "--allow-host", "other.example"});
  const std::string lab = "lab.example:" + std::to_string(named.port());
  EXPECT_EQ(get(named.port(), "/health", lab).substr(0, 12), "HTTP/1.1 200");
  const HttpReply dry = httpPostJson(named.port(), "/experiments?dry_run=true", R"({"kind":"evaluation"})",
                                     {{"Host", lab}, {"Origin", "http://" + lab}});
  EXPECT_EQ(dry.status, 200) << dry.body;
  EXPECT_EQ(get(named.port(), "/health", "evil.example").substr(0, 12), "HTTP/1.1 421");
}

// GET /%ff gave a 500 carrying a JSON library's exception text.
TEST(Security, BadBytesInTheTargetGetA400WithAPlainMessage) {
  Fixture f;
  ServerProcess server(f.db, f.web);
  for (const std::string target : {"/%ff", "/experiments/%ff", "/%c0%ae", "/controllers/%ff%fe", "/%ed%a0%80",
                                   "/experiments?name=%ff", "/experiments?%c3=1", "/%", "/a%zz", "/%00", "/\xff", "/experiments/\xc3"}) {
    const std::string reply = get(server.port(), target);
    EXPECT_EQ(reply.substr(0, 12), "HTTP/1.1 400") << target << ": " << reply;
    const std::optional<ParsedReply> parsed = parseReply(reply);
    ASSERT_TRUE(parsed) << target;
    const json j = json::parse(parsed->reply.body, nullptr, false);
    ASSERT_TRUE(j.is_object()) << target << ": " << parsed->reply.body;
    const std::string message = j["error"]["message"].get<std::string>();
    EXPECT_TRUE(j["error"]["details"].is_array());
    for (const std::string leak : {"json.exception", "type_error", "parse_error", "invalid UTF-8 byte", "SQL", "internal"})
      EXPECT_EQ(message.find(leak), std::string::npos) << target << ": " << message;
  }
  EXPECT_EQ(httpGet(server.port(), "/health").status, 200);  // and it goes on
}

// Only ?dry_run=true and =1 counted; TRUE, a bare ?dry_run or a typo queued a
// real experiment. Now every boolean spelling counts, and any name a route does not take
// is a 400 that names it.
TEST(Security, QueryParametersAreCheckedOnEveryRoute) {
  Fixture f;
  ServerProcess server(f.db, f.web);
  const unsigned short port = server.port();
  const std::string spec = R"({"kind":"evaluation","params":{"trials":1,"duration":5}})";
  for (const std::string q : {"dry_run=TRUE", "dry_run", "dry_run=", "dry_run=yes", "dry_run=On", "dry_run=1"}) {
    const HttpReply r = httpPostJson(port, "/experiments?" + q, spec);
    EXPECT_EQ(r.status, 200) << q << ": " << r.body;
    EXPECT_TRUE(body(r)["valid"].get<bool>()) << q;
  }
  for (const std::string q : {"dryrun=true", "dry_run=maybe", "dry_run=true&dry_run=true", "DRY_RUN=true"}) {
    const HttpReply r = httpPostJson(port, "/experiments?" + q, spec);
    EXPECT_EQ(r.status, 400) << q << ": " << r.body;
    EXPECT_EQ(body(r)["error"]["details"][0]["pointer"], q.substr(0, q.find('='))) << r.body;
  }
  EXPECT_EQ(body(httpGet(port, "/experiments"))["total"], 0);  // nothing was queued by any of them
  EXPECT_EQ(httpPostJson(port, "/experiments?dry_run=false", spec).status, 201);
  EXPECT_EQ(body(httpGet(port, "/experiments"))["total"], 1);

  for (const std::string target : {"/health?x=1", "/experiments/1?verbose", "/experiments?limit=5&limit=6", "/experiments?sort=colour",
                                   "/?v=2", "/js/app.js?v=2", "/openapi.json?format=yaml"}) {
    const HttpReply r = httpGet(port, target);
    EXPECT_EQ(r.status, 400) << target << ": " << r.body;
  }
  const HttpReply named = httpGet(port, "/health?verbose=1");
  EXPECT_NE(named.body.find("verbose"), std::string::npos) << named.body;
  EXPECT_EQ(httpChange(port, "POST", "/experiments/1/cancel?force=1").status, 400);
  EXPECT_EQ(httpGet(port, "/experiments?limit=5&kind=evaluation").status, 200);
}

}  // namespace
}  // namespace herdlab::testing
