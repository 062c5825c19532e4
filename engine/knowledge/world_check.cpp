// The exact check of a plan in every initial world (WorldModel::validate),
// and the rest of WorldModel (world.h). The plan is run in all worlds at
// once, and split at each branch by the value of the branch atom; runs are
// grouped into observation classes (runs that made the same observations),
// and a branch must not split a class: the agent could not tell its runs
// apart.

#include <map>
#include <unordered_map>

#include "knowledge/parser.h"
#include "knowledge/validate.h"
#include "knowledge/world.h"
#include "knowledge/world_ground.h"

namespace kvp::knowledge {

using namespace detail;

namespace {

struct Run {
  Bits bits;
  int world = 0;
  int cls = 0;  // observation class: runs with equal classes made the same observations
};

class Runner {
 public:
  Runner(const WorldData& m, const Plan& plan, const WorldLimits& limits)
      : m_(m), plan_(plan), limits_(limits), g_(m) {}

  WorldCheck run() {
    if (plan_.root < 0 || plan_.root >= static_cast<int>(plan_.nodes.size())) {
      fail(-1, "the plan is empty");
      return out_;
    }
    Bindings none;
    if (!m_.goal) throw ValidationError("problem " + m_.problem_name + " has no :goal");
    // Intern every atom before sizing states: init, goal, then the plan's nodes.
    InitSpec spec = readInit(m_, g_);
    goal_ = g_.formula(*m_.goal, none);
    std::vector<int> reach;
    std::vector<bool> seen(plan_.nodes.size(), false);
    std::vector<int> stack{plan_.root};
    while (!stack.empty()) {
      int i = stack.back();
      stack.pop_back();
      if (i < 0 || i >= static_cast<int>(plan_.nodes.size()) || seen[i]) continue;
      seen[i] = true;
      reach.push_back(i);
      const PlanNode& node = plan_.nodes[i];
      if (node.kind == PlanNode::Kind::kAction) stack.push_back(node.next);
      for (const auto& o : node.on) stack.push_back(o.second);
    }
    actions_.resize(plan_.nodes.size());
    branch_atom_.assign(plan_.nodes.size(), -1);
    compile_error_.resize(plan_.nodes.size());
    for (int i : reach) {
      const PlanNode& node = plan_.nodes[i];
      if (node.kind == PlanNode::Kind::kAction) {
        actions_[i] = g_.action(node.action + "(" + join(node.args) + ")", compile_error_[i]);
      } else if (node.kind == PlanNode::Kind::kBranch && !node.on_value) {
        std::string name;
        std::vector<std::string> args;
        if (!splitGroundName(node.branch, name, args)) {
          compile_error_[i] = "cannot read the branch formula '" + node.branch + "'";
          continue;
        }
        auto ar = m_.arity.find(name);
        if (ar == m_.arity.end() || ar->second != static_cast<int>(args.size())) {
          compile_error_[i] = "'" + node.branch + "' is not an atom of this problem";
          continue;
        }
        bool ok = true;
        for (const auto& a : args) ok = ok && m_.object_index.count(a);
        if (!ok) {
          compile_error_[i] = "'" + node.branch + "' names an object the problem does not have";
          continue;
        }
        branch_atom_[i] = g_.intern(name + "(" + join(args) + ")");
      }
    }
    const int words = (g_.numAtoms() + 63) / 64 + 1;
    InitialWorlds init = enumerate(spec, g_.numAtoms(), words, limits_.max_worlds, true);
    free_ = init.free;
    if (!init.consistent || (init.worlds.empty() && !init.too_many)) {
      fail(-1, "the :init allows no world (its oneof/or clauses contradict the facts)");
      return out_;
    }
    if (init.too_many) {
      out_.status = WorldCheck::Status::kTooManyWorlds;
      out_.worlds = limits_.max_worlds;
      out_.message = "the :init allows more than " + std::to_string(limits_.max_worlds) + " initial worlds";
      return out_;
    }
    out_.worlds = static_cast<std::int64_t>(init.worlds.size());
    initial_ = init.worlds;
    std::vector<Run> runs;
    runs.reserve(init.worlds.size());
    for (std::size_t w = 0; w < init.worlds.size(); ++w)
      runs.push_back({std::move(init.worlds[w]), static_cast<int>(w), 0});
    total_runs_ = static_cast<std::int64_t>(runs.size());
    visit(plan_.root, std::move(runs), 0);
    return out_;
  }

 private:
  const WorldData& m_;
  const Plan& plan_;
  WorldLimits limits_;
  WorldGrounder g_;
  GF goal_;
  std::vector<std::optional<GAction>> actions_;
  std::vector<int> branch_atom_;
  std::vector<std::string> compile_error_;
  std::vector<int> free_;
  std::vector<Bits> initial_;
  std::vector<std::string> path_;
  WorldCheck out_;
  int next_class_ = 1;
  std::int64_t total_runs_ = 0;

  static std::string join(const std::vector<std::string>& v) {
    std::string s;
    for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + v[i];
    return s;
  }

  bool failed() const { return out_.status != WorldCheck::Status::kValid; }

  std::string describeWorld(int w) const {
    std::string s;
    int shown = 0, total = 0;
    for (int a : free_) {
      if (!test(initial_[w], a)) continue;
      ++total;
      if (shown < 12) {
        s += (shown ? ", " : "") + g_.atomName(a);
        ++shown;
      }
    }
    if (total > shown) s += ", ... (" + std::to_string(total) + " in all)";
    return "#" + std::to_string(w) + " (true initially: " + (s.empty() ? "none of the uncertain atoms" : s) + ")";
  }

  void fail(int node, std::string message, int world = -1) {
    if (failed()) return;
    out_.status = WorldCheck::Status::kInvalid;
    out_.node = node;
    out_.message = std::move(message);
    for (std::size_t i = 0; i < path_.size(); ++i) out_.path += (i ? " > " : "") + path_[i];
    if (out_.path.empty()) out_.path = node >= 0 ? "nodes[" + std::to_string(node) + "]" : "the plan";
    if (world >= 0) out_.world = describeWorld(world);
  }

  void visit(int i, std::vector<Run> runs, std::size_t depth) {
    if (failed() || runs.empty()) return;
    if (depth > plan_.nodes.size() + 1) {
      fail(i, "the plan has a cycle");
      return;
    }
    const PlanNode& node = plan_.nodes[i];
    if (node.kind == PlanNode::Kind::kDone) {
      path_.push_back("nodes[" + std::to_string(i) + "] done");
      for (const Run& r : runs) {
        if (!eval(goal_, r.bits)) {
          fail(i, "the goal does not hold: " + whyFalse(goal_, r.bits, g_), r.world);
          break;
        }
      }
      out_.runs += static_cast<std::int64_t>(runs.size());
      path_.pop_back();
      return;
    }
    if (node.kind == PlanNode::Kind::kAction) {
      path_.push_back("nodes[" + std::to_string(i) + "] " + node.action + "(" + join(node.args) + ")");
      if (!actions_[i]) {
        fail(i, compile_error_[i]);
        return;
      }
      const GAction& a = *actions_[i];
      std::vector<Run> next;
      next.reserve(runs.size());
      for (Run& r : runs) {
        if (!eval(a.pre, r.bits)) {
          fail(i, "the precondition of " + a.name + " does not hold: " + whyFalse(a.pre, r.bits, g_), r.world);
          return;
        }
        apply(a, r, next);
        if (total_runs_ > limits_.max_worlds) {
          out_.status = WorldCheck::Status::kTooManyWorlds;
          out_.message = "non-deterministic effects fork more than " + std::to_string(limits_.max_worlds) + " runs";
          return;
        }
      }
      if (!a.observe.empty()) {
        std::map<std::pair<int, std::vector<bool>>, int> classes;
        for (Run& r : next) {
          std::vector<bool> seen;
          for (int o : a.observe) seen.push_back(test(r.bits, o));
          auto [it, fresh] = classes.emplace(std::make_pair(r.cls, std::move(seen)), next_class_);
          if (fresh) ++next_class_;
          r.cls = it->second;
        }
      }
      std::vector<Run>().swap(runs);  // only the runs below stay alive down a long plan
      visit(node.next, std::move(next), depth + 1);
      path_.pop_back();
      return;
    }
    // a branch
    if (node.on_value) {
      path_.push_back("nodes[" + std::to_string(i) + "] " + node.branch);
      fail(i, "branches on the value of '" + node.branch + "': PDDL problems have no functions");
      return;
    }
    if (branch_atom_[i] < 0) {
      path_.push_back("nodes[" + std::to_string(i) + "] " + node.branch);
      fail(i, compile_error_[i]);
      return;
    }
    const int p = branch_atom_[i];
    std::unordered_map<int, std::pair<bool, int>> by_class;  // class -> (value, world)
    for (const Run& r : runs) {
      bool v = test(r.bits, p);
      auto [it, fresh] = by_class.emplace(r.cls, std::make_pair(v, r.world));
      if (!fresh && it->second.first != v) {
        path_.push_back("nodes[" + std::to_string(i) + "] " + node.branch);
        fail(i,
             "the branch on " + node.branch + " is not justified: worlds " + std::to_string(it->second.second) +
                 " and " + std::to_string(r.world) +
                 " made the same observations so far but differ on it (a sensing action is missing)",
             r.world);
        return;
      }
    }
    std::vector<Run> parts[2];
    for (Run& r : runs) {
      bool v = test(r.bits, p);
      parts[v ? 0 : 1].push_back(std::move(r));
    }
    std::vector<Run>().swap(runs);
    for (bool v : {true, false}) {
      std::vector<Run>& part = parts[v ? 0 : 1];
      if (part.empty()) continue;
      const char* label = v ? "true" : "false";
      int child = -1;
      for (const auto& o : node.on) {
        if (o.first == label) child = o.second;
      }
      path_.push_back("nodes[" + std::to_string(i) + "] " + node.branch + "=" + label);
      if (child < 0) {
        fail(i, std::string("no branch for outcome '") + label + "', which this world reaches", part.front().world);
        return;
      }
      visit(child, std::move(part), depth + 1);
      path_.pop_back();
      if (failed()) return;
    }
  }

  void apply(const GAction& a, const Run& r, std::vector<Run>& out) {
    std::vector<Bits> next;
    std::size_t n = successors(a, r.bits, next);
    total_runs_ += static_cast<std::int64_t>(n) - 1;
    if (total_runs_ > limits_.max_worlds) return;
    for (auto& b : next) out.push_back({std::move(b), r.world, r.cls});
  }
};

// --- planning over explicit belief states -----------------------------------------

}  // namespace

std::string WorldCheck::str() const {
  std::string n = std::to_string(worlds) + " initial world" + (worlds == 1 ? "" : "s");
  switch (status) {
    case Status::kValid: return "valid in every world (" + n + ", " + std::to_string(runs) + " runs)";
    case Status::kTooManyWorlds: return "undecided: too many worlds: " + message;
    case Status::kInvalid: break;
  }
  return "invalid at " + path + ": " + message + (world.empty() ? "" : " [world " + world + "]");
}

WorldModel::WorldModel(std::unique_ptr<detail::WorldData> impl) : impl_(std::move(impl)) {}
WorldModel::WorldModel(WorldModel&&) noexcept = default;
WorldModel& WorldModel::operator=(WorldModel&&) noexcept = default;
WorldModel::~WorldModel() = default;

WorldModel WorldModel::fromPddl(std::string_view domain_text, const std::string& domain_file,
                                std::optional<std::string_view> problem_text, const std::string& problem_file) {
  return WorldModel(readWorldData(domain_text, domain_file, problem_text, problem_file));
}

WorldModel WorldModel::load(const std::string& domain_path, const std::optional<std::string>& problem_path) {
  std::string d = readTextFile(domain_path);
  if (!problem_path) return fromPddl(d, domain_path);
  std::string p = readTextFile(*problem_path);
  return fromPddl(d, domain_path, std::string_view(p), *problem_path);
}

std::int64_t WorldModel::countWorlds(std::int64_t max) const {
  WorldGrounder g(*impl_);
  InitSpec spec = readInit(*impl_, g);
  InitialWorlds w = enumerate(spec, g.numAtoms(), 1, max, false);
  if (!w.consistent) return 0;
  return w.too_many ? -1 : w.count;
}

WorldCheck WorldModel::validate(const Plan& plan, const WorldLimits& limits) const {
  if (limits.max_worlds <= 0) throw ValidationError("max_worlds must be positive");
  return Runner(*impl_, plan, limits).run();
}

}  // namespace kvp::knowledge
