#pragma once
// What every Store backend must keep across reopening (server/store.h),
// written and checked the same way for each: counters that go on, plans
// replaced in place and listed by state oldest first, executions, and the
// newest scene version of each scene name.

#include <gtest/gtest.h>

#include "server/store.h"

namespace kvp::test {

inline void writeRecords(server::Store& store) {
  EXPECT_EQ(store.next("plan"), 1u);
  EXPECT_EQ(store.next("plan"), 2u);
  EXPECT_EQ(store.next("execution"), 1u);
  store.putPlan({"p1", "queued", R"({"plan_id":"p1","state":"queued"})"});
  store.putPlan({"p1", "done", R"({"plan_id":"p1","state":"done"})"});  // replaced in place
  store.putPlan({"p2", "queued", "{}"});
  store.putPlan({"p3", "queued", "{\"third\":true}"});
  store.putExecution({"x1", "running", "{\"e\":1}"});
  store.putScene("default", 1, "{\"a\":1}");
  store.putScene("default", 2, "{\"a\":2}");
  store.putScene("cell2", 1, "{\"c\":1}");  // another scene: versions of its own
}

// On a store reopened after writeRecords.
inline void expectRecords(server::Store& store) {
  EXPECT_EQ(store.next("plan"), 3u);
  ASSERT_TRUE(store.plan("p1"));
  EXPECT_EQ(store.plan("p1")->state, "done");
  EXPECT_EQ(store.plan("p1")->body, R"({"plan_id":"p1","state":"done"})");
  const std::vector<server::StoredRecord> queued = store.plansIn("queued");
  ASSERT_EQ(queued.size(), 2u);
  EXPECT_EQ(queued[0].id, "p2");  // oldest first
  EXPECT_EQ(queued[1].id, "p3");
  EXPECT_FALSE(store.plan("p9"));
  ASSERT_EQ(store.executionsIn("running").size(), 1u);
  EXPECT_EQ(store.execution("x1")->body, "{\"e\":1}");
  auto scene = store.latestScene("default");
  ASSERT_TRUE(scene);
  EXPECT_EQ(scene->first, 2);
  EXPECT_EQ(scene->second, "{\"a\":2}");
  ASSERT_TRUE(store.latestScene("cell2"));
  EXPECT_EQ(store.latestScene("cell2")->second, "{\"c\":1}");
  EXPECT_FALSE(store.latestScene("cell3"));
  EXPECT_EQ(store.sceneNames(), (std::vector<std::string>{"cell2", "default"}));
}

}  // namespace kvp::test
