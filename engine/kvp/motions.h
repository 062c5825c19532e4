#pragma once
// Internal to engine/kvp (see session_geometry.h): the motions of a scene
// plan. MotionBuilder attaches to each physical action of a plan the motion
// of its arm, read from the action's effects (armAt assigned, handEmpty added
// or deleted), from where the plan has the arm to where it sends it;
// recheckPlan re-checks those motions densely along every branch.

#include <map>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include "knowledge/domain.h"
#include "knowledge/plan.h"
#include "kvp/geometer.h"
#include "kvp/scene.h"
#include "kvp/scene_problem.h"
#include "kvp/session.h"
#include "kvp/session_geometry.h"

namespace kvp::detail {

class MotionBuilder {
 public:
  // Fills out.motions and out.node_motion; the arms start at out.start_at.
  // Motion times (ActionMotion::seconds) use `trajectory`; a motion that
  // cannot be timed has seconds < 0 and untimed() says why.
  MotionBuilder(const knowledge::Domain& domain, const Geometry& g, Geometer& geo, const SceneProblemOptions& o,
                const motion::TrajectoryOptions& trajectory, ScenePlanResult& out);

  // Walks the plan from the root with every arm where it starts.
  // @throws kvp::Error (kInternal) if a node is reached with the arms in
  //   different places.
  void build(const knowledge::Plan& plan);
  const std::string& untimed() const { return untimed_; }

  // The time of the motion that action `name(args)` makes with the arms at
  // `at` (place indices, as in build), as build() would time it: 0 for an
  // action without a motion, -1 for one that cannot be timed, nothing for
  // one to or from a place the arm cannot visit.
  std::optional<double> secondsOf(const std::string& name, const std::vector<std::string>& args,
                                  const std::vector<int>& at);

 private:
  void walk(const knowledge::Plan& plan, int node, std::vector<int> at, std::vector<std::vector<int>>& seen);
  void action(int node, const knowledge::PlanNode& n, std::vector<int>& at);
  struct Move {
    int arm, to, motion;
  };
  // The motion of `name(args)` with the arms at `at`, made once per arm,
  // places, gripper and action; nothing for an action without one. With
  // `unvisitable`, a place the arm cannot visit sets it and is no motion.
  std::optional<Move> motionOf(const std::string& name, const std::vector<std::string>& args,
                               const std::vector<int>& at, bool* unvisitable = nullptr);
  int make(const std::string& action, int r, int from, int to, int gripper);

  const knowledge::Domain& domain_;
  const Geometry& g_;
  Geometer& geo_;
  const SceneProblemOptions& o_;
  const motion::TrajectoryOptions& trajectory_;
  ScenePlanResult& out_;
  std::string untimed_;
  std::map<std::tuple<int, int, int, int, std::string>, int> ids_;
};

// The place index of a location name, kHome for any other name (home).
int placeOf(const Geometry& g, const std::string& name);
// Per arm: its place at the start of a plan (home unless `start` says).
std::vector<int> startPlaces(const Geometry& g, const std::map<std::string, std::string>& start);

// Session::recheck: every motion of `plan` (result.node_motion), along every
// root-to-leaf path with the arms where the plan has them, densely against
// the static world and the parked arms. Returns "" or the first failure.
std::string recheckPlan(const knowledge::Plan& plan, const ScenePlanResult& result, const Scene& scene,
                        const Geometry& g);

}  // namespace kvp::detail
