#pragma once
// The Fast DDS plumbing of kvp_ros2 (ros2.h): writers and readers of the ROS
// 2 wire types (api/ros2.idl) on ROS 2's topic names and QoS, with the RTPS
// sample identities that pair service requests and replies, and the
// conversions to and from KVP's samples. Internal to client/ros2.

#include <fastdds/rtps/common/WriteParams.h>
#include <fastdds/dds/core/status/PublicationMatchedStatus.hpp>
#include <fastdds/dds/core/status/SubscriptionMatchedStatus.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>

#include "dds/participant_impl.h"
#include "dds/types.h"
#include "kvp_ros2_idl/ros2.h"
#include "kvp_ros2_idl/ros2PubSubTypes.h"

namespace kvp::ros2::wire {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::rtps::SampleIdentity;

// ROS 2's QoS profiles, as KVP uses them:
//   kCommand  RELIABLE, VOLATILE, KEEP_LAST (topics, services, feedback)
//   kSensor   BEST_EFFORT, VOLATILE, KEEP_LAST (joint state readers: they
//             match reliable and best-effort writers alike)
//   kStatus   RELIABLE, TRANSIENT_LOCAL, KEEP_LAST 1 (action status)
enum class Qos { kCommand, kSensor, kStatus };

// One writer of wire type W (fastddsgen type, PubSubType S) on a DDS topic.
template <class W, class S>
class Out : public fdds::DataWriterListener {
 public:
  Out(dds::Participant::Impl& participant, const std::string& topic, Qos qos, int depth = 64);
  ~Out() override;
  Out(const Out&) = delete;
  Out& operator=(const Out&) = delete;

  // Writes `sample` (with the related sample identity of a reply); returns
  // the identity the sample was written with. @throws DdsError.
  // A request names `reply_reader`, the reader its reply is for.
  SampleIdentity write(W& sample, const SampleIdentity* related = nullptr,
                       std::optional<eprosima::fastrtps::rtps::GUID_t> reply_reader = std::nullopt);
  int matched() const { return matched_.load(); }
  eprosima::fastrtps::rtps::GUID_t guid() const { return writer_->guid(); }
  // Waits until reader `reader` is matched (any reader, for an unknown
  // GUID); false on timeout. A reply written before its client's reader is
  // matched would be lost (the writer is VOLATILE): discovery is not
  // symmetric in time, so a request may arrive first.
  bool waitForReader(const eprosima::fastrtps::rtps::GUID_t& reader, std::chrono::milliseconds timeout) const;
  void on_publication_matched(fdds::DataWriter*, const fdds::PublicationMatchedStatus& info) override;

 private:
  dds::Participant::Impl& participant_;
  std::string topic_;
  fdds::DataWriter* writer_ = nullptr;
  std::atomic<int> matched_{0};
  std::mutex mutex_;  // one write at a time
  mutable std::mutex readers_mutex_;
  std::set<eprosima::fastrtps::rtps::GUID_t> readers_;  // matched readers
};

// One reader of wire type W on a DDS topic; `callback` gets each valid
// sample with its SampleInfo, one at a time (it must not throw: an exception
// loses that sample only).
template <class W, class S>
class In : public fdds::DataReaderListener {
 public:
  using Callback = std::function<void(const W&, const fdds::SampleInfo&)>;
  In(dds::Participant::Impl& participant, const std::string& topic, Qos qos, Callback callback, int depth = 64);
  ~In() override;
  In(const In&) = delete;
  In& operator=(const In&) = delete;

  int matched() const { return matched_.load(); }
  eprosima::fastrtps::rtps::GUID_t guid() const { return reader_->guid(); }
  // No callback after this returns (one running is waited for): call it on
  // every reader of an owner before the owner's parts go.
  void close();
  void on_subscription_matched(fdds::DataReader*, const fdds::SubscriptionMatchedStatus& info) override {
    matched_.store(info.current_count);
  }
  void on_data_available(fdds::DataReader* reader) override;

 private:
  dds::Participant::Impl& participant_;
  Callback callback_;
  fdds::DataReader* reader_ = nullptr;
  std::atomic<int> matched_{0};
  // Held while a callback runs (recursive: a callback's own write may be
  // delivered back within the process, in its thread).
  std::recursive_mutex callback_mutex_;
  bool closed_ = false;
};

// --- the wire types, by ROS 2 package ----------------------------------------
namespace msg {
using Time = builtin_interfaces::msg::Time;
using Duration = builtin_interfaces::msg::Duration;
using JointState = sensor_msgs::msg::JointState;
using JointTrajectory = trajectory_msgs::msg::JointTrajectory;
using JointTrajectoryPoint = trajectory_msgs::msg::JointTrajectoryPoint;
using Float64MultiArray = std_msgs::msg::Float64MultiArray;
using UUID = unique_identifier_msgs::msg::UUID;
using GoalInfo = action_msgs::msg::GoalInfo;
using GoalStatus = action_msgs::msg::GoalStatus;
using GoalStatusArray = action_msgs::msg::GoalStatusArray;
using CancelRequest = action_msgs::srv::CancelGoal_Request;
using CancelResponse = action_msgs::srv::CancelGoal_Response;
}  // namespace msg

template <class W>
struct Support;
#define KVP_ROS2_SUPPORT(W)     \
  template <>                   \
  struct Support<W> {           \
    using Type = W##PubSubType; \
  };
KVP_ROS2_SUPPORT(sensor_msgs::msg::JointState)
KVP_ROS2_SUPPORT(trajectory_msgs::msg::JointTrajectory)
KVP_ROS2_SUPPORT(std_msgs::msg::Float64MultiArray)
KVP_ROS2_SUPPORT(action_msgs::msg::GoalStatusArray)
KVP_ROS2_SUPPORT(action_msgs::srv::CancelGoal_Request)
KVP_ROS2_SUPPORT(action_msgs::srv::CancelGoal_Response)
KVP_ROS2_SUPPORT(control_msgs::action::FollowJointTrajectory_SendGoal_Request)
KVP_ROS2_SUPPORT(control_msgs::action::FollowJointTrajectory_SendGoal_Response)
KVP_ROS2_SUPPORT(control_msgs::action::FollowJointTrajectory_GetResult_Request)
KVP_ROS2_SUPPORT(control_msgs::action::FollowJointTrajectory_GetResult_Response)
KVP_ROS2_SUPPORT(control_msgs::action::FollowJointTrajectory_FeedbackMessage)
KVP_ROS2_SUPPORT(control_msgs::action::GripperCommand_SendGoal_Request)
KVP_ROS2_SUPPORT(control_msgs::action::GripperCommand_SendGoal_Response)
KVP_ROS2_SUPPORT(control_msgs::action::GripperCommand_GetResult_Request)
KVP_ROS2_SUPPORT(control_msgs::action::GripperCommand_GetResult_Response)
KVP_ROS2_SUPPORT(control_msgs::action::GripperCommand_FeedbackMessage)
#undef KVP_ROS2_SUPPORT

template <class W>
using Writer = Out<W, typename Support<W>::Type>;
template <class W>
using Reader = In<W, typename Support<W>::Type>;

// The wire types of one action (FollowJointTrajectory, GripperCommand).
template <class SendReq, class SendRes, class ResultReq, class ResultRes, class Feedback>
struct ActionTypes {
  using SendGoalRequest = SendReq;
  using SendGoalResponse = SendRes;
  using GetResultRequest = ResultReq;
  using GetResultResponse = ResultRes;
  using FeedbackMessage = Feedback;
};
using FollowJointTrajectory = ActionTypes<control_msgs::action::FollowJointTrajectory_SendGoal_Request,
                                          control_msgs::action::FollowJointTrajectory_SendGoal_Response,
                                          control_msgs::action::FollowJointTrajectory_GetResult_Request,
                                          control_msgs::action::FollowJointTrajectory_GetResult_Response,
                                          control_msgs::action::FollowJointTrajectory_FeedbackMessage>;
using GripperCommand = ActionTypes<
    control_msgs::action::GripperCommand_SendGoal_Request, control_msgs::action::GripperCommand_SendGoal_Response,
    control_msgs::action::GripperCommand_GetResult_Request, control_msgs::action::GripperCommand_GetResult_Response,
    control_msgs::action::GripperCommand_FeedbackMessage>;

// action_msgs/GoalStatus values.
enum GoalState : std::int8_t {
  kUnknown = 0,
  kGoalAccepted = 1,
  kGoalExecuting = 2,
  kCanceling = 3,
  kGoalSucceeded = 4,
  kCanceled = 5,
  kAborted = 6
};
inline bool goalTerminal(int s) { return s == kGoalSucceeded || s == kCanceled || s == kAborted; }

// The DDS endpoints of one action on its client's side: its three services'
// request writers and reply readers, its feedback and status readers.
template <class A>
struct ActionClientEndpoints {
  ActionClientEndpoints(dds::Participant::Impl& p, const std::string& action,
                        typename Reader<typename A::SendGoalResponse>::Callback on_send_reply,
                        typename Reader<typename A::GetResultResponse>::Callback on_result_reply,
                        typename Reader<msg::CancelResponse>::Callback on_cancel_reply,
                        typename Reader<typename A::FeedbackMessage>::Callback on_feedback,
                        typename Reader<msg::GoalStatusArray>::Callback on_status);
  Writer<typename A::SendGoalRequest> send_goal;
  Reader<typename A::SendGoalResponse> send_goal_reply;
  Writer<typename A::GetResultRequest> get_result;
  Reader<typename A::GetResultResponse> get_result_reply;
  Writer<msg::CancelRequest> cancel;
  Reader<msg::CancelResponse> cancel_reply;
  Reader<typename A::FeedbackMessage> feedback;
  Reader<msg::GoalStatusArray> status;
  void close() {
    send_goal_reply.close();
    get_result_reply.close();
    cancel_reply.close();
    feedback.close();
    status.close();
  }
  // Requests reach the server: its three request readers are matched.
  bool reachable() const {
    return send_goal.matched() > 0 && get_result.matched() > 0 && cancel.matched() > 0 &&
           send_goal_reply.matched() > 0 && get_result_reply.matched() > 0;
  }
};

// And on its server's side: request readers, reply writers, the feedback
// and status writers.
template <class A>
struct ActionServerEndpoints {
  ActionServerEndpoints(dds::Participant::Impl& p, const std::string& action,
                        typename Reader<typename A::SendGoalRequest>::Callback on_send,
                        typename Reader<typename A::GetResultRequest>::Callback on_result,
                        typename Reader<msg::CancelRequest>::Callback on_cancel);
  Reader<typename A::SendGoalRequest> send_goal;
  Writer<typename A::SendGoalResponse> send_goal_reply;
  Reader<typename A::GetResultRequest> get_result;
  Writer<typename A::GetResultResponse> get_result_reply;
  Reader<msg::CancelRequest> cancel;
  Writer<msg::CancelResponse> cancel_reply;
  Writer<typename A::FeedbackMessage> feedback;
  Writer<msg::GoalStatusArray> status;
  void close() {
    send_goal.close();
    get_result.close();
    cancel.close();
  }
};

// --- conversions ---------------------------------------------------------------
using Uuid = std::array<std::uint8_t, 16>;
Uuid randomUuid();
std::string hex(const Uuid& uuid);
Uuid uuidOf(const msg::UUID& wire);
msg::UUID wireUuid(const Uuid& uuid);
bool isZero(const Uuid& uuid);

msg::Time timeOf(std::uint64_t ns);  // since the Unix epoch
std::uint64_t nsOf(const msg::Time& t);
msg::Duration durationOf(double seconds);
double secondsOf(const msg::Duration& d);

msg::JointTrajectory toWire(const dds::JointTrajectory& t);
dds::JointTrajectory fromWire(const msg::JointTrajectory& t, const std::string& robot, const std::string& command_id);
msg::JointState toWire(const dds::JointState& s);
dds::JointState fromWire(const msg::JointState& s, const std::string& robot);

// Whether a reply with related identity `related` answers the request
// written with identity `request` by a client whose reply reader is
// `reply_reader`: the same sequence number, and the related writer GUID the
// request writer's or, as rmw_fastrtps servers answer when a request names
// it, the reply reader's.
bool answers(const SampleIdentity& request, const eprosima::fastrtps::rtps::GUID_t& reply_reader,
             const SampleIdentity& related);
// The related identity of a reply to request `request` whose client names
// its reply reader `reply_reader` (unknown when it names none), as
// rmw_fastrtps servers set it.
SampleIdentity replyIdentity(const SampleIdentity& request, const eprosima::fastrtps::rtps::GUID_t& reply_reader);

}  // namespace kvp::ros2::wire
