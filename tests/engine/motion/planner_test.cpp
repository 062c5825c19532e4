#include <gtest/gtest.h>

#include <random>

#include "collision/world.h"
#include "core/error.h"
#include "fixtures.h"
#include "motion/planner.h"

namespace kvp::motion {
namespace {

class PlannerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    start << -0.9, -1.0, 1.3, -1.9, -1.57, 0.0;
    goal << 0.9, -1.0, 1.3, -1.9, -1.57, 0.0;
    // A block where the tool passes halfway along the straight line (q1 = 0).
    Eigen::VectorXd mid = 0.5 * (start + goal);
    std::vector<Pose> poses, frames;
    body.partPoses(mid, poses, frames);
    Pose block = Pose::Identity();
    block.translation() = poses.back().translation();
    world.add(collision::CollisionVolume(geometry::ConvexBody::box(Vec3(0.12, 0.12, 0.12))), block, "block");
  }

  const kinematics::RobotModel& model = test::ur5WithVolumes();
  kinematics::Manipulator arm{model, {"ur5", "base_link", "wrist_3_link", Pose::Identity()}};
  ArmBody body{model, arm, Eigen::VectorXd::Zero(6)};
  collision::CollisionWorld world;
  Eigen::VectorXd start{6}, goal{6};
};

TEST_F(PlannerTest, FindsAPathAroundABlockOnTheStraightLine) {
  ArmCollisionChecker checker(body, world);
  ASSERT_TRUE(checker.valid(start));
  ASSERT_TRUE(checker.valid(goal));
  ASSERT_FALSE(segmentValid(body, checker.validity(), start, goal, 0.01));
  PlanRequest r;
  r.start = start;
  r.goal = goal;
  r.seed = 7;
  const PlanResult result = planPath(body, checker.validity(), r);
  ASSERT_EQ(result.status, PlanStatus::kPlanned) << toString(result.status);
  ASSERT_GE(result.path.size(), 3u);
  EXPECT_EQ(result.path.front(), start);
  EXPECT_EQ(result.path.back(), goal);
  EXPECT_GE(result.stats.raw_waypoints, result.path.size());
  // Every segment is free, checked much finer than the planner did.
  for (std::size_t i = 1; i < result.path.size(); ++i) {
    EXPECT_TRUE(segmentValid(body, checker.validity(), result.path[i - 1], result.path[i], 0.002)) << "segment " << i;
  }
  // Same request, same path.
  const PlanResult again = planPath(body, checker.validity(), r);
  ASSERT_EQ(again.path.size(), result.path.size());
  for (std::size_t i = 0; i < again.path.size(); ++i) EXPECT_EQ(again.path[i], result.path[i]);
}

TEST_F(PlannerTest, StraightLineWhenFreeAndStatusesForBadEnds) {
  ArmCollisionChecker checker(body, world);
  PlanRequest r;
  r.start = start;
  r.goal = start;
  r.goal[5] = 1.0;  // only the last wrist turns: nowhere near the block
  const auto free = planPath(body, checker.validity(), r);
  EXPECT_EQ(free.status, PlanStatus::kStraightLine);
  EXPECT_EQ(free.path.size(), 2u);
  Eigen::VectorXd inside = 0.5 * (start + goal);
  r.start = inside;
  EXPECT_EQ(planPath(body, checker.validity(), r).status, PlanStatus::kStartInvalid);
  r.start = start;
  r.goal = inside;
  EXPECT_EQ(planPath(body, checker.validity(), r).status, PlanStatus::kGoalInvalid);
}

TEST_F(PlannerTest, BadRequestsThrow) {
  ArmCollisionChecker checker(body, world);
  PlanRequest r;
  r.start = start;
  r.goal = goal;
  r.planner = "NoSuchPlanner";
  try {
    planPath(body, checker.validity(), r);
    FAIL();
  } catch (const ValidationError& e) {
    EXPECT_NE(std::string(e.what()).find("RRTConnect"), std::string::npos) << e.what();
  }
  r.planner = "RRTConnect";
  r.resolution = 0;
  EXPECT_THROW(planPath(body, checker.validity(), r), ValidationError);
  r.resolution = 0.01;
  r.goal = Eigen::VectorXd::Zero(5);
  EXPECT_THROW(planPath(body, checker.validity(), r), ValidationError);
  EXPECT_THROW(ArmCollisionChecker(body, world, -1.0), ValidationError);
}

TEST_F(PlannerTest, OtherPlannersByName) {
  ArmCollisionChecker checker(body, world);
  for (const char* name : {"RRT", "BKPIECE1"}) {
    PlanRequest r;
    r.start = start;
    r.goal = goal;
    r.planner = name;
    // Ample: the planners stop once solved (well under a second here), but
    // a sanitizer build or a loaded host is many times slower.
    r.time_limit = 60.0;
    const auto result = planPath(body, checker.validity(), r);
    EXPECT_EQ(result.status, PlanStatus::kPlanned) << name;
  }
}

}  // namespace
}  // namespace kvp::motion

namespace kvp::motion {
namespace {

TEST(ArmCollisionChecker, SelfCollision) {
  const auto& model = test::ur5WithVolumes();
  const kinematics::Manipulator arm{model, {"ur5", "base_link", "wrist_3_link", Pose::Identity()}};
  const ArmBody body{model, arm, Eigen::VectorXd::Zero(6)};
  collision::CollisionWorld empty;
  const ArmCollisionChecker with(body, empty), without(body, empty, 0.0, false);
  EXPECT_FALSE(with.selfPairs().empty());
  EXPECT_TRUE(without.selfPairs().empty());
  // No pair of a link and its parent is checked.
  for (const auto& [a, b] : with.selfPairs()) {
    if (b >= ArmCollisionChecker::kStatic) continue;
    EXPECT_NE(body.parts()[a].link, body.parts()[b].parent_link);
    EXPECT_NE(body.parts()[b].link, body.parts()[a].parent_link);
  }
  Eigen::VectorXd home(6), folded(6);
  home << 0, -1.57, 1.57, -1.57, -1.57, 0;
  folded << 0, -1.57, 3.1, -1.57, -1.57, 0;  // elbow folded: the wrist meets the upper arm
  EXPECT_TRUE(with.valid(home));
  EXPECT_TRUE(without.valid(folded));
  EXPECT_FALSE(with.valid(folded));
  // Pruning provably-apart pairs never changes an answer.
  const ArmCollisionChecker unpruned(body, empty, 0.0, true, false);
  EXPECT_GT(with.prunedPairs(), 0u);
  EXPECT_EQ(with.selfPairs().size() + with.prunedPairs(), unpruned.selfPairs().size());
  std::mt19937_64 rng(12);
  std::uniform_real_distribution<double> u(-M_PI, M_PI);
  int invalid = 0;
  for (int k = 0; k < 3000; ++k) {
    Eigen::VectorXd q(6);
    for (int i = 0; i < 6; ++i) q[i] = u(rng);
    const bool a = with.valid(q), b = unpruned.valid(q);
    ASSERT_EQ(a, b) << q.transpose();
    invalid += !b;
  }
  EXPECT_GT(invalid, 100);  // the sample does reach self-collisions
}

}  // namespace
}  // namespace kvp::motion
