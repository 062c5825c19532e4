// kvp::Session: a scene with its geometry prepared (session_geometry.h), the
// geometric checks for the service and the extern library over a Geometer
// (geometer.h, scene_externs.h), and planning on the scene: problem, search,
// the plan's motions (motions.h), validation and the dense re-check, and the
// result's JSON.

#include "kvp/session.h"

#include <chrono>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "knowledge/report.h"
#include "knowledge/solve.h"
#include "kvp/arm_moves.h"
#include "kvp/arrange.h"
#include "kvp/geometer.h"
#include "kvp/motions.h"
#include "kvp/scene_externs.h"
#include "kvp/scheduler.h"
#include "kvp/session_geometry.h"
#include "kvp/timing_table.h"

namespace kvp {

// The Session's parts, internal to engine/kvp.
using detail::Geometer;
using detail::Geometry;
using detail::kHome;
using detail::MotionBuilder;
using detail::prepareGeometry;
using detail::SceneExterns;
using detail::staticFingerprint;

struct Session::Impl {
  std::shared_ptr<const Scene> scene;
  std::shared_ptr<const Geometry> geometry;
  std::vector<TimingRegistry::Entry> definition;  // the domain-definition times of the geometry
};

Session::Session(std::shared_ptr<Impl> impl) : impl_(std::move(impl)) {}

std::shared_ptr<const Session> Session::create(std::shared_ptr<const Scene> scene, const SessionOptions& options,
                                               TimingRegistry* timing) {
  if (!scene) throw ValidationError("Session::create: no scene");
  for (const auto& r : scene->robots()) {
    if (!r.model) {
      throw ValidationError("robot '" + r.name + "' has no model: load the scene with SceneOptions::load_robots",
                            Location{scene->file(), 0, 0, r.path});
    }
  }
  if (!(options.clearance >= 0) || !(options.swept_tolerance > 0) || !(options.path_resolution > 0) ||
      !(options.path_time_limit > 0)) {
    throw ValidationError(
        "session options: clearance must be >= 0 and the swept tolerance, path resolution and "
        "path time limit > 0");
  }
  TimingRegistry local;
  auto impl = std::make_shared<Impl>();
  impl->scene = std::move(scene);
  {
    ScopedTimer t(local, timing::kDomainDefinition);
    impl->geometry = prepareGeometry(*impl->scene, options, &local);
  }
  impl->definition = local.entries();
  if (timing) timing->merge(local);
  return std::make_shared<const Session>(std::move(impl));
}

std::shared_ptr<const Session> Session::update(std::shared_ptr<const Scene> next, TimingRegistry* timing) const {
  if (!next) throw ValidationError("Session::update: no scene");
  if (staticFingerprint(*next) != impl_->geometry->fingerprint) {
    return create(std::move(next), impl_->geometry->options, timing);
  }
  // Only objects changed: the geometry and every cached answer stay valid
  // (answers about objects are keyed by their poses).
  auto impl = std::make_shared<Impl>();
  impl->scene = std::move(next);
  impl->geometry = impl_->geometry;
  impl->definition = impl_->definition;
  return std::make_shared<const Session>(std::move(impl));
}

const Scene& Session::scene() const { return *impl_->scene; }
const std::shared_ptr<const Scene>& Session::scenePtr() const { return impl_->scene; }
const SessionOptions& Session::options() const { return impl_->geometry->options; }

std::unique_ptr<knowledge::ExternRegistry> Session::externs() const {
  return std::make_unique<SceneExterns>(*impl_->scene, impl_->geometry, nullptr);
}

namespace {

int armIndex(const Geometry& g, const std::string& name) {
  auto it = g.arm_index.find(name);
  if (it == g.arm_index.end()) throw NotFoundError("no manipulator '" + name + "' in the scene");
  return it->second;
}

int placeIndex(const Geometry& g, const std::string& name, const std::string& home) {
  if (name == home) return kHome;
  auto it = g.location_index.find(name);
  if (it == g.location_index.end()) throw NotFoundError("no location '" + name + "' in the scene");
  return it->second;
}

}  // namespace

ReachAnswer Session::reachable(const std::string& location, const std::string& manipulator) const {
  const Geometry& g = *impl_->geometry;
  int r = armIndex(g, manipulator);
  int l = placeIndex(g, location, "");
  Geometer geo(*impl_->scene, g, nullptr);
  auto v = geo.visit(r, l);
  return {v->ok, v->reason, v->path};
}

bool Session::handsClear(const std::string& moving, const std::string& to, const std::string& other,
                         const std::string& other_at) const {
  const Geometry& g = *impl_->geometry;
  Geometer geo(*impl_->scene, g, nullptr);
  return geo.handsClear(armIndex(g, moving), placeIndex(g, to, "home"), armIndex(g, other),
                        placeIndex(g, other_at, "home"));
}

bool Session::inView(const std::string& object_or_location, const std::string& sensor) const {
  const Geometry& g = *impl_->geometry;
  auto c = g.sensor_index.find(sensor);
  if (c == g.sensor_index.end()) throw NotFoundError("no sensor '" + sensor + "' in the scene");
  if (!g.location_index.count(object_or_location) && impl_->scene->findObject(object_or_location) < 0) {
    throw NotFoundError("no object or location '" + object_or_location + "' in the scene");
  }
  Geometer geo(*impl_->scene, g, nullptr);
  return geo.inView(object_or_location, c->second);
}

geometry::ConvexSet Session::sweptVolume(const std::string& manipulator, const std::string& location) const {
  const Geometry& g = *impl_->geometry;
  int r = armIndex(g, manipulator);
  int l = placeIndex(g, location, "");
  Geometer geo(*impl_->scene, g, nullptr);
  auto v = geo.visit(r, l);
  return v->ok ? v->swept : geometry::ConvexSet{};
}

std::vector<Session::SceneVolume> Session::volumes() const {
  const Geometry& g = *impl_->geometry;
  const Scene& scene = *impl_->scene;
  std::vector<SceneVolume> out;
  for (std::size_t i = 0; i < g.world.size(); ++i)
    out.push_back(
        {SceneVolume::Kind::kObstacle, g.world.name(i), "", g.world.volume(i).set().transformed(g.world.pose(i))});
  for (const SceneObject& o : scene.objects()) {
    const auto type = static_cast<std::size_t>(o.type);
    out.push_back(
        {SceneVolume::Kind::kObject, o.name, scene.objectTypes()[type].name, g.type_volumes[type].transformed(o.pose)});
  }
  // The arms' links at home; not the envelope of a held object that the
  // planner's arm volumes carry in the gripper.
  for (const auto& arm : g.arms)
    out.push_back({SceneVolume::Kind::kArm, arm->name, "", detail::armVolumeAt(*arm->body, arm->home, false)});
  return out;
}

std::vector<Session::SceneVolume> Session::armVolumes(const JointsByRobot& at) const {
  const Geometry& g = *impl_->geometry;
  const std::vector<Eigen::VectorXd> q = detail::armsAt(g, at, 0.0);
  std::vector<SceneVolume> out;
  for (std::size_t i = 0; i < g.arms.size(); ++i)
    out.push_back({SceneVolume::Kind::kArm, g.arms[i]->name, "", detail::armVolumeAt(*g.arms[i]->body, q[i], false)});
  return out;
}

Session::CacheStats Session::cacheStats() const {
  const Geometry& g = *impl_->geometry;
  std::lock_guard<std::mutex> lock(g.mutex);
  CacheStats s;
  s.entries = static_cast<std::int64_t>(g.visits.size() + g.hands.size() + g.views.size());
  s.calls = g.calls;
  return s;
}

std::string Session::recheck(const knowledge::Plan& plan, const ScenePlanResult& result) const {
  return detail::recheckPlan(plan, result, *impl_->scene, *impl_->geometry);
}

std::string Session::recheckSchedule(const ScenePlanResult& result, const BranchSchedule& branch,
                                     const ScheduleOptions& options) const {
  return detail::recheckSchedule(branch, result, *impl_->scene, *impl_->geometry, options);
}

ArmMoves Session::homing(const JointsByRobot& at, const MoveOptions& options) const {
  return detail::homeMoves(*impl_->geometry, at, options);
}

ArmMoves Session::moveTo(const JointsByRobot& at, const std::string& robot, const std::map<std::string, double>& target,
                         const MoveOptions& options) const {
  return detail::targetMoves(*impl_->geometry, at, robot, target, options);
}

// --- plans -------------------------------------------------------------------

namespace {

nlohmann::ordered_json pathJson(const motion::JointPath& path) {
  nlohmann::ordered_json out = nlohmann::ordered_json::array();
  for (const auto& q : path) {
    nlohmann::ordered_json row = nlohmann::ordered_json::array();
    for (int i = 0; i < q.size(); ++i) row.push_back(q[i]);
    out.push_back(row);
  }
  return out;
}

// What each action costs for best-first search: the time of the motion it
// makes from where the arms are (as the plan's motion cost times it), read
// from the arm-location function of the state. Built for one plan; the
// search calls it on one thread.
class MotionCosts {
 public:
  MotionCosts(const knowledge::Domain& domain, const Geometry& g, Geometer& geo, const SceneProblemOptions& problem,
              const motion::TrajectoryOptions& trajectory)
      : domain_(domain), g_(g), problem_(problem), motions_(domain, g, geo, problem, trajectory, scratch_) {}

  double operator()(const knowledge::GroundTask& task, const knowledge::GroundAction& a, const knowledge::KState& s) {
    if (arm_fns_.empty()) {
      for (const auto& arm : g_.arms) {
        const int c = domain_.findConstant(arm->name);
        arm_fns_.push_back(c < 0 ? -1 : task.findFunction(problem_.arm_location, {c}));
      }
    }
    std::vector<int> at(g_.arms.size(), kHome);
    for (std::size_t i = 0; i < arm_fns_.size(); ++i) {
      const int v = arm_fns_[i] < 0 ? -1 : task.value(s, arm_fns_[i]);
      if (v >= 0) at[i] = placeOf(g_, task.constantName(v));
    }
    std::vector<std::string> args;
    for (int c : a.args) args.push_back(task.constantName(c));
    const std::optional<double> seconds =
        motions_.secondsOf(domain_.actions[static_cast<std::size_t>(a.schema)].name, args, at);
    // A motion that cannot be made is never taken; one that cannot be
    // timed costs a second; an action without a motion (sensing) nothing.
    if (!seconds) return std::numeric_limits<double>::infinity();
    return *seconds < 0 ? 1.0 : *seconds;
  }

 private:
  const knowledge::Domain& domain_;
  const Geometry& g_;
  const SceneProblemOptions& problem_;
  ScenePlanResult scratch_;
  MotionBuilder motions_;
  std::vector<int> arm_fns_;
};

// The plan's motion time: each action node costs its motion's seconds;
// a branch on an atom the prior names is true with its chance.
knowledge::PlanCost motionCost(const ScenePlanResult& r, const std::map<std::string, double>& prior) {
  const knowledge::Plan& plan = r.result.plan;
  auto seconds = [&](int node) {
    auto it = r.node_motion.find(node);
    return it == r.node_motion.end() ? 0.0 : r.motions[static_cast<std::size_t>(it->second)].seconds;
  };
  auto chance = [&](int node, const std::string& label) {
    const std::string& atom = plan.nodes[static_cast<std::size_t>(node)].branch;
    auto it = prior.find(atom);
    if (it == prior.end()) it = prior.find(atom.substr(0, atom.find('(')));
    if (it == prior.end() || (label != "true" && label != "false")) return 1.0;
    return label == "true" ? it->second : 1.0 - it->second;
  };
  return plan.cost(seconds, chance);
}

nlohmann::ordered_json scheduleJson(const Schedule& s) {
  using nlohmann::ordered_json;
  auto ms = [](double seconds) { return std::round(seconds * 1000) / 1000; };
  ordered_json branches = ordered_json::array();
  for (const BranchSchedule& b : s.branches) {
    ordered_json outcomes = ordered_json::array();
    for (const auto& [fact, value] : b.outcomes) outcomes.push_back({{"fact", fact}, {"outcome", value}});
    ordered_json actions = ordered_json::array();
    for (const ScheduledAction& a : b.actions)
      actions.push_back({{"node", a.node},
                         {"call", a.call},
                         {"arm", a.arm},
                         {"start_s", ms(a.start)},
                         {"end_s", ms(a.end)},
                         {"after", a.after},
                         {"timed_with", a.timed_with}});
    branches.push_back({{"outcomes", outcomes},
                        {"makespan_s", ms(b.makespan)},
                        {"sequential_s", ms(b.sequential)},
                        {"actions", actions}});
  }
  return {{"branch_count", s.branch_count},
          {"worst_makespan_s", ms(s.worst_makespan)},
          {"worst_sequential_s", ms(s.worst_sequential)},
          {"overlapping_pairs", s.overlapping_pairs},
          {"volumes_met", s.volumes_met},
          {"time_separated", s.time_separated},
          {"volume_waits", s.volume_waits},
          {"slack_s", ms(s.slack)},
          {"episode_swaps", s.episode_swaps},
          {"plan_order_makespan_s", ms(s.plan_order_makespan)},
          {"kept_in_plan_order", s.kept_in_plan_order},
          {"branches", branches}};
}

}  // namespace

ScenePlanResult Session::plan(const knowledge::Domain& domain, const ScenePlanRequest& request) const {
  for (const auto& [atom, chance] : request.prior) {
    if (!(chance >= 0 && chance <= 1)) {
      throw ValidationError("prior of '" + atom + "': a chance is in [0, 1], got " + std::to_string(chance));
    }
  }
  if (request.schedule) detail::checkScheduleOptions(request.schedule_options);  // before the search, not after
  auto timing = std::make_shared<TimingRegistry>();
  for (const auto& e : impl_->definition) timing->add(e.name, std::chrono::nanoseconds(e.nanos), e.count);
  ScenePlanResult out;
  knowledge::Task task;
  {
    ScopedTimer t(*timing, timing::kSceneProblem);
    task = sceneTask(*impl_->scene, domain, request.problem, &out.problem_text);
  }
  SceneExterns externs(*impl_->scene, impl_->geometry, timing.get(), request.problem.home_location);
  knowledge::SolveOptions options;
  options.search = request.search;
  options.limits = request.limits;
  options.validate = request.validate;
  options.anytime_ms = request.anytime_ms;
  options.reorder = request.reorder;
  options.keep_ground = request.schedule && request.arrange;  // arrangePlan replays on it
  if (request.search == knowledge::SearchKind::kBestFirst && request.motion_costs &&
      task.domain.findFunction(request.problem.arm_location) >= 0) {
    auto costs = std::make_shared<MotionCosts>(task.domain, *impl_->geometry, externs.geometer(), request.problem,
                                               impl_->geometry->options.trajectory);
    auto c = std::make_shared<knowledge::ActionCosts>();
    c->of = [costs](const knowledge::GroundTask& t, const knowledge::GroundAction& a, const knowledge::KState& s) {
      return (*costs)(t, a, s);
    };
    options.limits.costs = std::move(c);
  }
  static_cast<knowledge::Solution&>(out) = knowledge::solveTask(task, &externs, options, timing);
  if (task.domain.findFunction(request.problem.arm_location) < 0) {
    // The motions are read from the arm-location function's assignments.
    out.warnings.push_back(
        "domain " + domain.name + " has no function " + request.problem.arm_location +
        "(robot): location: its actions carry no motions, and the geometry answers only its externs");
  }
  out.start_at = request.problem.arm_at;
  out.scene_name = impl_->scene->name();
  out.scene_version = impl_->scene->version();
  if (out.result.status != knowledge::PlanStatus::kSolved) {
    out.ground.reset();
    return out;
  }
  // The motions of out's plan (and its motion cost).
  auto buildMotions = [&](ScenePlanResult& r, bool report) {
    r.motions.clear(), r.node_motion.clear(), r.cost.reset();
    MotionBuilder motions(task.domain, *impl_->geometry, externs.geometer(), request.problem,
                          impl_->geometry->options.trajectory, r);
    motions.build(r.result.plan);
    if (!motions.untimed().empty()) {
      if (report) r.warnings.push_back("the plan has no motion time: " + motions.untimed());
    } else if (!r.motions.empty()) {
      r.cost = motionCost(r, request.prior);
    }
  };
  {
    // The motions are part of planning (Table II), after the search.
    const auto start = std::chrono::steady_clock::now();
    {
      ScopedTimer m(*timing, timing::kMotions);
      buildMotions(out, true);
    }
    timing->add(timing::kPlanning, std::chrono::steady_clock::now() - start, 0);
  }
  if (request.schedule && out.cost) {
    const auto start = std::chrono::steady_clock::now();
    {
      ScopedTimer s(*timing, timing::kSchedule);
      detail::ArrangeStats arranged;
      if (request.arrange) {
        const knowledge::GroundTask ground(out.ground, &externs);
        arranged = detail::arrangeScenePlan(out, ground, *impl_->scene, *impl_->geometry, request.schedule_options,
                                            [&](ScenePlanResult& r) { buildMotions(r, false); });
        if (arranged.kept_as_is.empty()) buildMotions(out, true);
      }
      if (out.cost) {
        out.schedule = detail::schedulePlan(out, *impl_->scene, *impl_->geometry, request.schedule_options);
        out.schedule->episode_swaps = arranged.swaps;
        out.schedule->plan_order_makespan = arranged.worst_before;
        out.schedule->kept_in_plan_order = request.arrange ? arranged.kept_as_is : "";
      }
    }
    timing->add(timing::kPlanning, std::chrono::steady_clock::now() - start, 0);
  }
  out.ground.reset();  // not kept with the plan
  if (request.validate) {
    std::string motion = recheck(out.result.plan, out);
    if (!motion.empty()) throw Error(ErrorCode::kInternal, "a planned motion fails its re-check: " + motion);
  }
  return out;
}

nlohmann::ordered_json toJson(const ScenePlanResult& r) {
  using nlohmann::ordered_json;
  ordered_json j = knowledge::toJson(static_cast<const knowledge::Solution&>(r));
  ordered_json motions = ordered_json::array();
  for (const auto& m : r.motions) {
    ordered_json segs = ordered_json::array();
    for (const auto& s : m.segments) {
      if (s.kind == MotionSegment::Kind::kMove) {
        segs.push_back({{"move", pathJson(s.path)}});
      } else {
        segs.push_back({{"gripper", s.close ? "close" : "open"}});
      }
    }
    motions.push_back({{"id", m.id},
                       {"action", m.action},
                       {"manipulator", m.manipulator},
                       {"robot", m.robot},
                       {"from", m.from},
                       {"to", m.to},
                       {"joints", m.joint_names},
                       {"segments", std::move(segs)},
                       {"swept_volume", m.swept_volume},
                       {"seconds", m.seconds}});
  }
  ordered_json nodes = ordered_json::object();
  for (const auto& [node, id] : r.node_motion) nodes[std::to_string(node)] = id;
  if (r.cost) j["cost"] = {{"worst_s", r.cost->worst}, {"expected_s", r.cost->expected}};
  j["motions"] = std::move(motions);
  j["node_motions"] = std::move(nodes);
  if (r.schedule) j["schedule"] = scheduleJson(*r.schedule);
  j["scene"] = {{"name", r.scene_name}, {"version", r.scene_version}};
  return j;
}

}  // namespace kvp
