// Aggregates over the trials of one setup (a cell).
#pragma once

#include <optional>
#include <vector>

namespace herdlab::jobs {

struct CellStats {
  int trials = 0;
  double mean_success = 0;
  double std_success = 0;       // sample standard deviation (n - 1); 0 for one trial
  int completed = 0;            // trials in which every element was inside at once
  double mean_fitness = 0;
  // Completion-time quartiles over all trials, a trial that never completed counting as
  // infinitely late; null when that quartile would be "never".
  std::optional<double> completion_q1, completion_median, completion_q3;
};

// `completion` holds one entry per trial (nullopt: never completed).
CellStats cellStats(const std::vector<double>& success, const std::vector<std::optional<double>>& completion,
                    const std::vector<double>& fitness);

// The q-quantile (0 <= q <= 1, linear interpolation between order statistics) of values
// where nullopt sorts last as +infinity; nullopt if the quantile falls among those.
std::optional<double> quantileWithNever(std::vector<std::optional<double>> values, double q);

// The median of the values (the mean of the middle two when their number is even); NaN
// when there are none.
double median(std::vector<double> values);

}  // namespace herdlab::jobs
