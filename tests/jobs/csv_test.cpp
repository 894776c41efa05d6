// CSV fields: quoting, and text that a spreadsheet would run as a formula.
#include "herdlab/jobs/results/csv.h"

#include <gtest/gtest.h>

#include <limits>

namespace herdlab::jobs {
namespace {

TEST(Csv, TextIsQuotedOnlyWhenItMustBe) {
  EXPECT_EQ(csvText("A+P"), "A+P");
  EXPECT_EQ(csvText(""), "");
  EXPECT_EQ(csvText("a, b"), "\"a, b\"");
  EXPECT_EQ(csvText("say \"hi\""), "\"say \"\"hi\"\"\"");
  EXPECT_EQ(csvText("two\nlines"), "\"two\nlines\"");
  EXPECT_EQ(csvText("cr\rhere"), "\"cr\rhere\"");
}

TEST(Csv, AFormulaArrivesAsText) {
  EXPECT_EQ(csvText("=HYPERLINK(\"https://evil.example\",\"x\")"), "\"'=HYPERLINK(\"\"https://evil.example\"\",\"\"x\"\")\"");
  EXPECT_EQ(csvText("+cmd|' /C calc'!A0"), "\"'+cmd|' /C calc'!A0\"");
  EXPECT_EQ(csvText("-2+3+cmd"), "\"'-2+3+cmd\"");
  EXPECT_EQ(csvText("@SUM(A1)"), "\"'@SUM(A1)\"");
  EXPECT_EQ(csvText("\t=1"), "\"'\t=1\"");
  EXPECT_EQ(csvText("\r=1"), "\"'\r=1\"");
  // the same characters later in a text are harmless
  EXPECT_EQ(csvText("a=b"), "a=b");
}

TEST(Csv, NumbersStayNumbers) {
  // a controller given by its values is labelled by them; a negative first one stays
  EXPECT_EQ(csvText("-0.5;1;-1;0.25;1;1;-1e-3;0"), "-0.5;1;-1;0.25;1;1;-1e-3;0");
  EXPECT_EQ(csvText("-7"), "-7");
  EXPECT_EQ(csvNumber(-7.5), "-7.5");
  EXPECT_EQ(csvNumber(0.1), "0.1");
  EXPECT_EQ(csvNumber(std::numeric_limits<double>::quiet_NaN()), "");
}

TEST(Csv, ANumberIsWrittenWithoutTheNoiseOfItsLastBits) {
  // a mean of fractions: 0.94 in exact arithmetic, one unit in the last place off here
  double sum = 0;
  for (double x : {0.9, 1.0, 0.9, 1.0, 0.9}) sum += x;
  const double mean = sum / 5;
  ASSERT_NE(mean, 0.94);
  EXPECT_EQ(nlohmann::json(mean).dump(), "0.9400000000000001");
  EXPECT_EQ(csvStatistic(mean), "0.94");
  EXPECT_EQ(csvStatistic(0.1 + 0.2), "0.3");
  EXPECT_EQ(csvStatisticValue(nlohmann::json(0.1 + 0.2)), "0.3");
  EXPECT_EQ(csvStatisticValue(nlohmann::json(7)), "7");
  // a number that needs its 17 digits keeps them: it is not noise
  EXPECT_EQ(csvStatistic(1.0 / 3.0), "0.3333333333333333");
  EXPECT_EQ(csvStatistic(2.0), "2.0");
  EXPECT_EQ(csvStatistic(1e-300), "1e-300");
  // what a trial measured keeps every bit
  EXPECT_EQ(csvNumber(mean), "0.9400000000000001");
  EXPECT_EQ(csvNumber(6108646369.066204), "6108646369.066204");
}

}  // namespace
}  // namespace herdlab::jobs
