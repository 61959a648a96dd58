// The one reader policy for JSON inputs: duplicate keys, overflowing numbers, deep nesting,
// unknown fields with a suggestion, strict integers and ranges.

#include "orthocal/json/json_input.h"

#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "test_support.h"

namespace orthocal::json {
namespace {

using orthocal::testing::ErrorOf;
using ::testing::HasSubstr;

TEST(JsonInput, RefusesAKeyGivenTwiceAtAnyDepth) {
  EXPECT_THAT(ErrorOf([] { Parse(R"({"a": 1, "a": 2})", "f.json"); }),
              HasSubstr("f.json: the key 'a' is given twice"));
  EXPECT_THAT(ErrorOf([] { Parse(R"({"x": [{"b": 1, "c": 2, "b": 3}]})", "f.json"); }),
              HasSubstr("'b' is given twice"));
  // The same key in two different objects is fine.
  EXPECT_EQ(Parse(R"({"x": {"a": 1}, "y": {"a": 2}})", "f.json")["y"]["a"], 2);
}

TEST(JsonInput, RefusesNumbersADoubleCannotHoldAndDeepNesting) {
  EXPECT_THAT(ErrorOf([] { Parse(R"({"a": 1e400})", "f.json"); }),
              HasSubstr("f.json: a number is"));
  EXPECT_THAT(ErrorOf([] { Parse(R"([-1e400])", "f.json"); }), HasSubstr("f.json: a number is"));
  EXPECT_EQ(Parse(R"({"a": 1e300})", "f.json")["a"], 1e300);
  const std::string deep = std::string(65, '[') + std::string(65, ']');
  EXPECT_THAT(ErrorOf([&] { Parse(deep, "f.json"); }), HasSubstr("nested deeper than 64"));
  const std::string ok = std::string(64, '[') + std::string(64, ']');
  EXPECT_NO_THROW(Parse(ok, "f.json"));
  EXPECT_THAT(ErrorOf([] { Parse("{\"a\": ", "f.json"); }), HasSubstr("f.json: not valid JSON"));
}

// The parser's own messages are rewritten: where the text breaks and what stands there, printable,
// and an image given for a JSON file said to be one.
TEST(JsonInput, SaysWhereTheTextBreaksInItsOwnWords) {
  EXPECT_EQ(ErrorOf([] { Parse("{\"a\": 1,\n  \"b\": ,}", "f.json"); }),
            "f.json: not valid JSON at line 2, column 8: unexpected ','; fix the file there");
  EXPECT_EQ(ErrorOf([] { Parse("{\"a\": [1, 2", "f.json"); }),
            "f.json: not valid JSON at line 1, column 12: the file ends before the JSON does (a "
            "missing '}', ']' or '\"'?)");
  EXPECT_EQ(ErrorOf([] { Parse("{\"a\": \x01}", "f.json"); }),
            "f.json: not valid JSON at line 1, column 7: unexpected byte 0x01; fix the file there");
  EXPECT_EQ(ErrorOf([] { Parse(std::string("\x89PNG\r\n\x1a\n\0\0", 10), "m.json"); }),
            "m.json: is a PNG image, not valid JSON; give the .json file here");
  EXPECT_EQ(ErrorOf([] { Parse("\xff\xd8\xff\xe0", "m.json"); }),
            "m.json: is a JPEG image, not valid JSON; give the .json file here");
}

TEST(JsonInput, NamesTheUnknownFieldAndSuggestsTheNearest) {
  const Json j = Parse(R"({"flatz": []})", "m.json");
  const std::string e = ErrorOf([&] {
    Object(j, "m.json", {"target", "captures", "flats", "poses"});
  });
  EXPECT_THAT(e, HasSubstr("m.json: unknown field 'flatz'; did you mean 'flats'?"));
  EXPECT_EQ(Nearest("tag_szie", {"tag_size", "tag_spacing", "rows"}), "tag_size");
  EXPECT_EQ(Nearest("colour", {"tag_size", "rows", "cols"}), "");
}

TEST(JsonInput, IntegersAreStrictAndInRange) {
  const Json j =
      Parse(R"({"a": 6, "b": 6.7, "c": true, "d": "6", "e": 6.0, "f": -3, "g": 99999999999999})",
            "s.json");
  const Object o(j, "s.json", {"a", "b", "c", "d", "e", "f", "g"});
  EXPECT_EQ(o.Integer("a", 0), 6);
  EXPECT_EQ(o.Integer("missing", 42), 42);
  for (const char* key : {"b", "c", "d", "e"}) {
    EXPECT_THAT(ErrorOf([&] { o.Integer(key, 0); }),
                HasSubstr(std::string("s.json.") + key + " must be an integer"));
  }
  EXPECT_THAT(ErrorOf([&] { o.Integer("f", 0, 0, 10); }),
              HasSubstr("s.json.f is -3; it must be an integer from 0 to 10"));
  EXPECT_THAT(ErrorOf([&] { o.Integer("g", 0); }), HasSubstr("s.json.g is 99999999999999"));
  EXPECT_THAT(ErrorOf([&] { o.Number("f", 0, 0); }), HasSubstr("s.json.f is -3; it must be >= 0"));
  EXPECT_THAT(ErrorOf([&] { o.Boolean("a", false); }), HasSubstr("s.json.a must be true or false"));
  EXPECT_THAT(ErrorOf([&] { o.String("a", ""); }), HasSubstr("s.json.a must be a string"));
}

}  // namespace
}  // namespace orthocal::json
