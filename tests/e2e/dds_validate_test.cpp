// Validation of received DDS samples (client/dds/validate.h): each bad
// field is named in the message; well-formed samples pass.

#include <gtest/gtest.h>

#include <cmath>

#include "core/error.h"
#include "dds/validate.h"

namespace kvp::dds {
namespace {

std::string problem(const auto& sample) {
  try {
    validate(sample);
  } catch (const ValidationError& e) {
    return e.message();
  }
  return "";
}

JointTrajectory goodTrajectory() {
  JointTrajectory t{"arm", "c1", {"a", "b"}, {}};
  t.points.push_back({{0, 0}, {0, 0}, {0, 0}, 0.0});
  t.points.push_back({{1, 1}, {}, {}, 0.5});
  return t;
}

TEST(DdsValidate, JointState) {
  EXPECT_EQ(problem(JointState{"arm", {"a", "b"}, {0, 1}, {}, 1}), "");
  EXPECT_EQ(problem(JointState{"", {"a"}, {0}, {}, 1}), "JointState (no robot): robot: empty");
  EXPECT_EQ(problem(JointState{"arm", {"a", "a"}, {0, 1}, {}, 1}), "JointState arm: names[1]: 'a' twice");
  EXPECT_EQ(problem(JointState{"arm", {"a", "b"}, {0}, {}, 1}), "JointState arm: positions: 1 values for 2 joints");
  EXPECT_EQ(problem(JointState{"arm", {"a"}, {NAN}, {}, 1}), "JointState arm: positions[0]: not finite");
  EXPECT_EQ(problem(JointState{"arm", {"a"}, {0}, {1, 2}, 1}), "JointState arm: velocities: 2 values for 1 joints");
}

TEST(DdsValidate, JointTrajectory) {
  EXPECT_EQ(problem(goodTrajectory()), "");
  EXPECT_EQ(problem(JointTrajectory{"arm", "stop", {}, {}}), "") << "zero points: stop";
  JointTrajectory t = goodTrajectory();
  t.points[1].time_from_start = 0.0;
  EXPECT_EQ(problem(t), "JointTrajectory arm/c1: points[1].time_from_start: 0 does not follow 0");
  t = goodTrajectory();
  t.points[0].accelerations = {1};
  EXPECT_EQ(problem(t), "JointTrajectory arm/c1: points[0].accelerations: 1 values for 2 joints");
  t = goodTrajectory();
  t.points[0].time_from_start = -1;
  EXPECT_NE(problem(t).find("must be finite and >= 0"), std::string::npos);
  t = goodTrajectory();
  t.command_id = "";
  EXPECT_EQ(problem(t), "JointTrajectory arm/: command_id: empty");
  t = goodTrajectory();
  t.names = {};
  EXPECT_EQ(problem(t), "JointTrajectory arm/c1: names: empty");
}

TEST(DdsValidate, CommandsStatusesAndSensing) {
  EXPECT_EQ(problem(GripperCommand{"arm", "g", true}), "");
  EXPECT_EQ(problem(GripperCommand{"arm", "", true}), "GripperCommand arm/: command_id: empty");
  EXPECT_EQ(problem(CommandStatus{"arm", "c", CommandState::kExecuting, NAN, "", 0}),
            "CommandStatus arm/c: progress: not finite");
  EXPECT_EQ(problem(SenseRequest{"r1", ""}), "SenseRequest r1: fluent: empty");
  EXPECT_EQ(problem(SenseResult{"r1", "p(o)", "true", 1.5}), "SenseResult r1: confidence: 1.5 outside [0, 1]");
  EXPECT_EQ(problem(SenseResult{"r1", "p(o)", "true", 1.0}), "");
}

TEST(DdsValidate, Detections) {
  Detections d{"camera", {{"bottle0", "bottle", {0, 0, 1, 0, 0, 0, 1}, {{"isEmptyBottle", "true"}}, 0.9}}, 1};
  EXPECT_EQ(problem(d), "");
  d.objects[0].pose.qw = 0.5;
  EXPECT_EQ(problem(d), "Detections camera: objects[0].pose: quaternion norm 0.5, expected 1");
  d.objects[0].pose.qw = 1;
  d.objects[0].attributes[0].name = "";
  EXPECT_EQ(problem(d), "Detections camera: objects[0].attributes[0].name: empty");
  d.objects[0].attributes.clear();
  d.objects[0].object = "";
  EXPECT_EQ(problem(d), "Detections camera: objects[0].object: empty");
}

TEST(DdsValidate, NamesCountsAndTextsAreBounded) {
  const std::string longest(kMaxNameLength, 'r'), too_long(kMaxNameLength + 1, 'r');
  EXPECT_EQ(problem(JointState{longest, {"j"}, {0.0}, {}, 0}), "");
  const std::string state = problem(JointState{too_long, {"j"}, {0.0}, {}, 0});
  EXPECT_EQ(state, "JointState " + std::string(64, 'r') + "...: robot: 257 characters (at most 256)");
  EXPECT_EQ(problem(JointState{"arm", {too_long}, {0.0}, {}, 0}),
            "JointState arm: names[0]: 257 characters (at most 256)");
  JointState many{"arm", {}, {}, {}, 0};
  for (std::size_t i = 0; i <= kMaxJoints; ++i) {
    many.names.push_back("j" + std::to_string(i));
    many.positions.push_back(0.0);
  }
  EXPECT_EQ(problem(many), "JointState arm: names: 257 (at most 256)");
  // The message shows a long name cut to 64 characters.
  EXPECT_EQ(problem(GripperCommand{"arm", too_long, true}),
            "GripperCommand arm/" + std::string(64, 'r') + "...: command_id: 257 characters (at most 256)");
  EXPECT_NE(problem(CommandStatus{"arm", "c", CommandState::kFailed, 0.0, std::string(kMaxTextLength + 1, 'm'), 0})
                .find("message: 4097 characters (at most 4096)"),
            std::string::npos);
  EXPECT_NE(problem(SenseResult{"r1", "p(o)", std::string(kMaxTextLength + 1, 'v'), 1.0}).find("value: 4097"),
            std::string::npos);
  EXPECT_NE(problem(SenseRequest{"r1", std::string(kMaxTextLength + 1, 'f')}).find("fluent: 4097"), std::string::npos);

  Detections d{"camera", {}, 1};
  const Detection bottle{"bottle0", "bottle", {0, 0, 1, 0, 0, 0, 1}, {}, 0.9};
  d.objects = {bottle, bottle};
  EXPECT_EQ(problem(d), "Detections camera: objects[1].object: 'bottle0' twice");
  d.objects = {bottle};
  d.objects[0].object = too_long;
  EXPECT_EQ(problem(d), "Detections camera: objects[0].object: 257 characters (at most 256)");
  d.objects[0].object = "bottle0";
  d.objects[0].type = too_long;
  EXPECT_EQ(problem(d), "Detections camera: objects[0].type: 257 characters (at most 256)");
  d.objects[0].type = "bottle";
  for (std::size_t i = 0; i <= kMaxAttributes; ++i) d.objects[0].attributes.push_back({"a" + std::to_string(i), "1"});
  EXPECT_EQ(problem(d), "Detections camera: objects[0].attributes: 65 (at most 64)");
  d.objects[0].attributes = {{"isEmptyBottle", std::string(kMaxTextLength + 1, 't')}};
  EXPECT_EQ(problem(d), "Detections camera: objects[0].attributes[0].value: 4097 characters (at most 4096)");
  d.objects.clear();
  for (std::size_t i = 0; i <= kMaxDetected; ++i) {
    d.objects.push_back(bottle);
    d.objects.back().object = "o" + std::to_string(i);
  }
  EXPECT_EQ(problem(d), "Detections camera: objects: 1025 (at most 1024)");
  d.objects.pop_back();
  EXPECT_EQ(problem(d), "");
  d.objects.clear();
  d.sensor = too_long;
  EXPECT_EQ(problem(d), "Detections " + std::string(64, 'r') + "...: sensor: 257 characters (at most 256)");
}

}  // namespace
}  // namespace kvp::dds
