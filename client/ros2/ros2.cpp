// kvp_ros2 (ros2.h): ROS 2's topic, service and action conventions over
// the wire endpoints of wire.h.

#include "ros2/ros2.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <optional>
#include <thread>

#include "core/error.h"
#include "core/ros2_name.h"
#include "dds/validate.h"
#include "ros2/wire.h"

namespace kvp::ros2 {

using namespace wire;
using Clock = std::chrono::steady_clock;

std::string topicName(const std::string& name) { return "rt" + name; }
std::string requestTopic(const std::string& name) { return "rq" + name + "Request"; }
std::string replyTopic(const std::string& name) { return "rr" + name + "Reply"; }
std::string trajectoryTopic(const RobotEndpoints& e) { return e.trajectory_controller + "/joint_trajectory"; }
std::string trajectoryAction(const RobotEndpoints& e) { return e.trajectory_controller + "/follow_joint_trajectory"; }

namespace {

// Commands whose progress each side keeps (the newest).
constexpr std::size_t kKept = 64;
// How long after the status list shows a goal ended its result may take
// before the status list's word is taken (a lost get_result reply).
constexpr std::chrono::seconds kResultGrace{2};
// get_result requests kept per goal until it ends.
constexpr std::size_t kMaxWaiting = 8;
// How long a reply waits for its client's reader to be matched.
constexpr std::chrono::milliseconds kReplyMatch{1000};

void checkEndpoints(const RobotEndpoints& e) {
  if (e.robot.empty()) throw ValidationError("ROS 2 robot: no robot name");
  auto check = [&](const char* what, const std::string& name) {
    if (std::optional<std::string> problem = ros2NameProblem(name, /*absolute=*/true))
      throw ValidationError("ROS 2 robot " + e.robot + ": " + what + " '" + name +
                            "' is not an absolute ROS 2 name: " + *problem);
  };
  check("joint states topic", e.joint_states);
  check("trajectory controller", e.trajectory_controller);
  if (!e.gripper_action.empty()) check("gripper action", e.gripper_action);
  if (!e.gripper_topic.empty()) check("gripper topic", e.gripper_topic);
  if (!e.gripper_action.empty() && !e.gripper_topic.empty())
    throw ValidationError("ROS 2 robot " + e.robot + ": a gripper action or a gripper topic, not both");
  if (!(e.goal_tolerance > 0.0) || !(e.goal_time_tolerance >= 0.0) || !(e.gripper_settle >= 0.0))
    throw ValidationError("ROS 2 robot " + e.robot + ": tolerances must be > 0 (goal) and >= 0 (times)");
}

bool waitUntil(const std::function<bool()>& done, std::chrono::milliseconds timeout) {
  const auto until = Clock::now() + timeout;
  while (!done()) {
    if (Clock::now() >= until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

double duration(const dds::JointTrajectory& t) { return t.points.empty() ? 0.0 : t.points.back().time_from_start; }

Clock::time_point after(double seconds) {
  return Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
}

// Whether a commanded gripper position means "close": nearer the closed
// position than the open one.
bool closes(const RobotEndpoints& e, double position) {
  return std::abs(position - e.gripper_closed) < std::abs(position - e.gripper_open);
}

// A received trajectory that kvp_dds's checks accept (dds/validate.h).
bool valid(const dds::JointTrajectory& t) {
  try {
    dds::validate(t);
    return true;
  } catch (const ValidationError&) {
    return false;
  }
}

// A controller's error text, cut to what a command status may carry.
std::string bounded(std::string text) {
  constexpr std::size_t kMax = 1024;
  if (text.size() > kMax) text = text.substr(0, kMax) + "...";
  return text;
}

std::string number(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.4g", v);
  return text;
}

}  // namespace

// --- RobotClient ---------------------------------------------------------------

struct RobotClient::Impl {
  struct Sent {
    std::string command_id;
    bool gripper = false;
    bool topic = false;  // sent on a topic: progress judged here
    Uuid uuid{};
    SampleIdentity send_request, result_request;
    double duration = 0.0;
    std::vector<std::string> names;
    std::vector<double> goal;  // the last point (topic trajectories)
    Clock::time_point due;     // topic: when it should be done
    double progress = 0.0;
    bool executing = false;
    bool accepted = false;  // the send_goal reply said so (or the status list did)
    // A terminal state in the status list, and when it was first seen: if
    // no result comes within kResultGrace, it ends the command.
    int terminal = 0;
    Clock::time_point terminal_seen;
    bool ended = false;
  };
  using Reports = std::vector<dds::CommandStatus>;

  Impl(dds::Participant::Impl& p, RobotEndpoints endpoints, Callbacks callbacks)
      : e(std::move(endpoints)), cb(std::move(callbacks)) {
    trajectory_topic = std::make_unique<Writer<msg::JointTrajectory>>(p, topicName(trajectoryTopic(e)), Qos::kCommand);
    fjt = std::make_unique<ActionClientEndpoints<FollowJointTrajectory>>(
        p, trajectoryAction(e), [this](const auto& r, const auto& info) { onSendReply(r.accepted(), info, false); },
        [this](const auto& r, const auto& info) {
          const std::int32_t code = r.result().error_code();
          std::string text = code == 0 ? "" : "error_code " + std::to_string(code);
          if (!r.result().error_string().empty())
            text += (text.empty() ? "" : ": ") + bounded(r.result().error_string());
          onResult(r.status(), code == 0, text, info, false);
        },
        [](const auto&, const auto&) {},
        [this](const auto& f, const auto&) {
          onFeedback(uuidOf(f.goal_id()), secondsOf(f.feedback().desired().time_from_start()));
        },
        [this](const auto& s, const auto&) { onGoalStatus(s); });
    if (!e.gripper_action.empty()) {
      gripper = std::make_unique<ActionClientEndpoints<wire::GripperCommand>>(
          p, e.gripper_action, [this](const auto& r, const auto& info) { onSendReply(r.accepted(), info, true); },
          [this](const auto& r, const auto& info) {
            const bool done = r.result().reached_goal() || r.result().stalled();
            onResult(r.status(), done, done ? "" : "the gripper neither reached its goal nor stalled", info, true);
          },
          [](const auto&, const auto&) {}, [](const auto&, const auto&) {},
          [this](const auto& s, const auto&) { onGoalStatus(s); });
    }
    if (!e.gripper_topic.empty())
      gripper_topic = std::make_unique<Writer<msg::Float64MultiArray>>(p, topicName(e.gripper_topic), Qos::kCommand);
    // Last: its callback reads what the others hold.
    state = std::make_unique<Reader<msg::JointState>>(
        p, topicName(e.joint_states), Qos::kSensor,
        [this](const msg::JointState& w, const fdds::SampleInfo&) { onState(fromWire(w, e.robot)); }, 8);
  }

  ~Impl() {
    // No callback from here on (any running one is waited for), so that no
    // reply meets an endpoint already gone.
    state->close();
    fjt->close();
    if (gripper) gripper->close();
    // What was still in flight ends here: nothing will report it now.
    Reports out;
    {
      std::lock_guard lock(mutex);
      for (Sent& s : sent)
        end(s, dds::CommandState::kFailed,
            "robot " + e.robot + ": its ROS 2 connection closed (the scene changed its names, or the server stops)",
            out);
    }
    emit(out);
    state.reset();
    gripper.reset();
    fjt.reset();
  }

  dds::CommandStatus status(const Sent& s, dds::CommandState state_, const std::string& message = "") const {
    return {e.robot, s.command_id, state_, s.progress, message, dds::nowNs()};
  }
  void emit(const Reports& reports) const {
    for (const dds::CommandStatus& r : reports) cb.on_status(r);
  }
  void remember(Sent s) {
    sent.push_back(std::move(s));
    if (sent.size() > kKept) sent.pop_front();
  }
  void end(Sent& s, dds::CommandState st, const std::string& message, Reports& out) {
    if (s.ended) return;
    s.ended = true;
    if (st == dds::CommandState::kSucceeded) s.progress = 1.0;
    out.push_back(status(s, st, message));
  }
  template <class Match>
  Sent* find(Match&& match) {
    for (auto it = sent.rbegin(); it != sent.rend(); ++it)
      if (match(*it)) return &*it;
    return nullptr;
  }

  // A reply may come before the write of its request has returned (Fast
  // DDS delivers within a process synchronously, in the writer's thread), so
  // nothing is written with the mutex held: a reply whose request is not
  // known yet waits in `early` until the write returns its identity.
  struct Early {
    SampleIdentity request;
    bool result = false;  // a get_result reply (else send_goal)
    bool accepted = false;
    int goal_status = 0;
    bool done = false;
    std::string text;
  };

  void onSendReply(bool accepted, const fdds::SampleInfo& info, bool is_gripper) {
    Reports out;
    std::optional<Uuid> ask;
    {
      std::lock_guard lock(mutex);
      const auto reader = is_gripper ? gripper->send_goal_reply.guid() : fjt->send_goal_reply.guid();
      Sent* s = find([&](const Sent& c) {
        return !c.topic && c.gripper == is_gripper && answers(c.send_request, reader, info.related_sample_identity);
      });
      if (!s) return keepEarly({info.related_sample_identity, false, accepted, 0, false, ""});
      ask = sendReplied(*s, accepted, out);
    }
    emit(out);
    if (ask) askResult(*ask, is_gripper);
  }

  // With mutex held: `s`'s send_goal answered; the goal to ask the result
  // of, if accepted.
  std::optional<Uuid> sendReplied(Sent& s, bool accepted, Reports& out) {
    if (s.ended || s.accepted) return std::nullopt;
    if (!accepted) {
      end(s, dds::CommandState::kRejected, "goal rejected by " + (s.gripper ? e.gripper_action : trajectoryAction(e)),
          out);
      return std::nullopt;
    }
    s.accepted = true;
    out.push_back(status(s, dds::CommandState::kAccepted));
    return s.uuid;
  }

  void askResult(const Uuid& uuid, bool is_gripper) {
    SampleIdentity id;
    try {
      if (is_gripper) {
        control_msgs::action::GripperCommand_GetResult_Request req;
        req.goal_id(wireUuid(uuid));
        id = gripper->get_result.write(req, nullptr, gripper->get_result_reply.guid());
      } else {
        control_msgs::action::FollowJointTrajectory_GetResult_Request req;
        req.goal_id(wireUuid(uuid));
        id = fjt->get_result.write(req, nullptr, fjt->get_result_reply.guid());
      }
    } catch (const dds::DdsError& err) {
      Reports out;
      {
        std::lock_guard lock(mutex);
        if (Sent* s = find([&](const Sent& c) { return !c.topic && c.uuid == uuid; }))
          end(*s, dds::CommandState::kFailed, std::string("cannot ask for the goal's result: ") + err.what(), out);
      }
      return emit(out);
    }
    Reports out;
    {
      std::lock_guard lock(mutex);
      Sent* s = find([&](const Sent& c) { return !c.topic && c.uuid == uuid; });
      if (!s) return;
      s->result_request = id;
      const auto reader = is_gripper ? gripper->get_result_reply.guid() : fjt->get_result_reply.guid();
      if (std::optional<Early> r = takeEarly(id, reader, true)) resulted(*s, r->goal_status, r->done, r->text, out);
    }
    emit(out);
  }

  void onResult(int goal_status, bool done, const std::string& text, const fdds::SampleInfo& info, bool is_gripper) {
    Reports out;
    {
      std::lock_guard lock(mutex);
      const auto reader = is_gripper ? gripper->get_result_reply.guid() : fjt->get_result_reply.guid();
      Sent* s = find([&](const Sent& c) {
        return !c.topic && c.gripper == is_gripper && answers(c.result_request, reader, info.related_sample_identity);
      });
      if (!s) return keepEarly({info.related_sample_identity, true, false, goal_status, done, text});
      resulted(*s, goal_status, done, text, out);
    }
    emit(out);
  }

  // With mutex held: the goal of `s` ended with `goal_status`.
  void resulted(Sent& s, int goal_status, bool done, const std::string& text, Reports& out) {
    if (goal_status == kGoalSucceeded && done)
      end(s, dds::CommandState::kSucceeded, "", out);
    else if (goal_status == kGoalSucceeded)
      end(s, dds::CommandState::kFailed, text, out);
    else if (goal_status == kCanceled)
      end(s, dds::CommandState::kFailed, "canceled" + (text.empty() ? "" : ": " + text), out);
    else if (goal_status == kAborted)
      end(s, dds::CommandState::kFailed, "aborted" + (text.empty() ? "" : ": " + text), out);
    else
      end(s, dds::CommandState::kFailed, "the goal ended with status " + std::to_string(goal_status), out);
  }

  // With mutex held.
  void keepEarly(Early reply) {
    early.push_back(std::move(reply));
    if (early.size() > kKept) early.pop_front();
  }
  std::optional<Early> takeEarly(const SampleIdentity& request, const eprosima::fastrtps::rtps::GUID_t& reader,
                                 bool result) {
    for (auto it = early.begin(); it != early.end(); ++it) {
      if (it->result == result && answers(request, reader, it->request)) {
        Early r = std::move(*it);
        early.erase(it);
        return r;
      }
    }
    return std::nullopt;
  }

  void onFeedback(const Uuid& uuid, double desired) {
    Reports out;
    {
      std::lock_guard lock(mutex);
      Sent* s = find([&](const Sent& c) { return !c.topic && !c.gripper && c.uuid == uuid; });
      if (!s || s->ended) return;
      s->executing = true;
      s->progress = s->duration > 0 ? std::clamp(desired / s->duration, 0.0, 1.0) : 1.0;
      out.push_back(status(*s, dds::CommandState::kExecuting));
    }
    emit(out);
  }

  // The status list: EXECUTING; a goal the list shows that no send_goal
  // reply was heard for (the reply was lost) is taken as accepted; a
  // terminal state is kept, for when no result comes (onState).
  void onGoalStatus(const msg::GoalStatusArray& array) {
    Reports out;
    std::vector<std::pair<Uuid, bool>> ask;
    {
      std::lock_guard lock(mutex);
      for (const msg::GoalStatus& g : array.status_list()) {
        const Uuid uuid = uuidOf(g.goal_info().goal_id());
        Sent* s = find([&](const Sent& c) { return !c.topic && c.uuid == uuid; });
        if (!s || s->ended) continue;
        if (!s->accepted && g.status() >= kGoalAccepted) {
          if (sendReplied(*s, true, out)) ask.emplace_back(s->uuid, s->gripper);
        }
        if (g.status() == kGoalExecuting && !s->executing) {
          s->executing = true;
          out.push_back(status(*s, dds::CommandState::kExecuting));
        }
        if (goalTerminal(g.status()) && !s->terminal) {
          s->terminal = g.status();
          s->terminal_seen = Clock::now();
        }
      }
    }
    emit(out);
    for (const auto& [uuid, is_gripper] : ask) askResult(uuid, is_gripper);
  }

  // Judges the commands sent on topics from the joint state.
  void onState(const dds::JointState& js) {
    cb.on_state(js);
    Reports out;
    {
      std::lock_guard lock(mutex);
      const Clock::time_point now = Clock::now();
      for (Sent& s : sent) {
        if (!s.topic && !s.ended && s.terminal && now - s.terminal_seen > kResultGrace) {
          // The status list ended the goal and no result came: lost.
          resulted(s, s.terminal, true, "no result came; the action's status list says so", out);
          continue;
        }
        if (!s.topic || s.ended) continue;
        if (s.gripper) {
          if (now >= s.due) end(s, dds::CommandState::kSucceeded, "", out);
          continue;
        }
        double worst = 0.0;
        std::string worst_joint, missing;
        for (std::size_t j = 0; j < s.names.size(); ++j) {
          auto it = std::find(js.names.begin(), js.names.end(), s.names[j]);
          if (it == js.names.end() || static_cast<std::size_t>(it - js.names.begin()) >= js.positions.size()) {
            missing = s.names[j];
            break;
          }
          const double off = std::abs(js.positions[static_cast<std::size_t>(it - js.names.begin())] - s.goal[j]);
          if (off > worst) worst = off, worst_joint = s.names[j];
        }
        if (!missing.empty()) {
          end(s, dds::CommandState::kFailed, "the joint state of " + e.robot + " has no joint '" + missing + "'", out);
        } else if (now >= s.due && worst <= e.goal_tolerance) {
          end(s, dds::CommandState::kSucceeded, "", out);
        } else if (now >= s.due + std::chrono::duration_cast<Clock::duration>(
                                      std::chrono::duration<double>(e.goal_time_tolerance))) {
          end(s, dds::CommandState::kFailed,
              "joint " + worst_joint + " is " + number(worst) + " from the trajectory's end " +
                  number(e.goal_time_tolerance) + " s after it (goal tolerance " + number(e.goal_tolerance) + ")",
              out);
        } else if (now < s.due) {
          const double left = std::chrono::duration<double>(s.due - now).count();
          const double progress = s.duration > 0 ? std::clamp(1.0 - left / s.duration, 0.0, 1.0) : 1.0;
          if (!s.executing || progress >= s.progress + 0.05) {
            s.executing = true;
            s.progress = progress;
            out.push_back(status(s, dds::CommandState::kExecuting));
          }
        }
      }
    }
    emit(out);
  }

  void stop(const dds::JointTrajectory& t) {
    if (fjt->reachable()) {
      msg::CancelRequest cancel;  // zero goal id, zero stamp: every goal
      fjt->cancel.write(cancel, nullptr, fjt->cancel_reply.guid());
    }
    std::vector<std::string> names;
    Reports out;
    {
      std::lock_guard lock(mutex);
      // The joints of the last trajectory sent: the joint states may name
      // joints of other controllers, which the controller would refuse.
      for (auto it = sent.rbegin(); it != sent.rend() && names.empty(); ++it)
        if (!it->gripper && !it->names.empty()) names = it->names;
      for (Sent& s : sent)
        if (s.topic && !s.gripper) end(s, dds::CommandState::kFailed, "stopped by " + t.command_id, out);
    }
    if (trajectory_topic->matched() > 0 && !names.empty()) {
      msg::JointTrajectory hold = toWire(dds::JointTrajectory{e.robot, t.command_id, names, {}});
      trajectory_topic->write(hold);
    }
    Sent stop;
    stop.command_id = t.command_id;
    stop.ended = true;
    stop.progress = 1.0;
    out.push_back(status(stop, dds::CommandState::kSucceeded));
    {
      std::lock_guard lock(mutex);
      remember(std::move(stop));
    }
    emit(out);
  }

  // Sends goal `s` (uuid set) with `write`, which returns the request's
  // identity, and takes in a reply that came before the write returned.
  template <class Write>
  void sendGoal(Sent s, Write&& write) {
    const Uuid uuid = s.uuid;
    const bool is_gripper = s.gripper;
    {
      std::lock_guard lock(mutex);
      remember(std::move(s));
    }
    const SampleIdentity id = write();
    Reports out;
    std::optional<Uuid> ask;
    {
      std::lock_guard lock(mutex);
      Sent* sent_goal = find([&](const Sent& c) { return !c.topic && c.uuid == uuid; });
      if (!sent_goal) return;
      sent_goal->send_request = id;
      const auto reader = is_gripper ? gripper->send_goal_reply.guid() : fjt->send_goal_reply.guid();
      if (std::optional<Early> r = takeEarly(id, reader, false)) ask = sendReplied(*sent_goal, r->accepted, out);
    }
    emit(out);
    if (ask) askResult(*ask, is_gripper);
  }

  void sendTrajectory(const dds::JointTrajectory& t) {
    if (t.points.empty()) return stop(t);
    Sent s;
    s.command_id = t.command_id;
    s.duration = duration(t);
    s.names = t.names;
    if (fjt->reachable()) {
      s.uuid = randomUuid();
      control_msgs::action::FollowJointTrajectory_SendGoal_Request req;
      req.goal_id(wireUuid(s.uuid));
      req.goal().trajectory(toWire(t));
      req.goal().goal_time_tolerance(durationOf(e.goal_time_tolerance));
      return sendGoal(std::move(s), [&] { return fjt->send_goal.write(req, nullptr, fjt->send_goal_reply.guid()); });
    }
    Reports out;
    if (trajectory_topic->matched() > 0) {
      s.topic = true;
      s.goal = t.points.back().positions;
      s.due = after(s.duration);
      out.push_back(status(s, dds::CommandState::kAccepted));
      {
        std::lock_guard lock(mutex);
        remember(std::move(s));
      }
      msg::JointTrajectory w = toWire(t);
      trajectory_topic->write(w);
    } else {
      out.push_back(status(s, dds::CommandState::kRejected,
                           "robot " + e.robot + ": no action server of " + trajectoryAction(e) +
                               " and no subscriber of " + trajectoryTopic(e) + " on DDS"));
    }
    emit(out);
  }

  void sendGripper(const dds::GripperCommand& g) {
    Sent s;
    s.command_id = g.command_id;
    s.gripper = true;
    const double position = g.close ? e.gripper_closed : e.gripper_open;
    if (gripper && gripper->reachable()) {
      s.uuid = randomUuid();
      control_msgs::action::GripperCommand_SendGoal_Request req;
      req.goal_id(wireUuid(s.uuid));
      req.goal().command().position(position);
      req.goal().command().max_effort(e.gripper_max_effort);
      return sendGoal(std::move(s),
                      [&] { return gripper->send_goal.write(req, nullptr, gripper->send_goal_reply.guid()); });
    }
    Reports out;
    if (gripper_topic && gripper_topic->matched() > 0) {
      s.topic = true;
      s.due = after(e.gripper_settle);
      out.push_back(status(s, dds::CommandState::kAccepted));
      {
        std::lock_guard lock(mutex);
        remember(std::move(s));
      }
      msg::Float64MultiArray w;
      w.data({position});
      gripper_topic->write(w);
    } else {
      const std::string refused = gripper         ? "no action server of " + e.gripper_action + " on DDS"
                                  : gripper_topic ? "no subscriber of " + e.gripper_topic + " on DDS"
                                                  : "its ROS 2 names name no gripper (scene: robots[].ros2.gripper)";
      out.push_back(status(s, dds::CommandState::kRejected, "robot " + e.robot + ": " + refused));
    }
    emit(out);
  }

  RobotEndpoints e;
  Callbacks cb;
  std::mutex mutex;  // guards sent, early (never held across a write)
  std::deque<Sent> sent;
  std::deque<Early> early;
  std::unique_ptr<Writer<msg::JointTrajectory>> trajectory_topic;
  std::unique_ptr<ActionClientEndpoints<FollowJointTrajectory>> fjt;
  std::unique_ptr<ActionClientEndpoints<wire::GripperCommand>> gripper;
  std::unique_ptr<Writer<msg::Float64MultiArray>> gripper_topic;
  std::unique_ptr<Reader<msg::JointState>> state;
};

RobotClient::RobotClient(dds::Participant& participant, RobotEndpoints endpoints, Callbacks callbacks) {
  checkEndpoints(endpoints);
  if (!callbacks.on_state || !callbacks.on_status)
    throw ValidationError("ROS 2 robot " + endpoints.robot + ": a state and a status callback are needed");
  impl_ = std::make_unique<Impl>(participant.impl(), std::move(endpoints), std::move(callbacks));
}
RobotClient::~RobotClient() = default;

const RobotEndpoints& RobotClient::endpoints() const { return impl_->e; }
void RobotClient::sendTrajectory(const dds::JointTrajectory& t) { impl_->sendTrajectory(t); }
void RobotClient::sendGripper(const dds::GripperCommand& g) { impl_->sendGripper(g); }
int RobotClient::statePublishers() const { return impl_->state->matched(); }

bool RobotClient::waitForController(std::chrono::milliseconds timeout) const {
  const Impl& i = *impl_;
  return waitUntil(
      [&] {
        const bool arm = i.fjt->reachable() || i.trajectory_topic->matched() > 0;
        const bool hand = i.gripper ? i.gripper->reachable() : !i.gripper_topic || i.gripper_topic->matched() > 0;
        return arm && hand;
      },
      timeout);
}

// --- ControllerServer ------------------------------------------------------------

struct ControllerServer::Impl {
  // A request to answer: its identity (the reply's related identity) and
  // the client's reply reader (rmw_fastrtps clients name it in the
  // request's related identity; unknown for others).
  struct Request {
    SampleIdentity id;
    eprosima::fastrtps::rtps::GUID_t reply_reader;
    // The reply's related identity, as rmw_fastrtps servers set it.
    SampleIdentity replyTo() const { return replyIdentity(id, reply_reader); }
  };
  static Request requestOf(const fdds::SampleInfo& info) {
    return {info.sample_identity, info.related_sample_identity.writer_guid()};
  }
  static const eprosima::fastrtps::rtps::GUID_t& replyReader(const Request& r) { return r.reply_reader; }

  struct Goal {
    Uuid uuid{};
    std::string id;  // hex(uuid)
    bool gripper = false;
    bool close = false;
    double duration = 0.0;
    std::vector<std::string> names;
    Request send_request;
    bool answered = false;
    std::int8_t status = kUnknown;  // kUnknown until accepted
    msg::Time stamp;
    bool cancel_requested = false;
    std::vector<Request> waiting;  // get_result requests to answer at the end
    std::int32_t error_code = 0;
    std::string error_string;
  };

  Impl(dds::Participant::Impl& p, RobotEndpoints endpoints, Callbacks callbacks)
      : e(std::move(endpoints)), cb(std::move(callbacks)) {
    state = std::make_unique<Writer<msg::JointState>>(p, topicName(e.joint_states), Qos::kCommand, 10);
    fjt = std::make_unique<ActionServerEndpoints<FollowJointTrajectory>>(
        p, trajectoryAction(e),
        [this](const auto& req, const auto& info) {
          const dds::JointTrajectory t = fromWire(req.goal().trajectory(), e.robot, hex(uuidOf(req.goal_id())));
          if (!onGoal(uuidOf(req.goal_id()), false, false, duration(t), t.names, info)) return;
          // A malformed goal (or one of no points) never reaches the robot:
          // it is rejected.
          if (t.points.empty() || !valid(t)) return report(t.command_id, dds::CommandState::kRejected, 0.0, "");
          if (cb.on_trajectory) cb.on_trajectory(t);
        },
        [this](const auto& req, const auto& info) { onGetResult(uuidOf(req.goal_id()), false, info); },
        [this](const auto& req, const auto& info) { onCancel(req, info, false); });
    if (!e.gripper_action.empty()) {
      gripper = std::make_unique<ActionServerEndpoints<wire::GripperCommand>>(
          p, e.gripper_action,
          [this](const auto& req, const auto& info) {
            const double position = req.goal().command().position();
            const bool close = closes(e, position);
            if (!onGoal(uuidOf(req.goal_id()), true, close, 0.0, {}, info)) return;
            if (!std::isfinite(position))
              return report(hex(uuidOf(req.goal_id())), dds::CommandState::kRejected, 0.0, "");
            if (cb.on_gripper) cb.on_gripper({e.robot, hex(uuidOf(req.goal_id())), close});
          },
          [this](const auto& req, const auto& info) { onGetResult(uuidOf(req.goal_id()), true, info); },
          [this](const auto& req, const auto& info) { onCancel(req, info, true); });
    }
    trajectory_topic = std::make_unique<Reader<msg::JointTrajectory>>(
        p, topicName(trajectoryTopic(e)), Qos::kCommand,
        [this](const msg::JointTrajectory& w, const fdds::SampleInfo&) {
          const dds::JointTrajectory t = fromWire(w, e.robot, "topic/" + std::to_string(++topic_samples));
          if (valid(t) && cb.on_trajectory) cb.on_trajectory(t);  // a malformed sample is dropped
        });
    if (!e.gripper_topic.empty()) {
      gripper_topic = std::make_unique<Reader<msg::Float64MultiArray>>(
          p, topicName(e.gripper_topic), Qos::kCommand,
          [this](const msg::Float64MultiArray& w, const fdds::SampleInfo&) {
            if (w.data().empty() || !std::isfinite(w.data().front()) || !cb.on_gripper) return;
            const double position = w.data().front();
            const bool close = closes(e, position);
            cb.on_gripper({e.robot, "topic/" + std::to_string(++topic_samples), close});
          });
    }
  }

  ~Impl() {
    // No callback from here on (any running one is waited for).
    if (gripper_topic) gripper_topic->close();
    trajectory_topic->close();
    if (gripper) gripper->close();
    fjt->close();
    gripper_topic.reset();
    trajectory_topic.reset();
    gripper.reset();
    fjt.reset();
  }

  Goal* find(const std::string& id) {
    for (Goal& g : goals)
      if (g.id == id) return &g;
    return nullptr;
  }
  Goal* find(const Uuid& uuid, bool is_gripper) {
    for (Goal& g : goals)
      if (g.uuid == uuid && g.gripper == is_gripper) return &g;
    return nullptr;
  }

  // A new goal; false (and that request answered "not accepted") when its
  // id is already a goal's: the first stands.
  bool onGoal(const Uuid& uuid, bool is_gripper, bool close, double seconds, std::vector<std::string> names,
              const fdds::SampleInfo& info) {
    Writes out;
    {
      std::lock_guard lock(mutex);
      if (find(uuid, is_gripper)) {
        Goal repeated;
        repeated.gripper = is_gripper;
        repeated.send_request = requestOf(info);
        answer(repeated, false, out);
      } else {
        addGoal(uuid, is_gripper, close, seconds, std::move(names), info);
        return true;
      }
    }
    run(out);
    return false;
  }

  // With mutex held.
  void addGoal(const Uuid& uuid, bool is_gripper, bool close, double seconds, std::vector<std::string> names,
               const fdds::SampleInfo& info) {
    Goal g;
    g.uuid = uuid;
    g.id = hex(uuid);
    g.gripper = is_gripper;
    g.close = close;
    g.duration = seconds;
    g.names = std::move(names);
    g.send_request = requestOf(info);
    goals.push_back(std::move(g));
    while (goals.size() > kKept) {
      auto old = std::find_if(goals.begin(), goals.end(), [](const Goal& x) { return goalTerminal(x.status); });
      goals.erase(old == goals.end() ? goals.begin() : old);
    }
  }

  // Writes prepared with the mutex held and made after it is released
  // (Fast DDS may deliver within the process synchronously: a reply written
  // with the mutex held could wait for a client that waits for this).
  using Writes = std::vector<std::function<void()>>;
  static void run(const Writes& writes) {
    for (const auto& w : writes) w();
  }

  // With mutex held: answers `g`'s send_goal.
  void answer(Goal& g, bool accepted, Writes& out) {
    if (g.answered) return;
    g.answered = true;
    g.stamp = timeOf(dds::nowNs());
    if (accepted) g.status = kGoalAccepted;
    const Request request = g.send_request;
    const msg::Time stamp = g.stamp;
    if (g.gripper) {
      out.push_back([this, accepted, stamp, request] {
        control_msgs::action::GripperCommand_SendGoal_Response r;
        r.accepted(accepted);
        r.stamp(stamp);
        const SampleIdentity related = request.replyTo();
        gripper->send_goal_reply.waitForReader(replyReader(request), kReplyMatch);
        gripper->send_goal_reply.write(r, &related);
      });
    } else {
      out.push_back([this, accepted, stamp, request] {
        control_msgs::action::FollowJointTrajectory_SendGoal_Response r;
        r.accepted(accepted);
        r.stamp(stamp);
        const SampleIdentity related = request.replyTo();
        fjt->send_goal_reply.waitForReader(replyReader(request), kReplyMatch);
        fjt->send_goal_reply.write(r, &related);
      });
    }
  }

  // With mutex held: answers a get_result request of `g`.
  void reply(const Goal& g, const Request& request, Writes& out) {
    if (g.gripper) {
      control_msgs::action::GripperCommand_GetResult_Response r;
      r.status(static_cast<char>(g.status));
      r.result().position(g.close ? e.gripper_closed : e.gripper_open);
      r.result().reached_goal(g.status == kGoalSucceeded);
      out.push_back([this, r, request]() mutable {
        const SampleIdentity related = request.replyTo();
        gripper->get_result_reply.waitForReader(replyReader(request), kReplyMatch);
        gripper->get_result_reply.write(r, &related);
      });
    } else {
      control_msgs::action::FollowJointTrajectory_GetResult_Response r;
      r.status(static_cast<char>(g.status));
      r.result().error_code(g.error_code);
      r.result().error_string(g.error_string);
      out.push_back([this, r, request]() mutable {
        const SampleIdentity related = request.replyTo();
        fjt->get_result_reply.waitForReader(replyReader(request), kReplyMatch);
        fjt->get_result_reply.write(r, &related);
      });
    }
  }

  // With mutex held: the status of every goal of one action.
  void publishStatus(bool is_gripper, Writes& out) {
    msg::GoalStatusArray array;
    for (const Goal& g : goals) {
      if (g.gripper != is_gripper || g.status == kUnknown) continue;
      msg::GoalStatus s;
      s.goal_info().goal_id(wireUuid(g.uuid));
      s.goal_info().stamp(g.stamp);
      s.status(static_cast<char>(g.status));
      array.status_list().push_back(s);
    }
    out.push_back([this, array, is_gripper]() mutable { (is_gripper ? gripper->status : fjt->status).write(array); });
  }

  void report(const std::string& id, dds::CommandState state_, double progress, const std::string& message) {
    Writes out;
    {
      std::lock_guard lock(mutex);
      Goal* g = find(id);
      if (!g || goalTerminal(g->status)) return;
      const bool is_gripper = g->gripper;
      bool run_after_unlock = false;  // g is gone (rejected)
      switch (state_) {
        case dds::CommandState::kRejected:
          answer(*g, false, out);
          goals.erase(std::find_if(goals.begin(), goals.end(), [&](const Goal& x) { return &x == g; }));
          publishStatus(is_gripper, out);
          run_after_unlock = true;
          break;
        case dds::CommandState::kAccepted: answer(*g, true, out); break;
        case dds::CommandState::kExecuting:
          answer(*g, true, out);
          if (g->status == kGoalAccepted) g->status = kGoalExecuting;
          if (!g->gripper) {
            control_msgs::action::FollowJointTrajectory_FeedbackMessage f;
            f.goal_id(wireUuid(g->uuid));
            f.feedback().header().stamp(timeOf(dds::nowNs()));
            f.feedback().joint_names(g->names);
            f.feedback().desired().time_from_start(durationOf(std::clamp(progress, 0.0, 1.0) * g->duration));
            out.push_back([this, f]() mutable { fjt->feedback.write(f); });
          }
          break;
        case dds::CommandState::kSucceeded:
        case dds::CommandState::kFailed: {
          answer(*g, true, out);
          const bool ok = state_ == dds::CommandState::kSucceeded;
          g->status = ok ? kGoalSucceeded : g->cancel_requested ? kCanceled : kAborted;
          g->error_code = ok || g->cancel_requested ? 0 : -4;  // PATH_TOLERANCE_VIOLATED
          g->error_string = ok ? "" : message;
          for (const Request& request : g->waiting) reply(*g, request, out);
          g->waiting.clear();
          break;
        }
      }
      if (!run_after_unlock) publishStatus(is_gripper, out);
    }
    run(out);
  }

  void onGetResult(const Uuid& uuid, bool is_gripper, const fdds::SampleInfo& info) {
    Writes out;
    {
      std::lock_guard lock(mutex);
      Goal* g = find(uuid, is_gripper);
      if (!g) {
        Goal unknown;
        unknown.gripper = is_gripper;
        reply(unknown, requestOf(info), out);
      } else if (goalTerminal(g->status)) {
        reply(*g, requestOf(info), out);
      } else {
        // A client asks once; a few more are answered too, beyond that the
        // oldest waiting request is dropped (bounded memory).
        if (g->waiting.size() >= kMaxWaiting) g->waiting.erase(g->waiting.begin());
        g->waiting.push_back(requestOf(info));
      }
    }
    run(out);
  }

  void onCancel(const msg::CancelRequest& req, const fdds::SampleInfo& info, bool is_gripper) {
    Writes out;
    bool stop = false;
    {
      std::lock_guard lock(mutex);
      const Uuid uuid = uuidOf(req.goal_info().goal_id());
      const std::uint64_t before = nsOf(req.goal_info().stamp());
      msg::CancelResponse r;
      r.return_code(0);
      bool terminated = false, known = false;
      for (Goal& g : goals) {
        if (g.gripper != is_gripper || g.status == kUnknown) continue;
        const bool named = isZero(uuid) ? (before == 0 || nsOf(g.stamp) <= before) : g.uuid == uuid;
        if (!named) continue;
        known = true;
        if (goalTerminal(g.status)) {
          terminated = true;
          continue;
        }
        g.cancel_requested = true;
        g.status = kCanceling;
        msg::GoalInfo gi;
        gi.goal_id(wireUuid(g.uuid));
        gi.stamp(g.stamp);
        r.goals_canceling().push_back(gi);
      }
      if (r.goals_canceling().empty()) r.return_code(!isZero(uuid) && !known ? 2 : terminated ? 3 : 1);
      const Request request = requestOf(info);
      out.push_back([this, r, request, is_gripper]() mutable {
        auto& writer = is_gripper ? gripper->cancel_reply : fjt->cancel_reply;
        const SampleIdentity related = request.replyTo();
        writer.waitForReader(replyReader(request), kReplyMatch);
        writer.write(r, &related);
      });
      if (!r.goals_canceling().empty()) publishStatus(is_gripper, out);
      stop = !r.goals_canceling().empty() && !is_gripper;
    }
    run(out);
    if (stop && cb.on_trajectory) cb.on_trajectory({e.robot, "cancel/" + std::to_string(++cancels), {}, {}});
  }

  RobotEndpoints e;
  Callbacks cb;
  std::mutex mutex;  // guards goals (never held across a write)
  std::deque<Goal> goals;
  std::atomic<std::uint64_t> topic_samples{0}, cancels{0};
  std::unique_ptr<Writer<msg::JointState>> state;
  std::unique_ptr<ActionServerEndpoints<FollowJointTrajectory>> fjt;
  std::unique_ptr<ActionServerEndpoints<wire::GripperCommand>> gripper;
  std::unique_ptr<Reader<msg::JointTrajectory>> trajectory_topic;
  std::unique_ptr<Reader<msg::Float64MultiArray>> gripper_topic;
};

ControllerServer::ControllerServer(dds::Participant& participant, RobotEndpoints endpoints, Callbacks callbacks) {
  checkEndpoints(endpoints);
  impl_ = std::make_unique<Impl>(participant.impl(), std::move(endpoints), std::move(callbacks));
}
ControllerServer::~ControllerServer() = default;

void ControllerServer::publishState(const dds::JointState& s) {
  msg::JointState w = toWire(s);
  impl_->state->write(w);
}

void ControllerServer::reportStatus(const std::string& id, dds::CommandState state, double progress,
                                    const std::string& message) {
  impl_->report(id, state, progress, message);
}

bool ControllerServer::waitForClient(std::chrono::milliseconds timeout) const {
  const Impl& i = *impl_;
  return waitUntil([&] { return i.fjt->send_goal.matched() > 0 && (!i.gripper || i.gripper->send_goal.matched() > 0); },
                   timeout);
}

}  // namespace kvp::ros2
