// The motions of a scene plan (motions.h).

#include "kvp/motions.h"

#include <functional>
#include <set>

#include "collision/world.h"
#include "core/error.h"
#include "motion/arm_checker.h"
#include "motion/planner.h"
#include "motion/trajectory.h"

namespace kvp::detail {
namespace {

using collision::CollisionVolume;

// How an action of the domain moves an arm, read from its effects: which
// parameter is the arm, where it goes (the assignment armAt(?r) = X), and
// whether the hand closes (del handEmpty(?r)) or opens (add handEmpty(?r)).
struct ActionKinematics {
  int arm_param = -1;
  int target_param = -1;  // a location parameter, or -1 with to_home
  bool to_home = false;
  int gripper = 0;  // +1 close, -1 open, 0 none
};

ActionKinematics readAction(const knowledge::Domain& d, const knowledge::ActionDecl& a, const SceneProblemOptions& o) {
  ActionKinematics k;
  int arm_at = o.arm_location.empty() ? -1 : d.findFunction(o.arm_location);
  int hand_empty = o.hand_empty.empty() ? -1 : d.findPredicate(o.hand_empty);
  int home = d.findConstant(o.home_location);
  for (const auto& e : a.effects) {
    using K = knowledge::Effect::Kind;
    if (e.kind == K::kAssign && e.add && arm_at >= 0 && e.lhs.kind == knowledge::Term::Kind::kFunction &&
        e.lhs.id == arm_at && e.lhs.args.size() == 1 && e.lhs.args[0].kind == knowledge::Term::Kind::kVariable) {
      k.arm_param = e.lhs.args[0].id;
      if (e.rhs.kind == knowledge::Term::Kind::kVariable) k.target_param = e.rhs.id;
      if (e.rhs.kind == knowledge::Term::Kind::kConstant && e.rhs.id == home) k.to_home = true;
    }
    if (e.kind == K::kAtom && e.db == knowledge::Database::kKf && hand_empty >= 0 && e.atom.predicate == hand_empty &&
        !e.negative && e.atom.args.size() == 1 && e.atom.args[0].kind == knowledge::Term::Kind::kVariable) {
      k.gripper = e.add ? -1 : +1;
      if (k.arm_param < 0) k.arm_param = e.atom.args[0].id;
    }
  }
  return k;
}

// Dense re-check of one motion: each configuration along it, at the path
// resolution, against the static world and the other arms where they are
// parked (`at`), touching counts. Returns "" or what failed.
std::string recheckMotion(const ActionMotion& m, const std::vector<int>& at, const Geometry& g, Geometer& geo) {
  int ai = g.arm_index.at(m.manipulator);
  const Arm& arm = *g.arms[static_cast<std::size_t>(ai)];
  collision::CollisionWorld world;
  for (std::size_t i = 0; i < g.world.size(); ++i) world.add(g.world.volume(i), g.world.pose(i), g.world.name(i));
  std::vector<std::shared_ptr<const Visit>> keep(at.size());
  for (std::size_t s = 0; s < at.size(); ++s) {
    if (static_cast<int>(s) == ai) continue;
    const CollisionVolume* parked = geo.parkedVolume(static_cast<int>(s), at[s], keep[s]);
    if (parked) world.add(*parked, Pose::Identity(), g.arms[s]->name);
  }
  motion::ArmCollisionChecker checker(*arm.body, world, 0.0, false, false);
  for (const auto& seg : m.segments) {
    if (seg.kind != MotionSegment::Kind::kMove) continue;
    for (std::size_t i = 0; i + 1 < seg.path.size(); ++i) {
      if (!motion::segmentValid(*arm.body, checker.validity(), seg.path[i], seg.path[i + 1],
                                g.options.path_resolution)) {
        return "motion " + std::to_string(m.id) + " (" + m.action + " of " + m.manipulator + " from " + m.from +
               " to " + m.to + ") touches the static world or a parked arm";
      }
    }
  }
  return "";
}

}  // namespace

int placeOf(const Geometry& g, const std::string& name) {
  auto it = g.location_index.find(name);
  return it == g.location_index.end() ? kHome : it->second;
}

// Per arm: its place at the start of a plan (home unless `start` says).
std::vector<int> startPlaces(const Geometry& g, const std::map<std::string, std::string>& start) {
  std::vector<int> at(g.arms.size(), kHome);
  for (const auto& [arm, place] : start) {
    auto it = g.arm_index.find(arm);
    if (it != g.arm_index.end()) at[static_cast<std::size_t>(it->second)] = placeOf(g, place);
  }
  return at;
}

MotionBuilder::MotionBuilder(const knowledge::Domain& domain, const Geometry& g, Geometer& geo,
                             const SceneProblemOptions& o, const motion::TrajectoryOptions& trajectory,
                             ScenePlanResult& out)
    : domain_(domain), g_(g), geo_(geo), o_(o), trajectory_(trajectory), out_(out) {}

void MotionBuilder::build(const knowledge::Plan& plan) {
  std::vector<int> at = startPlaces(g_, out_.start_at);
  std::vector<std::vector<int>> seen(plan.nodes.size());
  walk(plan, plan.root, at, seen);
}

void MotionBuilder::walk(const knowledge::Plan& plan, int node, std::vector<int> at,
                         std::vector<std::vector<int>>& seen) {
  while (node >= 0) {
    const auto& n = plan.nodes[static_cast<std::size_t>(node)];
    if (n.kind == knowledge::PlanNode::Kind::kDone) return;
    if (n.kind == knowledge::PlanNode::Kind::kBranch) {
      for (const auto& [label, child] : n.on) walk(plan, child, at, seen);
      return;
    }
    auto& s = seen[static_cast<std::size_t>(node)];
    if (s == at) return;  // this subplan from this arm state is done
    if (!s.empty()) {
      // Cannot happen: a subplan is shared only between states that agree
      // on everything it writes (docs/language.md section 4.7), and a
      // motion's arm and its places are read from the armAt it assigns.
      throw Error(ErrorCode::kInternal, "plan node " + std::to_string(node) +
                                            " is reached with the arms in different places; motions need a tree");
    }
    s = at;
    action(node, n, at);
    node = n.next;
  }
}

std::optional<MotionBuilder::Move> MotionBuilder::motionOf(const std::string& name,
                                                           const std::vector<std::string>& args,
                                                           const std::vector<int>& at, bool* unvisitable) {
  int a = domain_.findAction(name);
  if (a < 0) return std::nullopt;
  const auto& decl = domain_.actions[static_cast<std::size_t>(a)];
  ActionKinematics k = readAction(domain_, decl, o_);
  if (k.arm_param < 0 || static_cast<std::size_t>(k.arm_param) >= args.size()) return std::nullopt;
  auto ai = g_.arm_index.find(args[static_cast<std::size_t>(k.arm_param)]);
  if (ai == g_.arm_index.end()) return std::nullopt;
  int r = ai->second;
  int from = at[static_cast<std::size_t>(r)];
  int to = kHome;
  if (!k.to_home) {
    if (k.target_param < 0 || static_cast<std::size_t>(k.target_param) >= args.size()) return std::nullopt;
    auto li = g_.location_index.find(args[static_cast<std::size_t>(k.target_param)]);
    if (li == g_.location_index.end()) return std::nullopt;
    to = li->second;
  }
  auto key = std::make_tuple(r, from, to, k.gripper, name);
  auto it = ids_.find(key);
  if (it == ids_.end()) {
    // Asked by a search (secondsOf), a place the arm cannot visit is no
    // motion; in a plan, it is an internal error (make asserts).
    for (int place : {from, to}) {
      if (unvisitable && place != kHome && !geo_.visit(r, place)->ok) {
        *unvisitable = true;
        return std::nullopt;
      }
    }
    it = ids_.emplace(key, make(name, r, from, to, k.gripper)).first;
  }
  return Move{r, to, it->second};
}

void MotionBuilder::action(int node, const knowledge::PlanNode& n, std::vector<int>& at) {
  const std::optional<Move> m = motionOf(n.action, n.args, at);
  if (!m) return;
  out_.node_motion[node] = m->motion;
  at[static_cast<std::size_t>(m->arm)] = m->to;
}

std::optional<double> MotionBuilder::secondsOf(const std::string& name, const std::vector<std::string>& args,
                                               const std::vector<int>& at) {
  bool unvisitable = false;
  const std::optional<Move> m = motionOf(name, args, at, &unvisitable);
  if (unvisitable) return std::nullopt;
  return m ? out_.motions[static_cast<std::size_t>(m->motion)].seconds : 0.0;
}

int MotionBuilder::make(const std::string& action, int r, int from, int to, int gripper) {
  const Arm& arm = *g_.arms[static_cast<std::size_t>(r)];
  ActionMotion m = armMotion(arm, static_cast<int>(out_.motions.size()), action);
  m.from = from == kHome ? o_.home_location : g_.location_names[static_cast<std::size_t>(from)];
  m.to = to == kHome ? o_.home_location : g_.location_names[static_cast<std::size_t>(to)];
  motion::JointPath move;
  if (from != kHome) {
    auto v = geo_.visit(r, from);
    KVP_ASSERT(v->ok, "a plan parks an arm only where it can go");
    move.assign(v->path.rbegin(), v->path.rend());  // back home the way it came
  }
  if (to == kHome) {
    if (move.empty()) move.push_back(arm.home);
    m.segments.push_back({MotionSegment::Kind::kMove, move, false});
  } else {
    auto v = geo_.visit(r, to);
    KVP_ASSERT(v->ok, "a plan moves an arm only where it can go");
    if (!move.empty()) move.pop_back();  // home, again first of the next leg
    move.insert(move.end(), v->path.begin(), v->path.begin() + static_cast<long>(v->grasp_index) + 1);
    m.segments.push_back({MotionSegment::Kind::kMove, move, false});
    if (gripper != 0) m.segments.push_back({MotionSegment::Kind::kGripper, {}, gripper > 0});
    m.segments.push_back({MotionSegment::Kind::kMove,
                          motion::JointPath(v->path.begin() + static_cast<long>(v->grasp_index), v->path.end()),
                          false});
    m.swept_volume = v->swept_id;
  }
  try {
    for (const auto& s : m.segments) {
      if (s.kind == MotionSegment::Kind::kMove && s.path.size() > 1) {
        m.seconds += motion::quinticTrajectory(arm.manipulator->chain, s.path, trajectory_).duration();
      }
    }
  } catch (const ValidationError& e) {
    m.seconds = -1;
    if (untimed_.empty()) untimed_ = arm.name + ": " + e.message();
  }
  out_.motions.push_back(std::move(m));
  return out_.motions.back().id;
}

std::string recheckPlan(const knowledge::Plan& plan, const ScenePlanResult& result, const Scene& scene,
                        const Geometry& g) {
  Geometer geo(scene, g, nullptr);
  std::set<std::pair<int, std::vector<int>>> done;  // (motion, arm places) already checked
  std::string failure;
  // Walks every root-to-leaf path, keeping where each arm is.
  std::function<void(int, std::vector<int>)> walk = [&](int node, std::vector<int> at) {
    while (node >= 0 && failure.empty()) {
      const auto& n = plan.nodes.at(static_cast<std::size_t>(node));
      if (n.kind == knowledge::PlanNode::Kind::kDone) return;
      if (n.kind == knowledge::PlanNode::Kind::kBranch) {
        for (const auto& [label, child] : n.on) walk(child, at);
        return;
      }
      auto it = result.node_motion.find(node);
      if (it != result.node_motion.end()) {
        const ActionMotion& m = result.motions.at(static_cast<std::size_t>(it->second));
        auto arm = g.arm_index.find(m.manipulator);
        if (arm == g.arm_index.end()) {
          failure = "motion " + std::to_string(m.id) + " moves an unknown manipulator '" + m.manipulator + "'";
          return;
        }
        if (at[static_cast<std::size_t>(arm->second)] != placeOf(g, m.from)) {
          failure = "motion " + std::to_string(m.id) + " of " + m.manipulator + " starts at " + m.from +
                    ", but the plan has the arm elsewhere";
          return;
        }
        if (done.emplace(m.id, at).second) failure = recheckMotion(m, at, g, geo);
        at[static_cast<std::size_t>(arm->second)] = placeOf(g, m.to);
      }
      node = n.next;
    }
  };
  walk(plan.root, startPlaces(g, result.start_at));
  return failure;
}

}  // namespace kvp::detail
