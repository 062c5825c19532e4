#pragma once
// kvp_ros2: ROS 2 robots over plain DDS, without linking ROS (docs/ros2.md).
// A ROS 2 system is a DDS system with conventions: topic "/a/b" is DDS topic
// "rt/a/b", service "/s" the topics "rq/sRequest" and "rr/sReply" paired by
// the RTPS related-sample identity (rmw_fastrtps, ROS 2's default
// middleware), an action three services and two topics under
// "<action>/_action/"; types carry ROS 2's DDS names (api/ros2.idl) and no
// keys. This library speaks those on a kvp::dds::Participant:
//
//   RobotClient       kvp-server's side of one robot: reads its
//                     sensor_msgs/JointState, sends trajectories as
//                     control_msgs/FollowJointTrajectory goals (or on the
//                     controller's joint_trajectory topic when no action
//                     server is there), gripper commands as
//                     control_msgs/GripperCommand goals (or a
//                     std_msgs/Float64MultiArray topic), and reports their
//                     progress as KVP CommandStatus samples.
//   ControllerServer  a robot's side, as ros2_control's
//                     joint_state_broadcaster, joint_trajectory_controller
//                     and a gripper action controller offer it: for fake
//                     robots and tests.
//
// QoS as ROS 2's defaults: RELIABLE, VOLATILE, KEEP_LAST for commands,
// services and feedback; TRANSIENT_LOCAL, KEEP_LAST 1 for action status;
// joint states read BEST_EFFORT, so that both best-effort (sensor data) and
// reliable publishers match.
//
// Thread-safety: every method may be called from any thread; callbacks run
// on Fast DDS threads, one sample at a time per endpoint, and must return
// quickly. Errors: kvp::dds::DdsError when Fast DDS refuses an entity or a
// write; kvp::ValidationError for bad endpoint names.

#include <chrono>
#include <functional>
#include <memory>
#include <string>

#include "dds/dds.h"
#include "dds/types.h"

namespace kvp::ros2 {

// The DDS topic of ROS 2 topic `name` (absolute): "rt" + name.
std::string topicName(const std::string& name);
// The DDS topics of ROS 2 service `name` (absolute): "rq" + name + "Request"
// and "rr" + name + "Reply".
std::string requestTopic(const std::string& name);
std::string replyTopic(const std::string& name);

// How one robot is reached: absolute ROS 2 names (kvp::Ros2Names of the
// scene) and the rules for commands whose progress no action reports.
struct RobotEndpoints {
  std::string robot;                  // the KVP robot name (samples' `robot`)
  std::string joint_states;           // "/arm/joint_states"
  std::string trajectory_controller;  // "/arm/joint_trajectory_controller"
  std::string gripper_action;         // GripperCommand action, or ""
  std::string gripper_topic;          // Float64MultiArray topic, or ""
  double gripper_open = 0.04, gripper_closed = 0.0, gripper_max_effort = 10.0;
  // A trajectory sent on the topic (no action server) succeeds once the
  // joint state is within goal_tolerance of its last point, and fails if it
  // is not within goal_time_tolerance s after its end.
  double goal_tolerance = 0.02;      // rad (m)
  double goal_time_tolerance = 1.0;  // s
  // A gripper command on the topic counts as done after this (s).
  double gripper_settle = 0.3;
};

// The action and topic names of a robot's controllers.
std::string trajectoryTopic(const RobotEndpoints& e);   // <controller>/joint_trajectory
std::string trajectoryAction(const RobotEndpoints& e);  // <controller>/follow_joint_trajectory

class RobotClient {
 public:
  struct Callbacks {
    // Every JointState sample, as a KVP sample (robot = endpoints.robot;
    // stamp_ns from the header, 0 when the header has none).
    std::function<void(const dds::JointState&)> on_state;
    // Progress of the commands sent: ACCEPTED (the goal was accepted, or
    // the topic sample written), EXECUTING (with progress), SUCCEEDED,
    // FAILED (aborted or canceled, with the controller's error string),
    // REJECTED (the goal was not accepted, or no gripper is named).
    std::function<void(const dds::CommandStatus&)> on_status;
  };
  // @throws kvp::ValidationError (an endpoint name that is not an absolute
  //   ROS 2 name, a missing callback), kvp::dds::DdsError.
  RobotClient(dds::Participant& participant, RobotEndpoints endpoints, Callbacks callbacks);
  ~RobotClient();
  RobotClient(const RobotClient&) = delete;
  RobotClient& operator=(const RobotClient&) = delete;

  const RobotEndpoints& endpoints() const;

  // A FollowJointTrajectory goal when the controller's action server is
  // matched, else a JointTrajectory on its topic. Zero points: stop now
  // (every goal of the action is canceled and an empty trajectory, which
  // makes a joint_trajectory_controller hold its position, is published);
  // the stop itself is reported SUCCEEDED once sent.
  void sendTrajectory(const dds::JointTrajectory& trajectory);
  // A GripperCommand goal (position gripper_closed or gripper_open), or the
  // position on the gripper topic.
  void sendGripper(const dds::GripperCommand& command);

  // True once the robot's trajectory controller can be reached (the action
  // server's send_goal service, or a subscriber of its topic) and, if it
  // names a gripper action, the gripper's, within `timeout`.
  bool waitForController(std::chrono::milliseconds timeout) const;
  // Publishers of the joint states matched.
  int statePublishers() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

class ControllerServer {
 public:
  struct Callbacks {
    // A FollowJointTrajectory goal (command_id: its goal id in hex) or a
    // sample of the joint_trajectory topic (command_id "topic/<n>"); zero
    // points: stop (a cancel request, command_id "cancel/<n>", or an empty
    // topic sample). The answer comes through reportStatus: ACCEPTED or
    // REJECTED first for a goal.
    std::function<void(const dds::JointTrajectory&)> on_trajectory;
    // A GripperCommand goal (goal id in hex) or a gripper topic sample
    // ("topic/<n>"): close when its position is nearer gripper_closed.
    std::function<void(const dds::GripperCommand&)> on_gripper;
  };
  // @throws as RobotClient.
  ControllerServer(dds::Participant& participant, RobotEndpoints endpoints, Callbacks callbacks);
  ~ControllerServer();
  ControllerServer(const ControllerServer&) = delete;
  ControllerServer& operator=(const ControllerServer&) = delete;

  // A sensor_msgs/JointState on the joint states topic (stamped now when
  // stamp_ns is 0).
  void publishState(const dds::JointState& state);
  // The progress of goal `command_id`, in KVP's terms: ACCEPTED or REJECTED
  // answers its send_goal; EXECUTING goes into the status and, for a
  // trajectory, the feedback (desired.time_from_start = progress ×
  // duration); SUCCEEDED and FAILED end it (FAILED is CANCELED after a
  // cancel request, else ABORTED with `message` as the error string) and
  // answer its get_result. Ids that are not goals (topic samples) are
  // ignored.
  void reportStatus(const std::string& command_id, dds::CommandState state, double progress = 0.0,
                    const std::string& message = "");
  // True once a client's send_goal requests are matched (and its gripper's,
  // with a gripper action), within `timeout`.
  bool waitForClient(std::chrono::milliseconds timeout) const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace kvp::ros2
