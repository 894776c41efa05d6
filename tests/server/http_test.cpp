// HTTP as RFC 9112 frames it, at the limit of
// connections, and while the server stops. Raw sockets throughout: an HTTP library would
// hide exactly these bytes.
#include <signal.h>
#include <sys/resource.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <thread>

#include "fixture.h"

namespace herdlab::testing {
namespace {

using nlohmann::json;

std::string headOf(const std::string& reply) { return reply.substr(0, reply.find("\r\n\r\n") + 4); }

// A finished experiment with a few trials, for the CSV downloads.
long finishedExperiment(unsigned short port) {
  const long id = submit(port, {{"kind", "evaluation"}, {"params", {{"trials", 3}, {"duration", 5}}}});
  waitForEnd(port, id);
  return id;
}

// HEAD on a streamed answer sent "0\r\n\r\n" as a body, which a keep-alive client
// then read as the start of the next answer.
TEST(Http, HeadOfAStreamedAnswerHasNoBody) {
  Fixture f;
  ServerProcess server(f.db, f.web);
  const long id = finishedExperiment(server.port());
  RawConnection c(server.port());
  c.send("HEAD /experiments/" + std::to_string(id) + "/trials.csv HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n"
         "GET /health HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n");
  const std::string all = c.readToClose();
  const std::string head = headOf(all);
  EXPECT_EQ(head.substr(0, 12), "HTTP/1.1 200") << all;
  EXPECT_NE(head.find("Content-Type: text/csv"), std::string::npos) << head;
  // the next answer follows the head at once
  EXPECT_EQ(all.substr(head.size(), 12), "HTTP/1.1 200") << all;
  const auto health = parseReply(all.substr(head.size()));
  ASSERT_TRUE(health) << all;
  EXPECT_NE(health->reply.body.find("\"status\":\"ok\""), std::string::npos);
}

// HTTP/1.0 clients got Transfer-Encoding: chunked, which HTTP/1.0 does not have.
TEST(Http, Http10ClientsGetStreamsWithoutChunks) {
  Fixture f;
  ServerProcess server(f.db, f.web);
  const long id = finishedExperiment(server.port());
  const std::string target = "/experiments/" + std::to_string(id) + "/trials.csv";
  const std::string csv = httpGet(server.port(), target).body;
  ASSERT_EQ(countLines(csv), 4u);
  RawConnection c(server.port());
  c.send("GET " + target + " HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n");
  const std::string all = c.readToClose();
  const std::string head = headOf(all);
  EXPECT_EQ(head.substr(0, 12), "HTTP/1.0 200") << all;
  EXPECT_EQ(head.find("Transfer-Encoding"), std::string::npos) << head;
  EXPECT_NE(head.find("Connection: close"), std::string::npos) << head;
  EXPECT_EQ(all.substr(head.size()), csv);  // the bytes as they are, up to the close
  EXPECT_TRUE(c.closed());
  EXPECT_FALSE(c.reset());
  // without Host, HTTP/1.0 is still served
  EXPECT_EQ(rawExchange(server.port(), "GET /health HTTP/1.0\r\n\r\n").substr(0, 12), "HTTP/1.0 200");
}

// "Transfer-Encoding: xchunked" was taken for no body, so the body was parsed as
// a second request; "gzip, chunked" was accepted. Both are 501, and the connection ends.
TEST(Http, TransferCodingsOtherThanChunkedAre501) {
  Fixture f;
  ServerProcess server(f.db, f.web);
  for (const std::string coding : {"xchunked", "gzip, chunked", "chunked, gzip", "identity"}) {
    RawConnection c(server.port());
    c.send("POST /experiments?dry_run=true HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
           "Transfer-Encoding: " + coding + "\r\n\r\n"
           "GET /health HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n");
    const std::string all = c.readToClose();
    EXPECT_EQ(all.substr(0, 12), "HTTP/1.1 501") << coding << ": " << all;
    EXPECT_EQ(all.find("HTTP/1.1 200"), std::string::npos) << coding << ": the body was read as a request";
    EXPECT_TRUE(c.closed());
  }
  // chunked itself works, and the connection goes on
  RawConnection c(server.port());
  const std::string spec = R"({"kind":"evaluation"})";
  char size[16];
  std::snprintf(size, sizeof size, "%zx", spec.size());
  c.send("POST /experiments?dry_run=true HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
         "Transfer-Encoding: chunked\r\n\r\n" + std::string(size) + "\r\n" + spec + "\r\n0\r\n\r\n"
         "GET /health HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n");
  const std::string all = c.readToClose();
  const auto first = parseReply(all);
  ASSERT_TRUE(first) << all;
  EXPECT_EQ(first->reply.status, 200) << all;
  EXPECT_EQ(all.substr(first->size, 12), "HTTP/1.1 200");
}

// HTTP/1.1 without Host was served; absolute-form targets were refused; the
// Bearer scheme was case-sensitive; a 100 KB URL got 431 instead of 414.
// Expect: 100-continue is answered before the body is sent; a CRLF after a body is no
// request; a version other than 1.0 and 1.1 is 505, an expectation not understood 417.
TEST(Http, ContinueBlankLinesAndVersionsAsTheRfcsSay) {
  Fixture f;
  ServerProcess server(f.db, f.web);
  const std::string spec = R"({"kind":"evaluation"})";
  {
    RawConnection c(server.port());
    c.send("POST /experiments?dry_run=true HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
           "Expect: 100-continue\r\nContent-Length: " + std::to_string(spec.size()) + "\r\n\r\n");
    // the interim answer comes before any byte of the body is sent
    const std::string& interim = c.readUntil([](const std::string& got) { return got.find("\r\n\r\n") != std::string::npos; });
    EXPECT_EQ(interim, "HTTP/1.1 100 Continue\r\n\r\n");
    c.send(spec);
    const std::string& all = c.readUntil([](const std::string& got) { return parseReply(got.substr(got.find("\r\n\r\n") + 4)).has_value(); });
    const auto reply = parseReply(all.substr(all.find("\r\n\r\n") + 4));
    ASSERT_TRUE(reply) << all;
    EXPECT_EQ(reply->reply.status, 200) << all;
  }
  {
    // a body, a CRLF the client added after it, and the next request on the same connection
    RawConnection c(server.port());
    c.send("POST /experiments?dry_run=true HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\nContent-Length: " +
           std::to_string(spec.size()) + "\r\n\r\n" + spec + "\r\n" + "GET /health HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n");
    const std::string all = c.readToClose();
    const auto first = parseReply(all);
    ASSERT_TRUE(first) << all;
    EXPECT_EQ(first->reply.status, 200) << all;
    const auto second = parseReply(all.substr(first->size));
    ASSERT_TRUE(second) << all;
    EXPECT_EQ(second->reply.status, 200) << all;
  }
  {
    // the body sent along with the header: no 100 Continue, for it or for the next request
    RawConnection c(server.port());
    c.send("POST /experiments?dry_run=true HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\nExpect: 100-continue\r\n"
           "Content-Length: " + std::to_string(spec.size()) + "\r\n\r\n" + spec +
           "POST /experiments?dry_run=true HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\nConnection: close\r\n"
           "Content-Length: " + std::to_string(spec.size()) + "\r\n\r\n" + spec);
    const std::string all = c.readToClose();
    EXPECT_EQ(all.find("100 Continue"), std::string::npos) << all;
    const auto first = parseReply(all);
    ASSERT_TRUE(first) << all;
    EXPECT_EQ(first->reply.status, 200);
    const auto second = parseReply(all.substr(first->size));
    ASSERT_TRUE(second) << all;
    EXPECT_EQ(second->reply.status, 200);
  }
  for (const std::string version : {"HTTP/1.2", "HTTP/2.0", "HTTP/0.9"}) {
    const std::string all = rawExchange(server.port(), "GET /health " + version + "\r\nHost: 127.0.0.1\r\n\r\n");
    EXPECT_EQ(all.substr(0, 12), "HTTP/1.1 505") << version << ": " << all;
  }
  const std::string odd = rawExchange(server.port(), "GET /health HTTP/1.1\r\nHost: 127.0.0.1\r\nExpect: teapot\r\n\r\n");
  EXPECT_EQ(odd.substr(0, 12), "HTTP/1.1 417") << odd;
}

TEST(Http, HostTargetsSchemesAndLongUrlsAsTheRfcsSay) {
  Fixture f;
  std::ofstream(f.dir + "/token") << "s3cret-0123456789abcdef\n";
  ServerProcess server(f.db, f.web, {"--token-file", f.dir + "/token"});
  const unsigned short port = server.port();
  const std::string p = std::to_string(port);
  EXPECT_EQ(rawExchange(port, "GET /health HTTP/1.1\r\nConnection: close\r\n\r\n").substr(0, 12), "HTTP/1.1 400");
  EXPECT_EQ(rawExchange(port, "GET /health HTTP/1.1\r\nHost: 127.0.0.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n").substr(0, 12),
            "HTTP/1.1 400");
  // absolute form: served, and its authority is what must name this server
  const std::string absolute = rawExchange(port, "GET http://127.0.0.1:" + p + "/health HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n");
  EXPECT_EQ(absolute.substr(0, 12), "HTTP/1.1 200") << absolute;
  EXPECT_EQ(rawExchange(port, "GET http://evil.example/health HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n").substr(0, 12),
            "HTTP/1.1 421");
  // RFC 7235: the scheme is case-insensitive
  for (const std::string scheme : {"Bearer", "bearer", "BEARER"}) {
    const HttpReply r = httpPostJson(port, "/experiments?dry_run=1", R"({"kind":"evaluation"})", {{"Authorization", scheme + " s3cret-0123456789abcdef"}});
    EXPECT_EQ(r.status, 200) << scheme << ": " << r.body;
  }
  EXPECT_EQ(httpPostJson(port, "/experiments?dry_run=1", R"({"kind":"evaluation"})", {{"Authorization", "Basic s3cret-0123456789abcdef"}}).status, 401);
  // a URL of 100 KB: 414 (the headers are small)
  const std::string huge = rawExchange(port, "GET /experiments?name=" + std::string(100 * 1024, 'a') + " HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n");
  EXPECT_EQ(huge.substr(0, 12), "HTTP/1.1 414") << huge.substr(0, 200);
  // and HTTP/2 without an upgrade: 505
  EXPECT_EQ(rawExchange(port, "GET /health HTTP/2.0\r\nHost: 127.0.0.1\r\n\r\n").substr(0, 12), "HTTP/1.1 505");
}

// With every connection open and idle, each request (/health too) waited up to
// 10 s, and the 503 declared 75 bytes but sent 72, then reset. Now the connection idle
// longest makes room; only when all are busy is a new one refused, with a whole 503.
TEST(Http, AtTheConnectionLimitTheOldestIdleConnectionMakesRoom) {
  Fixture f;
  ServerProcess server(f.db, f.web, {"--max-connections", "4"});
  const unsigned short port = server.port();
  std::vector<std::unique_ptr<RawConnection>> idle;
  for (int i = 0; i < 4; ++i) {
    idle.push_back(std::make_unique<RawConnection>(port));
    // one request each, so that the server has taken them all up before the next one
    idle.back()->send("GET /health HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n");
    idle.back()->readUntil([](const std::string& s) { return parseReply(s).has_value(); });
  }
  for (int k = 0; k < 4; ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    EXPECT_EQ(httpGet(port, "/health").status, 200);
    EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(2));
  }
  // idle ones were closed to make room (the one idle longest first; which one that is
  // depends on when each session thread got to mark itself idle, so any will do here)
  EXPECT_TRUE(waitFor([&] {
    for (auto& c : idle) c->readUntil({}, std::chrono::milliseconds(20));
    return std::any_of(idle.begin(), idle.end(), [](const auto& c) { return c->closed() && !c->reset(); });
  }, std::chrono::seconds(5)));

  // every connection busy (event streams of a running experiment): a well-formed 503
  const long id = submit(port, longSpec());
  std::vector<std::unique_ptr<RawConnection>> streams;
  for (int i = 0; i < 4; ++i) {
    streams.push_back(std::make_unique<RawConnection>(port));
    streams.back()->send("GET /experiments/" + std::to_string(id) + "/events HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n");
    ASSERT_NE(streams.back()->readUntil([](const std::string& s) { return s.find("event: status") != std::string::npos; })
                  .find("event: status"),
              std::string::npos);
  }
  RawConnection refused(port);
  refused.send("GET /health HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n");
  const std::string reply = refused.readToClose();
  const std::optional<ParsedReply> parsed = parseReply(reply);
  ASSERT_TRUE(parsed) << reply;  // complete: as many body bytes as Content-Length says
  EXPECT_EQ(parsed->reply.status, 503);
  EXPECT_EQ(parsed->size, reply.size());
  EXPECT_EQ(parsed->reply.header("retry-after"), "1");
  EXPECT_TRUE(json::parse(parsed->reply.body)["error"]["message"].is_string());
  EXPECT_TRUE(refused.closed());
  EXPECT_FALSE(refused.reset());
  streams.clear();
  EXPECT_TRUE(waitFor([&] { return httpGet(port, "/health").status == 200; }));
}

// With as many clients connected as the limit, none of which has sent anything yet, a
// newcomer is answered 503 with Retry-After, and none of the silent ones is closed
// unanswered: each still gets its answer when it sends (244 of 500 were closed with no
// answer at all when fresh connections counted as idle).
TEST(Http, AtTheConnectionLimitFreshConnectionsAreKeptAndANewcomerGets503) {
  Fixture f;
  ServerProcess server(f.db, f.web, {"--max-connections", "4"});
  const unsigned short port = server.port();
  std::vector<std::unique_ptr<RawConnection>> silent;
  for (int i = 0; i < 4; ++i) silent.push_back(std::make_unique<RawConnection>(port));
  // the server has taken all four up once a fifth is refused (the accept loop is in order)
  std::string reply;
  ASSERT_TRUE(waitFor([&] {
    RawConnection extra(port);
    extra.send("GET /health HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n");
    reply = extra.readToClose();
    return reply.rfind("HTTP/1.1 503", 0) == 0;
  }, std::chrono::seconds(10))) << reply;
  const std::optional<ParsedReply> parsed = parseReply(reply);
  ASSERT_TRUE(parsed) << reply;
  EXPECT_EQ(parsed->reply.header("retry-after"), "1");
  for (auto& c : silent) {
    c->send("GET /health HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n");
    const std::optional<ParsedReply> answer = parseReply(c->readUntil([](const std::string& s) { return parseReply(s).has_value(); }));
    ASSERT_TRUE(answer) << c->received();
    EXPECT_EQ(answer->reply.status, 200);
  }
}

// A field of /proc/PID/status ("Threads", "VmRSS" in kB), -1 if it is not there.
long procStatus(pid_t pid, const std::string& field) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(in, line);)
    if (line.rfind(field + ":", 0) == 0) return std::stol(line.substr(field.size() + 1));
  return -1;
}

// Each connection had a thread of its own, so 5,000 idle connections or 1,000 event
// streams were as many threads (and the limit was 256). One thread now waits on all of
// them: 2,300 open connections add no thread beyond the server's bounded pools (the
// --max-handlers that answer requests, and the 4 that take event streams' turns), and
// little memory; every stream hears its experiment end, and a request among them is
// answered.
TEST(Http, ThousandsOfIdleConnectionsAndEventStreamsHoldNoThreadEach) {
  rlimit files{};
  ::getrlimit(RLIMIT_NOFILE, &files);
  files.rlim_cur = files.rlim_max;
  ::setrlimit(RLIMIT_NOFILE, &files);
  if (files.rlim_cur < 5000) GTEST_SKIP() << "the open-file limit is " << files.rlim_cur;
  Fixture f;
  ServerProcess server(f.db, f.web, {"--max-handlers", "8"});
  const unsigned short port = server.port();
  const long id = submit(port, longSpec());
  const std::string health = "GET /health HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n";
  std::vector<std::unique_ptr<RawConnection>> idle;
  for (int i = 0; i < 100; ++i) idle.push_back(std::make_unique<RawConnection>(port));
  for (auto& c : idle) c->send(health);
  for (auto& c : idle) ASSERT_TRUE(parseReply(c->readUntil([](const std::string& s) { return parseReply(s).has_value(); })));
  const long threads_before = procStatus(server.pid(), "Threads");
  const long rss_before = procStatus(server.pid(), "VmRSS");

  // idle after an answer, fresh (nothing sent yet), and event streams
  for (int i = 0; i < 1400; ++i) {
    idle.push_back(std::make_unique<RawConnection>(port));
    idle.back()->send(health);
  }
  for (auto& c : idle) ASSERT_TRUE(parseReply(c->readUntil([](const std::string& s) { return parseReply(s).has_value(); }))) << c->received();
  std::vector<std::unique_ptr<RawConnection>> fresh;
  for (int i = 0; i < 500; ++i) fresh.push_back(std::make_unique<RawConnection>(port));
  std::vector<std::unique_ptr<RawConnection>> streams;
  const std::string events = "GET /experiments/" + std::to_string(id) + "/events HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n";
  for (int i = 0; i < 400; ++i) {
    streams.push_back(std::make_unique<RawConnection>(port));
    streams.back()->send(events);
  }
  for (auto& s : streams)
    ASSERT_NE(s->readUntil([](const std::string& got) { return got.find("event: status") != std::string::npos; }).find("event: status"),
              std::string::npos) << s->received();

  const long threads_after = procStatus(server.pid(), "Threads");
  const long rss_after = procStatus(server.pid(), "VmRSS");
  std::cout << "2,300 connections: threads " << threads_before << " -> " << threads_after << ", resident memory " << rss_before
            << " -> " << rss_after << " kB\n";
  // 8 handlers and 4 stream turns at most, however many connections (a thread each would be 2,300)
  EXPECT_LE(threads_after - threads_before, 8 + 4);
#if !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)  // (a sanitizer's shadow memory grows with what is allocated)
  EXPECT_LT(rss_after - rss_before, 30 * 1024) << "more than 13 kB per connection";
#endif

  // a request among them is answered, and so is one on a fresh connection
  EXPECT_EQ(httpGet(port, "/health").status, 200);
  fresh.front()->send(health);
  EXPECT_TRUE(parseReply(fresh.front()->readUntil([](const std::string& s) { return parseReply(s).has_value(); })));
  // every stream hears the end, with its last chunk
  ASSERT_EQ(httpPostJson(port, "/experiments/" + std::to_string(id) + "/cancel", "").status, 202);
  for (auto& s : streams) {
    const std::string& got = s->readUntil([](const std::string& all) { return all.size() >= 5 && all.compare(all.size() - 5, 5, "0\r\n\r\n") == 0; });
    EXPECT_NE(got.find("event: end"), std::string::npos) << got;
    EXPECT_EQ(got.substr(got.size() - 5), "0\r\n\r\n");
  }
}

// A download whose client does not read held its thread, and with every thread so held no
// request was answered for as long as those clients liked (64 readers of trials.csv at
// 8 KiB/s stopped /health, cancels and event streams). Downloads have threads of their
// own: with the one download thread and the one handler thread both needed here, a
// stalled download leaves the API answering, and a second download waits its turn.
TEST(Http, AStalledDownloadHoldsUpNoOtherRequest) {
  Fixture f;
  ServerProcess server(f.db, f.web, {"--max-handlers", "1", "--max-downloads", "1"});
  const unsigned short port = server.port();
  const long id = submit(port, {{"kind", "evaluation"},
                                {"params", {{"trials", 50000}, {"duration", 1}, {"shepherds", 1}, {"active", 1}, {"passive", 0}}}});
  waitForEnd(port, id);
  const std::string csv = "GET /experiments/" + std::to_string(id) + "/trials.csv HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n";
  RawConnection stalled(port, "127.0.0.1", 4096);
  stalled.send(csv);
  ASSERT_NE(stalled.readUntil([](const std::string& s) { return s.find("\r\n\r\n") != std::string::npos; }).find("200 OK"),
            std::string::npos);
  // (it reads no more: the download of about 3 MB cannot finish)
  RawConnection waiting(port);
  waiting.send(csv);
  // answered while the stalled download would hold a thread for its 30 s write deadline
  for (const std::string& target : std::vector<std::string>{"/health", "/experiments/" + std::to_string(id), "/health"}) {
    RawConnection c(port);
    c.send("GET " + target + " HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n");
    const std::optional<ParsedReply> r = parseReply(c.readUntil([](const std::string& got) { return parseReply(got).has_value(); }, std::chrono::seconds(10)));
    ASSERT_TRUE(r) << target << ": no answer within 10 s";
    EXPECT_EQ(r->reply.status, 200) << target;
  }
  EXPECT_EQ(waiting.readUntil({}, std::chrono::milliseconds(200)).size(), 0u) << "the second download did not wait";
  stalled.close();  // the first one's client goes: the second one is sent whole
  const std::string& all = waiting.readUntil([](const std::string& got) { return parseReply(got).has_value(); }, std::chrono::seconds(30));
  const std::optional<ParsedReply> reply = parseReply(all);
  ASSERT_TRUE(reply) << all.substr(0, 300);
  EXPECT_EQ(countLines(reply->reply.body), 50001u);
}

// A client that half-closes after its request (it sends no more, and still reads) got an
// event stream's head and then the end of the connection: no status, no `end`.
TEST(Http, AnEventStreamToAClientThatHalfClosesIsWhole) {
  Fixture f;
  ServerProcess server(f.db, f.web);
  const long id = finishedExperiment(server.port());
  RawConnection c(server.port());
  c.send("GET /experiments/" + std::to_string(id) + "/events HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n");
  c.shutdownWrite();
  const std::string all = c.readToClose();
  const std::optional<ParsedReply> parsed = parseReply(all);
  ASSERT_TRUE(parsed) << all;
  EXPECT_NE(parsed->reply.body.find("event: status"), std::string::npos) << parsed->reply.body;
  EXPECT_NE(parsed->reply.body.find("event: end"), std::string::npos) << parsed->reply.body;
}

// The dashboard's list opened a stream per live experiment, and a browser holds six
// connections per server: with six live experiments nothing else was answered. One stream
// (GET /events?ids=) carries them all: each one's status and progress with its id, an
// `end` per experiment as it ends (a deleted one's at once), and the last chunk once every
// one has ended.
TEST(Http, OneEventStreamFollowsSeveralExperimentsToTheirEnds) {
  Fixture f;
  ServerProcess server(f.db, f.web);
  const unsigned short port = server.port();
  const long a = submit(port, longSpec()), b = submit(port, longSpec());
  RawConnection c(port);
  c.send("GET /events?ids=" + std::to_string(a) + "," + std::to_string(b) + ",999 HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n");
  auto has = [](const std::string& what) { return [what](const std::string& got) { return got.find(what) != std::string::npos; }; };
  const std::string id_a = "\"id\":" + std::to_string(a), id_b = "\"id\":" + std::to_string(b);
  const std::string& first = c.readUntil(has("\"status\":\"deleted\""));
  EXPECT_NE(first.find("event: status"), std::string::npos) << first;
  EXPECT_NE(first.find(id_a), std::string::npos) << first;
  EXPECT_NE(first.find(id_b), std::string::npos) << first;
  ASSERT_EQ(httpPostJson(port, "/experiments/" + std::to_string(a) + "/cancel", "").status, 202);
  const std::string& after_a = c.readUntil(has("event: end\ndata: {" + id_a + "}"));
  ASSERT_NE(after_a.find("event: end\ndata: {" + id_a + "}"), std::string::npos) << after_a;
  EXPECT_NE(after_a.substr(after_a.size() - 5), "0\r\n\r\n") << "the stream ended with one experiment still running";
  ASSERT_EQ(httpPostJson(port, "/experiments/" + std::to_string(b) + "/cancel", "").status, 202);
  const std::string& all = c.readUntil([](const std::string& got) { return got.size() >= 5 && got.compare(got.size() - 5, 5, "0\r\n\r\n") == 0; });
  const std::optional<ParsedReply> parsed = parseReply(all);
  ASSERT_TRUE(parsed) << all;
  EXPECT_NE(parsed->reply.body.find("event: end\ndata: {" + id_b + "}"), std::string::npos) << parsed->reply.body;
  // ids that are not ids, or too many
  EXPECT_EQ(httpGet(port, "/events?ids=1,x").status, 400);
  std::string many;
  for (int i = 1; i <= 201; ++i) {
    if (i > 1) many += ',';
    many += std::to_string(i);
  }
  EXPECT_EQ(httpGet(port, "/events?ids=" + many).status, 400);
}

// SIGTERM cut open event streams without an `end` event or the last chunk
// (curl: "transfer closed with outstanding read data").
TEST(Http, SigtermEndsEventStreamsWithEndAndTheLastChunk) {
  Fixture f;
  ServerProcess server(f.db, f.web);
  const long id = submit(server.port(), longSpec());
  RawConnection c(server.port());
  c.send("GET /experiments/" + std::to_string(id) + "/events HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n");
  c.readUntil([](const std::string& s) { return s.find("event: status") != std::string::npos; });
  ASSERT_EQ(::kill(server.pid(), SIGTERM), 0);
  const std::string all = c.readToClose(std::chrono::seconds(15));
  const std::optional<ParsedReply> parsed = parseReply(all);
  ASSERT_TRUE(parsed) << all;  // a complete chunked body: the last chunk came
  EXPECT_EQ(all.substr(all.size() - 5), "0\r\n\r\n");
  EXPECT_NE(parsed->reply.body.find("event: end"), std::string::npos) << parsed->reply.body;
  EXPECT_FALSE(c.reset());
  EXPECT_EQ(server.stop(SIGTERM, 15), 0) << server.log();
}

// Stopping waited 3 s, then left a long POST /trials running on a detached thread that
// touched destroyed members. Now stop() stops the trials, answers 503, and joins.
TEST(Http, StoppingAnswersEveryConnectionAndWaitsForIt) {
  Fixture f;
  ServerProcess server(f.db, f.web, {"--workers", "1"});
  RawConnection c(server.port());
  const std::string trial = R"({"trials":10,"duration":1500,"shepherds":10,"active":5,"passive":5})";  // 300,000 body-seconds
  c.send("POST /trials HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\nContent-Length: " + std::to_string(trial.size()) +
         "\r\n\r\n" + trial);
  ASSERT_TRUE(waitFor([&] {
    return httpGet(server.port(), "/metrics").body.find("herdlab_trial_requests_running 1") != std::string::npos;
  }));
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_EQ(::kill(server.pid(), SIGTERM), 0);
  const std::string reply = c.readToClose(std::chrono::seconds(15));
  const std::optional<ParsedReply> parsed = parseReply(reply);
  ASSERT_TRUE(parsed) << reply;
  EXPECT_EQ(parsed->reply.status, 503);
  EXPECT_NE(parsed->reply.header("retry-after"), "");
  EXPECT_EQ(server.stop(SIGTERM, 15), 0) << server.log();
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(10));
  EXPECT_NE(server.log().find("herdlab: stopped"), std::string::npos) << server.log();
}

}  // namespace
}  // namespace herdlab::testing
