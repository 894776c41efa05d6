// CSV fields as every download writes them (RFC 4180), safe to open in a spreadsheet.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace herdlab::jobs {

// A double: the shortest form that reads back exactly; empty for none (NaN, infinities).
// What a trial measured is written so, every bit of it.
std::string csvNumber(double x);
// A statistic (a mean, a share, a quantile, an interval's end): as csvNumber, except that
// one within 4 units in the last place of a 15-digit decimal is written as that decimal
// (0.9400000000000001, the rounding noise of a mean of fractions, as 0.94).
std::string csvStatistic(double x);

// A text field: quoted when it holds a comma, a quote or a line break. A text that a
// spreadsheet would run as a formula (it begins with =, +, -, @, a tab or a carriage
// return: OWASP's CSV injection rule) is written with a leading apostrophe, quoted, so
// "=HYPERLINK(...)" arrives as the text it is. A text made only of numbers (digits, signs,
// '.', 'e', ';' and spaces, such as the controller label "-0.5;1;...") cannot call
// anything and is left as it is.
std::string csvText(const std::string& s);
// A JSON value as a field: null as nothing, a text as csvText, a number or a flag as JSON
// writes it (csvStatisticValue: a real number as csvStatistic).
std::string csvValue(const nlohmann::json& v);
std::string csvValue(const nlohmann::ordered_json& v);
std::string csvStatisticValue(const nlohmann::json& v);

}  // namespace herdlab::jobs
