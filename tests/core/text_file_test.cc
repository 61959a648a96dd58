#include "orthocal/core/text_file.h"

#include <cmath>
#include <cstdlib>
#include <string>

#include <gtest/gtest.h>

namespace orthocal {
namespace {

TEST(ParseDecimal, ReadsDecimalNumbersAsStrtodDoes) {
  for (const char* text :
       {"0", "-1.5", "+2", ".5", "5.", "2e-3", "1E+10", "-0", "123456789012345678901234567890",
        "1e-400", "0.1000000000000000055511151231257827"}) {
    const std::optional<double> v = ParseDecimal(text);
    ASSERT_TRUE(v.has_value()) << text;
    EXPECT_EQ(*v, std::strtod(text, nullptr)) << text;
  }
}

TEST(ParseDecimal, RefusesWhatIsNotAFiniteDecimalNumber) {
  for (const char* text : {"",      " 1",    "1 ",     "0x10", "0X1p3", "inf", "-infinity", "nan",
                           "NaN",   "1e400", "-1e309", "1e",   "e5",    ".",   "-",         "+-1",
                           "1.2.3", "1,5",   "１",     "true", "1e+",   "--1", "1e5x"}) {
    EXPECT_FALSE(ParseDecimal(text).has_value()) << "'" << text << "'";
  }
}

}  // namespace
}  // namespace orthocal
