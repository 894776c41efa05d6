#include "responses.h"

#include <iostream>
#include <sstream>

namespace herdlab::server {

using nlohmann::json;

std::string dumpJson(const json& j) { return j.dump(-1, ' ', false, json::error_handler_t::replace); }

Response jsonResponse(int status, const json& body) {
  Response r;
  r.status = status;
  r.body = dumpJson(body);
  return r;
}

Response orderedJsonResponse(int status, const nlohmann::ordered_json& body) {
  Response r;
  r.status = status;
  r.body = body.dump(-1, ' ', false, nlohmann::ordered_json::error_handler_t::replace);
  return r;
}

Response errorResponse(int status, const std::string& message, const jobs::Problems& details) {
  json d = json::array();
  for (const auto& p : details) d.push_back({{"pointer", p.pointer}, {"problem", p.problem}});
  return jsonResponse(status, {{"error", {{"message", message}, {"details", d}}}});
}

Response unavailable(const std::string& message, int retry_after_s) {
  Response r = errorResponse(503, message);
  r.headers.emplace_back("Retry-After", std::to_string(retry_after_s));
  return r;
}

Response refusalResponse(const jobs::Refusal& refusal) {
  switch (refusal.kind) {
    case jobs::Refusal::Kind::kNotFound:
      return errorResponse(404, refusal.message);
    case jobs::Refusal::Kind::kInvalid:
      return errorResponse(400, "invalid query", {{refusal.field, refusal.message}});
    case jobs::Refusal::Kind::kStopped:
      return unavailable(refusal.message + ": the server is stopping", 1);
    case jobs::Refusal::Kind::kConflict:
      break;
  }
  return errorResponse(409, refusal.message);
}

void logInternal(const std::string& what) {
  std::ostringstream line;  // one write, so that lines of two threads do not mix
  line << "herdlab: " << what << "\n";
  std::cerr << line.str() << std::flush;
}

}  // namespace herdlab::server
