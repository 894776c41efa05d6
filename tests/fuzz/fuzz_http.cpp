// libFuzzer: raw bytes into the HTTP layer, as a connection receives them. The request
// reader takes them in pieces (their size is the input's first byte), every request it
// yields goes through the API on an in-memory database (with a pool that runs nothing),
// and each answer is framed as a session sends it. Every answer must parse back as one
// well-formed HTTP/1.x response (Beast's parser), a JSON answer must be valid JSON, and
// nothing may crash (AddressSanitizer, UndefinedBehaviorSanitizer).
#include <boost/beast/http.hpp>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "api.h"
#include "http_codec.h"
#include "responses.h"

namespace {

namespace http = boost::beast::http;

struct World {
  herdlab::jobs::Storage storage{":memory:"};
  herdlab::jobs::Pool pool{storage, {}};
  std::unique_ptr<herdlab::server::Api> api;
  World() {
    pool.shutdown();  // submissions are stored, never run; trial requests answer 503 at once
    herdlab::server::ApiOptions options;
    options.access.token = "t0k3n";
    api = std::make_unique<herdlab::server::Api>(storage, pool, options);
  }
};

// Takes a streamed body (CSV) up to 1 MiB, then says the client has gone.
class StringSink : public herdlab::server::Sink {
 public:
  bool write(std::string_view data) override {
    if (out.size() + data.size() > (1u << 20)) return false;
    out.append(data);
    return true;
  }
  bool stopping() const override { return true; }
  std::string out;
};

void check(bool ok) {
  if (!ok) __builtin_trap();
}

// The bytes a session would send for `r`, parsed back strictly.
void send(const herdlab::server::Response& r, int version, bool head, bool keep_alive) {
  using herdlab::server::Framing;
  const herdlab::server::ResponseHead h = herdlab::server::responseHead(r, version, head, keep_alive);
  std::string body;
  if (h.body && r.stream) {  // (an event stream, r.feed, waits for events: not here)
    StringSink sink;
    try {
      r.stream(sink);
    } catch (const std::exception&) {
      // the sink's client "left": the session cuts the stream off, as here
    }
    body = h.framing == Framing::kChunked ? herdlab::server::chunk(sink.out) + std::string(herdlab::server::kLastChunk) : sink.out;
  } else if (h.body && !r.streamed()) {
    body = r.body;
  } else if (h.body && h.framing == Framing::kChunked) {
    body = std::string(herdlab::server::kLastChunk);
  }
  http::response_parser<http::string_body> parser;
  parser.eager(true);
  parser.body_limit(16u << 20);
  if (head) parser.skip(true);
  const std::string bytes = h.bytes + body;
  boost::beast::error_code ec;
  std::size_t used = 0;
  while (used < bytes.size() && !parser.is_done()) {
    const std::size_t n = parser.put(boost::asio::buffer(bytes.data() + used, bytes.size() - used), ec);
    used += n;
    if (ec && ec != http::error::need_more) check(false);
    if (n == 0) break;
  }
  if (!parser.is_done() && parser.is_header_done() && parser.need_eof()) parser.put_eof(ec);
  check(!ec && parser.is_done() && used == bytes.size());
  check(parser.get().result_int() == static_cast<unsigned>(r.status));
  if (h.body && !r.streamed() && r.content_type == "application/json") check(nlohmann::json::accept(r.body));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static World world;
  if (size == 0) return 0;
  const std::size_t piece = 1 + data[0] % 64;
  const std::string_view in(reinterpret_cast<const char*>(data) + 1, size - 1);
  herdlab::server::RequestReader reader;
  for (std::size_t at = 0; at < in.size();) {
    const std::size_t n = std::min({piece, in.size() - at, reader.room()});
    if (n == 0) check(false);  // the reader must have given an answer (431) before its buffer filled up
    reader.append(in.substr(at, n));
    at += n;
    for (;;) {
      herdlab::server::RequestReader::Result r = reader.next();
      using Kind = herdlab::server::RequestReader::Result::Kind;
      if (r.kind == Kind::kNeedMore) break;
      if (r.kind == Kind::kError) {
        check(r.status >= 400 && r.status <= 599);
        send(herdlab::server::errorResponse(r.status, r.message), 11, false, false);
        return 0;  // the connection closes
      }
      const herdlab::server::Response resp = world.api->handle(r.request);
      check(resp.status >= 100 && resp.status <= 599);
      send(resp, r.request.version, r.request.method == "HEAD", r.keep_alive);
      if (!r.keep_alive) return 0;
    }
  }
  return 0;
}
