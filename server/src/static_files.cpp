#include "static_files.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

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

}  // namespace

StaticFiles::StaticFiles(std::string root) : root_(std::move(root)) {}

bool StaticFiles::allowed(const std::string& path) {
  const std::vector<std::string> parts = components(path);
  if (!std::all_of(parts.begin(), parts.end(), plainName)) return false;
  if (parts.size() == 1) return parts[0] == "index.html";
  static const std::set<std::string> folders = {"css", "js", "vendor"};
  return folders.count(parts[0]) && extension(parts.back()) != ".html" && contentTypes().count(extension(parts.back()));
}

std::optional<Response> StaticFiles::serve(const std::string& path) const {
  if (root_.empty() || !allowed(path)) return std::nullopt;
  const std::vector<std::string> parts = components(path);
  auto dir = std::make_unique<Fd>(::open(root_.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC));
  if (dir->get() < 0) return std::nullopt;
  for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
    auto next = std::make_unique<Fd>(::openat(dir->get(), parts[i].c_str(), O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC));
    if (next->get() < 0) return std::nullopt;
    dir = std::move(next);
  }
  const Fd file(::openat(dir->get(), parts.back().c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC | O_NONBLOCK));
  struct stat st {};
  if (file.get() < 0 || ::fstat(file.get(), &st) != 0 || !S_ISREG(st.st_mode) || st.st_size > kMaxFileBytes) return std::nullopt;
  Response r;
  r.body.resize(static_cast<std::size_t>(st.st_size));
  std::size_t got = 0;
  while (got < r.body.size()) {
    const ssize_t n = ::read(file.get(), r.body.data() + got, r.body.size() - got);
    if (n <= 0) return std::nullopt;
    got += static_cast<std::size_t>(n);
  }
  r.content_type = contentTypes().at(extension(parts.back()));
  r.route = "static";
  return r;
}

}  // namespace herdlab::server
