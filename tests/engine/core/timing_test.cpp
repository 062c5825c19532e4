#include "core/timing.h"

#include <gtest/gtest.h>

#include <thread>
#include <vector>

namespace kvp {
namespace {

TEST(Timing, AccumulatesTimeAndCounts) {
  TimingRegistry reg;
  reg.add("planning/motion", std::chrono::milliseconds(3));
  reg.add("planning/motion", std::chrono::milliseconds(2));
  reg.count("planning/collision_checks", 7);
  EXPECT_EQ(reg.get("planning/motion").nanos, 5'000'000);
  EXPECT_EQ(reg.get("planning/motion").count, 2);
  EXPECT_EQ(reg.get("planning/collision_checks").count, 7);
  EXPECT_EQ(reg.get("never").count, 0);
}

TEST(Timing, KeepsFirstUseOrder) {
  TimingRegistry reg;
  reg.count("b");
  reg.count("a");
  reg.count("b");
  auto e = reg.entries();
  ASSERT_EQ(e.size(), 2u);
  EXPECT_EQ(e[0].name, "b");
  EXPECT_EQ(e[1].name, "a");
}

TEST(Timing, ScopedTimerMeasuresItsScope) {
  TimingRegistry reg;
  {
    ScopedTimer t(reg, "sleep");
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  EXPECT_GE(reg.get("sleep").nanos, 2'000'000);
  EXPECT_EQ(reg.get("sleep").count, 1);
}

TEST(Timing, SlotReferencesStayValidAndThreadSafe) {
  TimingRegistry reg;
  TimingRegistry::Slot& first = reg.slot("first");
  for (int i = 0; i < 1000; ++i) reg.count("other" + std::to_string(i));  // force growth
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&] {
      for (int i = 0; i < 10000; ++i) first.increment();
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(reg.get("first").count, 40000);
}

TEST(Timing, MergeAddsAndTablePrintsNested) {
  TimingRegistry a, b;
  a.add("planning", std::chrono::milliseconds(1));
  b.add("planning", std::chrono::milliseconds(2));
  b.add("planning/ik", std::chrono::milliseconds(1));
  a.merge(b);
  EXPECT_EQ(a.get("planning").nanos, 3'000'000);
  std::string table = a.table();
  EXPECT_NE(table.find("planning"), std::string::npos);
  EXPECT_NE(table.find("  ik"), std::string::npos);  // nested under planning
  EXPECT_NE(table.find("3.000"), std::string::npos);
}

}  // namespace
}  // namespace kvp
