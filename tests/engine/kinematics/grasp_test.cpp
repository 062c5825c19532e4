#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "core/error.h"
#include "kinematics/grasp.h"
#include "kinematics/robot_model.h"
#include "test_robots.h"

namespace kvp::kinematics {
namespace {

TEST(Grasp, TwelveCandidatesAroundTheVerticalAxis) {
  Pose object = Pose::Identity();
  object.translation() = Vec3(0.5, 0.1, 0.2);
  GraspOptions o;
  o.height = 0.08;
  o.standoff = 0.02;
  o.approach_distance = 0.1;
  o.retreat_distance = 0.05;
  const auto c = graspCandidates(object, o);
  ASSERT_EQ(c.size(), 12u);
  for (std::size_t k = 0; k < c.size(); ++k) {
    EXPECT_NEAR(c[k].angle, static_cast<double>(k) * M_PI / 6, 1e-12);
    const Vec3 approach_dir = c[k].grasp.linear() * o.approach_axis;  // tool z, in the world
    const Vec3 to_axis = Vec3(0.5, 0.1, 0.28) - c[k].grasp.translation();
    EXPECT_NEAR(to_axis.norm(), 0.02, 1e-12);
    EXPECT_LT((approach_dir - to_axis.normalized()).norm(), 1e-12);  // pointing at the object axis
    EXPECT_NEAR(approach_dir.z(), 0, 1e-12);
    EXPECT_NEAR((c[k].grasp.linear() * o.closing_axis).z(), 0, 1e-12);  // closing stays horizontal
    EXPECT_NEAR((c[k].approach.translation() - c[k].grasp.translation()).norm(), 0.1, 1e-12);
    EXPECT_LT((c[k].retreat.translation() - c[k].grasp.translation() - Vec3(0, 0, 0.05)).norm(), 1e-12);
  }
  o.step = 0;
  EXPECT_THROW(graspCandidates(object, o), ValidationError);
  o.step = M_PI / 6;
  o.closing_axis = o.approach_axis;
  EXPECT_THROW(graspCandidates(object, o), ValidationError);
}

TEST(Grasp, FeasibleSolutionsOrderedByDistance) {
  const auto model = RobotModel::fromUrdfFile(test::ur5Path());
  const Chain chain(model, "base", "tool0");
  const auto solver = makeIkSolver(chain);
  Pose object = Pose::Identity();
  object.translation() = Vec3(0.45, 0.15, 0.05);
  GraspOptions o;
  o.height = 0.1;
  const auto candidates = graspCandidates(object, o);
  Eigen::VectorXd reference(6);
  reference << 0, -1.5, 1.5, -1.5, -1.5, 0;
  const auto sols = solveGrasps(*solver, candidates, reference);
  ASSERT_GE(sols.size(), 6u);
  for (std::size_t i = 0; i < sols.size(); ++i) {
    const auto& s = sols[i];
    const auto& c = candidates[static_cast<std::size_t>(s.candidate)];
    EXPECT_LT(positionError(chain.fk(s.grasp), c.grasp), 1e-7);
    EXPECT_LT(positionError(chain.fk(s.approach), c.approach), 1e-7);
    EXPECT_LT(positionError(chain.fk(s.retreat), c.retreat), 1e-7);
    EXPECT_NEAR(s.distance, (s.grasp - reference).norm(), 1e-12);
    if (i > 0) {
      EXPECT_LE(sols[i - 1].distance, s.distance);
    }
  }
  // An object out of reach has no grasp.
  object.translation() = Vec3(3, 0, 0);
  EXPECT_TRUE(solveGrasps(*solver, graspCandidates(object, o), reference).empty());
}

}  // namespace
}  // namespace kvp::kinematics
