// What the cell kinds of kinds.cpp share: reading typed lists out of `params` (every
// problem at its pointer), and building cells.
#pragma once

#include <cstddef>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "herdlab/jobs/spec/controllers.h"
#include "herdlab/jobs/spec/json_reader.h"
#include "herdlab/jobs/spec/spec.h"

namespace herdlab::jobs {

// Reads the lists of `params`; each returns `defaults` when the field is absent.
struct ParamReader {
  ObjectReader& r;
  const ControllerLookup& lookup;

  std::vector<ControllerRef> controllers(const char* key, const std::vector<std::string>& defaults);
  ControllerRef controller(const char* key, const std::string& fallback);
  std::vector<std::string> scenarios(const char* key, const std::vector<std::string>& defaults);
  std::vector<int> ints(const char* key, const std::vector<int>& defaults, int lo, int hi);
  std::vector<double> numbers(const char* key, const std::vector<double>& defaults, double lo, double hi);
  std::vector<double> numberList(const nlohmann::json& v, const std::string& pointer, double lo, double hi);
  // A list of names, each one of `choices`.
  std::vector<nlohmann::json> choiceList(const nlohmann::json& v, const std::string& pointer,
                                         const std::vector<std::string>& choices);
  int integer(const char* key, int fallback, int lo, int hi);
};

// Builds a cell and records where its counts came from (for packing problems).
struct CellBuilder {
  ExperimentSpec& spec;
  std::vector<std::string> count_pointers;  // per cell

  static constexpr std::size_t kMaxCells = 100000;
  bool full() const { return spec.cells.size() >= kMaxCells; }
  // The new cell (in the spec's world), or the last one once the spec is full.
  Cell& add(const ControllerRef& c, const std::string& scenario, int m, int na, int np, std::string count_pointer);
};

// The product of list sizes, saturating above the cell limit (checked before expanding).
std::size_t product(std::initializer_list<std::size_t> sizes);

nlohmann::json controllersJson(const std::vector<ControllerRef>& cs);

}  // namespace herdlab::jobs
