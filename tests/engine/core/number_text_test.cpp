// integerFromText / numberFromText / parseInteger: numbers in user text are
// read whole and range-checked; nothing throws but kvp::ParseError.

#include "core/number_text.h"

#include <gtest/gtest.h>

namespace kvp {
namespace {

TEST(NumberText, IntegersAreReadWholeAndInRange) {
  EXPECT_EQ(integerFromText("42"), 42);
  EXPECT_EQ(integerFromText("-7"), -7);
  EXPECT_EQ(integerFromText("9223372036854775807"), INT64_MAX);
  for (const char* bad : {"", "-", "+1", " 1", "1 ", "1x", "0x10", "9223372036854775808", "1e3"}) {
    EXPECT_EQ(integerFromText(bad), std::nullopt) << bad;
  }
  const Location at{"d.xml", 3, 7, {}};
  EXPECT_EQ(parseInteger("12", 0, 64, "an arity", at), 12);
  try {
    parseInteger("99999999999999999999", 0, 64, "an arity", at);
    FAIL() << "no error";
  } catch (const ParseError& e) {
    EXPECT_STREQ(e.what(), "d.xml:3:7: an arity 99999999999999999999 is out of range [0, 64]");
  }
  EXPECT_THROW(parseInteger("65", 0, 64, "an arity", at), ParseError);
  try {
    parseInteger("two", 0, 64, "an arity", at);
    FAIL() << "no error";
  } catch (const ParseError& e) {
    EXPECT_EQ(e.message(), "expected an arity, found 'two'");
  }
}

TEST(NumberText, NumbersAreFiniteAndWhole) {
  EXPECT_EQ(numberFromText("0.25"), 0.25);
  EXPECT_EQ(numberFromText("+1"), 1.0);
  EXPECT_EQ(numberFromText("-2.5e-3"), -2.5e-3);
  for (const char* bad : {"", "+", "+-1", "1e400", "-1e400", "inf", "nan", "0.5 ", " 0.5", "0.5x", "1,5"}) {
    EXPECT_EQ(numberFromText(bad), std::nullopt) << bad;
  }
}

}  // namespace
}  // namespace kvp
