// parseJson / parseOrderedJson: hostile JSON text is a kvp::ParseError with
// its place (file, line, column, JSON path), never a crash or a foreign
// exception.

#include "core/json_reader.h"

#include <gtest/gtest.h>

#include <string>

#include "core/error.h"

namespace kvp {
namespace {

std::string nested(int depth) {
  return std::string(static_cast<std::size_t>(depth), '[') + std::string(static_cast<std::size_t>(depth), ']');
}

// Runs f; expects a ParseError whose message contains `needle`. Returns it.
template <class F>
ParseError expectParseError(F&& f, const std::string& needle) {
  try {
    f();
  } catch (const ParseError& e) {
    EXPECT_NE(e.message().find(needle), std::string::npos) << e.what();
    return e;
  } catch (const std::exception& e) {
    ADD_FAILURE() << "expected a ParseError, got: " << e.what();
    return ParseError("", {});
  }
  ADD_FAILURE() << "expected a ParseError, nothing thrown";
  return ParseError("", {});
}

TEST(ParseJson, NestingIsBounded) {
  // kMaxJsonDepth levels are fine, one more is not.
  EXPECT_NO_THROW(parseJson(nested(kMaxJsonDepth), "ok.json"));
  EXPECT_NO_THROW(parseOrderedJson(nested(kMaxJsonDepth), "ok.json"));
  expectParseError([] { parseJson(nested(kMaxJsonDepth + 1), "x.json"); }, "nested more than 100 levels");
  // 100,000 levels as a field's value (dumping it in an error message overflowed the stack).
  const std::string text = "{\n  \"name\": " + nested(100000) + "}";
  for (bool ordered : {false, true}) {
    ParseError e = expectParseError(
        [&] { ordered ? (void)parseOrderedJson(text, "scene.json") : (void)parseJson(text, "scene.json"); },
        "nested more than 100 levels deep");
    EXPECT_EQ(e.where().file, "scene.json");
    EXPECT_EQ(e.where().line, 2);
    // '{' is level 1, so the 100th '[' (column 11 + 99) opens level 101.
    EXPECT_EQ(e.where().column, 110);
    EXPECT_EQ(e.where().path.rfind("name[0][0][0]", 0), 0u) << e.where().path;
    EXPECT_LE(e.where().path.size(), 200u);
  }
  // Brackets inside strings do not count.
  EXPECT_NO_THROW(parseJson("{\"a\": \"" + nested(500) + "\\\"[[[\"}", "ok.json"));
}

TEST(ParseJson, NumbersBeyondDoubleRangeAreParseErrors) {
  struct Case {
    std::string text, path;
    int column;
  };
  const std::string digits(400, '9');
  for (const Case& c : {Case{"{\"limits\": {\"timeout_ms\": 1e400}}", "limits.timeout_ms", 27},
                        Case{"{\"pose\": {\"position\": [0, 0, -1e999]}}", "pose.position[2]", 30},
                        Case{"[1, " + digits + "]", "[1]", 5}, Case{"1e400", "", 1}}) {
    SCOPED_TRACE(c.text.substr(0, 60));
    ParseError e = expectParseError([&] { parseJson(c.text, "(body)"); }, "is out of range");
    EXPECT_EQ(e.code(), ErrorCode::kParse);
    EXPECT_EQ(e.where().file, "(body)");
    EXPECT_EQ(e.where().path, c.path);
    EXPECT_EQ(e.where().line, 1);
    EXPECT_EQ(e.where().column, c.column);
    EXPECT_LE(e.message().size(), 120u) << e.message();
    expectParseError([&] { parseOrderedJson(c.text, "plan.json"); }, "is out of range");
  }
  // The largest doubles are fine.
  EXPECT_DOUBLE_EQ(parseJson("[1.7e308]", "ok.json")[0].get<double>(), 1.7e308);
}

TEST(ParseJson, SyntaxErrorsKeepLineColumnAndGainAPath) {
  ParseError e =
      expectParseError([] { parseJson("{\n  \"a\": [1, 2,, 3]\n}", "x.json"); }, "not valid JSON: syntax error");
  EXPECT_EQ(e.where().line, 2);
  EXPECT_EQ(e.where().column, 14);  // the second comma
  EXPECT_EQ(e.where().path, "a[2]");
  // Between members: the object itself.
  e = expectParseError([] { parseJson("{\n  \"domain\": \"x\",\n  oops\n}", "(body)"); }, "syntax error");
  EXPECT_EQ(e.where().line, 3);
  EXPECT_EQ(e.where().path, "");
  expectParseError([] { parseJson("", "empty.json"); }, "syntax error");
  expectParseError([] { parseJson("{} x", "trailing.json"); }, "syntax error");
  // Well-formed input is read as before, key order kept by parseOrderedJson.
  EXPECT_EQ(parseJson("{\"b\": [1, {\"c\": null}], \"a\": 2.5}", "ok.json").dump(),
            "{\"a\":2.5,\"b\":[1,{\"c\":null}]}");
  EXPECT_EQ(parseOrderedJson("{\"b\": 1, \"a\": 2}", "ok.json").dump(), "{\"b\":1,\"a\":2}");
}

}  // namespace
}  // namespace kvp
