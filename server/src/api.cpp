#include "api.h"

#include <algorithm>
#include <condition_variable>
#include <deque>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>

#include "herdlab/jobs/json_reader.h"
#include "herdlab/jobs/results.h"
#include "herdlab/jobs/simulate.h"
#include "herdlab/jobs/spec.h"
#include "herdlab/jobs/embedded.h"

namespace herdlab::server {

using nlohmann::json;
// compiled in by schema/embed.cmake: schema/openapi.json, and presets/ (with quick/)
const std::vector<jobs::EmbeddedFile>& embeddedOpenApi();
const std::vector<jobs::EmbeddedFile>& embeddedPresets();

namespace {

constexpr std::size_t kMaxTrialBodies = 250;
constexpr double kMaxTrialDuration = 1500;

Response jsonResponse(int status, const json& body, const std::string& route = "") {
  Response r;
  r.status = status;
  r.body = body.dump();
  r.route = route;
  return r;
}

std::vector<std::string> split(const std::string& path) {
  std::vector<std::string> parts;
  std::size_t start = 1;
  while (start <= path.size()) {
    const std::size_t slash = path.find('/', start);
    const std::size_t end = slash == std::string::npos ? path.size() : slash;
    parts.push_back(path.substr(start, end - start));
    if (slash == std::string::npos) break;
    start = slash + 1;
  }
  return parts;
}

// Matches a decoded path against a pattern; fills {name} parameters.
bool match(const std::string& pattern, const std::vector<std::string>& parts, std::map<std::string, std::string>& params) {
  const std::vector<std::string> want = split(pattern);
  if (want.size() != parts.size()) return false;
  std::map<std::string, std::string> found;
  for (std::size_t i = 0; i < want.size(); ++i) {
    if (want[i].size() > 2 && want[i].front() == '{' && want[i].back() == '}') {
      if (parts[i].empty()) return false;
      found[want[i].substr(1, want[i].size() - 2)] = parts[i];
    } else if (want[i] != parts[i]) {
      return false;
    }
  }
  params = std::move(found);
  return true;
}

std::optional<long> parseId(const std::string& s) {
  if (s.empty() || s.size() > 18 || !std::all_of(s.begin(), s.end(), ::isdigit)) return std::nullopt;
  return std::stol(s);
}

std::optional<int> parseInt(const std::string& s, int lo, int hi) {
  if (s.empty() || s.size() > 9 || !std::all_of(s.begin(), s.end(), ::isdigit)) return std::nullopt;
  const long v = std::stol(s);
  if (v < lo || v > hi) return std::nullopt;
  return static_cast<int>(v);
}

bool isJson(const Request& r) {
  std::string ct = r.header("content-type");
  std::transform(ct.begin(), ct.end(), ct.begin(), ::tolower);
  const std::string type = ct.substr(0, ct.find(';'));
  return type == "application/json" || (type.size() > 5 && type.compare(type.size() - 5, 5, "+json") == 0);
}

std::string contentTypeFor(const std::string& path) {
  static const std::map<std::string, std::string> types = {
      {".html", "text/html; charset=utf-8"}, {".js", "text/javascript; charset=utf-8"},
      {".mjs", "text/javascript; charset=utf-8"}, {".css", "text/css; charset=utf-8"},
      {".json", "application/json"}, {".svg", "image/svg+xml"}, {".png", "image/png"},
      {".ico", "image/x-icon"}, {".txt", "text/plain; charset=utf-8"}, {".map", "application/json"},
      {".woff2", "font/woff2"}, {".csv", "text/csv; charset=utf-8"}};
  const std::string ext = std::filesystem::path(path).extension().string();
  auto it = types.find(ext);
  return it == types.end() ? "application/octet-stream" : it->second;
}

// A streambuf that sends what is written to a Sink in chunks of 64 KiB.
class SinkBuf : public std::streambuf {
 public:
  explicit SinkBuf(Sink& sink) : sink_(sink) { setp(buf_, buf_ + sizeof buf_); }
  ~SinkBuf() override { sync(); }
  int sync() override { return flushBuffer() ? 0 : -1; }

 protected:
  int_type overflow(int_type ch) override {
    if (!flushBuffer()) return traits_type::eof();
    if (ch != traits_type::eof()) {
      *pptr() = static_cast<char>(ch);
      pbump(1);
    }
    return ch;
  }

 private:
  bool flushBuffer() {
    const std::ptrdiff_t n = pptr() - pbase();
    if (n > 0 && !sink_.write(std::string_view(pbase(), static_cast<std::size_t>(n)))) {
      setp(buf_, buf_ + sizeof buf_);
      throw std::runtime_error("client gone");
    }
    setp(buf_, buf_ + sizeof buf_);
    return true;
  }
  Sink& sink_;
  char buf_[65536];
};

std::string sseEvent(const std::string& type, const json& data) { return "event: " + type + "\ndata: " + data.dump() + "\n\n"; }

}  // namespace

bool percentDecode(std::string_view in, std::string& out, bool plus_is_space) {
  out.clear();
  for (std::size_t i = 0; i < in.size(); ++i) {
    char c = in[i];
    if (c == '%') {
      if (i + 2 >= in.size()) return false;
      auto hex = [](char h) -> int {
        if (h >= '0' && h <= '9') return h - '0';
        if (h >= 'a' && h <= 'f') return h - 'a' + 10;
        if (h >= 'A' && h <= 'F') return h - 'A' + 10;
        return -1;
      };
      const int hi = hex(in[i + 1]), lo = hex(in[i + 2]);
      if (hi < 0 || lo < 0) return false;
      c = static_cast<char>(hi * 16 + lo);
      i += 2;
    } else if (c == '+' && plus_is_space) {
      c = ' ';
    }
    if (c == '\0') return false;
    out += c;
  }
  return true;
}

void HttpMetrics::count(const std::string& route, int status) {
  std::lock_guard<std::mutex> lock(mutex_);
  ++counts_[{route, status}];
}

const std::vector<double>& HttpMetrics::buckets() {
  static const std::vector<double> b = {0.0001, 0.00025, 0.0005, 0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.25, 0.5, 1, 5};
  return b;
}

void HttpMetrics::observe(const std::string& route, double seconds) {
  const auto& b = buckets();
  const std::size_t i = static_cast<std::size_t>(std::lower_bound(b.begin(), b.end(), seconds) - b.begin());
  std::lock_guard<std::mutex> lock(mutex_);
  Histogram& h = durations_[route];
  if (h.counts.empty()) h.counts.assign(b.size() + 1, 0);
  ++h.counts[i];
  h.sum += seconds;
  ++h.n;
}

std::string HttpMetrics::prometheus() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::ostringstream o;
  o << "# HELP herdlab_http_request_duration_seconds Server time per request, from the request read to the response sent.\n"
       "# TYPE herdlab_http_request_duration_seconds histogram\n";
  for (const auto& [route, h] : durations_) {
    long cumulative = 0;
    for (std::size_t i = 0; i < buckets().size(); ++i) {
      cumulative += h.counts[i];
      o << "herdlab_http_request_duration_seconds_bucket{route=\"" << route << "\",le=\"" << buckets()[i] << "\"} " << cumulative << "\n";
    }
    o << "herdlab_http_request_duration_seconds_bucket{route=\"" << route << "\",le=\"+Inf\"} " << h.n << "\n";
    o << "herdlab_http_request_duration_seconds_sum{route=\"" << route << "\"} " << h.sum << "\n";
    o << "herdlab_http_request_duration_seconds_count{route=\"" << route << "\"} " << h.n << "\n";
  }
  o << "# HELP herdlab_http_requests_total HTTP requests by route and status code.\n"
       "# TYPE herdlab_http_requests_total counter\n";
  for (const auto& [key, n] : counts_)
    o << "herdlab_http_requests_total{route=\"" << key.first << "\",code=\"" << key.second << "\"} " << n << "\n";
  return o.str();
}

Api::Api(jobs::Storage& storage, jobs::Pool& pool, ApiOptions options)
    : storage_(storage), pool_(pool), options_(std::move(options)), started_(std::chrono::steady_clock::now()) {}

const std::vector<Route>& Api::routes() {
  static const std::vector<Route> r = {
      {"GET", "/health"},
      {"GET", "/metrics"},
      {"GET", "/openapi.json"},
      {"GET", "/presets"},
      {"GET", "/experiments"},
      {"POST", "/experiments"},
      {"GET", "/experiments/{id}"},
      {"DELETE", "/experiments/{id}"},
      {"GET", "/experiments/{id}/results"},
      {"GET", "/experiments/{id}/trials.csv"},
      {"GET", "/experiments/{id}/cells.csv"},
      {"GET", "/experiments/{id}/generations.csv"},
      {"GET", "/experiments/{id}/events"},
      {"POST", "/experiments/{id}/cancel"},
      {"GET", "/controllers"},
      {"POST", "/controllers"},
      {"GET", "/controllers/{name}"},
      {"POST", "/trials"},
  };
  return r;
}

Response Api::error(int status, const std::string& message, const jobs::Problems& details) {
  json d = json::array();
  for (const auto& p : details) d.push_back({{"pointer", p.pointer}, {"problem", p.problem}});
  return jsonResponse(status, {{"error", {{"message", message}, {"details", d}}}});
}

Response Api::handle(const Request& req) {
  Response r;
  try {
    // split the target into a decoded path and query parameters
    const std::string& target = req.target;
    if (target.empty() || target[0] != '/') {
      r = error(400, "the request target must be an absolute path");
    } else {
      const std::size_t q = target.find('?');
      std::string path;
      std::map<std::string, std::string> query;
      bool ok = percentDecode(std::string_view(target).substr(0, q), path, false);
      if (ok && q != std::string::npos) {
        std::stringstream qs(target.substr(q + 1));
        std::string pair;
        while (ok && std::getline(qs, pair, '&')) {
          if (pair.empty()) continue;
          const std::size_t eq = pair.find('=');
          std::string k, v;
          ok = percentDecode(pair.substr(0, eq), k, true) &&
               percentDecode(eq == std::string::npos ? "" : pair.substr(eq + 1), v, true);
          query[k] = v;
        }
      }
      r = ok ? dispatch(req, path, query) : error(400, "malformed percent-encoding in the request target");
    }
  } catch (const jobs::ValidationError& e) {
    r = error(400, "invalid request", e.problems());
  } catch (const std::exception& e) {
    r = error(500, std::string("internal error: ") + e.what());
  }
  if (r.route.empty()) r.route = "other";
  metrics_.count(r.route, r.status);
  return r;
}

Response Api::dispatch(const Request& req, const std::string& path, const std::map<std::string, std::string>& query) {
  const std::vector<std::string> parts = split(path);
  std::map<std::string, std::string> params;
  std::vector<std::string> allowed;
  std::string allowed_pattern;
  const Route* route = nullptr;
  for (const Route& rt : routes()) {
    std::map<std::string, std::string> p;
    if (!match(rt.pattern, parts, p)) continue;
    if (rt.method == req.method || (rt.method == "GET" && req.method == "HEAD")) {
      route = &rt;
      params = std::move(p);
      break;
    }
    allowed.push_back(rt.method);
    allowed_pattern = rt.pattern;
  }
  if (!route) {
    if (!allowed.empty()) {
      std::string allow;
      for (const auto& m : allowed) allow += (allow.empty() ? "" : ", ") + m;
      Response r = error(405, "method " + req.method + " is not allowed on " + path + "; allowed: " + allow);
      r.headers.emplace_back("Allow", allow);
      r.route = allowed_pattern;
      return r;
    }
    if (req.method == "GET" || req.method == "HEAD") return staticFile(path);
    return error(404, "no route " + req.method + " " + path);
  }

  // changes need the token, when one is set; reads stay open
  if (route->method != "GET" && !options_.token.empty() && req.header("authorization") != "Bearer " + options_.token) {
    Response r = error(401, "this server needs 'Authorization: Bearer TOKEN' for " + route->method + " requests");
    r.headers.emplace_back("WWW-Authenticate", "Bearer");
    r.route = route->pattern;
    return r;
  }

  Response r;
  std::optional<long> id;
  if (params.count("id")) {
    id = parseId(params["id"]);
    if (!id) {
      r = error(404, "no experiment '" + params["id"] + "' (ids are positive integers)");
      r.route = route->pattern;
      return r;
    }
  }
  const std::string& p = route->pattern;
  if (p == "/health") r = health();
  else if (p == "/metrics") r = metricsText();
  else if (p == "/openapi.json") r = openapi();
  else if (p == "/presets") r = presets();
  else if (p == "/experiments") r = req.method == "POST" ? createExperiment(req, query) : listExperiments(query);
  else if (p == "/experiments/{id}") r = route->method == "DELETE" ? deleteExperiment(*id) : getExperiment(*id);
  else if (p == "/experiments/{id}/results") r = results(*id, query);
  else if (p == "/experiments/{id}/trials.csv") r = csv(*id, "trials");
  else if (p == "/experiments/{id}/cells.csv") r = csv(*id, "cells");
  else if (p == "/experiments/{id}/generations.csv") r = csv(*id, "generations");
  else if (p == "/experiments/{id}/events") r = events(*id);
  else if (p == "/experiments/{id}/cancel") r = cancelExperiment(*id);
  else if (p == "/controllers") r = req.method == "POST" ? createController(req) : listControllers();
  else if (p == "/controllers/{name}") r = getController(params["name"]);
  else if (p == "/trials") r = trial(req);
  r.route = p;
  return r;
}

Response Api::health() {
  const double up = std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count();
  return jsonResponse(200, {{"status", "ok"}, {"uptime_seconds", up}, {"schema_version", jobs::Storage::schemaVersion()},
                            {"workers", options_.workers}});
}

Response Api::metricsText() {
  std::ostringstream o;
  o << "# HELP herdlab_experiments Experiments by status.\n# TYPE herdlab_experiments gauge\n";
  for (const auto& [status, n] : storage_.countByStatus()) o << "herdlab_experiments{status=\"" << status << "\"} " << n << "\n";
  const jobs::Pool::Stats s = pool_.stats();
  o << "# HELP herdlab_trials_done_total Trials finished by this server since it started.\n"
       "# TYPE herdlab_trials_done_total counter\nherdlab_trials_done_total "
    << s.trials_done << "\n";
  o << "# HELP herdlab_trials_per_second Trial throughput over the last minute.\n"
       "# TYPE herdlab_trials_per_second gauge\nherdlab_trials_per_second "
    << s.trials_per_second << "\n";
  o << "# HELP herdlab_queue_length Experiments waiting for a slot.\n# TYPE herdlab_queue_length gauge\nherdlab_queue_length "
    << s.queued << "\n";
  o << "# HELP herdlab_running_experiments Experiments running.\n# TYPE herdlab_running_experiments gauge\n"
       "herdlab_running_experiments "
    << s.running << "\n";
  o << "# HELP herdlab_workers Simulation worker threads.\n# TYPE herdlab_workers gauge\nherdlab_workers " << s.workers << "\n";
  o << metrics_.prometheus();
  Response r;
  r.content_type = "text/plain; version=0.0.4; charset=utf-8";
  r.body = o.str();
  return r;
}

Response Api::openapi() {
  Response r;
  r.body = std::string(embeddedOpenApi().front().text);
  return r;
}

Response Api::presets() {
  json titles = json::object();
  for (const jobs::EmbeddedFile& f : embeddedPresets())
    if (f.path == "titles.json") titles = json::parse(f.text);
  json items = json::array();
  // presets/NAME.json at the published scale, presets/quick/NAME.json reduced
  for (const bool quick : {false, true})
    for (const jobs::EmbeddedFile& f : embeddedPresets()) {
      const bool in_quick = f.path.rfind("quick/", 0) == 0;
      if (f.path == "titles.json" || in_quick != quick) continue;
      const std::string file(f.path.substr(in_quick ? 6 : 0));
      const std::string name = file.substr(0, file.size() - 5);
      const json spec = json::parse(f.text);
      const jobs::ExperimentSpec parsed = jobs::parseSpec(spec);
      items.push_back({{"name", name}, {"quick", quick}, {"title", titles.value(name, name)}, {"kind", spec["kind"]}, {"spec", spec},
                       {"estimate", jobs::estimateToJson(jobs::estimate(parsed, options_.workers))}});
    }
  return jsonResponse(200, {{"presets", items}});
}

Response Api::listExperiments(const std::map<std::string, std::string>& query) {
  jobs::ExperimentFilter f;
  jobs::Problems problems;
  if (auto it = query.find("kind"); it != query.end()) {
    if (!jobs::kindFromName(it->second)) problems.push_back({"kind", "must be one of evolution, generalization, ratio, speed, noise, evaluation, sweep"});
    f.kind = it->second;
  }
  if (auto it = query.find("status"); it != query.end()) {
    if (!jobs::statusFromName(it->second)) problems.push_back({"status", "must be one of queued, running, done, failed, cancelled"});
    f.status = it->second;
  }
  if (auto it = query.find("name"); it != query.end()) f.name_contains = it->second;
  if (auto it = query.find("limit"); it != query.end()) {
    if (auto v = parseInt(it->second, 1, 1000)) f.limit = *v;
    else problems.push_back({"limit", "must be an integer in [1, 1000]"});
  }
  if (auto it = query.find("offset"); it != query.end()) {
    if (auto v = parseInt(it->second, 0, 1000000000)) f.offset = *v;
    else problems.push_back({"offset", "must be an integer >= 0"});
  }
  if (!problems.empty()) return error(400, "invalid query", problems);
  json items = json::array();
  for (const jobs::ExperimentRow& e : storage_.experiments(f)) items.push_back(jobs::experimentToJson(e));
  return jsonResponse(200, {{"experiments", items}, {"total", storage_.countExperiments(f)}, {"limit", f.limit}, {"offset", f.offset}});
}

Response Api::createExperiment(const Request& req, const std::map<std::string, std::string>& query) {
  if (!isJson(req)) return error(415, "POST /experiments needs Content-Type: application/json");
  const json spec = json::parse(req.body, nullptr, false);
  if (spec.is_discarded()) return error(400, "the body is not valid JSON");
  const bool dry = query.count("dry_run") && (query.at("dry_run") == "true" || query.at("dry_run") == "1");
  if (dry) {
    const jobs::ExperimentSpec parsed = jobs::parseSpec(spec, pool_.controllerLookup());
    return jsonResponse(200, {{"valid", true}, {"estimate", jobs::estimateToJson(jobs::estimate(parsed, options_.workers))},
                              {"resolved", parsed.resolved}});
  }
  const long id = pool_.submit(spec);
  const jobs::ExperimentRow row = *storage_.experiment(id);
  const std::string self = "/experiments/" + std::to_string(id);
  json links = {{"self", self}, {"results", self + "/results"}, {"events", self + "/events"}, {"cancel", self + "/cancel"},
                {"trials_csv", self + "/trials.csv"}};
  if (row.kind == "evolution") links["generations_csv"] = self + "/generations.csv";
  else links["cells_csv"] = self + "/cells.csv";
  Response r = jsonResponse(201, {{"id", id}, {"status", jobs::statusName(row.status)}, {"estimate", row.estimate}, {"links", links}});
  r.headers.emplace_back("Location", self);
  return r;
}

Response Api::getExperiment(long id) {
  const auto row = storage_.experiment(id);
  if (!row) return error(404, "no experiment " + std::to_string(id));
  json j = jobs::experimentToJson(*row);
  j["spec"] = row->resolved;
  j["submitted"] = row->spec;
  return jsonResponse(200, j);
}

Response Api::deleteExperiment(long id) {
  const auto row = storage_.experiment(id);
  if (!row) return error(404, "no experiment " + std::to_string(id));
  if (!jobs::isFinal(row->status) || pool_.isActive(id))
    return error(409, "experiment " + std::to_string(id) + " is " + jobs::statusName(row->status) + "; cancel it first");
  storage_.deleteExperiment(id);
  Response r;
  r.status = 204;
  r.content_type.clear();
  return r;
}

Response Api::cancelExperiment(long id) {
  const auto row = storage_.experiment(id);
  if (!row) return error(404, "no experiment " + std::to_string(id));
  if (jobs::isFinal(row->status)) return error(409, "experiment " + std::to_string(id) + " is " + jobs::statusName(row->status) + " already");
  if (pool_.cancel(id)) return jsonResponse(202, {{"id", id}, {"status", "cancelling"}});
  // not this server's: another process may run it (herdlab run, MPI rank 0)
  if (!storage_.claim(id))
    return error(409, "experiment " + std::to_string(id) +
                          " is being run by another process on this database (herdlab run); stop that process to stop it");
  storage_.setStatus(id, jobs::Status::kCancelled);  // nobody runs it
  return jsonResponse(200, {{"id", id}, {"status", "cancelled"}});
}

Response Api::results(long id, const std::map<std::string, std::string>& query) {
  const auto row = storage_.experiment(id);
  if (!row) return error(404, "no experiment " + std::to_string(id));
  int since = -1;
  if (auto it = query.find("since"); it != query.end()) {
    auto v = parseInt(it->second, 0, 1000000000);
    if (!v) return error(400, "invalid query", {{"since", "must be an integer >= 0 (the last cell or generation index seen)"}});
    since = *v;
  }
  json j = jobs::resultsToJson(storage_, *row, since);
  j["experiment"] = jobs::experimentToJson(*row);
  return jsonResponse(200, j);
}

Response Api::csv(long id, const std::string& which) {
  const auto row = storage_.experiment(id);
  if (!row) return error(404, "no experiment " + std::to_string(id));
  const bool evolution = row->kind == "evolution";
  if ((which == "generations" && !evolution) || (which == "cells" && evolution))
    return error(404, "a " + row->kind + " experiment has no " + which + ".csv");
  Response r;
  r.content_type = "text/csv; charset=utf-8";
  // the file name names the experiment
  std::string stem;
  for (char c : row->name) stem += std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' ? c : '_';
  r.headers.emplace_back("Content-Disposition",
                         "attachment; filename=\"experiment-" + std::to_string(id) + "-" + stem + "-" + which + ".csv\"");
  jobs::Storage& storage = storage_;
  const jobs::ExperimentRow e = *row;
  r.stream = [&storage, e, which](Sink& sink) {
    const jobs::ExperimentSpec spec = jobs::parseSpec(e.resolved);
    SinkBuf buf(sink);
    std::ostream out(&buf);
    out.exceptions(std::ios::badbit);
    if (which == "trials") jobs::writeTrialsCsv(storage, e, spec, out);
    else if (which == "cells") jobs::writeCellsCsv(storage, e, spec, out);
    else jobs::writeGenerationsCsv(storage, e, out);
    out.flush();
  };
  return r;
}

Response Api::events(long id) {
  if (!storage_.experiment(id)) return error(404, "no experiment " + std::to_string(id));
  Response r;
  r.content_type = "text/event-stream";
  r.headers.emplace_back("Cache-Control", "no-cache");
  jobs::Storage& storage = storage_;
  jobs::Pool& pool = pool_;
  r.stream = [&storage, &pool, id](Sink& sink) {
    std::mutex m;
    std::condition_variable cv;
    std::deque<jobs::Event> queue;
    // subscribe first, then read the state: nothing falls between the two
    const int token = pool.subscribe([&](const jobs::Event& e) {
      if (e.experiment != id) return;
      std::lock_guard<std::mutex> lock(m);
      queue.push_back(e);
      cv.notify_one();
    });
    struct Unsubscribe {
      jobs::Pool& pool;
      int token;
      ~Unsubscribe() { pool.unsubscribe(token); }
    } unsubscribe{pool, token};
    auto row = storage.experiment(id);
    if (!row) return;
    auto statusEvent = [&](const jobs::ExperimentRow& e) {
      json j = jobs::experimentToJson(e);
      return sseEvent("status", {{"id", id}, {"status", j["status"]}, {"progress", j["progress"]}, {"error", j["error"]}});
    };
    if (!sink.write("retry: 2000\n\n" + statusEvent(*row))) return;
    if (jobs::isFinal(row->status)) {
      sink.write(sseEvent("end", {{"id", id}, {"status", jobs::statusName(row->status)}}));
      return;
    }
    int idle = 0;
    long last_done = row->trials_done;
    for (;;) {
      std::unique_lock<std::mutex> lock(m);
      cv.wait_for(lock, std::chrono::seconds(1), [&] { return !queue.empty(); });
      std::deque<jobs::Event> batch;
      batch.swap(queue);
      lock.unlock();
      if (sink.stopping()) return;
      if (batch.empty()) {
        // another process may be running it (herdlab run, MPI rank 0, on this database):
        // its commits are the events then
        if (auto now = storage.experiment(id); now && (now->trials_done != last_done || jobs::isFinal(now->status))) {
          last_done = now->trials_done;
          std::string out = sseEvent("progress", {{"id", id}, {"done", now->trials_done}, {"total", now->trials_total}});
          if (jobs::isFinal(now->status)) out += statusEvent(*now) + sseEvent("end", {{"id", id}});
          if (!sink.write(out) || jobs::isFinal(now->status)) return;
          continue;
        }
        // a comment now and then keeps proxies open and notices clients that left
        if (++idle % 15 == 0 && !sink.write(": keep-alive\n\n")) return;
        continue;
      }
      idle = 0;
      std::string out;
      bool final = false;
      for (const jobs::Event& e : batch) {
        if (e.type == jobs::Event::Type::kProgress) {
          out += sseEvent("progress", {{"id", id}, {"done", e.done}, {"total", e.total}});
          last_done = e.done;
        }
        else if (e.type == jobs::Event::Type::kGeneration)
          out += sseEvent("generation", e.data);
        else if (e.type == jobs::Event::Type::kStatus) {
          if (auto now = storage.experiment(id)) {
            out += statusEvent(*now);
            final = jobs::isFinal(now->status);
          }
        }
      }
      if (final) out += sseEvent("end", {{"id", id}});
      if (!sink.write(out) || final) return;
    }
  };
  return r;
}

Response Api::listControllers() {
  json items = json::array();
  for (const jobs::ControllerRow& c : storage_.controllers()) {
    json j = {{"name", c.name}, {"values", c.values}, {"source", c.source}, {"description", c.description}, {"created_at", c.created_at}};
    j["experiment_id"] = c.experiment_id ? json(*c.experiment_id) : json(nullptr);
    items.push_back(j);
  }
  return jsonResponse(200, {{"controllers", items}});
}

Response Api::getController(const std::string& name) {
  const auto c = storage_.controller(name);
  if (!c) return error(404, "no controller '" + name + "'");
  json j = {{"name", c->name}, {"values", c->values}, {"source", c->source}, {"description", c->description}, {"created_at", c->created_at}};
  j["experiment_id"] = c->experiment_id ? json(*c->experiment_id) : json(nullptr);
  return jsonResponse(200, j);
}

Response Api::createController(const Request& req) {
  if (!isJson(req)) return error(415, "POST /controllers needs Content-Type: application/json");
  const json body = json::parse(req.body, nullptr, false);
  if (body.is_discarded()) return error(400, "the body is not valid JSON");
  jobs::Problems problems;
  std::string name, description;
  std::optional<jobs::ControllerRef> values;
  {
    jobs::ObjectReader r(body, "", problems);
    if (!r.string("name", name) && !r.has("name")) problems.push_back({"/name", "is required"});
    r.string("description", description);
    if (const json* v = r.field("values")) {
      if (!v->is_array()) problems.push_back({"/values", "must be an array of 8 numbers in [-1, 1]"});
      else values = jobs::resolveController(*v, "/values", problems);
    } else {
      problems.push_back({"/values", "is required: 8 numbers in [-1, 1]"});
    }
  }
  const bool name_ok = !name.empty() && name.size() <= 64 &&
                       std::all_of(name.begin(), name.end(), [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '+' || c == '.'; });
  if (body.is_object() && body.contains("name") && body["name"].is_string() && !name_ok)
    problems.push_back({"/name", "must be 1-64 characters of letters, digits, '-', '_', '+', '.'"});
  if (!problems.empty()) return error(400, "invalid controller", problems);
  jobs::ControllerRow row{name, values->values, "stored", std::nullopt, description, ""};
  if (!storage_.addController(row)) return error(409, "a controller named '" + name + "' exists already");
  Response r = getController(name);
  r.status = 201;
  r.headers.emplace_back("Location", "/controllers/" + name);
  return r;
}

Response Api::trial(const Request& req) {
  if (!isJson(req)) return error(415, "POST /trials needs Content-Type: application/json");
  const json body = json::parse(req.body, nullptr, false);
  if (body.is_discarded()) return error(400, "the body is not valid JSON");
  jobs::Problems problems;
  const jobs::SimulateRequest sim = jobs::parseSimulateRequest(body, pool_.controllerLookup(), 10);
  if (sim.duration_s > kMaxTrialDuration)
    problems.push_back({"/duration", "must be at most 1500 s for a synchronous trial (use POST /experiments)"});
  if (static_cast<std::size_t>(sim.shepherds + sim.active + sim.passive) > kMaxTrialBodies)
    problems.push_back({"/shepherds", "at most 250 bodies in a synchronous trial"});
  if (!problems.empty()) return error(400, "invalid trial", problems);
  jobs::SimulateResult result = jobs::simulate(sim, 1);
  json j = result.summary;
  if (result.trajectory) j["trajectory"] = jobs::trajectoryToJson(*result.trajectory, sim.world);
  return jsonResponse(200, j);
}

Response Api::staticFile(const std::string& path) {
  if (options_.web_dir.empty()) return error(404, "no route GET " + path);
  // no way out of the web folder: no '..' or '.' segments, no backslashes or NULs
  for (const std::string& seg : split(path))
    if (seg == ".." || seg == "." || seg.find('\\') != std::string::npos) return error(404, "not found: " + path);
  std::string rel = path.substr(1);
  if (rel.empty() || rel.back() == '/') rel += "index.html";
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path root = fs::weakly_canonical(options_.web_dir, ec);
  const fs::path file = fs::weakly_canonical(root / rel, ec);
  const std::string rs = root.string(), fsr = file.string();
  if (ec || fsr.compare(0, rs.size(), rs) != 0 || !fs::is_regular_file(file, ec)) return error(404, "not found: " + path);
  std::ifstream in(file, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  Response r;
  r.content_type = contentTypeFor(file.string());
  r.body = ss.str();
  r.route = "static";
  return r;
}

}  // namespace herdlab::server
