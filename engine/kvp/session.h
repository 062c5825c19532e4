#pragma once
// Planning on a scene: kvp::Session owns the prepared geometry of one Scene
// snapshot (decomposed volumes, arm bodies, the static collision world) and
// the extern cache, and plans any domain against it.
//
// Life cycle (the KVP paper's Table II): Session::create is "domain
// definition" (volume simplification, robot volumes, the static world);
// Session::plan is "planning" (search, and the externs it calls: inverse
// kinematics and paths, swept volumes, collision checks). Both record their
// times in the result's TimingRegistry under the row names of timing.h.
//
// Thread safety: a Session is shared (std::shared_ptr) and every const
// member may be called from any number of threads at once; each plan gets its
// own collision scratch, and the extern cache is locked.
//
// A changed scene is a new Session: Session::update keeps the cached extern
// answers the change cannot affect (docs/scenes.md, "What is cached").

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/timing.h"
#include "geometry/convex.h"
#include "kinematics/link_volume.h"
#include "knowledge/domain.h"
#include "knowledge/extern.h"
#include "knowledge/search/search.h"
#include "knowledge/solve.h"
#include "kvp/scene.h"
#include "kvp/scene_problem.h"
#include "kvp/schedule.h"
#include "motion/path.h"
#include "motion/trajectory.h"

namespace kvp::geometry {
class SharedVolumes;  // geometry/volume_cache.h
}  // namespace kvp::geometry

namespace kvp {

// A scene shape as convex bodies in its owner's frame: primitives exactly,
// meshes through `loader` (e.g. kinematics::decomposingMeshLoader).
geometry::ConvexSet shapeVolume(const Shape& shape, const kinematics::MeshVolumeLoader& loader);

struct SessionOptions {
  // Folder of the on-disk volume cache (decompositions by content hash);
  // empty: decompose in memory every time.
  std::string cache_folder;
  // The volume cache's shared level behind the folder (with a folder only;
  // kvp-server replicas share their database's).
  std::shared_ptr<geometry::SharedVolumes> shared_volumes;
  double clearance = 0.005;        // m, arms keep this far from static obstacles
  double swept_tolerance = 0.004;  // m, swept-volume chord error (motion::SweptVolumeOptions)
  double path_resolution = 0.01;   // m, largest arm displacement between collision checks
  double path_time_limit = 0.5;    // s, OMPL budget per path when the straight line is blocked
  std::uint64_t seed = 1;          // path planning: same scene, same paths
  // Limits of the quintic trajectories whose times a plan's cost reports
  // (ActionMotion::seconds; the executor's defaults).
  motion::TrajectoryOptions trajectory;
};

// One motion of a plan's physical action, ready for execution.
struct MotionSegment {
  enum class Kind { kMove, kGripper };
  Kind kind = Kind::kMove;
  motion::JointPath path;  // kMove: chain configurations, start ... goal
  bool close = false;      // kGripper: close (grasp) or open (release)
};

// What a physical action does: from where the arm is parked (`from`: a
// location, or the home location) out to `to`, with the gripper closing or
// opening there. Plans share motions: the same move appears once.
struct ActionMotion {
  int id = 0;                            // index into ScenePlanResult::motions
  std::string action;                    // the action's name (pickUp, putDown, park, ...)
  std::string from, to;                  // locations (the home constant for home)
  std::string manipulator;               // the arm that moves
  std::string robot;                     // the scene robot it belongs to
  std::vector<std::string> joint_names;  // the chain's joints, in path order
  std::vector<MotionSegment> segments;
  std::uint64_t swept_volume = 0;  // id of the swept volume of the moves (0: none)
  double seconds = 0;              // the moves as quintic trajectories (SessionOptions::trajectory)
};

struct ScenePlanRequest {
  knowledge::SearchKind search = knowledge::SearchKind::kAuto;
  knowledge::SearchLimits limits;
  SceneProblemOptions problem;
  // Replay the plan at the knowledge level (knowledge::validatePlan) and
  // re-check every motion densely against the static world and the other
  // arms; a failure is an internal error (kvp::Error with code kInternal).
  bool validate = true;
  // Schedule the plan's actions with the arms at once (ScenePlanResult::schedule).
  bool schedule = true;
  // With schedule: first arrange the plan for the arms at once (sensing
  // first, one arm's episodes reordered where that shortens a branch;
  // docs/schedule.md), kept only where it is faster and valid.
  bool arrange = true;
  ScheduleOptions schedule_options;
  // The chance that a sensed atom is true, for the expected cost: by the
  // atom ("isEmptyBottle(bottle0)") or its predicate ("isEmptyBottle");
  // outcomes of other branches are equally likely. A value outside [0, 1]
  // (or NaN) is a ValidationError.
  std::map<std::string, double> prior;
  // knowledge::SolveOptions::anytime_ms: search on for shorter branches (0: off).
  std::int64_t anytime_ms = 0;
  // knowledge::SolveOptions::reorder: fewer parks, by re-ordering around
  // sensing (the same motion time; false keeps the search's order).
  bool reorder = true;
  // Best-first search minimises the worst branch's motion time (each
  // action costs its motion's time, knowledge::ActionCosts) instead of its
  // number of actions.
  bool motion_costs = true;
};

// A plan on a scene: what the plan pipeline produced (knowledge::Solution:
// status, plan tree, search stats, extern counts, and `timing`, the Table II
// rows of timing.h), and the plan's motions.
struct ScenePlanResult : knowledge::Solution {
  std::vector<ActionMotion> motions;            // every distinct motion of the plan
  std::map<int, int> node_motion;               // action node (index into result.plan.nodes) -> motion id
  std::string problem_text;                     // the problem the scene became (KVP notation)
  std::map<std::string, std::string> start_at;  // where the arms started (SceneProblemOptions::arm_at)
  std::string scene_name;                       // the snapshot planned on
  std::uint64_t scene_version = 0;
  // Motion time in seconds, the plan's worst branch and expected over its
  // outcomes (ScenePlanRequest::prior); absent without motions or where an
  // arm's joints have no velocity limit (then a warning says so).
  std::optional<knowledge::PlanCost> cost;
  // The actions with the arms at once (kvp/schedule.h); absent when the
  // motions have no time or ScenePlanRequest::schedule is off.
  std::optional<Schedule> schedule;
};

// {"status", "plan", "stats": {..., "externs": {...}, "timing": {...}},
//  "cost": {"worst_s", "expected_s"}, "motions": [{..., "seconds"}], "node_motions": {NODE: MOTION}, "scene": {"name",
//  "version"}}
// (api/openapi.yaml, PlanResult).
nlohmann::ordered_json toJson(const ScenePlanResult& result);

// Moving arms from wherever they stand (Session::homing, Session::moveTo).
// Where robots stand: robot -> joint name -> position (e.g. the live joint
// states); other joints of a robot are ignored.
using JointsByRobot = std::map<std::string, std::map<std::string, double>>;

struct MoveOptions {
  // rad (or m): an arm this close to a goal is there already. A joint state
  // up to this far, and at least 0.05, beyond a limit is taken to be at the
  // limit (an arm stopped at speed overshoots a little).
  double tolerance = 1e-3;
  std::string home_location = "home";  // the name the motions give home (SceneProblemOptions::home_location)
};

// One motion per arm to move (action "home" or "move"; `from` and `to` the
// home location when the arm starts or ends at home, else ""), in the order
// they are to run: each is free of the static world and of the other arms
// — those moved before it where it left them, the others where they stand.
// `unmoved`: the arms already at their goal.
struct ArmMoves {
  std::vector<ActionMotion> motions;
  std::vector<std::string> unmoved;
};

// Answers of the geometric checks (POST /v1/check, `kvp check`).
struct ReachAnswer {
  bool reachable = false;
  std::string reason;      // why not: "no grasp", "no IK solution", "path blocked", ...
  motion::JointPath path;  // home ... approach, grasp, retreat
};

class Session {
 public:
  // Prepares the geometry of `scene` (loaded with load_robots). Times go to
  // `timing` (may be null) under "domain definition/...".
  // @throws kvp::Error: unreadable meshes, invalid robots.
  static std::shared_ptr<const Session> create(std::shared_ptr<const Scene> scene, const SessionOptions& options = {},
                                               TimingRegistry* timing = nullptr);

  // A session for `next`, a changed version of this one's scene, keeping the
  // cached answers that the change cannot affect.
  std::shared_ptr<const Session> update(std::shared_ptr<const Scene> next, TimingRegistry* timing = nullptr) const;

  const Scene& scene() const;
  const std::shared_ptr<const Scene>& scenePtr() const;
  const SessionOptions& options() const;

  // Plans `domain` on this scene. Outcomes are values (result.status); bad
  // input (a domain the scene does not fit) throws kvp::ValidationError.
  ScenePlanResult plan(const knowledge::Domain& domain, const ScenePlanRequest& request = {}) const;

  // Re-checks every motion of `plan` densely (at options().path_resolution)
  // against the static world and the other arms where the plan has them
  // parked; touching counts. Returns "" or the first failure. Plans with
  // ScenePlanRequest::validate are re-checked this way.
  std::string recheck(const knowledge::Plan& plan, const ScenePlanResult& result) const;
  // One branch of result.schedule re-checked densely on its clock: "" or
  // what fails (kvp/scheduler.h).
  std::string recheckSchedule(const ScenePlanResult& result, const BranchSchedule& branch,
                              const ScheduleOptions& options = {}) const;

  // The externs this session answers, as an ExternRegistry for a GroundTask
  // (isReachable, handsClear, inView; docs/scenes.md).
  std::unique_ptr<knowledge::ExternRegistry> externs() const;

  // Geometric checks. @throws kvp::NotFoundError for unknown names.
  ReachAnswer reachable(const std::string& location, const std::string& manipulator) const;
  bool handsClear(const std::string& moving, const std::string& to, const std::string& other,
                  const std::string& other_at) const;
  bool inView(const std::string& object_or_location, const std::string& sensor) const;
  // The swept volume of `manipulator`'s motion from home to `location` and
  // back (world frame); empty if unreachable.
  geometry::ConvexSet sweptVolume(const std::string& manipulator, const std::string& location) const;

  // The way home of every manipulator not at home, with the robots' joints
  // where `at` says; the arms of a robot `at` does not name are home.
  // @throws kvp::NotFoundError (a robot the scene has no manipulator of),
  //   kvp::ValidationError (a chain joint missing, not finite, or beyond its
  //   limits by more than the tolerance), kvp::Error kConflict (an arm with
  //   no free way home: it stands in collision — the reason names with what
  //   — or no path within the path planner's time).
  ArmMoves homing(const JointsByRobot& at, const MoveOptions& options = {}) const;
  // The way of `robot`'s arms to `target` (joint name -> position; joints
  // not named keep their place; only the arms with a joint named move).
  // @throws as homing, and kvp::ValidationError for a target joint the
  //   robot's arms do not have or beyond its limits; kConflict also for a
  //   target in collision.
  ArmMoves moveTo(const JointsByRobot& at, const std::string& robot, const std::map<std::string, double>& target,
                  const MoveOptions& options = {}) const;

  // The scene's volumes in the world frame, as collision sees them: every
  // obstacle, every object at its pose, every manipulator's links at home
  // (without the held-object envelope its planning volume carries), for a
  // rendered camera or a viewer.
  struct SceneVolume {
    enum class Kind { kObstacle, kObject, kArm };
    Kind kind = Kind::kObstacle;
    std::string name;  // the obstacle's, object's or manipulator's
    std::string type;  // an object's type ("" otherwise)
    geometry::ConvexSet volume;
  };
  std::vector<SceneVolume> volumes() const;
  // The manipulators' links (kArm volumes) where `at` has the robots'
  // joints (the arms of a robot it does not name at home), for a viewer of
  // the live robots. @throws as homing (an unknown robot, a joint missing).
  std::vector<SceneVolume> armVolumes(const JointsByRobot& at) const;

  struct CacheStats {
    std::int64_t entries = 0;
    std::map<std::string, std::pair<std::int64_t, std::int64_t>> calls;  // extern -> (calls, cache hits)
  };
  CacheStats cacheStats() const;

  struct Impl;
  explicit Session(std::shared_ptr<Impl> impl);

 private:
  std::shared_ptr<Impl> impl_;
};

}  // namespace kvp
