// JSON answers and the one error format: {"error": {"message", "details": [{"pointer",
// "problem"}]}}. What a client sees never carries a library's exception text, SQL or a
// file path: those go to the server's log (logInternal).
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "herdlab/jobs/refusal.h"
#include "herdlab/jobs/spec/problems.h"
#include "message.h"

namespace herdlab::server {

// JSON text that never throws: bytes that are not UTF-8 (echoed from a request) become U+FFFD.
std::string dumpJson(const nlohmann::json& j);
Response jsonResponse(int status, const nlohmann::json& body);
// the same, its keys in the order they were added
Response orderedJsonResponse(int status, const nlohmann::ordered_json& body);
Response errorResponse(int status, const std::string& message, const jobs::Problems& details = {});
// 503 with Retry-After (seconds)
Response unavailable(const std::string& message, int retry_after_s);
// A request the experiments service or a results reader refused: 404 (not found), 409 (its
// state does not allow it), 400 naming the parameter (invalid), 503 (stopped).
Response refusalResponse(const jobs::Refusal& refusal);
// Writes `what` to stderr, one line, for the operator: the client gets only a plain message.
void logInternal(const std::string& what);

}  // namespace herdlab::server
