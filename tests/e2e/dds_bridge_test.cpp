// The DdsBridge's memory stays bounded: it keeps the status of at most
// server::DdsBridge::kKeptCommands commands per robot and the result of at most
// kKeptSenseRequests sense requests, whatever the number sent, and a command
// still pending when many newer ones finish keeps its status. A driver in the
// same process answers over DDS loopback (domain 221).

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <mutex>
#include <set>
#include <string>
#include <thread>

#include "driver/driver.h"
#include "server/dds_bridge.h"

namespace kvp::e2e {
namespace {

using namespace std::chrono_literals;

constexpr int kDomain = 221;

template <class F>
bool eventually(F ok, std::chrono::milliseconds timeout) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < until) {
    if (ok()) return true;
    std::this_thread::sleep_for(5ms);
  }
  return ok();
}

execution::TrajectoryCommand stop(const std::string& robot, const std::string& id) { return {robot, id, {}, {}}; }

TEST(DdsBridgeMemory, ManyCommandsKeepTheStoredStatusesBoundedAndAPendingOneIsDelivered) {
  // The driver answers every command at once with SUCCEEDED, except "pending",
  // which it only ACCEPTs until the test lets it finish.
  std::mutex held_mutex;
  std::set<std::string> held{"arm/pending"};
  driver::Driver* self = nullptr;
  std::atomic<int> received{0};
  driver::DriverCallbacks callbacks;
  callbacks.on_trajectory = [&](const dds::JointTrajectory& t) {
    ++received;
    bool hold;
    {
      std::lock_guard lock(held_mutex);
      hold = held.count(t.command_id) > 0;
    }
    self->reportStatus(t.robot, t.command_id, hold ? dds::CommandState::kAccepted : dds::CommandState::kSucceeded);
  };
  callbacks.on_gripper = [&](const dds::GripperCommand& g) {
    self->reportStatus(g.robot, g.command_id, dds::CommandState::kSucceeded);
  };
  driver::Driver driver({kDomain, "bridge-test-driver", {}}, callbacks);
  self = &driver;
  server::DdsBridge bridge(kDomain);
  ASSERT_TRUE(bridge.waitForDrivers(1, 10s));
  ASSERT_TRUE(driver.waitForTrajectoryPublishers(1, 10s));

  bridge.sendTrajectory(stop("arm", "arm/pending"));
  ASSERT_TRUE(eventually([&] { return bridge.status("arm", "arm/pending").has_value(); }, 5s));
  EXPECT_EQ(bridge.status("arm", "arm/pending")->state, execution::CommandState::kAccepted);

  const int many = static_cast<int>(server::DdsBridge::kKeptCommands) * 5;
  for (int i = 0; i < many; ++i) {
    const std::string id = "arm/c" + std::to_string(i);
    bridge.sendTrajectory(stop("arm", id));
    // As the executor does: wait for each answer before the next command.
    ASSERT_TRUE(eventually([&] { return bridge.status("arm", id).has_value(); }, 5s)) << id;
    EXPECT_LE(bridge.keptCommands(), server::DdsBridge::kKeptCommands);
  }
  EXPECT_EQ(bridge.keptCommands(), server::DdsBridge::kKeptCommands);
  EXPECT_GE(received.load(), many + 1);
  // The newest are there; the oldest finished ones are gone.
  EXPECT_EQ(bridge.status("arm", "arm/c" + std::to_string(many - 1))->state, execution::CommandState::kSucceeded);
  EXPECT_FALSE(bridge.status("arm", "arm/c0").has_value());

  // The pending command was never dropped: its final answer still arrives.
  {
    std::lock_guard lock(held_mutex);
    held.clear();
  }
  driver.reportStatus("arm", "arm/pending", dds::CommandState::kSucceeded);
  ASSERT_TRUE(eventually(
      [&] {
        auto s = bridge.status("arm", "arm/pending");
        return s && s->state == execution::CommandState::kSucceeded;
      },
      5s));

  // A status for a command this bridge never sent is not stored.
  driver.reportStatus("arm", "someone-else/1", dds::CommandState::kSucceeded);
  driver.reportStatus("other_robot", "someone-else/2", dds::CommandState::kSucceeded);
  std::this_thread::sleep_for(200ms);
  EXPECT_FALSE(bridge.status("arm", "someone-else/1").has_value());
  EXPECT_FALSE(bridge.status("other_robot", "someone-else/2").has_value());
  EXPECT_EQ(bridge.keptCommands(), server::DdsBridge::kKeptCommands);
}

TEST(DdsBridgeMemory, SenseResultsAreKeptOnlyForTheLatestRequests) {
  driver::DriverCallbacks callbacks;
  callbacks.on_sense_request = [](const dds::SenseRequest& r) -> std::optional<dds::SenseResult> {
    return dds::SenseResult{r.request_id, r.fluent, "true", 1.0};
  };
  driver::Driver driver({kDomain + 1, "bridge-test-vision", {}}, callbacks);
  server::DdsBridge bridge(kDomain + 1);
  ASSERT_TRUE(bridge.waitForVision(1, 10s));
  const int many = static_cast<int>(server::DdsBridge::kKeptSenseRequests) * 3;
  for (int i = 0; i < many; ++i) {
    const std::string id = "x/sense/" + std::to_string(i);
    bridge.requestSense(id, "isEmptyBottle(bottle0)");
    ASSERT_TRUE(eventually([&] { return bridge.senseResult(id).has_value(); }, 5s)) << id;
    EXPECT_LE(bridge.keptSenseRequests(), server::DdsBridge::kKeptSenseRequests);
  }
  EXPECT_EQ(bridge.senseResult("x/sense/" + std::to_string(many - 1))->value, "true");
  EXPECT_FALSE(bridge.senseResult("x/sense/0").has_value());
}

}  // namespace
}  // namespace kvp::e2e
