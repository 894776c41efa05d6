// libFuzzer: arbitrary requests through the API router (method, target, headers, body),
// on an in-memory database with a pool that runs nothing. Every answer must be a
// response with a status, never a crash.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "api.h"

namespace {
struct World {
  herdlab::jobs::Storage storage{":memory:"};
  herdlab::jobs::Pool pool{storage, {}};
  std::unique_ptr<herdlab::server::Api> api;
  World() {
    pool.shutdown();  // submissions are stored, never run
    api = std::make_unique<herdlab::server::Api>(storage, pool, herdlab::server::ApiOptions{});
  }
};
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static World world;
  // "METHOD TARGET\nHeader: value\n...\n\nbody"
  const std::string in(reinterpret_cast<const char*>(data), size);
  herdlab::server::Request r;
  const std::size_t line = in.find('\n');
  const std::string first = in.substr(0, line);
  const std::size_t space = first.find(' ');
  r.method = first.substr(0, space);
  r.target = space == std::string::npos ? "/" : first.substr(space + 1);
  std::size_t pos = line == std::string::npos ? in.size() : line + 1;
  while (pos < in.size()) {
    const std::size_t end = in.find('\n', pos);
    const std::string h = in.substr(pos, end == std::string::npos ? std::string::npos : end - pos);
    pos = end == std::string::npos ? in.size() : end + 1;
    if (h.empty()) break;
    const std::size_t colon = h.find(':');
    r.headers[h.substr(0, colon)] = colon == std::string::npos ? "" : h.substr(colon + 1);
  }
  r.body = pos < in.size() ? in.substr(pos) : "";
  // as a browser on this machine would send it, unless the input says otherwise
  r.headers.emplace("host", "127.0.0.1:8080");
  r.headers.emplace("content-type", "application/json");
  // (POST /trials answers 503 at once: the pool runs nothing)
  const herdlab::server::Response resp = world.api->handle(r);
  if (resp.status < 100 || resp.status > 599) __builtin_trap();
  return 0;
}
