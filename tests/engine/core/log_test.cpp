#include "core/log.h"

#include <gtest/gtest.h>
#include <spdlog/spdlog.h>

#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "core/error.h"

namespace kvp {
namespace {

TEST(Log, SharedLoggerIsNamedKvp) {
  auto a = log();
  auto b = log();
  ASSERT_TRUE(a);
  EXPECT_EQ(a.get(), b.get());
  EXPECT_EQ(a->name(), "kvp");
}

TEST(Log, ConfigureSetsLevelAndRejectsUnknown) {
  configureLogging(LogFormat::kJson, "warn");
  EXPECT_EQ(log()->level(), spdlog::level::warn);
  configureLogging(LogFormat::kText, "off");
  EXPECT_EQ(log()->level(), spdlog::level::off);
  EXPECT_THROW(configureLogging(LogFormat::kText, "loud"), ValidationError);
  configureLogging(LogFormat::kText, "info");
}

// The lines `log` writes to stderr.
template <typename F>
std::vector<std::string> linesOf(F log) {
  ::testing::internal::CaptureStderr();
  log();
  std::istringstream in(::testing::internal::GetCapturedStderr());
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

TEST(Log, JsonLinesStayJsonWhateverTheMessageHolds) {
  configureLogging(LogFormat::kJson, "info");
  const std::vector<std::string> lines = linesOf([] {
    log()->info("a \"quoted\" path\\with\nnewline");
    log()->warn("{}", std::string("\xff\xfe not UTF-8"));
    logFields(LogLevel::kInfo, "http",
              {{"method", "GET"}, {"path", "/v1/x\",\"level\":\"error"}, {"status", 200LL}, {"ms", 0.25}});
    logFields(LogLevel::kDebug, "not shown", {});
  });
  configureLogging(LogFormat::kText, "info");
  ASSERT_EQ(lines.size(), 3u);
  for (const std::string& line : lines) {
    EXPECT_TRUE(nlohmann::json::accept(line)) << line;
  }
  const auto first = nlohmann::json::parse(lines[0]);
  EXPECT_EQ(first["level"], "info");
  EXPECT_EQ(first["msg"], "a \"quoted\" path\\with\nnewline");
  EXPECT_EQ(first["time"].get<std::string>().back(), 'Z');
  EXPECT_EQ(nlohmann::json::parse(lines[1])["level"], "warning");
  // A field's text cannot forge another member: it is one escaped string.
  const auto access = nlohmann::json::parse(lines[2]);
  EXPECT_EQ(access["msg"], "http");
  EXPECT_EQ(access["level"], "info");
  EXPECT_EQ(access["path"], "/v1/x\",\"level\":\"error");
  EXPECT_EQ(access["status"], 200);
  EXPECT_DOUBLE_EQ(access["ms"].get<double>(), 0.25);
}

TEST(Log, FieldsAsTextAreKeyValuePairs) {
  configureLogging(LogFormat::kText, "info");
  const std::vector<std::string> lines = linesOf([] {
    logFields(LogLevel::kWarn, "http", {{"method", "GET"}, {"path", "/a b"}, {"status", 404LL}, {"empty", ""}});
  });
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_NE(lines[0].find("warning http method=GET path=\"/a b\" status=404 empty=\"\""), std::string::npos)
      << lines[0];
}

}  // namespace
}  // namespace kvp
