#pragma once
// Executor: walks a plan tree on robots (the KVP paper, Section III-D), with
// the arms at once where the plan's schedule allows it (kvp/schedule.h).
//
// - Each action runs on its own thread once what it waits for has ended
//   (start_waits.h): where a scheduled branch runs through the walk, the
//   actions the schedule has ending before it starts, and its timed partners
//   at their planned offset; elsewhere every earlier action, one at a time.
//   The walk reaches past a branch once its value is known, so only what
//   follows a sensing action waits for it.
// - A physical action (a node with a motion): each move segment becomes a
//   quintic trajectory (motion::quinticTrajectory) from the robot's *current*
//   joint state along the plan-time path, sampled every sample_period and
//   sent to the RobotPort; the executor waits for SUCCEEDED (timeout from the
//   trajectory's duration) and then for the state to reach the goal. Gripper
//   segments are gripper commands.
// - A sensing action (an action node without motion whose next node is a
//   branch), or a branch reached without a value: the value comes from an
//   injected value (injectSense, e.g. POST /v1/sense), else the latest
//   detection attribute (fluents of the form pred(object)), else a sense
//   request to the VisionPort; the branch follows it.
// - Monitoring while a robot moves or grips (on each action's thread): every robot of the plan must
//   keep sending state (state_timeout), the moving robot must stay within
//   path_tolerance of the commanded path, and FAILED, REJECTED or a timeout
//   end the command. Then every robot is stopped (a zero-point trajectory)
//   and the execution fails with the reason — unless the command FAILED,
//   replanning is on and the replanner returns a plan. A fault of one arm
//   stops every arm (the other actions end unfinished: "action" without
//   "ended" in the trace).
// - Objects that vision reports and the plan does not know, and known
//   objects reported moved (replanFor), trigger a replan once the actions
//   under way have ended (nothing new starts meanwhile). Every replan is in
//   the trace.
//
// Thread safety: run() blocks its caller; cancel(), injectSense() and
// snapshot() may be called from any thread meanwhile.

#include <atomic>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "execution/ports.h"
#include "execution/result.h"
#include "execution/start_waits.h"
#include "knowledge/plan.h"
#include "kvp/scene.h"
#include "kvp/schedule.h"
#include "kvp/session.h"

namespace kvp::execution {

// A plan with the motions of its physical action nodes.
struct ExecutablePlan {
  knowledge::Plan plan;
  std::map<int, ActionMotion> motions;  // action node -> its motion
  // The arms at once; without it (or off its branches) actions run one at a time.
  std::optional<Schedule> schedule;

  // @throws kvp::ValidationError if a motion refers to a node that is not an action.
  static ExecutablePlan fromScenePlan(const ScenePlanResult& result);
};

struct ExecutionOptions {
  // Time scale of the commanded trajectories: 2 plays them twice as fast.
  // Above 1 only for simulated robots (it exceeds the velocity limits).
  double speed = 1.0;                    // (0, 1000]
  motion::TrajectoryOptions trajectory;  // limits of the quintic trajectories
  double sample_period = 0.02;           // s, spacing of trajectory points (before speed)
  double path_tolerance = 0.1;           // rad (or m), largest joint deviation from the commanded path
  double state_timeout = 0.5;            // s, a robot without state for longer has dropped out
  double timeout_factor = 1.5;           // a move times out after duration / speed * factor + margin
  double timeout_margin = 2.0;           // s
  double gripper_timeout = 5.0;          // s
  double sense_timeout = 10.0;           // s, waiting for a sensed value
  double sense_retry = 1.0;              // s, an unanswered sense request is sent again (same id)
  bool replan_on_failure = true;         // a FAILED command asks the replanner
  int max_replans = 5;
  // Checked by validate(); @throws kvp::ValidationError naming the option.
  void validate() const;
};

// What the replanner is told; it answers with a new plan from the current
// knowledge and robot states, or nullopt (the execution then fails).
struct ReplanRequest {
  std::string reason;
  std::vector<std::string> new_objects;       // objects vision reported that the plan did not know
  std::vector<std::string> moved_objects;     // known objects seen away from where the plan has them (replanFor)
  std::map<std::string, std::string> sensed;  // fluent -> value, so far
  int node = -1;                              // where the walk stood (in the old plan): its next action
  std::set<int> done;                         // the old plan's action nodes that have ended (arms at once:
                                              // not always every node before `node`)
  std::map<std::string, RobotState> robots;   // latest states
};
using Replanner = std::function<std::optional<ExecutablePlan>(const ReplanRequest&)>;

class Executor {
 public:
  // `scene` gives the manipulators' chains (velocity limits) and the objects
  // the first plan knows. `vision` may be null (then values come only from
  // injectSense). Ports must outlive the executor.
  // @throws kvp::ValidationError for invalid options.
  Executor(std::shared_ptr<const Scene> scene, RobotPort& robots, VisionPort* vision, ExecutionOptions options = {});

  void setReplanner(Replanner replanner) { replanner_ = std::move(replanner); }

  // Runs `plan` to a leaf, a failure or a cancel; outcomes are values.
  // `execution_id` prefixes command and request ids.
  // @throws kvp::ValidationError if a motion names an unknown manipulator
  //   or robot (checked before anything moves).
  ExecutionResult run(const ExecutablePlan& plan, const std::string& execution_id = "exec");

  // Sticky: a cancel before or during run() ends it (every robot stopped).
  void cancel();
  // A value for `fluent` (normalised: trimmed; "true"/"false" lower-cased).
  // @throws kvp::ValidationError for an empty fluent or value.
  void injectSense(const std::string& fluent, const std::string& value);

  // Adds an event the walk did not cause (e.g. vision saw a known object
  // move: kind "object moved") to the trace, at the current node; `t` and
  // `stamp_ns` are set here, `node` when it is -1. Ignored unless running.
  void note(TraceEntry entry);

  // Asks for a replan before the next node because known object `object`
  // was seen somewhere the plan does not have it (ReplanRequest::
  // moved_objects; the caller has put it at its new place in the world the
  // replanner reads). Without a replanner nothing happens (a note() is the
  // only record); ignored unless running. If the replanner finds no plan,
  // the execution fails ("cannot replan for moved object X (why)"). True
  // when a replan is now due.
  bool replanFor(const std::string& object);

  struct Snapshot {
    ExecutionResult result;  // so far
    int current_node = -1;
  };
  Snapshot snapshot() const;

 private:
  struct Failure {
    std::string reason;
    bool replannable = false;  // a FAILED command
    bool halted = false;       // stopped because another action failed
  };
  struct Task;  // one action of the walk on its thread (executor.cpp)
  // Runs action `node` of `plan` (its motion, or its sensing) on task's thread.
  void runAction(Task& task, const ExecutablePlan& plan, int node);
  // Sends unless the walk is stopping (then false): nothing new moves after stopAll.
  bool send(const TrajectoryCommand& command);
  bool send(const GripperCommand& command);
  // Whether the arm of `motion` stands at the start of `path` (within
  // path_tolerance), by its robot's latest state; fills where the chain's
  // joints are in that state and the chain configuration.
  std::optional<Failure> atStart(const ActionMotion& motion, const motion::JointPath& path, std::vector<int>& indices,
                                 Eigen::VectorXd& current) const;
  // atStart for the first motion of every arm the plan moves.
  std::optional<Failure> checkStarts(const ExecutablePlan& plan) const;
  std::optional<Failure> executeMotion(Task& task, int node, const ActionMotion& motion);
  std::optional<Failure> executeMove(Task& task, int node, const ActionMotion& motion, const motion::JointPath& path,
                                     int segment);
  std::optional<Failure> executeGripper(Task& task, int node, const ActionMotion& motion, bool close, int segment);
  // Timed overlaps (kvp/schedule.h timed_with) keep their timing: before
  // phase `phase` (a segment) of `task` it waits until no timed partner
  // lags its plan by more than half the slack behind it, then marks the
  // phase begun; during a phase, keptTime fails once a partner is more than
  // the slack apart from it (every arm is then stopped).
  // A scheduled action's phases on the branch's clock (`w`: where the
  // schedule has it): its moves as the executor times them, scaled to the
  // scheduled duration, its gripper commands at Schedule::gripper_seconds.
  void planPhases(Task& task, const StartWaits& w, const ExecutablePlan& plan);
  std::optional<Failure> keepTime(Task& task, int phase);
  std::optional<Failure> keptTime(const Task& task);
  // Where `task` is on the branch's clock (s of plan time), from when its
  // phase under way began (the commands' timing); +inf once it has ended.
  // Under timing_mutex_.
  double position(const Task& task, Clock::time_point now) const;
  std::optional<Failure> monitor(const std::string& moving, const std::vector<motion::TrajectorySample>* path,
                                 const std::vector<int>* indices);
  // Polls command `command_id` (a `what`: "trajectory", "gripper") sent to
  // `robot` until SUCCEEDED; FAILED or REJECTED (replannable if FAILED), no
  // SUCCEEDED by `deadline` (the reason `late`) or a failure from check()
  // (e.g. monitor) is a Failure.
  template <class Check>
  std::optional<Failure> awaitSucceeded(const std::string& robot, const char* what, const std::string& command_id,
                                        Clock::time_point deadline, const std::string& late, Check&& check);
  std::optional<std::string> sense(int node, const std::string& fluent, std::string& value);
  std::vector<std::string> newObjects();
  std::optional<ExecutablePlan> replan(const std::string& reason, const std::vector<std::string>& new_objects, int node,
                                       const std::vector<std::string>& moved_objects = {});
  std::vector<std::string> takeMoved();
  void stopAll(const std::string& reason);
  void record(TraceEntry entry);
  void recordAt(TraceEntry entry, Clock::time_point at);  // with `t` from `at`
  void setNode(int node);
  std::optional<std::vector<int>> jointIndices(const RobotState& state, const std::vector<std::string>& names) const;
  const kinematics::Chain& chain(const std::string& manipulator);

  std::shared_ptr<const Scene> scene_;
  RobotPort& robots_;
  VisionPort* vision_;
  ExecutionOptions options_;
  Replanner replanner_;

  std::map<std::string, kinematics::Manipulator> manipulators_;
  std::set<std::string> plan_robots_;
  std::set<std::string> known_objects_;
  std::string execution_id_;
  std::atomic<int> command_seq_{0};
  std::atomic<bool> halt_{false};    // stopAll was called: every action's thread ends
  std::mutex command_mutex_;         // a command is sent, or halt_ set, under it
  mutable std::mutex timing_mutex_;  // guards the tasks' partners and phases begun
  double slack_ = 0;                 // s of plan time: the running plan's Schedule::slack
  Clock::time_point started_;

  std::atomic<bool> cancelled_{false};
  mutable std::mutex mutex_;  // guards result_, current_node_, injected_, moved_
  ExecutionResult result_;
  int current_node_ = -1;
  std::map<std::string, std::string> injected_;
  std::set<std::string> moved_;  // replanFor since the last replan
  std::string last_replan_;      // the outcome of the latest replan ("no plan", "replanner failed: ...")
  std::set<int> walk_done_;      // the current plan's action nodes that have ended (ReplanRequest::done)
  double first_start_ = 0;       // s: the first action's start (ExecutionResult::makespan); under mutex_
};

}  // namespace kvp::execution
