// What the integration tests of herdlab serve share: a temporary folder with a database
// path and a small dashboard, and helpers to submit an experiment and wait for its end.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "../cli/run_process.h"
#include "test_server.h"

namespace herdlab::testing {

struct Fixture {
  std::string dir = makeTempDir();
  std::string db = dir + "/h.db";
  std::string web = dir + "/web";
  Fixture() {
    std::filesystem::create_directories(web + "/js");
    std::ofstream(web + "/index.html") << "<!doctype html><title>t</title>";
    std::ofstream(web + "/js/app.js") << "export const x = 1;";
    std::ofstream(dir + "/secret.txt") << "not for the web";
  }
};

inline nlohmann::json body(const HttpReply& r) { return nlohmann::json::parse(r.body); }

// Waits for an experiment to end by reading its event stream to the end.
inline std::string waitForEnd(unsigned short port, long id) {
  return httpGet(port, "/experiments/" + std::to_string(id) + "/events").body;
}

inline long submit(unsigned short port, const nlohmann::json& spec, const std::map<std::string, std::string>& headers = {}) {
  const HttpReply r = httpPostJson(port, "/experiments", spec.dump(), headers);
  EXPECT_EQ(r.status, 201) << r.body;
  return r.status == 201 ? body(r)["id"].get<long>() : -1;
}

inline std::size_t countLines(const std::string& s) { return static_cast<std::size_t>(std::count(s.begin(), s.end(), '\n')); }

// A long experiment (3 x 11 x 100 trials of 1,500 s): it runs for the whole of a test.
inline nlohmann::json longSpec() {
  return {{"kind", "ratio"}, {"params", {{"trials", 100}, {"duration", 1500}}}};
}

// The value of one line of /metrics ("name{labels} value"), -1 if there is none.
inline long metric(unsigned short port, const std::string& name) {
  std::istringstream text(httpGet(port, "/metrics").body);
  for (std::string line; std::getline(text, line);)
    if (line.rfind(name + " ", 0) == 0) return std::stol(line.substr(name.size() + 1));
  return -1;
}

}  // namespace herdlab::testing
