#include "target.h"

#include <algorithm>
#include <cctype>

namespace herdlab::server {

bool percentDecode(std::string_view in, std::string& out, bool plus_is_space) {
  out.clear();
  auto hex = [](char h) -> int {
    if (h >= '0' && h <= '9') return h - '0';
    if (h >= 'a' && h <= 'f') return h - 'a' + 10;
    if (h >= 'A' && h <= 'F') return h - 'A' + 10;
    return -1;
  };
  for (std::size_t i = 0; i < in.size(); ++i) {
    char c = in[i];
    if (c == '%') {
      if (i + 2 >= in.size()) return false;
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

bool isValidUtf8(std::string_view s) {
  const auto* p = reinterpret_cast<const unsigned char*>(s.data());
  const std::size_t n = s.size();
  for (std::size_t i = 0; i < n;) {
    const unsigned char c = p[i];
    if (c < 0x80) {
      ++i;
      continue;
    }
    std::size_t len = 0;
    std::uint32_t cp = 0, min = 0;
    if ((c & 0xe0) == 0xc0) len = 2, cp = c & 0x1f, min = 0x80;
    else if ((c & 0xf0) == 0xe0) len = 3, cp = c & 0x0f, min = 0x800;
    else if ((c & 0xf8) == 0xf0) len = 4, cp = c & 0x07, min = 0x10000;
    else return false;
    if (i + len > n) return false;
    for (std::size_t k = 1; k < len; ++k) {
      if ((p[i + k] & 0xc0) != 0x80) return false;
      cp = (cp << 6) | (p[i + k] & 0x3f);
    }
    if (cp < min || cp > 0x10ffff || (cp >= 0xd800 && cp <= 0xdfff)) return false;
    i += len;
  }
  return true;
}

std::optional<Target> parseTarget(std::string_view raw, std::string& error) {
  Target t;
  std::string_view rest = raw;
  // absolute form (RFC 9112 3.2.2): a server must accept it; its authority replaces Host
  if (rest.size() >= 7) {
    std::string scheme(rest.substr(0, std::min<std::size_t>(rest.size(), 8)));
    std::transform(scheme.begin(), scheme.end(), scheme.begin(), [](unsigned char c) { return std::tolower(c); });
    if (scheme.rfind("http://", 0) == 0) {
      rest.remove_prefix(7);
      const std::size_t end = std::min(rest.find('/'), rest.find('?'));
      const std::string_view authority = rest.substr(0, end);
      if (authority.empty() || authority.find('@') != std::string_view::npos) {
        error = "the request target's authority must be a host and port, without user information";
        return std::nullopt;
      }
      t.authority = std::string(authority);
      rest = end == std::string_view::npos ? std::string_view("/") : rest.substr(end);
    }
  }
  if (rest.empty() || rest.front() != '/') {
    error = "the request target must be a path starting with '/' (or an absolute http:// URL)";
    return std::nullopt;
  }
  const std::size_t q = rest.find('?');
  if (!percentDecode(rest.substr(0, q), t.path, false) || !isValidUtf8(t.path)) {
    error = "the request path holds a malformed percent-escape, a NUL, or bytes that are not UTF-8";
    return std::nullopt;
  }
  if (q != std::string_view::npos) {
    std::string_view query = rest.substr(q + 1);
    const std::size_t hash = query.find('#');  // a fragment is never sent; ignore one
    if (hash != std::string_view::npos) query = query.substr(0, hash);
    while (!query.empty()) {
      const std::size_t amp = query.find('&');
      const std::string_view pair = query.substr(0, amp);
      query = amp == std::string_view::npos ? std::string_view() : query.substr(amp + 1);
      if (pair.empty()) continue;
      const std::size_t eq = pair.find('=');
      std::string k, v;
      if (!percentDecode(pair.substr(0, eq), k, true) ||
          !percentDecode(eq == std::string_view::npos ? std::string_view() : pair.substr(eq + 1), v, true) ||
          !isValidUtf8(k) || !isValidUtf8(v)) {
        error = "the query holds a malformed percent-escape, a NUL, or bytes that are not UTF-8";
        return std::nullopt;
      }
      t.query.emplace_back(std::move(k), std::move(v));
    }
  }
  return t;
}

std::vector<std::string> pathSegments(const std::string& path) {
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

bool matchPattern(const std::string& pattern, const std::string& path, std::map<std::string, std::string>& params) {
  const std::vector<std::string> want = pathSegments(pattern), parts = pathSegments(path);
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

}  // namespace herdlab::server
