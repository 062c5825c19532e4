// kvp::Session: a scene with its geometry prepared (session_geometry.h), the
// geometric checks for the service and the extern library over a Geometer
// (geometer.h, scene_externs.h), and planning on the scene: problem, search,
// the plan's motions (motions.h), validation and the dense re-check, and the
// result's JSON.

#include "kvp/session.h"

#include <chrono>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "knowledge/report.h"
#include "knowledge/task.h"
#include "knowledge/validate.h"
#include "kvp/geometer.h"
#include "kvp/motions.h"
#include "kvp/scene_externs.h"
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

// --- plans -------------------------------------------------------------------

namespace {

nlohmann::json pathJson(const motion::JointPath& path) {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& q : path) {
    nlohmann::json row = nlohmann::json::array();
    for (int i = 0; i < q.size(); ++i) row.push_back(q[i]);
    out.push_back(row);
  }
  return out;
}

}  // namespace

ScenePlanResult Session::plan(const knowledge::Domain& domain, const ScenePlanRequest& request) const {
  ScenePlanResult out;
  out.timing = std::make_shared<TimingRegistry>();
  TimingRegistry& timing = *out.timing;
  for (const auto& e : impl_->definition) timing.add(e.name, std::chrono::nanoseconds(e.nanos), e.count);
  const Geometry& g = *impl_->geometry;
  knowledge::Task task;
  out.start_at = request.problem.arm_at;
  {
    ScopedTimer t(timing, timing::kSceneProblem);
    out.problem_text = sceneProblemText(*impl_->scene, domain, request.problem);
    task = sceneTask(*impl_->scene, domain, request.problem);
  }
  SceneExterns externs(*impl_->scene, impl_->geometry, &timing, request.problem.home_location);
  std::unique_ptr<knowledge::GroundTask> ground;
  {
    ScopedTimer t(timing, timing::kPlanning);
    ground = std::make_unique<knowledge::GroundTask>(task.domain, task.problem, &externs, &timing);
    {
      ScopedTimer s(timing, timing::kSearch);
      out.result = knowledge::makePlanner(request.search)->solve(*ground, request.limits);
    }
    if (out.result.status == knowledge::PlanStatus::kSolved) {
      ScopedTimer m(timing, timing::kMotions);
      MotionBuilder(task.domain, g, externs.geometer(), request.problem, out).build(out.result.plan);
    }
  }
  if (request.validate && out.result.status == knowledge::PlanStatus::kSolved) {
    knowledge::PlanCheck check = knowledge::validatePlan(*ground, out.result.plan);
    if (!check.valid) throw Error(ErrorCode::kInternal, "the plan found does not validate: " + check.str());
    std::string motion = recheck(out.result.plan, out);
    if (!motion.empty()) throw Error(ErrorCode::kInternal, "a planned motion fails its re-check: " + motion);
  }

  knowledge::Solution report;  // (temporary: Session::plan moves onto solveTask)
  report.result = out.result;
  for (const auto& [name, counts] : ground->externCountsByName()) {
    report.externs.push_back({name, counts.first, counts.second, timing.get("planning/externs/" + name).millis()});
  }
  report.timing = out.timing;
  nlohmann::json j = knowledge::toJson(report);
  nlohmann::json motions = nlohmann::json::array();
  for (const auto& m : out.motions) {
    nlohmann::json segs = nlohmann::json::array();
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
                       {"segments", segs},
                       {"swept_volume", m.swept_volume}});
  }
  nlohmann::json nodes = nlohmann::json::object();
  for (const auto& [node, id] : out.node_motion) nodes[std::to_string(node)] = id;
  j["motions"] = motions;
  j["node_motions"] = nodes;
  j["scene"] = {{"name", impl_->scene->name()}, {"version", impl_->scene->version()}};
  out.json = j.dump();
  return out;
}

}  // namespace kvp
