// A scene plan arranged for the arms at once (arrange.h).

#include "kvp/arrange.h"

#include <algorithm>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <utility>
#include <vector>

#include "core/error.h"
#include "knowledge/validate.h"
#include "kvp/scheduler.h"

namespace kvp::detail {
namespace {

using knowledge::GroundAction;
using knowledge::KState;
using knowledge::Plan;
using knowledge::PlanNode;

struct KeptAsIs {
  std::string why;
};

class Arranger {
 public:
  Arranger(const knowledge::GroundTask& task, const ScenePlanResult& result, const MakespanOf& makespan,
           const ArrangeOptions& options, ArrangeStats& stats)
      : task_(task),
        result_(result),
        plan_(result.result.plan),
        makespan_(makespan),
        options_(options),
        stats_(stats) {}

  std::optional<Plan> run() {
    try {
      if (plan_.root < 0) throw KeptAsIs{"an empty plan"};
      root_ = unfold(plan_.root, {}, task_.initial());
      for (Leaf& leaf : leaves_) {
        if (!replay(leaf.state, leaf.run))
          throw KeptAsIs{"a sensing action cannot come before what the plan does first"};
        const double before = measure(leaf.run);
        stats_.worst_before = std::max(stats_.worst_before, before);
        stats_.worst_after = std::max(stats_.worst_after, improve(leaf, before));
        ++stats_.leaves;
      }
      if (stats_.swaps == 0) throw KeptAsIs{"no swap of episodes makes a run faster"};
      Plan out;
      out.root = emit(out, root_);
      const knowledge::PlanCheck check = knowledge::validatePlan(task_, out);
      if (!check.valid) throw KeptAsIs{"the arranged plan fails its replay: " + check.str()};
      return out;
    } catch (const KeptAsIs& k) {
      stats_.kept_as_is = k.why;
      return std::nullopt;
    }
  }

 private:
  struct Leaf {
    KState state;          // after the sensing above it
    std::vector<int> run;  // the plan's action nodes on the way to it, in order
  };
  // A sensing action (or -1: a branch that senses for itself) and its
  // branch, with a child per outcome: a skeleton node (>= 0) or a leaf (-1 - index).
  struct Sensing {
    int action = -1, branch = -1;
    std::vector<std::pair<std::string, int>> children;
  };

  const PlanNode& node(int n) const {
    if (n < 0 || n >= static_cast<int>(plan_.nodes.size())) throw KeptAsIs{"the plan refers to a node it lacks"};
    return plan_.nodes[static_cast<std::size_t>(n)];
  }

  const GroundAction& ground(int n) {
    auto it = ground_.find(n);
    if (it != ground_.end()) return it->second;
    knowledge::ResolvedNode r = knowledge::resolveNode(task_, node(n));
    if (!r.ok) throw KeptAsIs{"node " + std::to_string(n) + ": " + r.error};
    return ground_.emplace(n, std::move(r.action)).first->second;
  }

  bool sensing(int n) const {
    const PlanNode& p = node(n);
    return p.kind == PlanNode::Kind::kAction && !result_.node_motion.count(n) && p.next >= 0 &&
           node(p.next).kind == PlanNode::Kind::kBranch;
  }

  void grow(std::size_t nodes) {
    size_ += nodes;
    if (size_ > options_.max_nodes)
      throw KeptAsIs{"unfolded it would have more than " + std::to_string(options_.max_nodes) + " nodes"};
  }

  // The plan below `n`, reached with `run` done (kept for the leaf) and
  // knowledge `s` (the sensing above it applied).
  int unfold(int n, std::vector<int> run, const KState& s) {
    while (node(n).kind == PlanNode::Kind::kAction && !sensing(n)) {
      run.push_back(n);
      if (run.size() > plan_.nodes.size()) throw KeptAsIs{"the plan has a cycle"};
      n = node(n).next;
    }
    if (node(n).kind == PlanNode::Kind::kDone) {
      if (static_cast<int>(leaves_.size()) >= options_.max_leaves)
        throw KeptAsIs{"more than " + std::to_string(options_.max_leaves) + " leaves"};
      grow(run.size() + 1);
      leaves_.push_back({s, std::move(run)});
      return -static_cast<int>(leaves_.size());
    }
    Sensing k;
    KState here = s;
    if (node(n).kind == PlanNode::Kind::kAction) {  // a sensing action: now, before anything moves
      const GroundAction& a = ground(n);
      KState next;
      if (!task_.applicable(a, here) || !task_.apply(a, here, next))
        throw KeptAsIs{node(n).call() + " cannot come before what the plan does first"};
      here = std::move(next);
      k.action = n;
      n = node(n).next;
    }
    k.branch = n;
    knowledge::ResolvedNode b = knowledge::resolveNode(task_, node(n));
    if (!b.ok) throw KeptAsIs{"node " + std::to_string(n) + ": " + b.error};
    std::vector<std::pair<std::string, KState>> outcomes;
    task_.branchOutcomes(here, b.branch, outcomes);
    for (const auto& [label, child] : node(n).on) {
      auto it = std::find_if(outcomes.begin(), outcomes.end(), [&](const auto& o) { return o.first == label; });
      if (it == outcomes.end()) throw KeptAsIs{"outcome " + label + " of " + node(n).branch + " is not possible first"};
      k.children.emplace_back(label, unfold(child, run, it->second));
    }
    grow(2);
    sensing_.push_back(std::move(k));
    return static_cast<int>(sensing_.size()) - 1;
  }

  // Every action of `run` applicable in turn from `s`, and the goal at the end.
  bool replay(const KState& s, const std::vector<int>& run) {
    KState cur = s, next;
    for (int n : run) {
      const GroundAction& a = ground(n);
      if (!task_.applicable(a, cur) || !task_.apply(a, cur, next)) return false;
      std::swap(cur, next);
    }
    return task_.isGoal(cur);
  }

  double measure(const std::vector<int>& run) {
    auto it = measured_.find(run);
    if (it != measured_.end()) return it->second;
    Plan linear;
    int next = linear.addDone();
    for (auto n = run.rbegin(); n != run.rend(); ++n) next = linear.addAction(node(*n).action, node(*n).args, next);
    linear.root = next;
    return measured_.emplace(run, makespan_(linear)).first->second;
  }

  // Positions in `run` of each arm's episodes: from its first action on to
  // the one that opens its gripper (puts down what it holds), in order.
  std::map<std::string, std::vector<std::vector<std::size_t>>> episodes(const std::vector<int>& run) const {
    std::map<std::string, std::vector<std::vector<std::size_t>>> out;
    std::map<std::string, bool> open;  // an episode is under way
    for (std::size_t i = 0; i < run.size(); ++i) {
      auto m = result_.node_motion.find(run[i]);
      if (m == result_.node_motion.end()) continue;
      const ActionMotion& motion = result_.motions.at(static_cast<std::size_t>(m->second));
      auto& list = out[motion.manipulator];
      if (!open[motion.manipulator]) list.emplace_back(), open[motion.manipulator] = true;
      list.back().push_back(i);
      for (const MotionSegment& seg : motion.segments)
        if (seg.kind == MotionSegment::Kind::kGripper && !seg.close) open[motion.manipulator] = false;
    }
    return out;
  }

  // Hill climbing on the leaf's makespan: an arm's later episode before an earlier one.
  double improve(Leaf& leaf, double best) {
    for (int round = 0; round < options_.max_rounds; ++round) {
      bool better = false;
      for (const auto& [arm, list] : episodes(leaf.run)) {
        for (std::size_t a = 0; a < list.size() && !better; ++a) {
          for (std::size_t b = a + 1; b < list.size() && !better; ++b) {
            const std::set<std::size_t> moving(list[b].begin(), list[b].end());
            std::vector<int> candidate;
            for (std::size_t i = 0; i < leaf.run.size(); ++i) {
              if (i == list[a].front())
                for (std::size_t p : list[b]) candidate.push_back(leaf.run[p]);
              if (!moving.count(i)) candidate.push_back(leaf.run[i]);
            }
            ++stats_.tried;
            if (!replay(leaf.state, candidate)) continue;
            ++stats_.measured;
            const double m = measure(candidate);
            if (m < best - 1e-3) best = m, leaf.run = std::move(candidate), better = true, ++stats_.swaps;
          }
        }
        if (better) break;
      }
      if (!better) break;
    }
    return best;
  }

  int emit(Plan& out, int ref) {
    if (ref < 0) {
      const Leaf& leaf = leaves_[static_cast<std::size_t>(-1 - ref)];
      int next = out.addDone();
      for (auto n = leaf.run.rbegin(); n != leaf.run.rend(); ++n)
        next = out.addAction(node(*n).action, node(*n).args, next);
      return next;
    }
    const Sensing& k = sensing_[static_cast<std::size_t>(ref)];
    std::vector<std::pair<std::string, int>> on;
    for (const auto& [label, child] : k.children) on.emplace_back(label, emit(out, child));
    const PlanNode& b = node(k.branch);
    const int branch = out.addBranch(b.branch, b.on_value, std::move(on));
    return k.action < 0 ? branch : out.addAction(node(k.action).action, node(k.action).args, branch);
  }

  const knowledge::GroundTask& task_;
  const ScenePlanResult& result_;
  const Plan& plan_;
  const MakespanOf& makespan_;
  const ArrangeOptions& options_;
  ArrangeStats& stats_;
  std::map<int, GroundAction> ground_;
  std::vector<Sensing> sensing_;
  std::vector<Leaf> leaves_;
  std::map<std::vector<int>, double> measured_;
  std::size_t size_ = 0;
  int root_ = -1;
};

}  // namespace

std::optional<knowledge::Plan> arrangePlan(const knowledge::GroundTask& task, const ScenePlanResult& result,
                                           const MakespanOf& makespan, const ArrangeOptions& options,
                                           ArrangeStats& stats) {
  stats = ArrangeStats{};
  return Arranger(task, result, makespan, options, stats).run();
}

namespace {

constexpr std::size_t kMaxRuns = 100000;   // Geometry::run_makespans
constexpr std::size_t kMaxArranged = 256;  // Geometry::arranged_plans

// What an arrangement of `r` depends on besides the scene's geometry: the
// schedule options, where the arms start, and the problem (what stands
// where, what is known, what a hand holds).
std::string optionsKey(const ScenePlanResult& r, const ScheduleOptions& o) {
  std::string key = std::to_string(o.margin) + "," + std::to_string(o.step) + "," + std::to_string(o.slack) + "," +
                    std::to_string(o.gripper_seconds);
  for (const auto& [arm, place] : r.start_at) key += ";" + arm + "@" + place;
  return key + "\n" + r.problem_text;
}

std::string planKey(const Plan& plan) {
  std::string key = std::to_string(plan.root);
  for (const PlanNode& n : plan.nodes) {
    key += n.kind == PlanNode::Kind::kAction   ? "|a" + n.call() + ">" + std::to_string(n.next)
           : n.kind == PlanNode::Kind::kBranch ? "|b" + n.branch
                                               : "|d";
    for (const auto& [label, child] : n.on) key += "," + label + ">" + std::to_string(child);
  }
  return key;
}

}  // namespace

ArrangeStats arrangeScenePlan(ScenePlanResult& out, const knowledge::GroundTask& task, const Scene& scene,
                              const Geometry& g, const ScheduleOptions& options,
                              const std::function<void(ScenePlanResult&)>& build_motions) {
  ScheduleOptions one = options;
  one.max_branches = 1;
  const std::string options_key = optionsKey(out, options);
  // A run's makespan: its actions, their motions (arm:from>to and segments), the options.
  auto makespan = [&](const Plan& linear) {
    ScenePlanResult run;
    run.result.plan = linear;
    run.start_at = out.start_at;
    try {
      build_motions(run);
    } catch (const Error&) {
      return std::numeric_limits<double>::infinity();
    }
    if (!run.cost) return run.motions.empty() ? 0.0 : std::numeric_limits<double>::infinity();
    std::string key = options_key;
    for (const PlanNode& n : linear.nodes)
      if (n.kind == PlanNode::Kind::kAction) key += ";" + n.call();
    for (const ActionMotion& m : run.motions) {
      key += ";" + m.manipulator + ":" + m.from + ">" + m.to + ":";
      for (const MotionSegment& seg : m.segments)
        key += seg.kind == MotionSegment::Kind::kMove ? 'm' : seg.close ? 'c' : 'o';
    }
    {
      std::lock_guard<std::mutex> lock(g.mutex);
      if (auto it = g.run_makespans.find(key); it != g.run_makespans.end()) return it->second;
    }
    const double m = schedulePlan(run, scene, g, one).worst_makespan;
    std::lock_guard<std::mutex> lock(g.mutex);
    if (g.run_makespans.size() >= kMaxRuns) g.run_makespans.clear();
    return g.run_makespans.emplace(std::move(key), m).first->second;
  };

  const std::string key = options_key + "#" + planKey(out.result.plan);
  std::shared_ptr<const ArrangedPlan> arranged;
  {
    std::lock_guard<std::mutex> lock(g.mutex);
    if (auto it = g.arranged_plans.find(key); it != g.arranged_plans.end()) arranged = it->second;
  }
  // Remembered, perhaps for another domain with the same plan: replayed on this one before it is taken.
  std::optional<knowledge::PlanCheck> check;
  if (arranged && arranged->plan) {
    check = knowledge::validatePlan(task, *arranged->plan);
    if (!check->valid) arranged.reset(), check.reset();
  }
  if (!arranged) {
    auto fresh = std::make_shared<ArrangedPlan>();
    fresh->plan = arrangePlan(task, out, makespan, ArrangeOptions{}, fresh->stats);
    std::lock_guard<std::mutex> lock(g.mutex);
    if (g.arranged_plans.size() >= kMaxArranged) g.arranged_plans.clear();
    g.arranged_plans[key] = fresh;
    arranged = std::move(fresh);
  }
  ArrangeStats stats = arranged->stats;
  if (arranged->plan) {
    if (!check) check = knowledge::validatePlan(task, *arranged->plan);  // arrangePlan replayed it: valid
    if (check->valid) {
      out.result.plan = *arranged->plan;
      out.check = std::move(check);
    } else {
      stats.kept_as_is = "the arranged plan fails its replay: " + check->str();
    }
  }
  return stats;
}

}  // namespace kvp::detail
