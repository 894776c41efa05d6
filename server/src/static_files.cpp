#include "static_files.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cctype>
#include <map>
#include <memory>
#include <set>
#include <vector>

#include "target.h"

namespace herdlab::server {

namespace {

const std::map<std::string, std::string>& contentTypes() {
  static const std::map<std::string, std::string> types = {
      {".html", "text/html; charset=utf-8"}, {".js", "text/javascript; charset=utf-8"},
      {".mjs", "text/javascript; charset=utf-8"}, {".css", "text/css; charset=utf-8"},
      {".svg", "image/svg+xml"}, {".png", "image/png"}, {".ico", "image/x-icon"},
      {".map", "application/json"}, {".woff2", "font/woff2"}};
  return types;
}

std::string extension(const std::string& name) {
  const std::size_t dot = name.rfind('.');
  return dot == std::string::npos ? std::string() : name.substr(dot);
}

// a plain name: letters, digits, '-', '_', '.', and not starting with '.'
bool plainName(const std::string& s) {
  return !s.empty() && s.front() != '.' && std::all_of(s.begin(), s.end(), [](unsigned char c) {
    return std::isalnum(c) || c == '-' || c == '_' || c == '.';
  });
}

std::vector<std::string> components(const std::string& path) {
  std::vector<std::string> parts = pathSegments(path);
  if (parts.size() == 1 && parts[0].empty()) parts[0] = "index.html";
  return parts;
}

class Fd {
 public:
  explicit Fd(int fd) : fd_(fd) {}
  ~Fd() {
    if (fd_ >= 0) ::close(fd_);
  }
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  int get() const { return fd_; }

 private:
  int fd_;
};

constexpr off_t kMaxFileBytes = 64 << 20;

// worth compressing: text, and more than a packet
bool compressible(const std::string& name, std::size_t size) {
  static const std::set<std::string> text = {".html", ".js", ".mjs", ".css", ".svg", ".map"};
  return size > 1024 && text.count(extension(name));
}

}  // namespace

StaticFiles::StaticFiles(std::string root) : root_(std::move(root)) {}

bool StaticFiles::allowed(const std::string& path) {
  const std::vector<std::string> parts = components(path);
  if (!std::all_of(parts.begin(), parts.end(), plainName)) return false;
  if (parts.size() == 1) return parts[0] == "index.html";
  static const std::set<std::string> folders = {"css", "js", "vendor"};
  return folders.count(parts[0]) && extension(parts.back()) != ".html" && contentTypes().count(extension(parts.back()));
}

std::string StaticFiles::gzipped(const std::string& bytes, int level) {
  z_stream z{};
  // windowBits 15 + 16: a gzip header and trailer around the deflate stream
  if (deflateInit2(&z, level, Z_DEFLATED, 15 + 16, 9, Z_DEFAULT_STRATEGY) != Z_OK)
    throw std::runtime_error("zlib: deflateInit2 failed");
  std::string out(deflateBound(&z, static_cast<uLong>(bytes.size())), '\0');
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(bytes.data()));
  z.avail_in = static_cast<uInt>(bytes.size());
  z.next_out = reinterpret_cast<Bytef*>(out.data());
  z.avail_out = static_cast<uInt>(out.size());
  const int rc = deflate(&z, Z_FINISH);
  out.resize(z.total_out);
  deflateEnd(&z);
  if (rc != Z_STREAM_END) throw std::runtime_error("zlib: deflate did not finish");
  return out;
}

const std::string* StaticFiles::packedCopy(const std::string& path, long long size, long long mtime_ns,
                                           const std::string& body) const {
  std::lock_guard<std::mutex> lock(packed_mutex_);
  Packed& p = packed_[path];
  if (p.bytes.empty() || p.size != size || p.mtime_ns != mtime_ns) p = {size, mtime_ns, gzipped(body)};
  return &p.bytes;  // entries are replaced, never erased: the map keeps the address
}

namespace {
// A regular file below `dir`, opened without following links; its bytes and stat.
bool readBelow(int dir, const std::string& name, std::string& body, struct stat& st) {
  const Fd file(::openat(dir, name.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC | O_NONBLOCK));
  if (file.get() < 0 || ::fstat(file.get(), &st) != 0 || !S_ISREG(st.st_mode) || st.st_size > kMaxFileBytes) return false;
  body.resize(static_cast<std::size_t>(st.st_size));
  std::size_t got = 0;
  while (got < body.size()) {
    const ssize_t n = ::read(file.get(), body.data() + got, body.size() - got);
    if (n <= 0) return false;
    got += static_cast<std::size_t>(n);
  }
  return true;
}

bool namesTag(const std::string& if_none_match, const std::string& etag) {
  if (if_none_match.empty()) return false;
  if (if_none_match.find('*') != std::string::npos) return true;
  return if_none_match.find(etag) != std::string::npos;
}
}  // namespace

std::optional<Response> StaticFiles::serve(const std::string& path, bool gzip, const std::string& if_none_match) const {
  if (root_.empty() || !allowed(path)) return std::nullopt;
  const std::vector<std::string> parts = components(path);
  auto dir = std::make_unique<Fd>(::open(root_.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC));
  if (dir->get() < 0) return std::nullopt;
  for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
    auto next = std::make_unique<Fd>(::openat(dir->get(), parts[i].c_str(), O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC));
    if (next->get() < 0) return std::nullopt;
    dir = std::move(next);
  }
  Response r;
  struct stat st {};
  if (!readBelow(dir->get(), parts.back(), r.body, st)) return std::nullopt;
  // the precompressed copy, if it is at least as new as the file
  std::string packed;
  struct stat gz {};
  bool use_gz = gzip && readBelow(dir->get(), parts.back() + ".gz", packed, gz) && gz.st_mtime >= st.st_mtime;
  if (gzip && !use_gz && compressible(parts.back(), r.body.size())) {
    // none on disk: compressed here once per version of the file, then from memory
    const long long mtime_ns = static_cast<long long>(st.st_mtim.tv_sec) * 1000000000LL + st.st_mtim.tv_nsec;
    packed = *packedCopy(path, static_cast<long long>(st.st_size), mtime_ns, r.body);
    use_gz = true;
  }
  const std::string etag = "\"" + std::to_string(st.st_size) + "-" + std::to_string(st.st_mtim.tv_sec) + "." +
                           std::to_string(st.st_mtim.tv_nsec) + (use_gz ? "-gz" : "") + "\"";
  r.headers.emplace_back("ETag", etag);
  r.headers.emplace_back("Cache-Control", parts[0] == "vendor" ? "public, max-age=86400" : "no-cache");
  r.headers.emplace_back("Vary", "Accept-Encoding");
  r.content_type = contentTypes().at(extension(parts.back()));
  r.route = "static";
  if (namesTag(if_none_match, etag)) {
    r.status = 304;
    r.body.clear();
    return r;
  }
  if (use_gz) {
    r.body = std::move(packed);
    r.headers.emplace_back("Content-Encoding", "gzip");
  }
  return r;
}

}  // namespace herdlab::server
