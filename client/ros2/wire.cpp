#include "ros2/wire.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "core/error.h"
#include "ros2/ros2.h"

namespace kvp::ros2::wire {

namespace {

constexpr int kStatusDepth = 1;

template <class Qos_>
void setQos(Qos_& q, Qos qos, int depth) {
  q.reliability().kind = qos == Qos::kSensor ? fdds::BEST_EFFORT_RELIABILITY_QOS : fdds::RELIABLE_RELIABILITY_QOS;
  q.durability().kind = qos == Qos::kStatus ? fdds::TRANSIENT_LOCAL_DURABILITY_QOS : fdds::VOLATILE_DURABILITY_QOS;
  q.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  q.history().depth = qos == Qos::kStatus ? kStatusDepth : depth;
  // ROS 2 types have no keys: one instance.
  q.resource_limits().max_instances = 1;
  q.resource_limits().max_samples_per_instance = q.history().depth;
  q.resource_limits().max_samples = q.history().depth;
}

}  // namespace

template <class W, class S>
Out<W, S>::Out(dds::Participant::Impl& participant, const std::string& topic, Qos qos, int depth)
    : participant_(participant), topic_(topic) {
  fdds::Topic* t = participant.topic(topic, new S());
  fdds::DataWriterQos q;
  participant.publisher->get_default_datawriter_qos(q);
  setQos(q, qos, depth);
  // Replies and commands lost to a late match come again within ~100 ms
  // instead of Fast DDS's default 3 s heartbeat; writer side only.
  if (qos != Qos::kSensor) q.reliable_writer_qos().times.heartbeatPeriod = eprosima::fastrtps::Duration_t(0, 100000000);
  writer_ = participant.publisher->create_datawriter(t, q, this);
  if (!writer_) throw dds::DdsError("DDS: cannot create a writer on " + topic);
}

template <class W, class S>
Out<W, S>::~Out() {
  writer_->set_listener(nullptr);
  participant_.publisher->delete_datawriter(writer_);
}

template <class W, class S>
SampleIdentity Out<W, S>::write(W& sample, const SampleIdentity* related,
                                std::optional<eprosima::fastrtps::rtps::GUID_t> reply_reader) {
  eprosima::fastrtps::rtps::WriteParams params;
  if (related) params.related_sample_identity(*related);
  // rmw_fastrtps clients name their reply reader in the request's related
  // identity, so that the server can tell when it is matched.
  if (reply_reader) params.related_sample_identity().writer_guid(*reply_reader);
  std::lock_guard lock(mutex_);
  if (!writer_->write(&sample, params)) throw dds::DdsError("DDS: write to " + topic_ + " failed");
  return params.sample_identity();
}

template <class W, class S>
void Out<W, S>::on_publication_matched(fdds::DataWriter*, const fdds::PublicationMatchedStatus& info) {
  const eprosima::fastrtps::rtps::GUID_t reader = eprosima::fastrtps::rtps::iHandle2GUID(info.last_subscription_handle);
  {
    std::lock_guard lock(readers_mutex_);
    if (info.current_count_change > 0) readers_.insert(reader);
    if (info.current_count_change < 0) readers_.erase(reader);
  }
  matched_.store(info.current_count);
}

template <class W, class S>
bool Out<W, S>::waitForReader(const eprosima::fastrtps::rtps::GUID_t& reader, std::chrono::milliseconds timeout) const {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (true) {
    {
      std::lock_guard lock(readers_mutex_);
      if (reader == eprosima::fastrtps::rtps::GUID_t::unknown() ? !readers_.empty() : readers_.count(reader) > 0)
        return true;
    }
    if (std::chrono::steady_clock::now() >= until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
}

template <class W, class S>
In<W, S>::In(dds::Participant::Impl& participant, const std::string& topic, Qos qos, Callback callback, int depth)
    : participant_(participant), callback_(std::move(callback)) {
  fdds::Topic* t = participant.topic(topic, new S());
  fdds::DataReaderQos q;
  participant.subscriber->get_default_datareader_qos(q);
  setQos(q, qos, depth);
  reader_ = participant.subscriber->create_datareader(t, q, this);
  if (!reader_) throw dds::DdsError("DDS: cannot create a reader on " + topic);
}

template <class W, class S>
In<W, S>::~In() {
  close();
  reader_->set_listener(nullptr);
  participant_.subscriber->delete_datareader(reader_);
}

template <class W, class S>
void In<W, S>::close() {
  std::lock_guard lock(callback_mutex_);
  closed_ = true;
}

template <class W, class S>
void In<W, S>::on_data_available(fdds::DataReader* reader) {
  std::lock_guard lock(callback_mutex_);
  if (closed_) return;
  W sample;
  fdds::SampleInfo info;
  while (reader->take_next_sample(&sample, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data) continue;
    try {
      callback_(sample, info);
    } catch (...) {
      // Documented: a throwing callback loses that sample only.
    }
  }
}

template <class A>
ActionClientEndpoints<A>::ActionClientEndpoints(
    dds::Participant::Impl& p, const std::string& action,
    typename Reader<typename A::SendGoalResponse>::Callback on_send_reply,
    typename Reader<typename A::GetResultResponse>::Callback on_result_reply,
    typename Reader<msg::CancelResponse>::Callback on_cancel_reply,
    typename Reader<typename A::FeedbackMessage>::Callback on_feedback,
    typename Reader<msg::GoalStatusArray>::Callback on_status)
    : send_goal(p, requestTopic(action + "/_action/send_goal"), Qos::kCommand),
      send_goal_reply(p, replyTopic(action + "/_action/send_goal"), Qos::kCommand, std::move(on_send_reply)),
      get_result(p, requestTopic(action + "/_action/get_result"), Qos::kCommand),
      get_result_reply(p, replyTopic(action + "/_action/get_result"), Qos::kCommand, std::move(on_result_reply)),
      cancel(p, requestTopic(action + "/_action/cancel_goal"), Qos::kCommand),
      cancel_reply(p, replyTopic(action + "/_action/cancel_goal"), Qos::kCommand, std::move(on_cancel_reply)),
      feedback(p, topicName(action + "/_action/feedback"), Qos::kCommand, std::move(on_feedback)),
      status(p, topicName(action + "/_action/status"), Qos::kStatus, std::move(on_status)) {}

template <class A>
ActionServerEndpoints<A>::ActionServerEndpoints(dds::Participant::Impl& p, const std::string& action,
                                                typename Reader<typename A::SendGoalRequest>::Callback on_send,
                                                typename Reader<typename A::GetResultRequest>::Callback on_result,
                                                typename Reader<msg::CancelRequest>::Callback on_cancel)
    : send_goal(p, requestTopic(action + "/_action/send_goal"), Qos::kCommand, std::move(on_send)),
      send_goal_reply(p, replyTopic(action + "/_action/send_goal"), Qos::kCommand),
      get_result(p, requestTopic(action + "/_action/get_result"), Qos::kCommand, std::move(on_result)),
      get_result_reply(p, replyTopic(action + "/_action/get_result"), Qos::kCommand),
      cancel(p, requestTopic(action + "/_action/cancel_goal"), Qos::kCommand, std::move(on_cancel)),
      cancel_reply(p, replyTopic(action + "/_action/cancel_goal"), Qos::kCommand),
      feedback(p, topicName(action + "/_action/feedback"), Qos::kCommand),
      status(p, topicName(action + "/_action/status"), Qos::kStatus) {}

// --- conversions ---------------------------------------------------------------

Uuid randomUuid() {
  static std::mutex mutex;
  static std::mt19937_64 random = [] {
    std::random_device device;
    std::seed_seq seed{device(), device(), device(), device(), device(), device(), device(), device()};
    return std::mt19937_64(seed);
  }();
  std::lock_guard lock(mutex);
  Uuid u;
  for (std::size_t i = 0; i < u.size(); i += 8) {
    const std::uint64_t r = random();
    for (std::size_t k = 0; k < 8; ++k) u[i + k] = static_cast<std::uint8_t>(r >> (8 * k));
  }
  u[6] = static_cast<std::uint8_t>((u[6] & 0x0f) | 0x40);  // version 4
  u[8] = static_cast<std::uint8_t>((u[8] & 0x3f) | 0x80);  // RFC 4122 variant
  return u;
}

std::string hex(const Uuid& uuid) {
  static const char* digits = "0123456789abcdef";
  std::string out;
  for (std::uint8_t b : uuid) out += digits[b >> 4], out += digits[b & 15];
  return out;
}

Uuid uuidOf(const msg::UUID& wire) {
  Uuid u;
  for (std::size_t i = 0; i < u.size(); ++i) u[i] = wire.uuid()[i];
  return u;
}

msg::UUID wireUuid(const Uuid& uuid) {
  msg::UUID w;
  for (std::size_t i = 0; i < uuid.size(); ++i) w.uuid()[i] = uuid[i];
  return w;
}

bool isZero(const Uuid& uuid) {
  for (std::uint8_t b : uuid)
    if (b) return false;
  return true;
}

msg::Time timeOf(std::uint64_t ns) {
  msg::Time t;
  t.sec(static_cast<std::int32_t>(ns / 1000000000ULL));
  t.nanosec(static_cast<std::uint32_t>(ns % 1000000000ULL));
  return t;
}

std::uint64_t nsOf(const msg::Time& t) {
  if (t.sec() < 0) return 0;
  return static_cast<std::uint64_t>(t.sec()) * 1000000000ULL + t.nanosec();
}

msg::Duration durationOf(double seconds) {
  msg::Duration d;
  const double whole = std::floor(seconds);
  d.sec(static_cast<std::int32_t>(whole));
  d.nanosec(static_cast<std::uint32_t>(std::min(999999999.0, std::round((seconds - whole) * 1e9))));
  return d;
}

double secondsOf(const msg::Duration& d) {
  return static_cast<double>(d.sec()) + static_cast<double>(d.nanosec()) * 1e-9;
}

msg::JointTrajectory toWire(const dds::JointTrajectory& t) {
  msg::JointTrajectory w;
  w.header().stamp(timeOf(0));  // zero stamp: start on receipt (ROS 2 convention)
  w.joint_names(t.names);
  std::vector<msg::JointTrajectoryPoint> points;
  points.reserve(t.points.size());
  for (const dds::TrajectoryPoint& p : t.points) {
    msg::JointTrajectoryPoint wp;
    wp.positions(p.positions);
    wp.velocities(p.velocities);
    wp.accelerations(p.accelerations);
    wp.time_from_start(durationOf(p.time_from_start));
    points.push_back(std::move(wp));
  }
  w.points(std::move(points));
  return w;
}

dds::JointTrajectory fromWire(const msg::JointTrajectory& w, const std::string& robot, const std::string& command_id) {
  dds::JointTrajectory t{robot, command_id, w.joint_names(), {}};
  t.points.reserve(w.points().size());
  for (const msg::JointTrajectoryPoint& p : w.points())
    t.points.push_back({p.positions(), p.velocities(), p.accelerations(), secondsOf(p.time_from_start())});
  return t;
}

msg::JointState toWire(const dds::JointState& s) {
  msg::JointState w;
  w.header().stamp(timeOf(s.stamp_ns ? s.stamp_ns : dds::nowNs()));
  w.name(s.names);
  w.position(s.positions);
  w.velocity(s.velocities);
  return w;
}

dds::JointState fromWire(const msg::JointState& w, const std::string& robot) {
  return {robot, w.name(), w.position(), w.velocity(), nsOf(w.header().stamp())};
}

bool answers(const SampleIdentity& request, const eprosima::fastrtps::rtps::GUID_t& reply_reader,
             const SampleIdentity& related) {
  return related.sequence_number() == request.sequence_number() &&
         (related.writer_guid() == request.writer_guid() || related.writer_guid() == reply_reader);
}

SampleIdentity replyIdentity(const SampleIdentity& request, const eprosima::fastrtps::rtps::GUID_t& reply_reader) {
  SampleIdentity out = request;
  if (reply_reader != eprosima::fastrtps::rtps::GUID_t::unknown()) out.writer_guid(reply_reader);
  return out;
}

// --- instantiations ----------------------------------------------------------------

#define KVP_ROS2_ENDPOINTS(W)              \
  template class Out<W, Support<W>::Type>; \
  template class In<W, Support<W>::Type>;
KVP_ROS2_ENDPOINTS(sensor_msgs::msg::JointState)
KVP_ROS2_ENDPOINTS(trajectory_msgs::msg::JointTrajectory)
KVP_ROS2_ENDPOINTS(std_msgs::msg::Float64MultiArray)
KVP_ROS2_ENDPOINTS(action_msgs::msg::GoalStatusArray)
KVP_ROS2_ENDPOINTS(action_msgs::srv::CancelGoal_Request)
KVP_ROS2_ENDPOINTS(action_msgs::srv::CancelGoal_Response)
KVP_ROS2_ENDPOINTS(control_msgs::action::FollowJointTrajectory_SendGoal_Request)
KVP_ROS2_ENDPOINTS(control_msgs::action::FollowJointTrajectory_SendGoal_Response)
KVP_ROS2_ENDPOINTS(control_msgs::action::FollowJointTrajectory_GetResult_Request)
KVP_ROS2_ENDPOINTS(control_msgs::action::FollowJointTrajectory_GetResult_Response)
KVP_ROS2_ENDPOINTS(control_msgs::action::FollowJointTrajectory_FeedbackMessage)
KVP_ROS2_ENDPOINTS(control_msgs::action::GripperCommand_SendGoal_Request)
KVP_ROS2_ENDPOINTS(control_msgs::action::GripperCommand_SendGoal_Response)
KVP_ROS2_ENDPOINTS(control_msgs::action::GripperCommand_GetResult_Request)
KVP_ROS2_ENDPOINTS(control_msgs::action::GripperCommand_GetResult_Response)
KVP_ROS2_ENDPOINTS(control_msgs::action::GripperCommand_FeedbackMessage)
#undef KVP_ROS2_ENDPOINTS
template struct ActionClientEndpoints<FollowJointTrajectory>;
template struct ActionClientEndpoints<GripperCommand>;
template struct ActionServerEndpoints<FollowJointTrajectory>;
template struct ActionServerEndpoints<GripperCommand>;

}  // namespace kvp::ros2::wire
