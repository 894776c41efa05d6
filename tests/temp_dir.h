// Temporary folders for tests: a fresh one under $TMPDIR (or /tmp) for each call, removed
// with everything in it when the test that asked for it has passed. A failed test's folders
// are kept for a look, and named on stderr. (A developer runs the suite every few minutes:
// each run had left about two hundred folders of databases behind.)
#pragma once

#include <gtest/gtest.h>
#include <stdlib.h>

#include <cerrno>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

namespace herdlab::testing {

namespace detail {

// Removes the folders made during a test when it ends (after its fixture and every object of
// its body, e.g. a server it started, are gone).
class TempDirs : public ::testing::EmptyTestEventListener {
 public:
  std::vector<std::string> made;
  void OnTestEnd(const ::testing::TestInfo& info) override {
    const bool keep = info.result() && info.result()->Failed();
    for (const std::string& dir : made) {
      if (keep) {
        std::cerr << "kept the temporary folder of " << info.test_suite_name() << "." << info.name() << ": " << dir << "\n";
      } else {
        std::error_code ignored;  // a folder a test removed itself, or a file still open
        std::filesystem::remove_all(dir, ignored);
      }
    }
    made.clear();
  }
};

// Registered with gtest the first time a test asks for a folder; gtest owns it from then on.
inline TempDirs& tempDirs() {
  static TempDirs* const dirs = [] {
    auto* d = new TempDirs;
    ::testing::UnitTest::GetInstance()->listeners().Append(d);
    return d;
  }();
  return *dirs;
}

}  // namespace detail

// A fresh empty folder named PREFIX followed by six random characters.
inline std::string makeTempDir(const std::string& prefix = "herdlab-test-") {
  const char* base = std::getenv("TMPDIR");
  std::string path = std::string(base && *base ? base : "/tmp") + "/" + prefix + "XXXXXX";
  if (!mkdtemp(path.data())) throw std::runtime_error("mkdtemp " + path + ": " + std::generic_category().message(errno));
  detail::tempDirs().made.push_back(path);
  return path;
}

}  // namespace herdlab::testing
