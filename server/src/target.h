// The request target (RFC 9112 3.2) taken apart and decoded, and route patterns matched
// against it. Bytes a path or query may not hold (a bad escape, a NUL, anything that is
// not UTF-8 once decoded) make a 400 with a plain message, never an exception later on.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace herdlab::server {

struct Target {
  std::string path;  // percent-decoded
  // decoded names and values in the order given; a bare `?name` has the value ""
  std::vector<std::pair<std::string, std::string>> query;
  // the absolute form's authority ("http://127.0.0.1:8080/health"), which then stands for Host
  std::optional<std::string> authority;
};

// Origin form "/path?query" or absolute form "http://host[:port]/path?query". nullopt,
// with `error` saying why, for anything else (asterisk or authority form included).
std::optional<Target> parseTarget(std::string_view target, std::string& error);

// Percent-decodes a path or query component; false on a malformed escape or a NUL.
bool percentDecode(std::string_view in, std::string& out, bool plus_is_space);
// Well-formed UTF-8: no overlong forms, surrogates or code points beyond U+10FFFF.
bool isValidUtf8(std::string_view s);

// The segments of "/a/b" ("a", "b"); "/" has one empty segment.
std::vector<std::string> pathSegments(const std::string& path);
// Matches a decoded path against an OpenAPI-style pattern ("/experiments/{id}") and
// fills the {name} parameters (never empty).
bool matchPattern(const std::string& pattern, const std::string& path, std::map<std::string, std::string>& params);

}  // namespace herdlab::server
