#include "api.h"

#include <algorithm>
#include <cctype>
#include <limits>
#include <optional>
#include <regex>
#include <sstream>

#include "herdlab/jobs/spec/problems.h"
#include "herdlab/jobs/storage/sqlite.h"
#include "responses.h"
#include "target.h"

namespace herdlab::server {

Api::Api(jobs::Storage& storage, jobs::Pool& pool, ApiOptions options)
    : storage_(storage),
      pool_(pool),
      options_(std::move(options)),
      guard_(options_.access),
      static_files_(options_.web_dir),
      started_(std::chrono::steady_clock::now()),
      experiments_(storage, pool) {}

namespace {
const std::vector<std::string>& statusNames() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> v;
    for (jobs::Status st : {jobs::Status::kQueued, jobs::Status::kRunning, jobs::Status::kDone, jobs::Status::kFailed, jobs::Status::kCancelled})
      v.push_back(jobs::statusName(st));
    return v;
  }();
  return names;
}

std::string notEmpty(const std::string& v) { return v.empty() ? "must not be empty" : ""; }

// tag: one tag as PATCH takes them (nothing would match "a," or a blank)
std::string oneTag(const std::string& v) {
  if (v.find_first_not_of(" \t") == std::string::npos) return "must not be empty";
  return v.find_first_of(",;") == std::string::npos ? "" : "is one tag, and a tag holds no comma or semicolon";
}

// created_after: a date or a time as the server writes them (2026-12-24, 2026-12-24T18:00Z,
// 2026-12-24T18:00:00.000Z)
std::string isoTime(const std::string& v) {
  static const std::regex shape(
      R"(\d{4}-(0[1-9]|1[0-2])-(0[1-9]|[12]\d|3[01])(T([01]\d|2[0-3]):[0-5]\d(:[0-5]\d(\.\d{1,3})?)?Z?)?)");
  if (v.size() > 30 || !std::regex_match(v, shape)) return "must be a date or a UTC time, as 2026-12-24 or 2026-12-24T18:00:00Z";
  // a day the month has (2026-02-30 has the shape of a date)
  const int year = std::stoi(v.substr(0, 4)), month = std::stoi(v.substr(5, 2)), day = std::stoi(v.substr(8, 2));
  const bool leap = (year % 4 == 0 && year % 100 != 0) || year % 400 == 0;
  const int days[] = {31, leap ? 29 : 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  return day <= days[month - 1] ? "" : "is not a day: " + v.substr(0, 7) + " has " + std::to_string(days[month - 1]) + " days";
}
}  // namespace

std::vector<std::pair<std::string, std::string>> paramConditions(const std::string& list, std::string* problem) {
  std::vector<std::pair<std::string, std::string>> out;
  for (const std::string& item : splitList(list)) {
    const std::size_t colon = item.find(':');
    const std::string path = item.substr(0, colon);
    // dot-separated names of letters, digits and '_', none empty ("a..b", ".a", "a." are not)
    const bool path_ok = !path.empty() && path.front() != '.' && path.back() != '.' &&
                         path.find("..") == std::string::npos && std::all_of(path.begin(), path.end(), [](unsigned char ch) {
                           return std::isalnum(ch) || ch == '_' || ch == '.';
                         });
    if (colon == std::string::npos || !path_ok || colon + 1 == item.size()) {
      if (problem) *problem = "must be FIELD:VALUE items separated by commas (e.g. shepherds:3,parameters.sensor_half_angle:5), got '" + item + "'";
      return {};
    }
    out.emplace_back(path, item.substr(colon + 1));
  }
  if (out.size() > kMaxParamConditions && problem) *problem = "takes at most " + std::to_string(kMaxParamConditions) + " conditions";
  return out;
}

namespace {
// GET /experiments and /experiments.csv: the filters and the page (`limit` up to max_limit)
std::vector<QueryParam> listQuery(long max_limit) {
  return {choiceParam("kind", jobs::kindNames()),
          choiceParam("status", statusNames()),
          textParam("name"),
          textParam("tag", oneTag),
          textParam("controller", notEmpty),
          textParam("param",
                    [](const std::string& v) {
                      if (v.empty()) return notEmpty(v);
                      std::string problem;
                      paramConditions(v, &problem);
                      return problem;
                    }),
          numberParam("min_success", 0, 1, "the least mean success"),
          textParam("created_after", isoTime),
          integerParam("limit", 1, max_limit, "experiments per page"),
          integerParam("offset", 0, 1000000000, "experiments to skip"),
          choiceParam("sort", jobs::experimentSortFields()),
          choiceParam("order", {"asc", "desc"})};
}
}  // namespace

namespace {
QueryParam param(std::string name, QueryParam::Type type, std::string what = "") {
  QueryParam q;
  q.name = std::move(name);
  q.type = type;
  q.what = std::move(what);
  return q;
}
}  // namespace

QueryParam textParam(std::string name, std::function<std::string(const std::string&)> check) {
  QueryParam q = param(std::move(name), QueryParam::Type::kText);
  q.check = std::move(check);
  return q;
}
QueryParam numberParam(std::string name, double low, double high, std::string what) {
  QueryParam q = param(std::move(name), QueryParam::Type::kNumber, std::move(what));
  q.low = low;
  q.high = high;
  return q;
}
QueryParam integerParam(std::string name, long min, long max, std::string what) {
  QueryParam q = param(std::move(name), QueryParam::Type::kInteger, std::move(what));
  q.min = min;
  q.max = max;
  return q;
}
QueryParam flagParam(std::string name) { return param(std::move(name), QueryParam::Type::kFlag); }
QueryParam choiceParam(std::string name, std::vector<std::string> choices) {
  QueryParam q = param(std::move(name), QueryParam::Type::kChoice);
  q.choices = std::move(choices);
  return q;
}

std::optional<std::string> Call::text(const std::string& name) const {
  const auto it = query.find(name);
  return it == query.end() ? std::nullopt : std::optional<std::string>(it->second);
}
std::optional<long> Call::integer(const std::string& name) const {
  const auto it = query.find(name);
  // its range was checked by dispatch (the route table's): here only read
  return it == query.end() ? std::nullopt : parseQueryInt(it->second, 0, std::numeric_limits<long>::max());
}
std::optional<Response> Call::badQuery() const {
  if (query_problems.empty()) return std::nullopt;
  return errorResponse(400, "invalid query", query_problems);
}

std::optional<double> Call::number(const std::string& name) const {
  const auto it = query.find(name);
  return it == query.end() ? std::nullopt : parseQueryNumber(it->second, -1e300, 1e300);
}

std::optional<bool> Call::flag(const std::string& name) const {
  const auto it = query.find(name);
  return it == query.end() ? std::nullopt : parseFlag(it->second);
}

const std::vector<Route>& Api::routes() {
  static const std::vector<Route> r = {
      {"GET", "/health", &Api::health, {}},
      {"GET", "/metrics", &Api::metricsText, {}},
      {"GET", "/openapi.json", &Api::openapi, {}},
      {"GET", "/presets", &Api::presets, {}},
      {"GET", "/kinds", &Api::kinds, {}},
      {"GET", "/experiments", &Api::listExperiments, listQuery(kListPageMax)},
      {"POST", "/experiments", &Api::createExperiment, {flagParam("dry_run")}},
      {"GET", "/experiments.csv", &Api::listExperimentsCsv, listQuery(kListCsvMax)},
      {"GET", "/experiments/{id}", &Api::getExperiment, {}},
      {"DELETE", "/experiments/{id}", &Api::deleteExperiment, {}},
      {"PATCH", "/experiments/{id}", &Api::labelExperiment, {}},
      {"GET", "/experiments/{id}/results", &Api::results,
       {integerParam("since", 0, 1000000000, "the last cell or generation index seen")}},
      {"GET", "/experiments/{id}/trials", &Api::experimentTrials,
       {integerParam("cell", 0, 100000000, "a cell index, or for an evolution a run"),
        integerParam("limit", 1, kTrialsPageMax, "trials per page"), textParam("cursor")}},
      {"GET", "/experiments/{id}/replay", &Api::replayTrial,
       {integerParam("cell", 0, 100000000, "a cell index, or for an evolution a run"),
        integerParam("trial", 0, 100000000, "the trial's index in its cell"),
        integerParam("every", 1, 1000000, "control steps between frames")}},
      {"GET", "/experiments/{id}/trials.csv", &Api::trialsCsv, {}},
      {"GET", "/experiments/{id}/cells.csv", &Api::cellsCsv, {}},
      {"GET", "/experiments/{id}/generations.csv", &Api::generationsCsv, {}},
      {"GET", "/experiments/{id}/events", &Api::events, {}},
      {"GET", "/events", &Api::allEvents, {textParam("ids")}},
      {"POST", "/experiments/{id}/cancel", &Api::cancelExperiment, {}},
      {"POST", "/experiments/{id}/resume", &Api::resumeExperiment, {}},
      {"GET", "/controllers", &Api::listControllers, {}},
      {"POST", "/controllers", &Api::createController, {}},
      {"GET", "/controllers/{name}", &Api::getController, {}},
      {"POST", "/trials", &Api::runTrials, {}},
      {"GET", "/compare", &Api::compare, {textParam("ids"), textParam("controllers"), choiceParam("format", {"json", "csv"})}},
  };
  return r;
}

std::optional<bool> parseFlag(const std::string& value) {
  std::string v = value;
  std::transform(v.begin(), v.end(), v.begin(), [](unsigned char c) { return std::tolower(c); });
  if (v.empty() || v == "1" || v == "true" || v == "yes" || v == "on") return true;
  if (v == "0" || v == "false" || v == "no" || v == "off") return false;
  return std::nullopt;
}

std::vector<std::string> splitList(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  for (std::string item; std::getline(in, item, ',');) {
    item.erase(0, item.find_first_not_of(' '));
    item.erase(item.find_last_not_of(' ') + 1);
    out.push_back(item);
  }
  if (!s.empty() && s.back() == ',') out.emplace_back();  // "1,2," ends in an empty item, as "1,,2" has one
  return out;
}

namespace {
// an experiment id, in a path or a list (beyond the ids given: a 404, not a 400)
std::optional<long> parseId(const std::string& s) { return parseQueryInt(s, 1, std::numeric_limits<long>::max()); }
}  // namespace

std::vector<long> experimentIds(const std::string& list, jobs::Problems& problems) {
  std::vector<long> ids;
  for (const std::string& s : splitList(list)) {
    const std::optional<long> v = parseId(s);
    if (!v) {
      problems.push_back({"ids", "'" + s + "' is not an experiment id (a positive integer)"});
      break;
    }
    ids.push_back(*v);
  }
  return ids;
}

std::optional<double> parseQueryNumber(const std::string& s, double lo, double hi) {
  // digits with at most one point and a leading minus: what a person types, nothing else
  if (s.empty() || s.size() > 30) return std::nullopt;
  std::size_t digits = 0, points = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (std::isdigit(static_cast<unsigned char>(s[i]))) ++digits;
    else if (s[i] == '.') ++points;
    else if (!(s[i] == '-' && i == 0)) return std::nullopt;
  }
  if (digits == 0 || points > 1) return std::nullopt;
  const double v = std::strtod(s.c_str(), nullptr);
  if (!(v >= lo && v <= hi)) return std::nullopt;
  return v;
}

std::optional<long> parseQueryInt(const std::string& s, long lo, long hi) {
  // up to 18 digits fit a long; the range decides (a bound of 10^9 is itself 10 digits)
  if (s.empty() || s.size() > 18 || !std::all_of(s.begin(), s.end(), ::isdigit)) return std::nullopt;
  const long v = std::stol(s);
  if (v < lo || v > hi) return std::nullopt;
  return v;
}

namespace {
std::string joined(const std::vector<std::string>& items) {
  std::string out;
  for (const auto& s : items) out += (out.empty() ? "" : ", ") + s;
  return out;
}

// What is wrong with a query parameter's value ("" if nothing).
std::string queryProblem(const QueryParam& q, const std::string& value) {
  const std::string what = q.what.empty() ? "" : " (" + q.what + ")";
  switch (q.type) {
    case QueryParam::Type::kText: return q.check ? q.check(value) : "";
    case QueryParam::Type::kNumber:
      if (parseQueryNumber(value, q.low, q.high)) return "";
      return "must be a number in [" + nlohmann::json(q.low).dump() + ", " + nlohmann::json(q.high).dump() + "]" + what;
    case QueryParam::Type::kInteger:
      if (parseQueryInt(value, q.min, q.max)) return "";
      return "must be an integer in [" + std::to_string(q.min) + ", " + std::to_string(q.max) + "]" + what;
    case QueryParam::Type::kFlag:
      return parseFlag(value) ? "" : "must be true or false (or 1/0, yes/no, on/off; bare ?" + q.name + " is true)";
    case QueryParam::Type::kChoice:
      if (std::find(q.choices.begin(), q.choices.end(), value) != q.choices.end()) return "";
      return q.choices.size() == 2 ? "must be " + q.choices[0] + " or " + q.choices[1] : "must be one of " + joined(q.choices);
  }
  return "";
}

bool acceptsGzip(const Request& req) {
  std::string accept = req.header("accept-encoding");
  std::transform(accept.begin(), accept.end(), accept.begin(), [](unsigned char ch) { return std::tolower(ch); });
  return accept.find("gzip") != std::string::npos && accept.find("gzip;q=0") == std::string::npos &&
         accept.find("gzip; q=0") == std::string::npos;
}

// An answer of the API that is not small (a replay, a page of trials, a comparison), gzipped
// for a client that takes it: Vary says the answer depends on Accept-Encoding either way.
void gzipIfTaken(const Request& req, Response& r) {
  if (r.streamed() || r.body.size() < kGzipAtLeast || r.route == "static") return;
  for (const auto& [name, value] : r.headers)
    if (name == "Content-Encoding") return;
  r.headers.emplace_back("Vary", "Accept-Encoding");
  if (!acceptsGzip(req)) return;
  r.body = StaticFiles::gzipped(r.body, /*level=*/6);
  r.headers.emplace_back("Content-Encoding", "gzip");
}
}  // namespace

Response Api::handle(const Request& request) {
  Response r;
  std::string route = "other";
  try {
    r = dispatch(request, route);
  } catch (const jobs::ValidationError& e) {
    r = errorResponse(400, "invalid request", e.problems());
  } catch (const jobs::DiskFull& e) {
    logInternal(request.method + " " + route + ": " + e.what());
    r = errorResponse(507, "the disk that holds the database is full: nothing was stored; free some space and try again");
  } catch (const jobs::WriteRefused& e) {
    logInternal(request.method + " " + route + ": " + e.what());
    r = unavailable("the database does not take writes now (its file turned read-only, or the disk failed a write): nothing was stored; try again once it does", 10);
  } catch (const jobs::DatabaseBusy& e) {
    logInternal(request.method + " " + route + ": " + e.what());
    r = unavailable("the database is busy: another process holds it locked; try again shortly", 2);
  } catch (const std::exception& e) {
    // the text may hold SQL, a path or a library's words: the log gets it, the client not
    logInternal("internal error in " + request.method + " " + route + ": " + e.what());
    r = errorResponse(500, "internal error (the server's log has the details)");
  }
  r.route = route;
  metrics_.count(route, r.status);
  gzipIfTaken(request, r);
  return r;
}

Response Api::dispatch(const Request& req, std::string& route) {
  std::string problem;
  const std::optional<Target> target = parseTarget(req.target, problem);
  if (!target) return errorResponse(400, problem);
  if (auto refused = guard_.checkHost(req, target->authority)) return *refused;

  const Route* match = nullptr;
  std::map<std::string, std::string> params;
  std::vector<std::string> allowed;
  for (const Route& rt : routes()) {
    std::map<std::string, std::string> p;
    if (!matchPattern(rt.pattern, target->path, p)) continue;
    route = rt.pattern;
    if (rt.method == req.method || (rt.method == "GET" && req.method == "HEAD")) {
      match = &rt;
      params = std::move(p);
      break;
    }
    allowed.push_back(rt.method);
  }
  if (!match) {
    if (!allowed.empty()) {
      Response r = errorResponse(405, "method " + req.method + " is not allowed on " + target->path + "; allowed: " + joined(allowed));
      r.headers.emplace_back("Allow", joined(allowed));
      return r;
    }
    if (req.method != "GET" && req.method != "HEAD") return errorResponse(404, "no route " + req.method + " " + target->path);
    route = "static";
    if (!target->query.empty()) return errorResponse(400, "the dashboard's files take no query parameters");
    if (auto file = static_files_.serve(target->path, acceptsGzip(req), req.header("if-none-match"))) return *file;
    return errorResponse(404, "not found: " + target->path);
  }

  if (req.method != "GET" && req.method != "HEAD")
    if (auto refused = guard_.checkChange(req, target->authority)) return *refused;

  // each query parameter the route takes, once; anything else is named in a 400
  Call call{req, std::move(params), {}, 0, {}};
  jobs::Problems problems;
  for (const auto& [name, value] : target->query) {
    const auto param = std::find_if(match->query.begin(), match->query.end(), [&](const QueryParam& q) { return q.name == name; });
    if (param == match->query.end()) {
      std::vector<std::string> names;
      for (const QueryParam& q : match->query) names.push_back(q.name);
      problems.push_back({name, "unknown query parameter; " + req.method + " " + match->pattern + " takes " +
                                    (names.empty() ? std::string("none") : joined(names))});
    } else if (!call.query.emplace(name, value).second) {
      problems.push_back({name, "given more than once"});
    } else if (std::string wrong = queryProblem(*param, value); !wrong.empty()) {
      call.query_problems.push_back({name, wrong});
    }
  }
  if (!problems.empty()) return errorResponse(400, "invalid query", problems);
  // a value that is wrong: a 400 now, or on a route of one experiment once it is found
  // (no such experiment is a 404 whatever the query: Call::badQuery)
  if (!call.query_problems.empty() && match->pattern.find("{id}") == std::string::npos)
    return errorResponse(400, "invalid query", call.query_problems);

  if (auto it = call.params.find("id"); it != call.params.end()) {
    const std::optional<long> id = parseId(it->second);
    if (!id) return errorResponse(404, "no experiment '" + it->second + "' (ids are positive integers)");
    call.id = *id;
  }
  return (this->*(match->handler))(call);
}

}  // namespace herdlab::server
