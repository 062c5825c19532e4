#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>

#include <unistd.h>

#include "core/error.h"
#include "geometry/mesh.h"
#include "geometry/volume_cache.h"
#include "kinematics/chain.h"
#include "kinematics/forward.h"
#include "kinematics/link_volume.h"
#include "kinematics/robot_model.h"
#include "test_robots.h"

namespace kvp::kinematics {
namespace {

using test::dataPath;

UrdfOptions toyOptions() {
  UrdfOptions o;
  o.package_paths = {dataPath("pkg")};
  return o;
}

TEST(RobotModel, LoadsEveryJointType) {
  const auto model = RobotModel::fromUrdfFile(dataPath("toy_arm.urdf"), toyOptions());
  EXPECT_EQ(model.name(), "toy");
  ASSERT_EQ(model.links().size(), 7u);
  ASSERT_EQ(model.joints().size(), 6u);
  EXPECT_EQ(model.link(model.rootLink()).name, "base");
  // Topological order, and joint i's child is link i + 1.
  for (std::size_t i = 0; i < model.joints().size(); ++i) {
    EXPECT_EQ(model.joint(static_cast<int>(i)).child_link, static_cast<int>(i) + 1);
    EXPECT_LT(model.joint(static_cast<int>(i)).parent_link, model.joint(static_cast<int>(i)).child_link);
  }
  // j1, j2, slide, finger_a are variables; finger_b mimics, tool_joint is fixed.
  EXPECT_EQ(model.variableCount(), 4);
  const auto& j2 = model.joint(model.findJoint("j2"));
  EXPECT_EQ(j2.type, JointType::kContinuous);
  EXPECT_TRUE(std::isinf(j2.limits.lower));
  EXPECT_DOUBLE_EQ(j2.limits.velocity, 2.0);
  const auto& slide = model.joint(model.findJoint("slide"));
  EXPECT_EQ(slide.type, JointType::kPrismatic);
  EXPECT_NEAR(slide.axis.norm(), 1.0, 1e-15);  // "2 0 0" normalised
  const auto& fb = model.joint(model.findJoint("finger_b"));
  EXPECT_EQ(fb.mimic_joint, model.findJoint("finger_a"));
  EXPECT_EQ(fb.variable, -1);
  EXPECT_DOUBLE_EQ(fb.mimic_offset, 0.001);
  const auto& l3 = model.link(model.findLink("l3"));
  ASSERT_EQ(l3.collision.size(), 1u);
  EXPECT_EQ(l3.collision[0].kind, CollisionShape::Kind::kMesh);
  EXPECT_NE(l3.collision[0].mesh_file.find("testpkg/meshes/cube.stl"), std::string::npos);
  EXPECT_DOUBLE_EQ(l3.collision[0].scale.x(), 0.5);
}

TEST(RobotModel, MimicJointFollowsItsSource) {
  const auto model = RobotModel::fromUrdfFile(dataPath("toy_arm.urdf"), toyOptions());
  RobotData data(model);
  Eigen::VectorXd q = model.neutralConfiguration();
  q[model.joint(model.findJoint("finger_a")).variable] = 0.015;
  forwardKinematics(model, q, data);
  const Vec3 a = data.link_poses[static_cast<std::size_t>(model.findLink("fa"))].translation();
  const Vec3 b = data.link_poses[static_cast<std::size_t>(model.findLink("fb"))].translation();
  const Vec3 l3 = data.link_poses[static_cast<std::size_t>(model.findLink("l3"))].translation();
  EXPECT_NEAR((a - l3).y(), 0.01 + 0.015, 1e-12);
  EXPECT_NEAR((b - l3).y(), -(0.01 + 0.016), 1e-12);
}

TEST(RobotModel, VolumesFromPrimitivesAndMeshLoader) {
  auto options = toyOptions();
  LinkVolumeOptions vo;
  int mesh_calls = 0;
  vo.mesh_loader = [&](const std::string& file, const Vec3& scale) {
    ++mesh_calls;
    EXPECT_NE(file.find("cube.stl"), std::string::npos);
    geometry::ConvexSet s;
    s.bodies.push_back(geometry::ConvexBody::box(scale));  // stands in for the mesh
    return s;
  };
  options.volume_builder = makeVolumeBuilder(vo);
  const auto model = RobotModel::fromUrdfFile(dataPath("toy_arm.urdf"), options);
  EXPECT_EQ(mesh_calls, 1);
  const auto& base = model.link(model.findLink("base")).volume;
  ASSERT_EQ(base.bodies.size(), 1u);
  EXPECT_NEAR(base.aabb().min.z(), 0.0, 1e-12);
  EXPECT_NEAR(base.aabb().max.z(), 0.1, 1e-12);
  EXPECT_NEAR(base.aabb().max.x(), 0.1, 1e-12);
  const auto& l1 = model.link(model.findLink("l1")).volume;
  ASSERT_EQ(l1.bodies.size(), 1u);
  EXPECT_NEAR(l1.aabb().max.z(), 0.3, 1e-9);
  EXPECT_GE(l1.aabb().max.x(), 0.05 - 1e-12);  // circumscribed prism contains the cylinder
  const auto& l2 = model.link(model.findLink("l2")).volume;
  EXPECT_GE(l2.aabb().max.x(), 0.14 - 1e-12);
  EXPECT_TRUE(model.link(model.findLink("tool")).volume.bodies.empty());
}

TEST(RobotModel, MeshWithoutLoaderIsAnError) {
  auto options = toyOptions();
  options.volume_builder = makeVolumeBuilder({});
  try {
    RobotModel::fromUrdfFile(dataPath("toy_arm.urdf"), options);
    FAIL() << "expected UnsupportedError";
  } catch (const UnsupportedError& e) {
    EXPECT_NE(std::string(e.what()).find("l3"), std::string::npos) << e.what();
  }
}

// Each broken URDF fails with the expected error type, naming the element.
struct BadCase {
  const char* file;
  ErrorCode code;
  const char* mentions;
};

class BadUrdf : public ::testing::TestWithParam<BadCase> {};

TEST_P(BadUrdf, FailsWithAClearError) {
  const auto& c = GetParam();
  try {
    RobotModel::fromUrdfFile(dataPath(c.file));
    FAIL() << c.file << ": expected an error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), c.code) << e.what();
    EXPECT_NE(std::string(e.what()).find(c.mentions), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(c.file), std::string::npos) << e.what();
  }
}

INSTANTIATE_TEST_SUITE_P(Files, BadUrdf,
                         ::testing::Values(BadCase{"no_limit.urdf", ErrorCode::kParse, "hinge"},
                                           BadCase{"missing_mesh.urdf", ErrorCode::kNotFound, "nothing_here.stl"},
                                           BadCase{"two_parents.urdf", ErrorCode::kParse, "c"},
                                           BadCase{"floating.urdf", ErrorCode::kUnsupported, "free"},
                                           BadCase{"bad_limits.urdf", ErrorCode::kValidation, "hinge"},
                                           BadCase{"zero_axis.urdf", ErrorCode::kValidation, "hinge"}));

TEST(RobotModel, FileAndTextErrors) {
  EXPECT_THROW(RobotModel::fromUrdfFile(dataPath("does_not_exist.urdf")), NotFoundError);
  EXPECT_THROW(RobotModel::fromUrdfFile(dataPath("")), IoError);  // a directory
  EXPECT_THROW(RobotModel::fromUrdfString("<robot", "text", "."), ParseError);
  EXPECT_THROW(RobotModel::fromUrdfString("", "text", "."), ParseError);
  EXPECT_THROW(RobotModel::fromUrdfString("<robot name='x'><link name='a'><collision><geometry><box size='1 -1 1'/>"
                                          "</geometry></collision></link></robot>",
                                          "text", "."),
               ValidationError);
  // package:// with an empty search path names what it looked for.
  try {
    RobotModel::fromUrdfFile(dataPath("toy_arm.urdf"));
    FAIL();
  } catch (const NotFoundError& e) {
    EXPECT_NE(std::string(e.what()).find("package://testpkg"), std::string::npos) << e.what();
  }
}

TEST(RobotModel, MeshesOutsideTheFileRootsAreRefused) {
  namespace fs = std::filesystem;
  const std::string data = fs::canonical(dataPath("")).string();
  UrdfOptions inside = toyOptions();
  inside.file_roots = {data};
  EXPECT_NO_THROW(RobotModel::fromUrdfFile(dataPath("toy_arm.urdf"), inside));
  UrdfOptions elsewhere = toyOptions();
  elsewhere.file_roots = {data + "/elsewhere"};  // a folder the meshes are not in, wherever the tree is
  EXPECT_THROW(RobotModel::fromUrdfFile(dataPath("toy_arm.urdf"), elsewhere), ValidationError);
  // A file beside a root's name is not inside it ("/a/data" is not in "/a/dat").
  UrdfOptions prefix = toyOptions();
  prefix.file_roots = {data.substr(0, data.size() - 1)};
  EXPECT_THROW(RobotModel::fromUrdfFile(dataPath("toy_arm.urdf"), prefix), ValidationError);

  // Whichever way the URDF names a file outside: file://, an absolute path,
  // '..', a symbolic link out of the root.
  const fs::path root = fs::canonical(fs::temp_directory_path()) / ("kvp_file_roots_" + std::to_string(::getpid()));
  fs::remove_all(root);
  fs::create_directories(root / "meshes");
  fs::create_directory_symlink("/etc", root / "escape");
  UrdfOptions confined;
  confined.file_roots = {root.string()};
  for (const std::string uri :
       {"file:///etc/hostname", "/etc/hostname", "../../../../../../../../etc/hostname", "../escape/hostname"}) {
    const std::string xml = "<robot name='r'><link name='a'><collision><geometry><mesh filename='" + uri +
                            "'/></geometry></collision></link></robot>";
    try {
      RobotModel::fromUrdfString(xml, "r.urdf", (root / "meshes").string(), confined);
      ADD_FAILURE() << uri << " was read";
    } catch (const ValidationError& e) {
      EXPECT_NE(std::string(e.what()).find("outside the folders models may be read from"), std::string::npos)
          << e.what();
      EXPECT_NE(std::string(e.what()).find("r.urdf"), std::string::npos) << e.what();
    }
  }
  fs::remove_all(root);
}

TEST(RobotModel, LookupAndValidation) {
  const auto model = RobotModel::fromUrdfFile(dataPath("toy_arm.urdf"), toyOptions());
  EXPECT_EQ(model.linkIndex("nope"), -1);
  try {
    model.findLink("l4");
    FAIL();
  } catch (const NotFoundError& e) {
    EXPECT_NE(std::string(e.what()).find("l1"), std::string::npos) << e.what();  // suggests close names
  }
  Eigen::VectorXd q = model.neutralConfiguration();
  EXPECT_NO_THROW(model.validateConfiguration(q));
  q[0] = 3.0;  // j1 limit is ±2
  EXPECT_THROW(model.validateConfiguration(q), ValidationError);
  EXPECT_THROW(model.validateConfiguration(Eigen::VectorXd::Zero(2)), ValidationError);
  q[0] = std::nan("");
  EXPECT_THROW(model.validateConfiguration(q), ValidationError);
  RobotData data(model);
  EXPECT_THROW(forwardKinematics(model, Eigen::VectorXd::Zero(3), data), ValidationError);
}

TEST(RobotModel, YumiLoadsAsTwoManipulators) {
  const auto model = RobotModel::fromUrdfFile(test::yumiPath());
  const auto arms = detectManipulators(model);
  ASSERT_EQ(arms.size(), 2u);
  for (const auto& spec : arms) {
    Chain chain(model, spec.base_link, spec.tip_link);
    EXPECT_EQ(chain.dof(), 7) << spec.tip_link;
    EXPECT_EQ(spec.base_link, "yumi_body");
  }
  EXPECT_NE(arms[0].tip_link, arms[1].tip_link);
  // Two 7-DoF arms and two gripper joints (the other two fingers mimic them).
  EXPECT_EQ(model.variableCount(), 16);
  // A chain to the gripper base (through a fixed joint) works too.
  Manipulator right(model, {"right", "yumi_body", "gripper_r_base", Pose::Identity()});
  EXPECT_EQ(right.chain.dof(), 7);
}

TEST(RobotModel, Ur5HasOneManipulator) {
  const auto model = RobotModel::fromUrdfFile(test::ur5Path());
  const auto arms = detectManipulators(model);
  ASSERT_EQ(arms.size(), 1u);
  EXPECT_EQ(arms[0].base_link, "base_link");
  EXPECT_EQ(arms[0].tip_link, "wrist_3_link");
  EXPECT_EQ(model.variableCount(), 6);
}

TEST(Chain, RejectsABaseThatMoves) {
  const auto model = RobotModel::fromUrdfFile(test::ur5Path());
  EXPECT_THROW(Chain(model, "forearm_link", "base_link"), ValidationError);
  EXPECT_THROW(Chain(model, "base", "no_such_link"), NotFoundError);
  Chain c(model, "base", "tool0");
  EXPECT_EQ(c.dof(), 6);
  EXPECT_THROW(c.checkSize(Eigen::VectorXd::Zero(5)), ValidationError);
}

}  // namespace
}  // namespace kvp::kinematics

namespace kvp::kinematics {
namespace {

TEST(LinkVolume, HullLoaderContainsEveryMeshVertex) {
  UrdfOptions o;
  LinkVolumeOptions vo;
  vo.mesh_loader = hullMeshLoader();
  o.volume_builder = makeVolumeBuilder(vo);
  const auto model = RobotModel::fromUrdfFile(test::ur5Path(), o);
  int meshes = 0;
  for (const auto& link : model.links()) {
    for (const auto& shape : link.collision) {
      if (shape.kind != CollisionShape::Kind::kMesh) continue;
      ++meshes;
      ASSERT_EQ(link.volume.bodies.size(), 1u) << link.name;
      const auto mesh = geometry::loadMesh(shape.mesh_file);
      for (const auto& v : mesh.mesh.vertices) ASSERT_TRUE(link.volume.contains(shape.origin * v, 1e-9)) << link.name;
    }
  }
  EXPECT_EQ(meshes, 7);
}

TEST(LinkVolume, DecomposingLoaderUsesTheVolumeCache) {
  const std::string folder = std::string(KVP_BINARY_DIR) + "/kinematics_test_cache";
  std::filesystem::remove_all(folder);
  geometry::VolumeCache cache(folder);
  UrdfOptions o;
  o.package_paths = {test::dataPath("pkg")};
  LinkVolumeOptions vo;
  vo.mesh_loader = decomposingMeshLoader({}, &cache);
  o.volume_builder = makeVolumeBuilder(vo);
  const auto first = RobotModel::fromUrdfFile(test::dataPath("toy_arm.urdf"), o);
  const auto second = RobotModel::fromUrdfFile(test::dataPath("toy_arm.urdf"), o);
  EXPECT_EQ(cache.misses(), 1);
  EXPECT_EQ(cache.hits(), 1);
  const auto& volume = second.link(second.findLink("l3")).volume;
  ASSERT_FALSE(volume.bodies.empty());
  // The mesh is the unit corner tetrahedron, scaled by 0.5.
  for (const Vec3& v : {Vec3(0, 0, 0), Vec3(0.5, 0, 0), Vec3(0, 0.5, 0), Vec3(0, 0, 0.5)}) {
    EXPECT_TRUE(volume.contains(v, 1e-9)) << v.transpose();
  }
  EXPECT_FALSE(volume.contains(Vec3(0.6, 0, 0), 1e-9));
  std::filesystem::remove_all(folder);
}

}  // namespace
}  // namespace kvp::kinematics

namespace kvp::kinematics {
namespace {

TEST(RobotModel, DeepChainLoadsWithoutRecursion) {
  const int n = 5000;
  std::string xml = "<robot name='snake'><link name='l0'/>";
  for (int i = 1; i <= n; ++i) {
    xml +=
        "<link name='l" + std::to_string(i) + "'/><joint name='j" + std::to_string(i) +
        "' type='revolute'><parent link='l" + std::to_string(i - 1) + "'/><child link='l" + std::to_string(i) +
        "'/><origin xyz='0 0 0.01'/><axis xyz='0 1 0'/><limit lower='-1' upper='1' velocity='1' effort='1'/></joint>";
  }
  xml += "</robot>";
  const auto model = RobotModel::fromUrdfString(xml, "snake", ".");
  EXPECT_EQ(model.variableCount(), n);
  const Chain chain(model, "l0", "l" + std::to_string(n));
  EXPECT_NEAR(chain.fk(Eigen::VectorXd::Zero(n)).translation().z(), 0.01 * n, 1e-9);
}

}  // namespace
}  // namespace kvp::kinematics
