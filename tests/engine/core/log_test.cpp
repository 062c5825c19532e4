#include "core/log.h"

#include <gtest/gtest.h>
#include <spdlog/spdlog.h>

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

}  // namespace
}  // namespace kvp
