// ROS 2 names (core/ros2_name.h): ROS 2's rules with the reason, and names
// resolved in a namespace.

#include "core/ros2_name.h"

#include <gtest/gtest.h>

namespace kvp {
namespace {

TEST(Ros2Name, ValidNames) {
  for (const char* name : {"/", "/arm", "/arm/joint_states", "joint_states", "a/b_c/d9", "_private", "/cell_1/left"})
    EXPECT_EQ(ros2NameProblem(name), std::nullopt) << name;
  EXPECT_EQ(ros2NameProblem("/arm", true), std::nullopt);
}

TEST(Ros2Name, EachRuleSaysWhy) {
  auto problem = [](const std::string& name, bool absolute = false) {
    return ros2NameProblem(name, absolute).value_or("(none)");
  };
  EXPECT_EQ(problem(""), "empty");
  EXPECT_EQ(problem("arm", true), "not absolute (it must start with '/')");
  EXPECT_EQ(problem("/arm/"), "ends with '/'");
  EXPECT_EQ(problem("/arm//x"), "has an empty token ('//')");
  EXPECT_EQ(problem("/arm__x"), "has '__' (reserved by ROS 2)");
  EXPECT_EQ(problem("/arm-1"), "has '-' at 4 (letters, digits, '_' and '/' only)");
  EXPECT_EQ(problem("/arm/2nd"), "has a token starting with a digit at 5");
  EXPECT_EQ(problem(std::string(256, 'a')), "longer than 255 characters");
}

TEST(Ros2Name, RelativeNamesResolveInTheNamespace) {
  EXPECT_EQ(ros2Resolve("/left", "joint_states"), "/left/joint_states");
  EXPECT_EQ(ros2Resolve("/", "joint_states"), "/joint_states");
  EXPECT_EQ(ros2Resolve("/left", "/joint_states"), "/joint_states");
  EXPECT_EQ(ros2Resolve("/cell/left", "a/b"), "/cell/left/a/b");
}

}  // namespace
}  // namespace kvp
