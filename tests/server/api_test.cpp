// In process, without sockets: the one route table is the only dispatch (every row
// answers through its own handler), and the HTTP layer frames raw bytes as RFC 9112
// says, however they are split.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "api.h"
#include "herdlab/jobs/provenance.h"
#include "herdlab/jobs/running/pool.h"
#include "http_codec.h"

namespace herdlab::server {
namespace {

using nlohmann::json;

// A request as a same-origin client sends it.
Request request(const std::string& method, const std::string& target, const std::string& body) {
  Request r;
  r.method = method;
  r.target = target;
  r.headers["host"] = "127.0.0.1:8080";
  if (method == "POST" || method == "DELETE") r.headers["content-type"] = "application/json";
  r.body = body;
  return r;
}

struct InProcess {
  jobs::Storage storage{":memory:"};
  jobs::Pool pool{storage, {}};
  std::unique_ptr<Api> api;
  InProcess() {
    pool.shutdown();  // submissions are stored, never run
    api = std::make_unique<Api>(storage, pool, ApiOptions{});
  }
  Response call(const std::string& method, const std::string& target, const std::string& body = "") {
    return api->handle(request(method, target, body));
  }
};

// The old router had a table and an if chain that had to agree by hand; a route missing
// from the chain answered an empty 200.
TEST(Routes, EveryRowOfTheTableAnswersThroughItsHandler) {
  InProcess w;
  ASSERT_EQ(w.call("POST", "/experiments", R"({"kind":"evaluation","params":{"trials":1,"duration":5}})").status, 201);
  for (const Route& rt : Api::routes()) {
    std::string path = rt.pattern;
    if (auto at = path.find("{id}"); at != std::string::npos) path.replace(at, 4, "1");
    if (auto at = path.find("{name}"); at != std::string::npos) path.replace(at, 6, "A");
    const Response r = w.call(rt.method, path, rt.method == "POST" ? "{}" : "");
    EXPECT_EQ(r.route, rt.pattern) << rt.method << " " << path;
    EXPECT_NE(r.status, 405) << rt.method << " " << path;
    EXPECT_TRUE(r.status == 204 || !r.body.empty() || r.streamed()) << rt.method << " " << path << ": an empty " << r.status;
    if (r.status == 404) {
      EXPECT_EQ(r.body.find("no route"), std::string::npos) << rt.method << " " << path << ": " << r.body;
    }
  }
  const Response wrong = w.call("PUT", "/experiments/1");
  EXPECT_EQ(wrong.status, 405);
  ASSERT_EQ(wrong.headers.size(), 1u);
  EXPECT_EQ(wrong.headers[0], std::make_pair(std::string("Allow"), std::string("GET, DELETE, PATCH")));
  EXPECT_EQ(w.call("POST", "/nowhere", "{}").status, 404);
  EXPECT_EQ(w.call("GET", "/nowhere").route, "static");
}

// The request handler with a running pool (one worker) on an in-memory database: what a
// client sees for a small experiment, for errors, and for the service itself.
jobs::PoolOptions oneWorker() {
  jobs::PoolOptions o;
  o.workers = 1;
  return o;
}

struct Running {
  jobs::Storage storage{":memory:"};
  jobs::Pool pool{storage, oneWorker()};
  Api api{storage, pool, ApiOptions{}};
  ~Running() { pool.shutdown(); }
  Response call(const std::string& method, const std::string& target, const std::string& body = "") {
    return api.handle(request(method, target, body));
  }
  json get(const std::string& target, int status = 200) {
    const Response r = call("GET", target);
    EXPECT_EQ(r.status, status) << target << ": " << r.body;
    return json::parse(r.body);
  }
};

TEST(Handler, ASmallExperimentRunsToItsResultsWithItsProvenance) {
  Running w;
  const Response created = w.call("POST", "/experiments",
                                  R"({"kind":"evaluation","seed":3,"params":{"trials":2,"duration":5,"active":1,"passive":1}})");
  ASSERT_EQ(created.status, 201) << created.body;
  const long id = json::parse(created.body)["id"];
  EXPECT_EQ(w.pool.wait(id), jobs::Status::kDone);
  const json e = w.get("/experiments/" + std::to_string(id));
  EXPECT_EQ(e["status"], "done");
  EXPECT_EQ(e["progress"]["done"], 2);
  EXPECT_EQ(e["provenance"], jobs::provenanceToJson(jobs::thisBuild()));
  const json results = w.get("/experiments/" + std::to_string(id) + "/results");
  EXPECT_EQ(results["provenance"], e["provenance"]);
  ASSERT_EQ(results["cells"].size(), 1u);
  EXPECT_EQ(results["cells"][0]["trials"], 2);
  EXPECT_EQ(results["spec"]["params"]["controller"]["name"], "A+P");  // the default, resolved
  // the same spec run again gives the same numbers (trial seeds come from the spec)
  const Response again = w.call("POST", "/experiments",
                                R"({"kind":"evaluation","seed":3,"params":{"trials":2,"duration":5,"active":1,"passive":1}})");
  ASSERT_EQ(again.status, 201);
  const long id2 = json::parse(again.body)["id"];
  EXPECT_EQ(w.pool.wait(id2), jobs::Status::kDone);
  EXPECT_EQ(w.get("/experiments/" + std::to_string(id2) + "/results")["cells"], results["cells"]);
}

TEST(Handler, BadRequestsGetA4xxNamingTheProblem) {
  Running w;
  const Response bad_kind = w.call("POST", "/experiments", R"({"kind":"dance"})");
  EXPECT_EQ(bad_kind.status, 400);
  const json b = json::parse(bad_kind.body);
  ASSERT_FALSE(b["error"]["details"].empty());
  EXPECT_EQ(b["error"]["details"][0]["pointer"], "/kind");
  const Response unknown = w.call("POST", "/experiments", R"({"kind":"evaluation","params":{"trails":3}})");
  EXPECT_EQ(unknown.status, 400);
  EXPECT_NE(unknown.body.find("/params/trails"), std::string::npos) << unknown.body;
  EXPECT_EQ(w.call("POST", "/experiments", "{not json").status, 400);
  const json missing = w.get("/experiments/999", 404);
  EXPECT_NE(missing["error"]["message"].get<std::string>().find("999"), std::string::npos);
  EXPECT_EQ(w.call("DELETE", "/experiments/999").status, 404);
  EXPECT_EQ(w.call("GET", "/experiments?limit=many").status, 400);
}

TEST(Handler, HealthNamesTheBuild) {
  Running w;
  const json h = w.get("/health");
  EXPECT_EQ(h["status"], "ok");
  EXPECT_EQ(h["provenance"]["herdlab_version"], jobs::thisBuild().herdlab_version);
  EXPECT_EQ(h["provenance"]["box2d_version"], jobs::thisBuild().box2d_version);
  EXPECT_EQ(h["provenance"]["git_commit"], jobs::thisBuild().git_commit);
  EXPECT_EQ(h["provenance"]["compiler"], jobs::thisBuild().compiler);
}

// GET /kinds: every parameter of every kind, and every world field, with help from
// docs/specs.md and, where the readers know it, its type and range as they check it.
TEST(Handler, KindsGiveEachFieldItsTypeRangeAndHelp) {
  InProcess w;
  const Response r = w.call("GET", "/kinds");
  ASSERT_EQ(r.status, 200) << r.body;
  const json j = json::parse(r.body);
  ASSERT_EQ(j["kinds"].size(), 7u);
  for (const json& kind : j["kinds"]) {
    SCOPED_TRACE(kind["name"].get<std::string>());
    for (auto it = kind["params"].begin(); it != kind["params"].end(); ++it) {
      ASSERT_TRUE(kind["fields"].contains(it.key())) << it.key();
      const json& f = kind["fields"][it.key()];
      EXPECT_FALSE(f.value("help", "").empty()) << it.key();
      EXPECT_EQ(f.value("help", "").find("]("), std::string::npos) << "a Markdown link left in: " << f["help"];
      EXPECT_TRUE(f.contains("type")) << it.key() << ": " << f.dump();
      // a value outside the range given is what the spec refuses, and the ends are taken
      if (f.value("type", "") == "integer" && f.contains("maximum") && f["maximum"].get<double>() < 1e9) {
        for (const long v : {f["minimum"].get<long>(), f["maximum"].get<long>() + 1}) {
          json spec = {{"kind", kind["name"]}, {"params", {{it.key(), v}}}};
          const Response dry = w.call("POST", "/experiments?dry_run=1", spec.dump());
          const bool refused_here = dry.body.find("\"/params/" + it.key() + "\",\"problem\":\"must be an integer in") != std::string::npos;
          EXPECT_EQ(refused_here, v > f["maximum"].get<long>()) << spec.dump() << " -> " << dry.body.substr(0, 300);
        }
      }
    }
  }
  for (const json& kind : j["kinds"])
    if (kind["name"] == "evaluation") {
      EXPECT_EQ(kind["fields"]["trials"]["type"], "integer");
      EXPECT_EQ(kind["fields"]["trials"]["minimum"], 1);
      EXPECT_EQ(kind["fields"]["trials"]["maximum"], 1000000);
      EXPECT_EQ(kind["fields"]["controller"]["type"], "controller");
    }
  // every world field, by its dotted path
  ASSERT_TRUE(j["world_fields"].contains("passive.mu"));
  EXPECT_EQ(j["world_fields"]["passive.mu"]["type"], "number");
  EXPECT_FALSE(j["world_fields"]["passive.mu"].value("help", "").empty());
  ASSERT_TRUE(j["world_fields"].contains("init_region.shape"));
  EXPECT_EQ(j["world_fields"]["init_region.shape"]["type"], "string");
  EXPECT_FALSE(j["world_fields"]["init_region.shape"]["enum"].empty());
}

std::vector<Request> readAll(const std::string& bytes, std::size_t piece, std::vector<int>* errors = nullptr) {
  RequestReader reader;
  std::vector<Request> out;
  for (std::size_t at = 0; at < bytes.size(); at += piece) {
    reader.append(std::string_view(bytes).substr(at, piece));
    for (;;) {
      RequestReader::Result r = reader.next();
      if (r.kind == RequestReader::Result::Kind::kNeedMore) break;
      if (r.kind == RequestReader::Result::Kind::kError) {
        if (errors) errors->push_back(r.status);
        return out;
      }
      out.push_back(std::move(r.request));
    }
  }
  return out;
}

TEST(HttpCodec, RequestsSplitAnywhereParseTheSame) {
  const std::string bytes =
      "GET /health HTTP/1.1\r\nHost: a\r\n\r\n"
      "POST /experiments?dry_run HTTP/1.1\r\nHost: a\r\nContent-Type: application/json\r\nContent-Length: 2\r\n\r\n{}"
      "POST /trials HTTP/1.1\r\nHost: a\r\nTransfer-Encoding: chunked\r\nX-A: 1\r\nx-a: 2\r\n\r\n3\r\n{\"d\r\n2\r\n\":\r\n1\r\n1\r\n1\r\n}\r\n0\r\n\r\n"
      "GET http://a/health HTTP/1.0\r\n\r\n";
  for (std::size_t piece : {bytes.size(), std::size_t(1), std::size_t(7), std::size_t(64)}) {
    const std::vector<Request> got = readAll(bytes, piece);
    ASSERT_EQ(got.size(), 4u) << piece;
    EXPECT_EQ(got[0].target, "/health");
    EXPECT_EQ(got[1].body, "{}");
    EXPECT_EQ(got[2].body, "{\"d\":1}");
    EXPECT_EQ(got[2].header("x-a"), "1, 2");  // repeated fields joined
    EXPECT_EQ(got[3].target, "http://a/health");
    EXPECT_EQ(got[3].version, 10);
  }
}

TEST(HttpCodec, FramingItCannotTrustEndsTheConnection) {
  const std::string host = "Host: a\r\n";
  const std::vector<std::pair<std::string, int>> cases = {
      {"POST / HTTP/1.1\r\n" + host + "Transfer-Encoding: xchunked\r\n\r\nGET / HTTP/1.1\r\n\r\n", 501},
      {"POST / HTTP/1.1\r\n" + host + "Transfer-Encoding: gzip, chunked\r\n\r\n0\r\n\r\n", 501},
      {"POST / HTTP/1.1\r\n" + host + "Transfer-Encoding: chunked\r\nTransfer-Encoding: chunked\r\n\r\n0\r\n\r\n", 400},
      {"POST / HTTP/1.1\r\n" + host + "Transfer-Encoding: chunked\r\nContent-Length: 3\r\n\r\n0\r\n\r\n", 400},
      {"POST / HTTP/1.1\r\n" + host + "Content-Length: 3\r\nContent-Length: 4\r\n\r\nabcd", 400},
      {"POST / HTTP/1.1\r\n" + host + "Content-Length: 2\r\nContent-Length: 2\r\n\r\n{}GET / HTTP/1.1\r\n\r\n", 400},
      {"POST / HTTP/1.1\r\n" + host + "Content-Length: 2, 2\r\n\r\n{}GET / HTTP/1.1\r\n\r\n", 400},
      {"GET / HTTP/1.1\r\n" + host + host + "\r\n", 400},
      {"GET /" + std::string(9000, 'a') + " HTTP/1.1\r\n" + host + "\r\n", 414},
      {"GET / HTTP/1.1\r\n" + host + "X: " + std::string(20000, 'a') + "\r\n\r\n", 431},
      {"POST / HTTP/1.1\r\n" + host + "Content-Length: 2000000\r\n\r\n", 413},
      {"GET / HTTP/2.0\r\n" + host + "\r\n", 505},
      {"GET /a b HTTP/1.1\r\n" + host + "\r\n", 400},
      {"NOT HTTP\r\n\r\n", 400},
  };
  for (const auto& [bytes, status] : cases) {
    for (std::size_t piece : {bytes.size(), std::size_t(1)}) {
      std::vector<int> errors;
      const std::vector<Request> got = readAll(bytes, piece, &errors);
      EXPECT_TRUE(got.empty()) << bytes.substr(0, 60);
      ASSERT_EQ(errors.size(), 1u) << bytes.substr(0, 60);
      EXPECT_EQ(errors[0], status) << bytes.substr(0, 60);
    }
  }
}

TEST(HttpCodec, ResponsesFramedForTheirClient) {
  Response stream;
  stream.stream = [](Sink&) {};
  const ResponseHead chunked = responseHead(stream, 11, false, true);
  EXPECT_EQ(chunked.framing, Framing::kChunked);
  EXPECT_NE(chunked.bytes.find("Transfer-Encoding: chunked\r\n"), std::string::npos);
  EXPECT_TRUE(chunked.keep_alive);
  const ResponseHead head = responseHead(stream, 11, true, true);  // HEAD: the same fields, no body
  EXPECT_EQ(head.bytes, chunked.bytes);
  EXPECT_FALSE(head.body);
  const ResponseHead old = responseHead(stream, 10, false, true);  // HTTP/1.0: no chunks, close ends it
  EXPECT_EQ(old.framing, Framing::kUntilClose);
  EXPECT_FALSE(old.keep_alive);
  EXPECT_EQ(old.bytes.find("Transfer-Encoding"), std::string::npos);
  EXPECT_EQ(old.bytes.substr(0, 13), "HTTP/1.0 200 ");
  Response plain;
  plain.body = "{}";
  plain.headers.emplace_back("X-Evil", "a\r\nSet-Cookie: b");
  const ResponseHead p = responseHead(plain, 11, false, false);
  EXPECT_NE(p.bytes.find("Content-Length: 2\r\n"), std::string::npos);
  EXPECT_NE(p.bytes.find("Connection: close\r\n"), std::string::npos);
  EXPECT_EQ(p.bytes.find("\r\nSet-Cookie"), std::string::npos);
  Response none;
  none.status = 204;
  none.content_type.clear();
  EXPECT_EQ(responseHead(none, 11, false, true).bytes.find("Content-Length"), std::string::npos);
  EXPECT_EQ(chunk(""), "");
  EXPECT_EQ(chunk("abc"), "3\r\nabc\r\n");
}

}  // namespace
}  // namespace herdlab::server
