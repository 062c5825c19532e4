// The Executor (executor.h) and ExecutablePlan::fromScenePlan.
//
// Why the Executor stays one file: its parts (executing a motion, sensing,
// replanning, the trace) are members over one walk's shared state (the
// plan's robots, command ids, the mutex-guarded result, pending replan
// requests), and run() interleaves them with its own control flow (fail,
// switch to a replanned plan). Split across files, every part would need
// that state and these helpers through an internal header, and run() would
// still hold them together. What stands apart has its own file: the result
// and its JSON (result.h/.cpp), toString of the ports' states (ports.cpp).

#include "execution/executor.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <regex>
#include <sstream>
#include <system_error>
#include <thread>
#include <utility>

#include "core/error.h"
#include "execution/start_waits.h"

namespace kvp::execution {

namespace {

constexpr auto kPoll = std::chrono::milliseconds(2);

std::string fmt(double v, int precision = 3) {
  std::ostringstream out;
  out.precision(precision);
  out << v;
  return out.str();
}

double seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

std::uint64_t wallNs() {
  return static_cast<std::uint64_t>(
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
          .count());
}

std::string normalise(const std::string& value) {
  std::size_t b = 0, e = value.size();
  while (b < e && std::isspace(static_cast<unsigned char>(value[b]))) ++b;
  while (e > b && std::isspace(static_cast<unsigned char>(value[e - 1]))) --e;
  std::string v = value.substr(b, e - b);
  std::string lower = v;
  std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return std::tolower(c); });
  if (lower == "true" || lower == "false") return lower;
  return v;
}

// Largest |a_i - b_i| and its index.
std::pair<double, int> maxDeviation(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  double worst = 0.0;
  int at = 0;
  for (Eigen::Index i = 0; i < a.size(); ++i) {
    const double d = std::abs(a[i] - b[i]);
    if (d > worst) worst = d, at = static_cast<int>(i);
  }
  return {worst, at};
}

void checkActionNode(const knowledge::Plan& plan, int node) {
  if (node < 0 || node >= static_cast<int>(plan.nodes.size()) ||
      plan.nodes[static_cast<std::size_t>(node)].kind != knowledge::PlanNode::Kind::kAction)
    throw ValidationError("scene plan: motion of node " + std::to_string(node) + ", which is not an action node");
}

// Scene plans either share motions between nodes (node_motion: node -> index
// into motions) or give each motion its node (ActionMotion::node); a template
// so that this file builds against either shape of kvp/session.h.
template <class Result>
ExecutablePlan fromScenePlanImpl(const Result& result) {
  ExecutablePlan out;
  out.plan = result.result.plan;
  if constexpr (requires { result.node_motion; }) {
    for (const auto& [node, id] : result.node_motion) {
      checkActionNode(out.plan, node);
      if (id < 0 || id >= static_cast<int>(result.motions.size()))
        throw ValidationError("scene plan: node " + std::to_string(node) + " refers to motion " + std::to_string(id) +
                              ", but there are " + std::to_string(result.motions.size()));
      out.motions.emplace(node, result.motions[static_cast<std::size_t>(id)]);
    }
  } else {
    for (const auto& m : result.motions) {
      checkActionNode(out.plan, m.node);
      out.motions.emplace(m.node, m);
    }
  }
  if constexpr (requires { result.schedule; }) out.schedule = result.schedule;
  return out;
}

}  // namespace

ExecutablePlan ExecutablePlan::fromScenePlan(const ScenePlanResult& result) { return fromScenePlanImpl(result); }

void ExecutionOptions::validate() const {
  auto positive = [](const char* name, double v) {
    if (!std::isfinite(v) || v <= 0.0)
      throw ValidationError(std::string("execution options: ") + name + " = " + fmt(v) +
                            ", expected a finite value > 0");
  };
  positive("speed", speed);
  if (speed > 1000.0) throw ValidationError("execution options: speed = " + fmt(speed) + ", at most 1000");
  positive("sample_period", sample_period);
  positive("path_tolerance", path_tolerance);
  positive("state_timeout", state_timeout);
  positive("timeout_factor", timeout_factor);
  positive("gripper_timeout", gripper_timeout);
  positive("sense_timeout", sense_timeout);
  positive("sense_retry", sense_retry);
  if (!std::isfinite(timeout_margin) || timeout_margin < 0.0)
    throw ValidationError("execution options: timeout_margin = " + fmt(timeout_margin) + ", expected >= 0");
  if (max_replans < 0) throw ValidationError("execution options: max_replans must be >= 0");
}

Executor::Executor(std::shared_ptr<const Scene> scene, RobotPort& robots, VisionPort* vision, ExecutionOptions options)
    : scene_(std::move(scene)), robots_(robots), vision_(vision), options_(std::move(options)) {
  if (!scene_) throw ValidationError("executor: no scene");
  options_.validate();
}

void Executor::cancel() { cancelled_.store(true); }

void Executor::injectSense(const std::string& fluent, const std::string& value) {
  const std::string f = normalise(fluent), v = normalise(value);
  if (f.empty()) throw ValidationError("sense: empty fluent");
  if (v.empty()) throw ValidationError("sense: empty value for " + f);
  std::lock_guard lock(mutex_);
  injected_[f] = v;
}

Executor::Snapshot Executor::snapshot() const {
  std::lock_guard lock(mutex_);
  return {result_, current_node_};
}

void Executor::record(TraceEntry entry) { recordAt(std::move(entry), Clock::now()); }

void Executor::recordAt(TraceEntry entry, Clock::time_point at) {
  entry.t = seconds(at - started_);
  entry.stamp_ns = wallNs();
  std::lock_guard lock(mutex_);
  result_.trace.push_back(std::move(entry));
}

void Executor::note(TraceEntry entry) {
  std::lock_guard lock(mutex_);
  if (result_.state != ExecutionState::kRunning) return;
  entry.t = seconds(Clock::now() - started_);  // started_ is set before the state becomes running
  entry.stamp_ns = wallNs();
  if (entry.node < 0) entry.node = current_node_;
  result_.trace.push_back(std::move(entry));
}

bool Executor::replanFor(const std::string& object) {
  std::lock_guard lock(mutex_);
  if (result_.state != ExecutionState::kRunning || !replanner_) return false;
  moved_.insert(object);
  return true;
}

std::vector<std::string> Executor::takeMoved() {
  std::lock_guard lock(mutex_);
  std::vector<std::string> out(moved_.begin(), moved_.end());
  moved_.clear();
  return out;
}

void Executor::setNode(int node) {
  std::lock_guard lock(mutex_);
  current_node_ = node;
}

const kinematics::Chain& Executor::chain(const std::string& manipulator) {
  auto it = manipulators_.find(manipulator);
  if (it != manipulators_.end()) return it->second.chain;
  auto found = scene_->findManipulator(manipulator);
  if (!found) throw ValidationError("execution: motion for unknown manipulator '" + manipulator + "'");
  const RobotDecl& r = scene_->robots()[static_cast<std::size_t>(found->first)];
  const ManipulatorDecl& m = r.manipulators[static_cast<std::size_t>(found->second)];
  return manipulators_.emplace(manipulator, makeManipulator(r, m)).first->second.chain;
}

std::optional<std::vector<int>> Executor::jointIndices(const RobotState& state,
                                                       const std::vector<std::string>& names) const {
  std::vector<int> out;
  for (const std::string& n : names) {
    auto it = std::find(state.names.begin(), state.names.end(), n);
    if (it == state.names.end() || static_cast<std::size_t>(it - state.names.begin()) >= state.positions.size())
      return std::nullopt;
    out.push_back(static_cast<int>(it - state.names.begin()));
  }
  return out;
}

bool Executor::send(const TrajectoryCommand& command) {
  std::lock_guard lock(command_mutex_);
  if (halt_.load()) return false;
  robots_.sendTrajectory(command);
  return true;
}

bool Executor::send(const GripperCommand& command) {
  std::lock_guard lock(command_mutex_);
  if (halt_.load()) return false;
  robots_.sendGripper(command);
  return true;
}

void Executor::stopAll(const std::string& reason) {
  {
    std::lock_guard lock(command_mutex_);  // no action's thread sends after this
    halt_.store(true);
  }
  std::set<std::string> all = plan_robots_;
  for (const std::string& r : robots_.robots()) all.insert(r);
  for (const std::string& r : all) {
    TrajectoryCommand stop{r, execution_id_ + "/stop/" + std::to_string(++command_seq_), {}, {}};
    robots_.sendTrajectory(stop);
    TraceEntry e;
    e.kind = "stop";
    e.robot = r;
    e.command_id = stop.command_id;
    e.text = reason;
    record(std::move(e));
  }
}

std::optional<Executor::Failure> Executor::monitor(const std::string& moving,
                                                   const std::vector<motion::TrajectorySample>* path,
                                                   const std::vector<int>* indices) {
  if (cancelled_.load()) return Failure{"cancelled", false};
  if (halt_.load()) return Failure{"stopped with every arm", false, true};
  const Clock::time_point now = Clock::now();
  for (const std::string& r : plan_robots_) {
    std::optional<RobotState> s = robots_.state(r);
    if (!s) return Failure{"robot " + r + ": no joint state", false};
    const double age = seconds(now - s->received);
    if (age > options_.state_timeout)
      return Failure{"robot " + r + ": no joint state for " + fmt(age) + " s (dropped out)", false};
    if (r != moving || !path || !indices || path->empty()) continue;
    Eigen::VectorXd q(static_cast<Eigen::Index>(indices->size()));
    for (std::size_t i = 0; i < indices->size(); ++i)
      q[static_cast<Eigen::Index>(i)] = s->positions[static_cast<std::size_t>((*indices)[i])];
    double best = std::numeric_limits<double>::infinity();
    int worst_joint = 0;
    for (const motion::TrajectorySample& p : *path) {
      auto [d, j] = maxDeviation(q, p.position);
      if (d < best) best = d, worst_joint = j;
    }
    if (best > options_.path_tolerance)
      return Failure{"robot " + r + " strayed " + fmt(best) + " from the commanded path (joint " +
                         s->names[static_cast<std::size_t>((*indices)[static_cast<std::size_t>(worst_joint)])] +
                         ", tolerance " + fmt(options_.path_tolerance) + ")",
                     false};
  }
  return std::nullopt;
}

template <class Check>
std::optional<Executor::Failure> Executor::awaitSucceeded(const std::string& robot, const char* what,
                                                          const std::string& command_id, Clock::time_point deadline,
                                                          const std::string& late, Check&& check) {
  while (true) {
    if (auto f = check()) return f;
    if (std::optional<CommandStatus> st = robots_.status(robot, command_id)) {
      if (st->state == CommandState::kSucceeded) return std::nullopt;
      if (st->state == CommandState::kFailed || st->state == CommandState::kRejected)
        return Failure{"robot " + robot + ": " + what + " " + command_id + " " + toString(st->state) +
                           (st->message.empty() ? "" : ": " + st->message),
                       st->state == CommandState::kFailed};
    }
    if (Clock::now() > deadline) return Failure{"robot " + robot + ": " + late, false};
    std::this_thread::sleep_for(kPoll);
  }
}

std::optional<Executor::Failure> Executor::atStart(const ActionMotion& m, const motion::JointPath& path,
                                                   std::vector<int>& indices, Eigen::VectorXd& current) const {
  const std::optional<RobotState> s = robots_.state(m.robot);
  if (!s) return Failure{"robot " + m.robot + ": no joint state", false};
  std::optional<std::vector<int>> found = jointIndices(*s, m.joint_names);
  if (!found) return Failure{"robot " + m.robot + ": its joint state lacks a joint of " + m.manipulator, false};
  indices = std::move(*found);
  current.resize(static_cast<Eigen::Index>(indices.size()));
  for (std::size_t i = 0; i < indices.size(); ++i)
    current[static_cast<Eigen::Index>(i)] = s->positions[static_cast<std::size_t>(indices[i])];
  if (path.front().size() != current.size())
    return Failure{"motion of " + m.manipulator + ": path has " + std::to_string(path.front().size()) +
                       " joints, the chain " + std::to_string(current.size()),
                   false};
  auto [off, joint] = maxDeviation(current, path.front());
  if (off > options_.path_tolerance)
    return Failure{"robot " + m.robot + " is " + fmt(off) + " from the planned start (joint " +
                       m.joint_names[static_cast<std::size_t>(joint)] + ")",
                   false};
  return std::nullopt;
}

std::optional<Executor::Failure> Executor::checkStarts(const ExecutablePlan& plan) const {
  // Every branch starts an arm at the same place: its first motion on any
  // path starts where the plan has it.
  std::set<std::string> seen;
  std::vector<int> stack{plan.plan.root};
  std::set<int> visited;
  while (!stack.empty()) {
    const int node = stack.back();
    stack.pop_back();
    if (node < 0 || node >= static_cast<int>(plan.plan.nodes.size()) || !visited.insert(node).second) continue;
    const knowledge::PlanNode& n = plan.plan.nodes[static_cast<std::size_t>(node)];
    if (n.kind == knowledge::PlanNode::Kind::kBranch) {
      for (auto it = n.on.rbegin(); it != n.on.rend(); ++it) stack.push_back(it->second);
      continue;
    }
    if (n.kind == knowledge::PlanNode::Kind::kDone) continue;
    if (auto motion = plan.motions.find(node); motion != plan.motions.end()) {
      const ActionMotion& m = motion->second;
      auto move = std::find_if(m.segments.begin(), m.segments.end(), [](const MotionSegment& seg) {
        return seg.kind == MotionSegment::Kind::kMove && !seg.path.empty();
      });
      if (move != m.segments.end() && seen.insert(m.manipulator).second) {
        std::vector<int> indices;
        Eigen::VectorXd current;
        if (std::optional<Failure> f = atStart(m, move->path, indices, current)) {
          f->reason += ": the plan starts " + m.manipulator + " at " +
                       (m.from.empty() ? "where it stood when the plan was made" : m.from) +
                       " (bring it there first, e.g. home)";
          return f;
        }
      }
    }
    stack.push_back(n.next);
  }
  return std::nullopt;
}

std::optional<Executor::Failure> Executor::executeMove(Task& task, int node, const ActionMotion& m,
                                                       const motion::JointPath& path, int segment) {
  if (path.empty()) return std::nullopt;
  const kinematics::Chain& c = chain(m.manipulator);
  std::vector<int> indices;
  Eigen::VectorXd current;
  if (std::optional<Failure> f = atStart(m, path, indices, current)) return f;

  motion::JointPath from_here = path;
  from_here.front() = current;
  motion::Trajectory trajectory;
  try {
    trajectory = motion::quinticTrajectory(c, from_here, options_.trajectory);
  } catch (const Error& e) {
    return Failure{"trajectory for " + m.manipulator + ": " + e.message(), false};
  }
  if (trajectory.duration() <= 0.0) return std::nullopt;  // already there
  const std::vector<motion::TrajectorySample> samples = trajectory.sample(options_.sample_period);

  const double speed = options_.speed;
  TrajectoryCommand command;
  command.robot = m.robot;
  command.command_id = execution_id_ + "/n" + std::to_string(node) + "/s" + std::to_string(segment) + "/" +
                       std::to_string(++command_seq_);
  command.names = m.joint_names;
  command.points.reserve(samples.size());
  for (const motion::TrajectorySample& p : samples)
    command.points.push_back({p.time / speed, p.position, p.velocity * speed, p.acceleration * speed * speed});
  const double duration = trajectory.duration() / speed;

  TraceEntry e;
  e.kind = "move";
  e.node = node;
  e.robot = m.robot;
  e.command_id = command.command_id;
  e.text = m.manipulator + " segment " + std::to_string(segment);
  e.duration = duration;
  record(e);
  if (auto f = keepTime(task, segment)) return f;
  if (!send(command)) return Failure{"stopped with every arm", false, true};

  const Clock::time_point sent = Clock::now();
  const auto deadline = sent + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(
                                   duration * options_.timeout_factor + options_.timeout_margin));
  if (auto f = awaitSucceeded(
          m.robot, "trajectory", command.command_id, deadline,
          "no SUCCEEDED for " + command.command_id + " within " + fmt(seconds(deadline - sent)) + " s", [&] {
            if (auto f = monitor(m.robot, &samples, &indices)) return f;
            return keptTime(task);
          }))
    return f;
  // SUCCEEDED: the state must arrive at the goal (allowing for state lag).
  const Eigen::VectorXd& goal = samples.back().position;
  const auto settle =
      Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(options_.state_timeout));
  double last = 0.0;
  while (true) {
    if (auto f = monitor(m.robot, &samples, &indices)) return f;
    std::optional<RobotState> now = robots_.state(m.robot);
    Eigen::VectorXd q(goal.size());
    for (std::size_t i = 0; i < indices.size(); ++i)
      q[static_cast<Eigen::Index>(i)] = now->positions[static_cast<std::size_t>(indices[i])];
    last = maxDeviation(q, goal).first;
    if (last <= options_.path_tolerance) break;
    if (Clock::now() > settle)
      return Failure{"robot " + m.robot + " reported SUCCEEDED for " + command.command_id + " but is " + fmt(last) +
                         " from the goal",
                     false};
    std::this_thread::sleep_for(kPoll);
  }
  TraceEntry done;
  done.kind = "moved";
  done.node = node;
  done.robot = m.robot;
  done.command_id = command.command_id;
  done.duration = seconds(Clock::now() - sent);
  record(std::move(done));
  return std::nullopt;
}

std::optional<Executor::Failure> Executor::executeGripper(Task& task, int node, const ActionMotion& m, bool close,
                                                          int segment) {
  GripperCommand command{m.robot,
                         execution_id_ + "/n" + std::to_string(node) + "/s" + std::to_string(segment) + "/" +
                             std::to_string(++command_seq_),
                         close};
  TraceEntry e;
  e.kind = "gripper";
  e.node = node;
  e.robot = m.robot;
  e.command_id = command.command_id;
  e.text = close ? "close" : "open";
  record(std::move(e));
  if (auto f = keepTime(task, segment)) return f;
  if (!send(command)) return Failure{"stopped with every arm", false, true};
  const Clock::time_point sent = Clock::now();
  const auto deadline =
      sent + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(options_.gripper_timeout));
  return awaitSucceeded(
      m.robot, "gripper", command.command_id, deadline,
      "no SUCCEEDED for gripper " + command.command_id + " within " + fmt(options_.gripper_timeout) + " s", [&] {
        if (auto f = monitor("", nullptr, nullptr)) return f;
        return keptTime(task);
      });
}

std::optional<Executor::Failure> Executor::executeMotion(Task& task, int node, const ActionMotion& m) {
  int segment = 0;
  for (const MotionSegment& s : m.segments) {
    std::optional<Failure> f = s.kind == MotionSegment::Kind::kMove ? executeMove(task, node, m, s.path, segment)
                                                                    : executeGripper(task, node, m, s.close, segment);
    if (f) return f;
    ++segment;
  }
  return std::nullopt;
}

std::optional<std::string> Executor::sense(int node, const std::string& fluent, std::string& value) {
  static const std::regex unary(R"(^\s*([A-Za-z_][A-Za-z0-9_\-]*)\s*\(\s*([A-Za-z_][A-Za-z0-9_\-]*)\s*\)\s*$)");
  std::smatch match;
  const bool is_unary = std::regex_match(fluent, match, unary);
  const std::string predicate = is_unary ? match[1].str() : "", object = is_unary ? match[2].str() : "";
  const Clock::time_point asked = Clock::now();
  std::string request_id, source;

  auto lookup = [&]() -> bool {
    {
      std::lock_guard lock(mutex_);
      auto it = injected_.find(normalise(fluent));
      if (it != injected_.end()) {
        value = it->second, source = "injected";
        return true;
      }
    }
    if (!vision_) return false;
    if (is_unary) {
      if (std::optional<SensedValue> v = vision_->attribute(object, predicate)) {
        value = normalise(v->value), source = "detection";
        return true;
      }
    }
    if (!request_id.empty()) {
      if (std::optional<SensedValue> v = vision_->senseResult(request_id)) {
        value = normalise(v->value), source = "sense request " + request_id;
        return true;
      }
    }
    return false;
  };

  bool found = lookup();
  if (!found && vision_) {
    request_id = execution_id_ + "/sense/" + std::to_string(++command_seq_);
    TraceEntry e;
    e.kind = "sense request";
    e.node = node;
    e.text = fluent;
    e.command_id = request_id;
    record(std::move(e));
    vision_->requestSense(request_id, fluent);
  }
  const auto deadline =
      asked + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(options_.sense_timeout));
  Clock::time_point last_request = Clock::now();
  while (!found) {
    if (auto f = monitor("", nullptr, nullptr)) return f->reason;
    // A request can be lost while vision is still being discovered (volatile
    // topics keep nothing for late readers): ask again, same id.
    if (!request_id.empty() && seconds(Clock::now() - last_request) >= options_.sense_retry) {
      vision_->requestSense(request_id, fluent);
      last_request = Clock::now();
    }
    if (Clock::now() > deadline)
      return "no value for " + fluent + " within " + fmt(options_.sense_timeout) + " s" +
             (vision_ ? "" : " (no vision: only a posted value can answer)");
    std::this_thread::sleep_for(kPoll);
    found = lookup();
  }
  TraceEntry e;
  e.kind = "sensed";
  e.node = node;
  e.text = fluent;
  e.value = value;
  e.source = source;
  e.duration = seconds(Clock::now() - asked);
  record(std::move(e));
  std::lock_guard lock(mutex_);
  result_.sensed[fluent] = value;
  return std::nullopt;
}

std::vector<std::string> Executor::newObjects() {
  std::vector<std::string> out;
  if (!vision_) return out;
  for (const std::string& o : vision_->objects())
    if (known_objects_.insert(o).second) out.push_back(o);
  return out;
}

std::optional<ExecutablePlan> Executor::replan(const std::string& reason, const std::vector<std::string>& new_objects,
                                               int node, const std::vector<std::string>& moved_objects) {
  int replans;
  {
    std::lock_guard lock(mutex_);
    replans = result_.replans;
  }
  TraceEntry e;
  e.kind = "replan";
  e.node = node;
  e.text = reason;
  auto give = [&](std::string value) -> std::optional<ExecutablePlan> {
    e.value = std::move(value);
    last_replan_ = e.value;
    record(std::move(e));
    return std::nullopt;
  };
  if (!replanner_) return give("no replanner");
  if (replans >= options_.max_replans) return give("replan limit " + std::to_string(options_.max_replans) + " reached");
  ReplanRequest request;
  request.reason = reason;
  request.new_objects = new_objects;
  request.moved_objects = moved_objects;
  request.node = node;
  request.done = walk_done_;
  {
    std::lock_guard lock(mutex_);
    request.sensed = result_.sensed;
    ++result_.replans;
  }
  for (const std::string& r : plan_robots_)
    if (auto s = robots_.state(r)) request.robots.emplace(r, *s);
  const Clock::time_point t0 = Clock::now();
  std::optional<ExecutablePlan> plan;
  try {
    plan = replanner_(request);
  } catch (const std::exception& ex) {
    e.duration = seconds(Clock::now() - t0);
    return give(std::string("replanner failed: ") + ex.what());
  }
  e.duration = seconds(Clock::now() - t0);
  e.value = plan ? "new plan (" + std::to_string(plan->plan.nodes.size()) + " nodes)" : "no plan";
  last_replan_ = e.value;
  record(std::move(e));
  return plan;
}

struct Executor::Task {
  int node = -1;
  Clock::time_point started;
  std::optional<Failure> failure;  // written by the thread before `ended`
  std::atomic<bool> ended{false};
  std::thread thread;
  // Timed overlaps: its place on the branch's clock (plan time), its phases
  // (a segment each: start from the action's start, duration), and, under
  // timing_mutex_, when each phase began and its timed partners.
  struct Phase {
    double start = 0, duration = 0;
  };
  double scheduled = 0;
  std::vector<Phase> phases;
  int current = -1;         // the phase under way (a move already where it goes has none)
  Clock::time_point begun;  // when it began
  std::vector<const Task*> partners;
};

void Executor::planPhases(Task& t, const StartWaits& w, const ExecutablePlan& plan) {
  t.scheduled = w.start;
  auto motion = plan.motions.find(t.node);
  if (motion == plan.motions.end() || !plan.schedule) return;
  const double grip = plan.schedule->gripper_seconds;
  std::vector<double> moves;  // per segment: a move's time as the executor would command it, 0 for a gripper
  double moving = 0, grips = 0;
  for (const MotionSegment& seg : motion->second.segments) {
    double d = 0;
    if (seg.kind == MotionSegment::Kind::kGripper) {
      grips += grip;
    } else if (seg.path.size() >= 2) {
      try {
        d = motion::quinticTrajectory(chain(motion->second.manipulator), seg.path, options_.trajectory).duration();
      } catch (const Error&) {
        d = 0;  // executeMove says why when it gets there
      }
    }
    moves.push_back(d);
    moving += d;
  }
  // The moves scaled to the scheduled duration (the planner may time them with other limits).
  const double scheduled_moves = (w.end - w.start) - grips;
  const double scale = moving > 0 && scheduled_moves > 0 ? scheduled_moves / moving : 1.0;
  double at = 0;
  for (std::size_t i = 0; i < moves.size(); ++i) {
    const bool gripper = motion->second.segments[i].kind == MotionSegment::Kind::kGripper;
    const double d = gripper ? grip : moves[i] * scale;
    t.phases.push_back({at, d});
    at += d;
  }
}

double Executor::position(const Task& t, Clock::time_point now) const {
  if (t.ended.load()) return std::numeric_limits<double>::infinity();
  if (t.current < 0 || t.current >= static_cast<int>(t.phases.size())) return t.scheduled;
  const Task::Phase& p = t.phases[static_cast<std::size_t>(t.current)];
  const double into = seconds(now - t.begun) * options_.speed;
  return t.scheduled + p.start + std::min(p.duration, into);
}

std::optional<Executor::Failure> Executor::keepTime(Task& task, int phase) {
  while (true) {
    {
      std::lock_guard lock(timing_mutex_);
      const bool planned = phase >= 0 && phase < static_cast<int>(task.phases.size());
      const double here = planned ? task.scheduled + task.phases[static_cast<std::size_t>(phase)].start : 0.0;
      bool behind = false;  // a partner lags behind where this phase begins
      const Clock::time_point now = Clock::now();
      for (const Task* p : task.partners)
        if (planned && here - position(*p, now) > 0.5 * slack_) behind = true;
      if (!behind) {
        task.current = phase;
        task.begun = Clock::now();
        return std::nullopt;
      }
    }
    if (auto f = monitor("", nullptr, nullptr)) return f;
    std::this_thread::sleep_for(kPoll);
  }
}

std::optional<Executor::Failure> Executor::keptTime(const Task& task) {
  std::lock_guard lock(timing_mutex_);
  if (task.partners.empty()) return std::nullopt;
  const Clock::time_point now = Clock::now();
  const double here = position(task, now);
  for (const Task* p : task.partners) {
    const double there = position(*p, now);
    if (std::isfinite(there) && std::abs(here - there) > slack_ + 1e-9)
      return Failure{"a timed overlap with node " + std::to_string(p->node) + " lost its timing (" +
                         fmt(std::abs(here - there)) + " s of plan time apart: at " + fmt(here, 4) + " s and " +
                         fmt(there, 4) + " s of the branch's clock; slack " + fmt(slack_) + " s)",
                     false};
  }
  return std::nullopt;
}

void Executor::runAction(Task& task, const ExecutablePlan& plan, int node) {
  const knowledge::PlanNode& n = plan.plan.nodes[static_cast<std::size_t>(node)];
  const auto motion = plan.motions.find(node);
  TraceEntry e;
  e.kind = "action";
  e.node = node;
  e.text = n.call();
  if (motion != plan.motions.end()) e.robot = motion->second.robot;
  recordAt(e, task.started);  // when the walk started it (its thread may start later)
  std::optional<Failure> failure;
  try {
    if (motion != plan.motions.end()) {
      failure = executeMotion(task, node, motion->second);
    } else if (n.next >= 0 && n.next < static_cast<int>(plan.plan.nodes.size()) &&
               plan.plan.nodes[static_cast<std::size_t>(n.next)].kind == knowledge::PlanNode::Kind::kBranch) {
      std::string value;
      if (std::optional<std::string> why = sense(node, plan.plan.nodes[static_cast<std::size_t>(n.next)].branch, value))
        failure = Failure{*why, false};
    }
  } catch (const std::exception& ex) {
    failure = Failure{ex.what(), false};
  }
  if (!failure) {
    const Clock::time_point now = Clock::now();
    TraceEntry end = e;
    end.kind = "ended";
    end.duration = seconds(now - task.started);
    record(end);
    std::lock_guard lock(mutex_);
    const double from = seconds(task.started - started_), to = seconds(now - started_);
    first_start_ = std::min(first_start_, from);
    result_.makespan = std::max(0.0, to - first_start_);
    result_.sequential_duration += end.duration;
  }
  if (failure) {
    std::lock_guard lock(command_mutex_);  // no other action sends a command before the walk stops them all
    halt_.store(true);
  }
  task.failure = std::move(failure);
  task.ended.store(true);
}

ExecutionResult Executor::run(const ExecutablePlan& first, const std::string& execution_id) {
  auto prepare = [this](const ExecutablePlan& p) {
    for (const auto& [node, m] : p.motions) {
      if (node < 0 || node >= static_cast<int>(p.plan.nodes.size()) ||
          p.plan.nodes[static_cast<std::size_t>(node)].kind != knowledge::PlanNode::Kind::kAction)
        throw ValidationError("execution: motion for node " + std::to_string(node) + ", not an action node");
      const kinematics::Chain& c = chain(m.manipulator);
      auto found = scene_->findManipulator(m.manipulator);
      const std::string& owner = scene_->robots()[static_cast<std::size_t>(found->first)].name;
      if (owner != m.robot)
        throw ValidationError("execution: manipulator " + m.manipulator + " belongs to robot " + owner + ", not '" +
                              m.robot + "'");
      if (m.joint_names != c.jointNames())
        throw ValidationError("execution: joint names of the motion of node " + std::to_string(node) +
                              " differ from the chain of " + m.manipulator);
      plan_robots_.insert(m.robot);
    }
  };
  plan_robots_.clear();
  prepare(first);
  execution_id_ = execution_id;
  started_ = Clock::now();
  halt_.store(false);
  known_objects_.clear();
  for (const SceneObject& o : scene_->objects()) known_objects_.insert(o.name);
  {
    std::lock_guard lock(mutex_);
    moved_.clear();
    result_ = ExecutionResult{};
    result_.state = ExecutionState::kRunning;
    first_start_ = std::numeric_limits<double>::infinity();
  }

  // The walk of the current plan: its actions as reached (start_waits.h),
  // their tasks once started, and the next node to reach.
  ExecutablePlan plan = first;
  slack_ = plan.schedule ? plan.schedule->slack : 0.0;  // before any action's thread
  std::vector<int> walk;
  std::vector<std::unique_ptr<Task>> tasks;
  std::vector<StartWaits> waits;
  int frontier = plan.plan.root;
  std::size_t steps = 0;
  walk_done_.clear();
  // Every task's thread ends before run() returns, whatever it returns.
  struct Joiner {
    std::vector<std::unique_ptr<Task>>& tasks;
    std::atomic<bool>& halt;
    void join() {
      for (auto& t : tasks)
        if (t && t->thread.joinable()) t->thread.join();
    }
    ~Joiner() {
      halt.store(true);
      join();
    }
  } joiner{tasks, halt_};
  auto running = [&] {
    return std::any_of(tasks.begin(), tasks.end(), [](const auto& t) { return t && !t->ended.load(); });
  };

  auto finish = [this](ExecutionState state, std::string reason, int leaf) {
    std::lock_guard lock(mutex_);
    result_.state = state;
    result_.reason = std::move(reason);
    result_.leaf = leaf;
    result_.duration = seconds(Clock::now() - started_);
    return result_;
  };
  auto fail = [&](const std::string& reason, int node) {
    TraceEntry e;
    e.kind = "failure";
    e.node = node;
    e.text = reason;
    record(std::move(e));
    stopAll(reason);
    joiner.join();
    if (cancelled_.load()) return finish(ExecutionState::kCancelled, "cancelled", -1);
    return finish(ExecutionState::kFailed, reason, -1);
  };

  // Every robot of the plan must be heard from before anything moves.
  const auto first_state_deadline =
      started_ + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(options_.state_timeout));
  for (std::optional<Failure> f = monitor("", nullptr, nullptr); f; f = monitor("", nullptr, nullptr)) {
    if (Clock::now() > first_state_deadline || f->reason == "cancelled")
      return fail(f->reason == "cancelled" ? f->reason : f->reason + " (is its driver on this DDS domain?)", -1);
    std::this_thread::sleep_for(kPoll);
  }

  // Every arm where the plan starts it, before anything moves.
  if (std::optional<Failure> f = checkStarts(first)) return fail(f->reason, -1);

  // The first action not started: where a replan finds the walk.
  auto nextNode = [&] {
    for (std::size_t i = 0; i < walk.size(); ++i)
      if (!tasks[i]) return walk[i];
    return frontier;
  };
  // A replanned plan, from its root (every task has ended); or why it cannot run.
  auto switchTo = [&](ExecutablePlan&& next) -> std::optional<std::string> {
    joiner.join();
    try {
      prepare(next);
    } catch (const Error& e) {
      return "replanned plan: " + e.message();
    }
    plan = std::move(next);
    slack_ = plan.schedule ? plan.schedule->slack : 0.0;  // no action runs now
    walk.clear(), tasks.clear(), waits.clear(), walk_done_.clear();
    frontier = plan.plan.root;
    steps = 0;
    halt_.store(false);
    return std::nullopt;
  };
  std::vector<std::string> fresh;  // new objects, replanned for once what runs has ended
  // The actions that ended (ReplanRequest::done), read just before a replan.
  auto refreshDone = [&] {
    for (std::size_t i = 0; i < tasks.size(); ++i)
      if (tasks[i] && tasks[i]->ended.load() && !tasks[i]->failure) walk_done_.insert(walk[i]);
  };

  while (true) {
    if (cancelled_.load()) return fail("cancelled", nextNode());

    // An action that failed stops every arm; a FAILED command may be
    // replanned. The failure that stopped the others is the one told.
    std::vector<std::size_t> failed;
    for (std::size_t i = 0; i < tasks.size(); ++i)
      if (tasks[i] && tasks[i]->ended.load() && tasks[i]->failure) failed.push_back(i);
    std::stable_partition(failed.begin(), failed.end(), [&](std::size_t i) { return !tasks[i]->failure->halted; });
    if (!failed.empty() && tasks[failed.front()]->failure->halted && running()) {
      std::this_thread::sleep_for(kPoll);  // the action that stopped them is about to tell why
      continue;
    }
    for (std::size_t i : failed) {
      const Failure f = *tasks[i]->failure;
      const int node = walk[i];
      const std::string call = plan.plan.nodes[static_cast<std::size_t>(node)].call();
      if (f.replannable && options_.replan_on_failure && replanner_) {
        stopAll(f.reason);
        joiner.join();
        refreshDone();
        if (std::optional<ExecutablePlan> next = replan(call + " failed: " + f.reason, {}, node)) {
          if (std::optional<std::string> why = switchTo(std::move(*next))) return fail(*why, node);
          break;
        }
      }
      return fail(call + ": " + f.reason, node);
    }

    // New or moved objects: a replan, once the actions under way have ended.
    for (std::string& o : newObjects()) fresh.push_back(std::move(o));
    bool moved_due;
    {
      std::lock_guard lock(mutex_);
      moved_due = !moved_.empty() && replanner_;
    }
    if (!fresh.empty() || moved_due) {
      if (running()) {
        std::this_thread::sleep_for(kPoll);
        continue;
      }
      const int node = nextNode();
      refreshDone();
      if (!fresh.empty()) {
        std::string reason = "new object";
        for (const std::string& o : fresh) reason += " " + o;
        const std::vector<std::string> objects = std::exchange(fresh, {});
        // Moves seen meanwhile are in the scene this replan reads.
        if (std::optional<ExecutablePlan> next = replan(reason, objects, node, takeMoved())) {
          if (std::optional<std::string> why = switchTo(std::move(*next))) return fail(*why, node);
          continue;
        }
        if (replanner_) return fail("cannot replan for " + reason.substr(4) + " (" + last_replan_ + ")", node);
      }
      if (std::vector<std::string> moved = takeMoved(); !moved.empty() && replanner_) {
        std::string reason = "object moved";
        for (const std::string& o : moved) reason += " " + o;
        if (std::optional<ExecutablePlan> next = replan(reason, {}, node, moved)) {
          if (std::optional<std::string> why = switchTo(std::move(*next))) return fail(*why, node);
          continue;
        }
        return fail("cannot replan for moved object" + reason.substr(12) + " (" + last_replan_ + ")", node);
      }
    }

    // Reach on along the plan: actions, and branches whose value is known.
    bool reached = false;
    int unsensed = -1;      // a branch whose value is not known yet
    auto all_ended = [&] {  // and none failed
      return std::all_of(tasks.begin(), tasks.end(), [](const auto& t) { return t && t->ended.load() && !t->failure; });
    };
    while (true) {
      if (frontier < 0 || frontier >= static_cast<int>(plan.plan.nodes.size()))
        return fail("plan refers to node " + std::to_string(frontier) + ", but has " +
                        std::to_string(plan.plan.nodes.size()) + " nodes",
                    frontier);
      const knowledge::PlanNode& n = plan.plan.nodes[static_cast<std::size_t>(frontier)];
      if (n.kind == knowledge::PlanNode::Kind::kDone) break;
      if (++steps > plan.plan.nodes.size() + 1)  // counted as the walk passes a node
        return fail("plan has a cycle through node " + std::to_string(frontier), frontier);
      if (n.kind == knowledge::PlanNode::Kind::kAction) {
        walk.push_back(frontier);
        tasks.emplace_back();
        reached = true;
        frontier = n.next;
        continue;
      }
      std::string value;
      {
        std::lock_guard lock(mutex_);
        if (auto it = result_.sensed.find(n.branch); it != result_.sensed.end()) value = it->second;
      }
      if (value.empty()) {  // its sensing action has not answered yet
        --steps;
        unsensed = frontier;
        break;
      }
      auto next = std::find_if(n.on.begin(), n.on.end(), [&](const auto& kv) { return kv.first == value; });
      if (next == n.on.end()) {
        std::string expected;
        for (const auto& kv : n.on) expected += (expected.empty() ? "" : ", ") + kv.first;
        return fail("sensed value '" + value + "' for " + n.branch + " matches no branch (expected " + expected + ")",
                    frontier);
      }
      TraceEntry e;
      e.kind = "branch";
      e.node = frontier;
      e.text = n.branch;
      e.value = value;
      record(std::move(e));
      frontier = next->second;
    }
    if (reached) waits = startWaits(plan.schedule ? &*plan.schedule : nullptr, walk);

    // Start what may start.
    const Clock::time_point now = Clock::now();
    const double plan_time = 1.0 / options_.speed;  // s of execution per s of plan time
    auto ended = [&](std::size_t i) { return tasks[i] && tasks[i]->ended.load() && !tasks[i]->failure; };
    int started_now = 0;
    for (std::size_t k = 0; k < walk.size(); ++k) {
      if (tasks[k]) continue;
      const StartWaits& w = waits[k];
      bool ready = !w.hold && std::all_of(w.ended.begin(), w.ended.end(), ended);
      // A timed partner: at the planned offset from its start, within half
      // the slack; later than that, only once it has ended.
      for (const StartWaits::Timed& t : w.timed) {
        if (!ready) break;
        if (!tasks[t.position])
          ready = false;
        else if (!ended(t.position)) {
          const double since = seconds(now - tasks[t.position]->started);
          ready = since >= t.offset * plan_time && since <= (t.offset + 0.5 * slack_) * plan_time;
        }
      }
      if (!ready) continue;
      auto task = std::make_unique<Task>();
      task->node = walk[k];
      if (w.scheduled) planPhases(*task, w, plan);
      {
        std::lock_guard lock(timing_mutex_);
        for (const StartWaits::Timed& p : w.timed) {
          Task& partner = *tasks[p.position];
          task->partners.push_back(&partner);
          partner.partners.push_back(task.get());
        }
      }
      task->started = Clock::now();
      setNode(walk[k]);
      Task& t = *task;
      tasks[k] = std::move(task);
      try {
        t.thread = std::thread([this, &t, &plan, node = walk[k]] { runAction(t, plan, node); });
      } catch (const std::system_error& e) {
        const std::string call = plan.plan.nodes[static_cast<std::size_t>(walk[k])].call();
        tasks[k].reset();
        return fail("cannot start a thread for " + call + ": " + e.what(), walk[k]);
      }
      ++started_now;
    }

    // A branch without a sensing action before it senses for itself, once
    // nothing runs and nothing else can start.
    if (unsensed >= 0 && started_now == 0 && !running()) {
      const knowledge::PlanNode& b = plan.plan.nodes[static_cast<std::size_t>(unsensed)];
      setNode(unsensed);
      std::string value;
      if (std::optional<std::string> why = sense(unsensed, b.branch, value)) return fail(*why, unsensed);
      continue;  // reached past it next
    }

    // The end: a leaf reached and every action ended.
    if (plan.plan.nodes[static_cast<std::size_t>(frontier)].kind == knowledge::PlanNode::Kind::kDone && all_ended()) {
      joiner.join();
      TraceEntry e;
      e.kind = "done";
      e.node = frontier;
      record(std::move(e));
      setNode(frontier);
      return finish(ExecutionState::kSucceeded, "", frontier);
    }
    std::this_thread::sleep_for(kPoll);
  }
}

}  // namespace kvp::execution
