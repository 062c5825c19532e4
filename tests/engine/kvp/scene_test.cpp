// kvp::Scene: loading the bartender scene, every kind of scene error with its
// JSON path and offending value, and paths resolved against the scene file.

#include "kvp/scene.h"

#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "kvp/scene_edit.h"
#include "test_util.h"

namespace kvp {
namespace {

using nlohmann::json;
using test::bartenderDir;
using test::bartenderScene;
using test::expectValidation;

json bartenderJson() { return json::parse(test::readFile(bartenderScene())); }

Scene load(const json& j, const SceneOptions& options = {}) {
  return Scene::fromJson(j.dump(2), "scene.json", bartenderDir(), options);
}

TEST(Scene, LoadsTheBartenderScene) {
  Scene s = Scene::fromFile(bartenderScene());
  json raw = bartenderJson();
  EXPECT_EQ(s.name(), "bartender");
  EXPECT_EQ(s.version(), 1u);
  ASSERT_EQ(s.robots().size(), raw["robots"].size());
  ASSERT_EQ(s.locations().size(), raw["locations"].size());
  ASSERT_EQ(s.objects().size(), raw["objects"].size());
  EXPECT_GE(s.locations().size(), 6u);
  for (std::size_t i = 0; i < s.robots().size(); ++i) {
    const RobotDecl& r = s.robots()[i];
    ASSERT_TRUE(r.model);
    EXPECT_EQ(r.model->variableCount(), 6);
    ASSERT_EQ(r.home_q.size(), 6);
    for (const auto& [joint, value] : raw["robots"][i]["home"].items()) {
      int var = r.model->joint(r.model->findJoint(joint)).variable;
      EXPECT_DOUBLE_EQ(r.home_q[var], value.get<double>()) << joint;
    }
    auto p = raw["robots"][i]["base_pose"]["position"];
    EXPECT_DOUBLE_EQ(r.base_pose.translation().x(), p[0].get<double>());
    EXPECT_EQ(r.urdf, bartenderDir() + "/arm.urdf");
    ASSERT_EQ(r.manipulators.size(), 1u);
    EXPECT_EQ(r.manipulators[0].tool_link, raw["robots"][i]["manipulators"][0]["tool_link"].get<std::string>());
  }
  // Objects: "at" gives the location and, by default, its placement pose.
  for (std::size_t i = 0; i < s.objects().size(); ++i) {
    const SceneObject& o = s.objects()[i];
    ASSERT_GE(o.location, 0) << o.name;
    EXPECT_EQ(s.locations()[static_cast<std::size_t>(o.location)].name, raw["objects"][i]["at"].get<std::string>());
    EXPECT_TRUE(o.pose.isApprox(s.locations()[static_cast<std::size_t>(o.location)].pose));
    EXPECT_EQ(o.attributes.size(), raw["objects"][i].value("attributes", json::object()).size());
  }
  int rack = s.findLocation("dishwasher");
  ASSERT_GE(rack, 0);
  EXPECT_TRUE(s.locations()[static_cast<std::size_t>(rack)].rack);
  ASSERT_EQ(s.objectTypes().size(), 1u);
  ASSERT_EQ(s.objectTypes()[0].shapes.size(), 1u);
  EXPECT_EQ(s.objectTypes()[0].shapes[0].kind, Shape::Kind::kMesh);
  EXPECT_EQ(s.objectTypes()[0].shapes[0].mesh, bartenderDir() + "/meshes/bottle.obj");
  ASSERT_EQ(s.sensors().size(), 1u);
  EXPECT_DOUBLE_EQ(s.sensors()[0].fov_x, raw["sensors"][0]["fov"][0].get<double>());
  EXPECT_DOUBLE_EQ(s.sensors()[0].far, raw["sensors"][0]["range"][1].get<double>());
  // The camera's quaternion [1, 0, 0, 0] turns its +z (the view direction) to world -z.
  EXPECT_TRUE((s.sensors()[0].pose.linear() * Vec3::UnitZ()).isApprox(-Vec3::UnitZ()));
}

TEST(Scene, WithoutRobotsLoadsNoUrdf) {
  SceneOptions o;
  o.load_robots = false;
  Scene s = Scene::fromFile(bartenderScene(), o);
  ASSERT_FALSE(s.robots().empty());
  EXPECT_FALSE(s.robots()[0].model);
  EXPECT_EQ(s.robots()[0].home_q.size(), 0);
}

TEST(Scene, OrientationIsAUnitQuaternionInXyzwOrder) {
  json j = bartenderJson();
  double h = std::sqrt(0.5);
  j["locations"][0]["pose"]["orientation"] = {0.0, 0.0, h, h};  // 90 degrees about z
  Scene s = load(j);
  Vec3 x = s.locations()[0].pose.linear() * Vec3::UnitX();
  EXPECT_NEAR(x.y(), 1.0, 1e-12);
  // Within the tolerance the quaternion is normalised.
  j["locations"][0]["pose"]["orientation"] = {0.0, 0.0, 0.0, 1.0 + 0.5 * Scene::kQuaternionTolerance};
  Scene t = load(j);
  EXPECT_NEAR((t.locations()[0].pose.linear() - Eigen::Matrix3d::Identity()).norm(), 0.0, 1e-12);
}

// One entry per kind of mistake: the change, the JSON path the error must
// name, and a piece of the message that shows the offending value.
struct BadCase {
  const char* label;
  std::function<void(json&)> change;
  const char* path;
  const char* needle;
};

TEST(Scene, EveryMistakeNamesItsPathAndValue) {
  double h = std::sqrt(0.5);
  std::vector<BadCase> cases = {
      {"position too short",
       [](json& j) {
         j["objects"][0]["pose"] = {{"position", {1.0, 2.0}}};
       },
       "objects[0].pose.position", "expected 3 numbers, got 2"},
      {"orientation too long",
       [](json& j) {
         j["locations"][1]["pose"]["orientation"] = {0, 0, 0, 1, 0};
       },
       "locations[1].pose.orientation", "expected 4 numbers, got 5"},
      {"not a unit quaternion",
       [](json& j) {
         j["locations"][2]["pose"]["orientation"] = {0, 0, 0, 2};
       },
       "locations[2].pose.orientation", "norm 2"},
      {"nearly unit, beyond tolerance",
       [h](json& j) {
         j["locations"][2]["pose"]["orientation"] = {0, 0, h, h + 1e-4};
       },
       "locations[2].pose.orientation", "expected 1"},
      {"a string for a number", [](json& j) { j["locations"][0]["pose"]["position"][1] = "x"; },
       "locations[0].pose.position[1]", "expected a number, got a string \"x\""},
      {"pose not an object", [](json& j) { j["robots"][1]["base_pose"] = {0, 0, 0, 0, 0, 0, 1}; },
       "robots[1].base_pose", "expected an object, got [0,0,0,0,0,0,1]"},
      {"unknown top-level field", [](json& j) { j["colour"] = "red"; }, "colour", "unknown field 'colour'"},
      {"unknown location field", [](json& j) { j["locations"][3]["size"] = 1; }, "locations[3].size",
       "unknown field 'size'"},
      {"unknown pose field", [](json& j) { j["locations"][3]["pose"]["rotation"] = 1; }, "locations[3].pose.rotation",
       "unknown field 'rotation'"},
      {"unknown gripper field", [](json& j) { j["robots"][0]["manipulators"][0]["gripper"]["force"] = 20; },
       "robots[0].manipulators[0].gripper.force", "unknown field 'force'"},
      {"missing field", [](json& j) { j["robots"][0].erase("name"); }, "robots[0]", "missing required field 'name'"},
      {"missing document name", [](json& j) { j.erase("name"); }, "(document)", "missing required field 'name'"},
      {"list not an array", [](json& j) { j["objects"] = json::object(); }, "objects", "expected an array, got {}"},
      {"unusable name", [](json& j) { j["objects"][0]["name"] = "bottle 0"; }, "objects[0].name", "'bottle 0'"},
      {"unknown object type", [](json& j) { j["objects"][1]["type"] = "cup"; }, "objects[1].type",
       "unknown object type 'cup'"},
      {"unknown location", [](json& j) { j["objects"][2]["at"] = "nowhere"; }, "objects[2].at",
       "unknown location 'nowhere'"},
      {"neither at nor pose", [](json& j) { j["objects"][0].erase("at"); }, "objects[0]", "needs 'at'"},
      {"pose away from at",
       [](json& j) {
         j["objects"][0]["pose"] = j["locations"][j["objects"][0]["at"] == "far_left" ? 0 : 1]["pose"];
         j["objects"][0]["pose"]["position"][0] = j["objects"][0]["pose"]["position"][0].get<double>() + 0.5;
       },
       "objects[0].pose", "m from location"},
      {"duplicate planning name", [](json& j) { j["objects"][1]["name"] = j["locations"][0]["name"]; },
       "objects[1].name", "duplicate planning name"},
      {"duplicate robot", [](json& j) { j["robots"][1]["name"] = j["robots"][0]["name"]; }, "robots[1].name",
       "duplicate name"},
      {"two objects at one place", [](json& j) { j["objects"][1]["at"] = j["objects"][0]["at"]; }, "objects[1]",
       "both stand at location"},
      {"attribute not boolean",
       [](json& j) {
         j["objects"][0]["attributes"] = {{"isEmptyBottle", 1}};
       },
       "objects[0].attributes.isEmptyBottle", "expected true or false, got 1"},
      {"mesh missing", [](json& j) { j["object_types"][0]["shapes"][0]["mesh"] = "meshes/missing.obj"; },
       "object_types[0].shapes[0].mesh", "no such file 'meshes/missing.obj'"},
      {"two shape kinds", [](json& j) { j["object_types"][0]["shapes"][0]["sphere"] = 0.1; },
       "object_types[0].shapes[0]", "exactly one of"},
      {"no shapes", [](json& j) { j["obstacles"][0]["shapes"] = json::array(); }, "obstacles[0].shapes",
       "non-empty array"},
      {"negative box edge",
       [](json& j) {
         j["obstacles"][0]["shapes"][0] = {{"box", {1.0, -0.5, 1.0}}};
       },
       "obstacles[0].shapes[0].box[1]", "-0.5"},
      {"cylinder without radius",
       [](json& j) {
         j["obstacles"][0]["shapes"][0] = {{"cylinder", {{"length", 1.0}}}};
       },
       "obstacles[0].shapes[0].cylinder", "missing required field 'radius'"},
      {"scale on a box",
       [](json& j) {
         j["obstacles"][0]["shapes"][0]["scale"] = {1, 1, 1};
       },
       "obstacles[0].shapes[0].scale", "meshes only"},
      {"zero grasp axis",
       [](json& j) {
         j["object_types"][0]["grasp"]["axis"] = {0, 0, 0};
       },
       "object_types[0].grasp.axis", "non-zero"},
      {"negative standoff", [](json& j) { j["object_types"][0]["grasp"]["standoff"] = -0.01; },
       "object_types[0].grasp.standoff", "-0.01"},
      {"field of view too wide",
       [](json& j) {
         j["sensors"][0]["fov"] = {4.0, 1.0};
       },
       "sensors[0].fov[0]", "4 rad is outside (0, pi)"},
      {"far before near",
       [](json& j) {
         j["sensors"][0]["range"] = {1.0, 0.5};
       },
       "sensors[0].range[1]", "far distance 0.5"},
      {"intrinsics that disagree with the field of view",
       [](json& j) {
         j["sensors"][0]["intrinsics"] = {{"width", 640}, {"height", 480}, {"fx", 100.0},
                                          {"fy", 350.0},  {"cx", 319.5},   {"cy", 239.5}};
       },
       "sensors[0].intrinsics.fx", "field of view"},
      {"depth units of more than a metre",
       [](json& j) {
         j["sensors"][0]["intrinsics"] = {{"width", 640}, {"height", 480}, {"fx", 300.0},       {"fy", 300.0},
                                          {"cx", 319.5},  {"cy", 239.5},   {"depth_scale", 5.0}};
       },
       "sensors[0].intrinsics.depth_scale", "more than 1"},
      {"intrinsics without a width",
       [](json& j) {
         j["sensors"][0]["intrinsics"] = {{"height", 480}, {"fx", 300.0}, {"fy", 300.0}, {"cx", 319.5}, {"cy", 239.5}};
       },
       "sensors[0].intrinsics", "width"},
      {"urdf missing", [](json& j) { j["robots"][1]["urdf"] = "robots/none.urdf"; }, "robots[1].urdf",
       "no such file 'robots/none.urdf'"},
      {"unknown base link", [](json& j) { j["robots"][0]["manipulators"][0]["base_link"] = "torso"; },
       "robots[0].manipulators[0].base_link", "no link 'torso'"},
      {"tool link is the base", [](json& j) { j["robots"][0]["manipulators"][0]["tool_link"] = "base_link"; },
       "robots[0].manipulators[0].tool_link", "no moving joint"},
      {"unknown home joint", [](json& j) { j["robots"][0]["home"]["elbw"] = 0.0; }, "robots[0].home.elbw",
       "no joint 'elbw'"},
      {"home outside limits", [](json& j) { j["robots"][1]["home"]["elbow"] = 7.0; }, "robots[1].home.elbow",
       "home value 7 is outside"},
      {"fixed home joint", [](json& j) { j["robots"][1]["home"]["gripper_tcp"] = 0.0; }, "robots[1].home.gripper_tcp",
       "not actuated"},
      {"closing axis not orthogonal",
       [](json& j) {
         j["robots"][0]["manipulators"][0]["gripper"]["closing_axis"] = {0, 1, 1};
       },
       "robots[0].manipulators[0].gripper.closing_axis", "orthogonal"},
      {"no manipulators", [](json& j) { j["robots"][0]["manipulators"] = json::array(); }, "robots[0].manipulators",
       "non-empty array of manipulators"},
      // Coordinates and sizes are bounded (Scene::kMaxCoordinate): an
      // obstacle at z = 1e308 corrupted the collision tree.
      {"obstacle far away", [](json& j) { j["obstacles"][0]["pose"]["position"][2] = 1e308; },
       "obstacles[0].pose.position[2]", "1e+308 is beyond the scene's bound (|value| <= 10000 m"},
      {"location far away", [](json& j) { j["locations"][0]["pose"]["position"][0] = -2e4; },
       "locations[0].pose.position[0]", "-20000 is beyond"},
      {"robot far away", [](json& j) { j["robots"][1]["base_pose"]["position"][1] = 1e300; },
       "robots[1].base_pose.position[1]", "is beyond"},
      {"shape origin far away",
       [](json& j) {
         j["obstacles"][0]["shapes"][0]["origin"] = {{"position", {0, 0, 1e10}}};
       },
       "obstacles[0].shapes[0].origin.position[2]", "is beyond"},
      {"huge box",
       [](json& j) {
         j["obstacles"][0]["shapes"][0] = {{"box", {1.0, 1e5, 1.0}}};
       },
       "obstacles[0].shapes[0].box[1]", "100000 is beyond"},
      {"huge sphere",
       [](json& j) {
         j["obstacles"][0]["shapes"][0] = {{"sphere", 1e300}};
       },
       "obstacles[0].shapes[0].sphere", "is beyond"},
      {"huge cylinder",
       [](json& j) {
         j["obstacles"][0]["shapes"][0] = {{"cylinder", {{"radius", 0.1}, {"length", 1e7}}}};
       },
       "obstacles[0].shapes[0].cylinder.length", "is beyond"},
      {"huge mesh scale",
       [](json& j) {
         j["object_types"][0]["shapes"][0]["scale"] = {1.0, 1.0, 1e6};
       },
       "object_types[0].shapes[0].scale[2]", "is beyond"},
      {"huge standoff", [](json& j) { j["object_types"][0]["grasp"]["standoff"] = 1e9; },
       "object_types[0].grasp.standoff", "is beyond"},
      {"huge grasp axis",
       [](json& j) {
         j["object_types"][0]["grasp"]["axis"] = {1e308, 1e308, 0};
       },
       "object_types[0].grasp.axis[0]", "is beyond"},
      {"huge gripper", [](json& j) { j["robots"][0]["manipulators"][0]["gripper"]["max_opening"] = 1e20; },
       "robots[0].manipulators[0].gripper.max_opening", "is beyond"},
      {"huge sensor range",
       [](json& j) {
         j["sensors"][0]["range"] = {0.1, 1e9};
       },
       "sensors[0].range[1]", "is beyond"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.label);
    json j = bartenderJson();
    c.change(j);
    expectValidation([&] { load(j); }, c.path, c.needle);
  }
}

TEST(Scene, ErrorTextIsFileThenPathThenMessage) {
  json j = bartenderJson();
  j["objects"][0]["pose"] = {{"position", {1.0, 2.0, 3.0, 4.0, 5.0, 6.0}}};
  try {
    load(j);
    FAIL() << "no error";
  } catch (const ValidationError& e) {
    EXPECT_EQ(e.where().file, "scene.json");
    EXPECT_EQ(std::string(e.what()),
              "scene.json: objects[0].pose.position: expected 3 numbers, got 6: [1.0,2.0,3.0,4.0,5.0,6.0]");
  }
}

TEST(Scene, MalformedJsonIsAParseErrorWithLineAndColumn) {
  try {
    Scene::fromJson("{\n  \"name\": \"x\",\n  \"objects\": [ }\n", "bad.json", bartenderDir());
    FAIL() << "no error";
  } catch (const ParseError& e) {
    EXPECT_EQ(e.where().file, "bad.json");
    EXPECT_EQ(e.where().line, 3);
    EXPECT_GT(e.where().column, 1);
  }
  EXPECT_THROW(Scene::fromFile(bartenderDir() + "/no_such_scene.json"), NotFoundError);
}

// Hostile JSON text: 100,000 nested brackets as a field's value crashed the
// reader (a stack overflow in nlohmann's dump, quoting the value in the
// error); a number beyond double range was nlohmann's out_of_range. Both are
// ParseErrors with their place.
TEST(Scene, HostileJsonIsAParseErrorWithItsPlace) {
  const std::string deep(100000, '[');
  for (const std::string& field : {std::string("name"), std::string("objects"), std::string("colour")}) {
    SCOPED_TRACE(field);
    const std::string text = "{\"" + field + "\": " + deep + std::string(100000, ']') + "}";
    try {
      Scene::fromJson(text, "deep.json", bartenderDir());
      FAIL() << "no error";
    } catch (const ParseError& e) {
      EXPECT_EQ(e.where().file, "deep.json");
      EXPECT_EQ(e.where().line, 1);
      EXPECT_NE(e.message().find("nested more than 100 levels deep"), std::string::npos) << e.message();
      EXPECT_EQ(e.where().path.rfind(field + "[0]", 0), 0u) << e.where().path;
    }
  }
  json j = bartenderJson();
  j["objects"][0]["pose"] = {{"position", {0.0, 0.0, 12345.5}}};
  std::string text = j.dump();
  text.replace(text.find("12345.5"), 7, "1e400");
  try {
    Scene::fromJson(text, "big.json", bartenderDir());
    FAIL() << "no error";
  } catch (const ParseError& e) {
    EXPECT_EQ(e.where().file, "big.json");
    EXPECT_EQ(e.where().path, "objects[0].pose.position[2]");
    EXPECT_NE(e.message().find("number 1e400 is out of range"), std::string::npos) << e.message();
  }
}

// Poses that do not come from scene JSON (detections, library callers) are
// bounded the same way.
TEST(Scene, EditsRefuseAbsurdPoses) {
  Scene s = Scene::fromFile(bartenderScene(), SceneOptions::withoutRobots());
  const std::string name = s.objects()[0].name;
  Pose far = s.objects()[0].pose;
  far.translation().z() = 1e308;
  expectValidation([&] { withObjectPose(s, name, far); }, "pose.position[2]", "1e+308 is beyond the scene's bound");
  Pose nan = s.objects()[0].pose;
  nan.translation().x() = std::nan("");
  expectValidation([&] { withObjectPose(s, name, nan); }, "pose", "not finite");
  ObjectSpec spec;
  spec.name = "extra";
  spec.type = s.objectTypes()[0].name;
  spec.pose = far;
  expectValidation([&] { withObject(s, spec); }, "pose.position[2]", "is beyond");
}

TEST(Scene, PathsResolveAgainstTheSceneFile) {
  // A scene in one folder referring to a mesh and the arm elsewhere by relative paths.
  auto root = test::freshDir("paths");
  std::filesystem::create_directories(root / "scenes" / "here");
  std::filesystem::create_directories(root / "models" / "meshes");
  std::filesystem::copy_file(bartenderDir() + "/meshes/bottle.obj", root / "models" / "meshes" / "thing.obj");
  std::filesystem::copy(bartenderDir(), root / "arm", std::filesystem::copy_options::recursive);
  json j = bartenderJson();
  j["object_types"][0]["shapes"][0]["mesh"] = "../../models/meshes/thing.obj";
  for (auto& r : j["robots"]) r["urdf"] = "../../arm/arm.urdf";
  auto file = root / "scenes" / "here" / "scene.json";
  std::ofstream(file) << j.dump(2);
  Scene s = Scene::fromFile(file.string());
  EXPECT_EQ(s.objectTypes()[0].shapes[0].mesh, (root / "models" / "meshes" / "thing.obj").string());
  EXPECT_EQ(s.objectTypes()[0].shapes[0].mesh_as_written, "../../models/meshes/thing.obj");
  EXPECT_EQ(s.robots()[0].urdf, (root / "arm" / "arm.urdf").string());
  // The URDF's own mesh paths resolve against the URDF's folder.
  const auto& link1 = s.robots()[0].model->link(s.robots()[0].model->findLink("link1"));
  ASSERT_EQ(link1.collision.size(), 1u);
  EXPECT_EQ(link1.collision[0].mesh_file, (root / "arm" / "meshes" / "link1.obj").string());
  // The same text read as if it lived in the bartender folder finds nothing.
  expectValidation([&] { Scene::fromJson(j.dump(), "scene.json", bartenderDir()); }, "robots[0].urdf",
                   "no such file '../../arm/arm.urdf'");
  std::filesystem::remove_all(root);
}

TEST(Scene, SnapshotsAreValuesWithVersions) {
  Scene s = Scene::fromFile(bartenderScene());
  int free_location = -1;
  for (std::size_t l = 0; l < s.locations().size(); ++l) {
    bool taken = false;
    for (const auto& o : s.objects()) taken = taken || o.location == static_cast<int>(l);
    if (!taken && !s.locations()[l].rack) free_location = static_cast<int>(l);
  }
  ASSERT_GE(free_location, 0);
  const std::string& where = s.locations()[static_cast<std::size_t>(free_location)].name;
  Scene t = s.withObjectAt(s.objects()[0].name, where);
  EXPECT_EQ(t.version(), s.version() + 1);
  EXPECT_EQ(t.objects()[0].location, free_location);
  EXPECT_TRUE(t.objects()[0].pose.isApprox(s.locations()[static_cast<std::size_t>(free_location)].pose));
  EXPECT_NE(s.objects()[0].location, free_location);  // the original is unchanged
  EXPECT_EQ(s.version(), 1u);
  EXPECT_THROW(s.withObjectAt("no_such_object", where), NotFoundError);
  // Onto a taken spot: refused.
  EXPECT_THROW(t.withObjectAt(t.objects()[1].name, where), ValidationError);
}

TEST(Scene, ManipulatorsAndGraspsForTheExternLibrary) {
  Scene s = Scene::fromFile(bartenderScene());
  const RobotDecl& r = s.robots()[1];
  const ManipulatorDecl& m = r.manipulators[0];
  kinematics::Manipulator arm = makeManipulator(r, m);
  EXPECT_EQ(arm.name, m.name);
  EXPECT_EQ(arm.chain.dof(), 6);
  // The base link is the URDF root here: the base pose is the robot's.
  EXPECT_TRUE(arm.base_pose.isApprox(r.base_pose));
  // The tool at home, in the world, is the robot's base pose times chain FK.
  Eigen::VectorXd q = arm.chain.fromModel(r.home_q);
  EXPECT_TRUE(arm.toolInWorld(q).isApprox(r.base_pose * arm.chain.fk(q)));
  const ObjectType& bottle = s.objectTypes()[0];
  kinematics::GraspOptions g = graspOptions(bottle, m.gripper);
  EXPECT_DOUBLE_EQ(g.height, bottle.grasp.height);
  EXPECT_TRUE(g.closing_axis.isApprox(m.gripper.closing_axis));
  // graspFrame turns the object's z onto the grasp axis.
  ObjectType lying = bottle;
  lying.grasp.axis = Vec3::UnitX();
  Pose p = Pose::Identity();
  p.translation() = Vec3(1, 2, 3);
  Pose f = graspFrame(p, lying);
  EXPECT_TRUE((f.linear() * Vec3::UnitZ()).isApprox(Vec3::UnitX()));
  EXPECT_TRUE(f.translation().isApprox(p.translation()));
  EXPECT_TRUE(graspFrame(p, bottle).isApprox(p));
  // Without models there is nothing to build.
  SceneOptions o;
  o.load_robots = false;
  Scene bare = Scene::fromFile(bartenderScene(), o);
  EXPECT_THROW(makeManipulator(bare.robots()[0], bare.robots()[0].manipulators[0]), ValidationError);
}

// How a robot is reached in the ros2 DDS profile: defaults from its name,
// relative names in the namespace, absolute ones kept, written back by
// sceneToJson, and bad names refused with their path.
TEST(Scene, Ros2NamesDefaultResolveAndRoundTrip) {
  SceneOptions no_robots;
  no_robots.load_robots = false;
  Scene plain = load(bartenderJson(), no_robots);
  const Ros2Names& d = plain.robots()[0].ros2;
  EXPECT_FALSE(d.written);
  EXPECT_EQ(d.ns, "/arm_left");
  EXPECT_EQ(d.joint_states, "/arm_left/joint_states");
  EXPECT_EQ(d.trajectory_controller, "/arm_left/joint_trajectory_controller");
  EXPECT_EQ(d.gripper_action, "/arm_left/gripper_controller/gripper_cmd");
  EXPECT_TRUE(d.gripper_topic.empty());
  EXPECT_FALSE(sceneToJson(plain)["robots"][0].contains("ros2"));

  json j = bartenderJson();
  j["robots"][0]["ros2"] = {{"namespace", "/cell1/left"},
                            {"joint_states", "/joint_states"},
                            {"trajectory_controller", "arm_controller"},
                            {"gripper", {{"topic", "hand/commands"}, {"open", 0.08}, {"closed", 0.01}}}};
  Scene s = load(j, no_robots);
  const Ros2Names& n = s.robots()[0].ros2;
  EXPECT_TRUE(n.written);
  EXPECT_EQ(n.joint_states, "/joint_states");  // absolute: kept
  EXPECT_EQ(n.trajectory_controller, "/cell1/left/arm_controller");
  EXPECT_TRUE(n.gripper_action.empty());
  EXPECT_EQ(n.gripper_topic, "/cell1/left/hand/commands");
  EXPECT_DOUBLE_EQ(n.gripper_open, 0.08);
  EXPECT_DOUBLE_EQ(n.gripper_closed, 0.01);
  // Written back, read again: the same names.
  Scene again = Scene::fromJson(sceneToJson(s).dump(), "scene.json", bartenderDir(), no_robots);
  EXPECT_EQ(again.robots()[0].ros2.trajectory_controller, n.trajectory_controller);
  EXPECT_EQ(again.robots()[0].ros2.gripper_topic, n.gripper_topic);
  EXPECT_DOUBLE_EQ(again.robots()[0].ros2.gripper_open, 0.08);

  auto bad = [&](const json& ros2, const std::string& path, const std::string& needle) {
    json b = bartenderJson();
    b["robots"][1]["ros2"] = ros2;
    expectValidation([&] { load(b, no_robots); }, path, needle);
  };
  bad({{"namespace", "cell1"}}, "robots[1].ros2.namespace", "not absolute");
  bad({{"joint_states", "joint-states"}}, "robots[1].ros2.joint_states", "has '-' at 5");
  bad({{"trajectory_controller", "arm//controller"}}, "robots[1].ros2.trajectory_controller", "empty token");
  bad({{"trajectory_controller", "1arm"}}, "robots[1].ros2.trajectory_controller", "starting with a digit");
  bad({{"gripper", {{"action", "a"}, {"topic", "b"}}}}, "robots[1].ros2.gripper", "not both");
  bad({{"gripper", {{"max_effort", -1}}}}, "robots[1].ros2.gripper.max_effort", "expected a number >= 0");
  bad({{"nickname", "x"}}, "robots[1].ros2.nickname", "unknown field");
}

}  // namespace
}  // namespace kvp
