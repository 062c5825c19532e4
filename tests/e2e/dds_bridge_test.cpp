// The DdsBridge's memory stays bounded: it keeps the status of at most
// server::DdsBridge::kKeptCommands commands per robot and the result of at most
// kKeptSenseRequests sense requests, whatever the number sent, and a command
// still pending when many newer ones finish keeps its status. A driver in the
// same process answers over DDS loopback (domains 221, 222). A flood of robot
// and object names fills the world model only up to kMaxRobots and
// kMaxObjects, and the ones known first keep updating; a flood that stops
// makes room for new names once its own have gone silent (domain 190), and
// a flood of more names than a DDS reader keeps instances for does not lock
// out a later robot (domain 191); absurdly long names are dropped as
// invalid (domains 231, 232).

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <mutex>
#include <set>
#include <string>
#include <thread>

#include "dds/dds.h"
#include "dds/validate.h"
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

// Publishes `robot`'s state through `driver`; a writer at its instance
// limit refuses now and then, which the floods here provoke.
void publishState(driver::Driver& driver, const std::string& robot) {
  try {
    driver.publishState({robot, {"j1"}, {0.0}, {}, 0});
  } catch (const dds::DdsError&) {
    std::this_thread::sleep_for(1ms);
  }
}

bool knows(const server::DdsBridge& bridge, const std::string& robot) {
  for (const server::RobotInfo& r : bridge.robotInfo())
    if (r.robot == robot) return true;
  return false;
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

TEST(DdsBridgeMemory, AFloodOfNamesFillsTheWorldModelOnlyUpToItsBounds) {
  constexpr int kFloodDomain = 231;
  driver::Driver driver({kFloodDomain, "bridge-test-flood", {}}, {});
  server::DdsBridge bridge(kFloodDomain);
  std::mutex handled_mutex;
  std::set<std::string> handled;
  bridge.onDetection([&](const server::ObjectInfo& o, bool) {
    std::lock_guard lock(handled_mutex);
    handled.insert(o.object);
  });
  // A writer refuses a sample now and then when flooded: a flood goes on.
  auto publish = [&](const dds::JointState& s) {
    try {
      driver.publishState(s);
    } catch (const dds::DdsError&) {
      std::this_thread::sleep_for(1ms);
    }
  };
  auto detect = [&](const dds::Detections& d) {
    try {
      driver.publishDetections(d);
    } catch (const dds::DdsError&) {
      std::this_thread::sleep_for(1ms);
    }
  };
  auto state = [](const std::string& robot, double q) { return dds::JointState{robot, {"j1"}, {q}, {}, 0}; };
  auto samplesOf = [&](const std::string& robot) -> std::int64_t {
    for (const server::RobotInfo& r : bridge.robotInfo())
      if (r.robot == robot) return r.samples;
    return 0;
  };
  // The real robot first.
  ASSERT_TRUE(eventually(
      [&] {
        publish(state("arm", 0.0));
        return samplesOf("arm") > 0;
      },
      10s));

  // Robots: twice the bound, until the bridge has dropped some.
  const std::size_t robots = server::DdsBridge::kMaxRobots * 2;
  ASSERT_TRUE(eventually(
      [&] {
        for (std::size_t i = 0; i < robots; ++i) {
          publish(state("flood_robot_" + std::to_string(i), 0.0));
          if (i % 16 == 0) publish(state("arm", 0.0));  // live: a full table may forget silent robots
        }
        return bridge.robotInfo().size() == server::DdsBridge::kMaxRobots && bridge.droppedSamples() > 0;
      },
      10s))
      << bridge.robotInfo().size() << " robots, " << bridge.droppedSamples() << " dropped";
  EXPECT_EQ(bridge.robots().size(), server::DdsBridge::kMaxRobots);
  const std::int64_t before = samplesOf("arm");
  ASSERT_TRUE(eventually(
      [&] {
        publish(state("arm", 0.5));
        return samplesOf("arm") > before;
      },
      5s));
  EXPECT_EQ(bridge.state("arm")->positions, std::vector<double>{0.5});

  // Objects: bottle0 first, then more names than the bound, in full samples.
  const dds::Pose at{0, 0, 1, 0, 0, 0, 1};
  ASSERT_TRUE(eventually(
      [&] {
        detect({"camera", {{"bottle0", "bottle", at, {}, 1.0}}, 0});
        return bridge.objects().size() == 1;
      },
      10s));
  const std::size_t objects = server::DdsBridge::kMaxObjects + 200;
  const std::int64_t dropped_robots = bridge.droppedSamples();
  ASSERT_TRUE(eventually(
      [&] {
        for (std::size_t first = 0; first < objects; first += dds::kMaxDetected) {
          dds::Detections d{"camera", {}, 0};
          for (std::size_t i = first; i < std::min(objects, first + dds::kMaxDetected); ++i)
            d.objects.push_back({"flood_object_" + std::to_string(i), "bottle", at, {}, 1.0});
          detect(d);
        }
        return bridge.objects().size() == server::DdsBridge::kMaxObjects && bridge.droppedSamples() > dropped_robots;
      },
      10s))
      << bridge.objects().size() << " objects";
  EXPECT_EQ(bridge.objectInfo().size(), server::DdsBridge::kMaxObjects);
  {
    std::lock_guard lock(handled_mutex);
    EXPECT_LE(handled.size(), server::DdsBridge::kMaxObjects) << "the handler heard of dropped objects";
    EXPECT_TRUE(handled.count("bottle0"));
  }
  // bottle0 still updates: a new pose and an attribute.
  ASSERT_TRUE(eventually(
      [&] {
        detect({"camera", {{"bottle0", "bottle", {0.5, 0, 1, 0, 0, 0, 1}, {{"isEmptyBottle", "true"}}, 1.0}}, 0});
        auto a = bridge.attribute("bottle0", "isEmptyBottle");
        return a && a->value == "true";
      },
      5s));
  for (const server::ObjectInfo& o : bridge.objectInfo())
    if (o.object == "bottle0") {
      EXPECT_EQ(o.pose.x, 0.5);
    }
  // Attribute names of one object are bounded too.
  const std::int64_t dropped_objects = bridge.droppedSamples();
  ASSERT_TRUE(eventually(
      [&] {
        for (int round = 0; round < 3; ++round) {
          dds::Detection d{"bottle0", "bottle", at, {}, 1.0};
          for (std::size_t i = 0; i < dds::kMaxAttributes; ++i)
            d.attributes.push_back({"a" + std::to_string(round) + "_" + std::to_string(i), "1"});
          detect({"camera", {d}, 0});
        }
        return bridge.droppedSamples() > dropped_objects;
      },
      5s));
  for (const server::ObjectInfo& o : bridge.objectInfo())
    if (o.object == "bottle0") {
      EXPECT_EQ(o.attributes.size(), server::DdsBridge::kMaxObjectAttributes);
    }
}

TEST(DdsBridgeMemory, AFloodThatStopsMakesRoomForNewNames) {
  constexpr int kDomainId = 190;
  driver::Driver driver({kDomainId, "bridge-test-silent-flood", {}}, {});
  // Robots not live after 1 s, objects forgettable after 1 s unseen.
  server::DdsBridge bridge(kDomainId, 1.0, 1.0);
  auto publish = [&](const std::string& robot) { publishState(driver, robot); };
  auto known = [&](const std::string& robot) { return knows(bridge, robot); };
  ASSERT_TRUE(eventually(
      [&] {
        publish("arm");
        return known("arm");
      },
      10s));
  // Fill the robot table once; one of the flood's names is commanded by
  // this bridge (it is then never forgotten).
  ASSERT_TRUE(eventually(
      [&] {
        for (std::size_t i = 0; i < server::DdsBridge::kMaxRobots; ++i) publish("flood_robot_" + std::to_string(i));
        publish("arm");
        return bridge.robotInfo().size() == server::DdsBridge::kMaxRobots;
      },
      10s));
  ASSERT_TRUE(known("flood_robot_0"));
  bridge.sendTrajectory(stop("flood_robot_0", "silent-flood/stop/1"));
  // The flood stops; the arm goes on. A new robot gets in once the flood's
  // names are no longer live, in place of one of them.
  ASSERT_TRUE(eventually(
      [&] {
        publish("arm");
        publish("late_arm");
        return known("late_arm");
      },
      10s))
      << bridge.droppedSamples() << " dropped";
  EXPECT_GT(bridge.forgottenEntries(), 0);
  EXPECT_TRUE(known("arm"));
  EXPECT_TRUE(known("flood_robot_0")) << "a robot this bridge commanded was forgotten";
  EXPECT_EQ(bridge.robotInfo().size(), server::DdsBridge::kMaxRobots);

  // Objects: the table filled once, then a new one gets in once the old
  // ones have been unseen for the object memory.
  const dds::Pose at{0, 0, 1, 0, 0, 0, 1};
  auto detect = [&](const dds::Detections& d) {
    try {
      driver.publishDetections(d);
    } catch (const dds::DdsError&) {
      std::this_thread::sleep_for(1ms);
    }
  };
  ASSERT_TRUE(eventually(
      [&] {
        for (std::size_t first = 0; first < server::DdsBridge::kMaxObjects; first += dds::kMaxDetected) {
          dds::Detections d{"camera", {}, 0};
          for (std::size_t i = first; i < std::min(server::DdsBridge::kMaxObjects, first + dds::kMaxDetected); ++i)
            d.objects.push_back({"flood_object_" + std::to_string(i), "bottle", at, {}, 1.0});
          detect(d);
        }
        return bridge.objects().size() == server::DdsBridge::kMaxObjects;
      },
      10s));
  const std::int64_t forgotten = bridge.forgottenEntries();
  auto seen = [&](const std::string& object) {
    for (const std::string& o : bridge.objects())
      if (o == object) return true;
    return false;
  };
  ASSERT_TRUE(eventually(
      [&] {
        detect({"camera", {{"late_bottle", "bottle", at, {}, 1.0}}, 0});
        return seen("late_bottle");
      },
      10s));
  EXPECT_EQ(bridge.objects().size(), server::DdsBridge::kMaxObjects);
  EXPECT_GT(bridge.forgottenEntries(), forgotten);
}

TEST(DdsBridgeMemory, MoreNamesThanADdsReaderKeepsInstancesForStillLetANewRobotIn) {
  // Each DDS reader keeps at most dds::kMaxInstances instances, and Fast DDS
  // rejects a new one while the writer of the old ones lives. A flood of
  // twice as many names from one participant that stays (and goes silent)
  // must not lock out a robot that comes afterwards: the reader is renewed
  // once it has seen its limit of instances.
  constexpr int kDomainId = 191;
  driver::Driver flood({kDomainId, "bridge-test-instance-flood", {}}, {});
  server::DdsBridge bridge(kDomainId, 0.5, 1.0);
  auto publish = [](driver::Driver& d, const std::string& robot) { publishState(d, robot); };
  auto known = [&](const std::string& robot) { return knows(bridge, robot); };
  ASSERT_TRUE(eventually(
      [&] {
        publish(flood, "flood_robot_0");
        return known("flood_robot_0");
      },
      10s));
  // Until the bridge's state reader holds as many instances as it may
  // (state is best effort: on a loaded machine a round may lose some).
  ASSERT_TRUE(eventually(
      [&] {
        for (int i = 0; i < 2 * dds::kMaxInstances; ++i) publish(flood, "flood_robot_" + std::to_string(i));
        return bridge.stateInstances() >= static_cast<std::size_t>(dds::kMaxInstances);
      },
      30s))
      << bridge.stateInstances() << " instances";
  driver::Driver late({kDomainId, "bridge-test-late-robot", {}}, {});
  EXPECT_TRUE(eventually(
      [&] {
        publish(late, "late_arm");
        return known("late_arm");
      },
      15s))
      << bridge.droppedSamples() << " dropped, " << bridge.forgottenEntries() << " forgotten, "
      << bridge.readerRenewals() << " reader renewals";
  // The full reader, its flood silent, is renewed (Fast DDS does not always
  // keep the late robot out meanwhile, so this may come after it is seen).
  EXPECT_TRUE(eventually([&] { return bridge.readerRenewals() > 0; }, 10s));
}

TEST(DdsBridgeMemory, SamplesWithAbsurdNamesAreDroppedAsInvalid) {
  // A raw writer (libkvpdriver would refuse to publish these).
  constexpr int kDomainId = 232;
  server::DdsBridge bridge(kDomainId);
  dds::Participant participant(kDomainId, "bridge-test-raw");
  dds::Writer<dds::JointState> states(participant);
  dds::Writer<dds::Detections> detections(participant);
  ASSERT_TRUE(states.waitForMatch(1, 10s));
  ASSERT_TRUE(detections.waitForMatch(1, 10s));
  // Longer than kMaxNameLength. (Fast DDS itself cannot write a key — robot,
  // sensor — longer than 255 characters; other fields it can.)
  const std::string absurd(10000, 'x');
  ASSERT_TRUE(eventually(
      [&] {
        states.write({"arm", {absurd}, {0.0}, {}, 1});
        states.write({"", {"j1"}, {0.0}, {}, 1});
        detections.write({"camera", {{absurd, "bottle", {0, 0, 1, 0, 0, 0, 1}, {}, 1.0}}, 1});
        detections.write({"camera", {{"bottle0", absurd, {0, 0, 1, 0, 0, 0, 1}, {}, 1.0}}, 1});
        return bridge.invalidSamples() >= 4;
      },
      10s))
      << bridge.invalidSamples();
  EXPECT_TRUE(bridge.robotInfo().empty());
  EXPECT_TRUE(bridge.objectInfo().empty());
  EXPECT_EQ(bridge.droppedSamples(), 0);
  // A well-formed one still gets in.
  ASSERT_TRUE(eventually(
      [&] {
        states.write({"arm", {"j1"}, {0.0}, {}, 1});
        return bridge.robotInfo().size() == 1;
      },
      5s));
}

}  // namespace
}  // namespace kvp::e2e
