// A driver built on Cyclone DDS (tests/e2e/cyclone_driver.c) and kvp_dds on
// Fast DDS, on one private domain: JointState from a default Cyclone writer
// reaches our BEST_EFFORT reader; a JointTrajectory from our RELIABLE writer
// reaches a default Cyclone reader.

#include <gtest/gtest.h>

#include <condition_variable>

#include "child_process.h"
#include "dds/dds.h"

namespace kvp::e2e {
namespace {

using namespace std::chrono_literals;

TEST(CycloneInterop, CycloneJointStateIsSeenAndTrajectoriesReachCyclone) {
  const int domain = 210;
  ChildProcess driver({KVP_BINARY_DIR "/bin/kvp-cyclone-driver", std::to_string(domain), "cyclone_arm", "8"},
                      KVP_BINARY_DIR "/tests/e2e/cyclone_driver_210.log");
  dds::Participant participant(domain, "kvp-e2e-interop");
  std::mutex mutex;
  std::condition_variable changed;
  std::optional<dds::JointState> seen;
  dds::Reader<dds::JointState> state(participant, [&](const dds::JointState& s) {
    std::lock_guard lock(mutex);
    if (s.robot == "cyclone_arm") seen = s;
    changed.notify_all();
  });
  {
    std::unique_lock lock(mutex);
    ASSERT_TRUE(changed.wait_for(lock, 10s, [&] { return seen.has_value(); })) << driver.log();
    EXPECT_EQ(seen->names, (std::vector<std::string>{"joint_a", "joint_b", "joint_c"}));
    EXPECT_EQ(seen->positions, (std::vector<double>{0.1, -0.2, 0.3}));
    EXPECT_GT(seen->stamp_ns, 0u);
  }
  dds::Writer<dds::JointTrajectory> trajectory(participant);
  ASSERT_TRUE(trajectory.waitForMatch(1, 10s)) << driver.log();
  dds::JointTrajectory t{"cyclone_arm", "interop-1", {"joint_a", "joint_b", "joint_c"}, {}};
  for (int i = 0; i < 4; ++i) t.points.push_back({{0.1 * i, 0, 0}, {}, {}, 0.1 * i});
  // Cyclone's default reader is BEST_EFFORT: a sample written before it has
  // matched our writer is not repaired, so write until it arrives.
  bool received = false;
  for (int i = 0; i < 25 && !received; ++i) {
    trajectory.write(t);
    received = driver.waitForLog("trajectory cyclone_arm interop-1 4 points 3 names", 200ms);
  }
  EXPECT_TRUE(received) << driver.log();
}

TEST(CycloneInterop, BadArgumentsExitWithTwo) {
  ChildProcess driver({KVP_BINARY_DIR "/bin/kvp-cyclone-driver", "300", "arm", "1"},
                      KVP_BINARY_DIR "/tests/e2e/cyclone_driver_bad.log");
  EXPECT_EQ(driver.wait(5s), 2);
  EXPECT_NE(driver.log().find("not an integer in [0, 232]"), std::string::npos) << driver.log();
}

}  // namespace
}  // namespace kvp::e2e
