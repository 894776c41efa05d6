// The dashboard's own files from the --web folder, and nothing else there: index.html
// (for "/") at the top, and under css/, js/ and vendor/ only files of the kinds a page
// loads (.css, .js, .mjs, .map, .svg, .png, .ico, .woff2). No dotfiles, no other folder
// (package.json, node_modules/, scripts/ stay private); a NAME.gz is never served by its
// own name, only as the gzip encoding of NAME. Each path component is opened
// below the folder's own descriptor with O_NOFOLLOW, so no '..', absolute path or link
// (inside the folder or out of it) leads anywhere else.
#pragma once

#include <map>
#include <mutex>
#include <optional>
#include <string>

#include "message.h"

namespace herdlab::server {

class StaticFiles {
 public:
  explicit StaticFiles(std::string root);  // "": none served
  // The file for a decoded request path, or nullopt (the caller answers 404). With an
  // ETag (size and modification time) and Cache-Control (vendor/: a day; the rest:
  // no-cache, i.e. revalidate); 304 when `if_none_match` names the ETag. When `gzip` (the
  // client accepts it) and a precompressed NAME.gz lies next to the file, that is sent
  // with Content-Encoding: gzip (web/scripts/vendor.mjs writes one for Plotly); a text
  // file (.html, .js, .mjs, .css, .svg, .map) without one is compressed here, once per
  // version of it (size and modification time), and kept in memory.
  std::optional<Response> serve(const std::string& path, bool gzip = false, const std::string& if_none_match = "") const;
  // Whether `path` is one a page may load (whether or not it exists).
  static bool allowed(const std::string& path);
  // gzip (RFC 1952) of `bytes` at zlib's `level` (9: the best compression; 6: zlib's
  // default, for answers made per request)
  static std::string gzipped(const std::string& bytes, int level = 9);

 private:
  // the gzip of a file that has no NAME.gz, for the version (size, mtime) it was made of
  struct Packed {
    long long size = 0, mtime_ns = 0;
    std::string bytes;
  };
  const std::string* packedCopy(const std::string& path, long long size, long long mtime_ns, const std::string& body) const;
  std::string root_;
  mutable std::mutex packed_mutex_;  // guards packed_
  mutable std::map<std::string, Packed> packed_;  // by request path; allowlisted, so few
};

}  // namespace herdlab::server
