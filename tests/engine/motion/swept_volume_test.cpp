#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <random>

#include "core/error.h"
#include "fixtures.h"
#include "motion/swept_volume.h"

namespace kvp::motion {
namespace {

// Distance from p to the nearest body of part `part` (m); stops early at a
// body within `enough` (then returns that body's distance).
double distanceTo(const SweptVolume& sv, std::size_t part, const Vec3& p, double enough) {
  double d = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < sv.volume.bodies.size(); ++i) {
    const auto& group = sv.groups[static_cast<std::size_t>(sv.group_of[i])];
    if (std::find(group.begin(), group.end(), part) == group.end()) continue;
    const auto& b = sv.volume.bodies[i];
    // The box distance is a lower bound of the body distance.
    const Vec3 out = (b.aabb().min - p).cwiseMax(p - b.aabb().max).cwiseMax(0.0);
    if (out.norm() >= d) continue;
    d = std::min(d, b.distance(p));
    if (d <= enough) break;
  }
  return d;
}

// The configuration a fraction s along the path (by segment index, then linearly).
Eigen::VectorXd along(const JointPath& path, double s) {
  const double x = s * static_cast<double>(path.size() - 1);
  const auto i = std::min(static_cast<std::size_t>(x), path.size() - 2);
  return path[i] + (path[i + 1] - path[i]) * (x - static_cast<double>(i));
}

class SweptVolumeTest : public ::testing::Test {
 protected:
  const kinematics::RobotModel& model = test::ur5WithVolumes();
  kinematics::Manipulator arm{model, {"ur5", "base_link", "wrist_3_link", Pose::Identity()}, [] {
                                Pose p = Pose::Identity();
                                p.translation() = Vec3(0.1, -0.2, 0.8);
                                return p;
                              }()};

  // Worst distance (m) of any vertex of any part's own volume from the swept
  // volume, over `n` random configurations along the path.
  double worstMiss(const ArmBody& body, const JointPath& path, const SweptVolume& sv, int n, std::uint64_t seed,
                   double enough = 1e-9) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::vector<Pose> poses, frames;
    double worst = 0.0;
    for (int k = 0; k < n; ++k) {
      body.partPoses(along(path, u(rng)), poses, frames);
      for (std::size_t p = 0; p < body.parts().size(); ++p)
        for (const auto& b : body.parts()[p].volume.bodies)
          for (const auto& x : b.points()) worst = std::max(worst, distanceTo(sv, p, poses[p] * x, enough));
    }
    return worst;
  }
};

TEST_F(SweptVolumeTest, ContainsTheLinksBetweenSamples) {
  geometry::ConvexSet held;
  held.bodies.push_back(
      geometry::ConvexBody::box(Vec3(0.06, 0.06, 0.2)).transformed(Pose(Eigen::Translation3d(0, 0.15, 0))));
  const ArmBody body(model, arm, Eigen::VectorXd::Zero(6), held);
  ASSERT_EQ(body.parts().size(), 8u);  // seven moving links (ee_link has a box) + the held object
  JointPath path;
  Eigen::VectorXd a(6), b(6), c(6);
  a << -1.2, -1.4, 1.6, -1.8, -1.5, 0.3;
  b << 0.4, -0.9, 1.1, -1.2, -1.2, 1.2;
  c << 1.3, -1.6, 0.6, -0.8, -1.7, -0.4;
  path = {a, b, c};
  SweptVolumeOptions o;
  o.tolerance = 0.005;
  const SweptVolume sv = sweptVolume(body, path, o);
  EXPECT_GT(sv.margin, 0.0);
  EXPECT_LE(sv.margin, o.tolerance);
  EXPECT_GE(sv.stats.bodies, 2 * static_cast<int>(sv.groups.size()));
  EXPECT_LE(sv.stats.bodies, 300);
  EXPECT_EQ(sv.group_of.size(), sv.volume.bodies.size());
  std::size_t grouped = 0;
  for (const auto& g : sv.groups) grouped += g.size();
  EXPECT_EQ(grouped, body.parts().size());  // every part in exactly one group
  std::printf("bodies: %d in %zu groups, margin %.4f m\n", sv.stats.bodies, sv.groups.size(), sv.margin);
  EXPECT_LE(worstMiss(body, path, sv, 100, 1, sv.margin), sv.margin + 1e-9);

  // Inflated bodies contain the parts exactly.
  o.inflate = true;
  const SweptVolume exact = sweptVolume(body, path, o);
  EXPECT_EQ(exact.margin, 0.0);
  EXPECT_LE(worstMiss(body, path, exact, 100, 2), 1e-9);
}

TEST_F(SweptVolumeTest, CoarserToleranceMeansFewerBodiesAndAWeakerBound) {
  const ArmBody body(model, arm, Eigen::VectorXd::Zero(6));
  Eigen::VectorXd a(6), b(6);
  a << -1.5, -1.0, 1.0, -1.5, -1.5, 0;
  b << 1.5, -1.8, 2.0, -0.5, -1.0, 1;
  SweptVolumeOptions fine, coarse;
  fine.tolerance = 0.002;
  coarse.tolerance = 0.05;
  const auto f = sweptVolume(body, {a, b}, fine), c = sweptVolume(body, {a, b}, coarse);
  EXPECT_LT(c.stats.bodies, f.stats.bodies);
  EXPECT_LE(worstMiss(body, {a, b}, f, 100, 3, f.margin), f.margin + 1e-9);
  EXPECT_LE(worstMiss(body, {a, b}, c, 100, 4, c.margin), c.margin + 1e-9);
  // The check is not vacuous: the coarse volume misses some link point by
  // more than the fine volume's margin.
  EXPECT_GT(worstMiss(body, {a, b}, c, 100, 5, f.margin), f.margin);
  std::printf("bodies: fine %d (margin %.4f m), coarse %d (margin %.4f m)\n", f.stats.bodies, f.margin, c.stats.bodies,
              c.margin);
}

TEST_F(SweptVolumeTest, StillPathAndBadInput) {
  const ArmBody body(model, arm, Eigen::VectorXd::Zero(6));
  Eigen::VectorXd q(6);
  q << 0.2, -1.0, 1.0, -1.0, -1.0, 0;
  TimingRegistry timing;
  const auto sv = sweptVolume(body, {q}, {}, &timing);
  EXPECT_EQ(timing.get("motion/swept/sampling").count, 1);
  EXPECT_EQ(timing.get("motion/swept/bodies").count, 1);
  EXPECT_EQ(sv.stats.bodies, static_cast<int>(sv.groups.size()));
  SweptVolumeOptions ungrouped;
  ungrouped.group_radius = 0;
  EXPECT_EQ(sweptVolume(body, {q}, ungrouped).stats.bodies, 7);
  EXPECT_EQ(sv.margin, 0.0);
  EXPECT_LE(worstMiss(body, {q, q}, sv, 3, 6), 1e-9);
  EXPECT_THROW(sweptVolume(body, {}, {}), ValidationError);
  SweptVolumeOptions o;
  o.tolerance = 0;
  EXPECT_THROW(sweptVolume(body, {q}, o), ValidationError);
  EXPECT_THROW(ArmBody(model, arm, Eigen::VectorXd::Zero(3)), ValidationError);
}

}  // namespace
}  // namespace kvp::motion

namespace kvp::motion {
namespace {

TEST(YumiArms, TwoManipulatorsOfOneRobot) {
  kinematics::UrdfOptions o;
  kinematics::LinkVolumeOptions vo;
  vo.mesh_loader = kinematics::hullMeshLoader();
  o.volume_builder = kinematics::makeVolumeBuilder(vo);
  const auto model = kinematics::RobotModel::fromUrdfFile(std::string(KVP_SHARED_DIR) + "/models/yumi/yumi.urdf", o);
  const auto specs = kinematics::detectManipulators(model);
  ASSERT_EQ(specs.size(), 2u);
  Pose base = Pose::Identity();
  base.translation() = Vec3(0.3, 0, 0.75);  // the robot on a bar
  const Eigen::VectorXd rest = model.neutralConfiguration();
  std::vector<ArmBody> arms;
  for (const auto& spec : specs) arms.emplace_back(model, kinematics::Manipulator(model, spec, base), rest);
  for (std::size_t a = 0; a < 2; ++a) {
    const auto& body = arms[a];
    const auto& other = specs[1 - a];
    // Seven arm links, the gripper base and two fingers move with the arm.
    EXPECT_EQ(body.parts().size(), 10u);
    bool sees_body = false, sees_other_arm = false;
    for (const auto& s : body.staticParts()) {
      sees_body = sees_body || s.name == "yumi_body";
      sees_other_arm = sees_other_arm || s.name == other.tip_link;
    }
    EXPECT_TRUE(sees_body);
    EXPECT_TRUE(sees_other_arm);
    // The base pose is applied: the arm's parts sit above the bar.
    std::vector<Pose> poses, frames;
    body.partPoses(body.restChain(), poses, frames);
    for (const auto& p : poses) EXPECT_GT(p.translation().z(), 0.75);
    // A swept volume of one arm holds only that arm's parts.
    Eigen::VectorXd goal = body.restChain();
    goal[0] += 0.5;
    goal[3] -= 0.4;
    const auto sv = sweptVolume(body, {body.restChain(), goal});
    EXPECT_GT(sv.stats.bodies, 0);
    std::size_t parts = 0;
    for (const auto& g : sv.groups) parts += g.size();
    EXPECT_EQ(parts, body.parts().size());
  }
}

}  // namespace
}  // namespace kvp::motion
