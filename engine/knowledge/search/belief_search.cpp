// Planning over explicit belief states (WorldModel::plan, `--search world`):
// a depth-first AND-OR search whose states are beliefs (the sets of world
// states the agent cannot tell apart), for PDDL problems the knowledge-level
// translation cannot represent exactly (localize, doors, medpks ...).

#include <algorithm>
#include <chrono>
#include <functional>
#include <unordered_map>

#include "knowledge/search/belief_search.h"
#include "knowledge/search/search_common.h"
#include "knowledge/world_ground.h"

namespace kvp::knowledge {

using namespace detail;

namespace {

inline std::uint64_t mix(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

// A belief: the states the agent cannot tell apart, sorted and distinct.
struct Belief {
  std::vector<Bits> states;
  std::size_t hash = 0;
  bool operator==(const Belief& o) const { return hash == o.hash && states == o.states; }
  void finish() {
    std::sort(states.begin(), states.end());
    states.erase(std::unique(states.begin(), states.end()), states.end());
    std::uint64_t h = mix(states.size());
    for (const auto& b : states) {
      for (std::uint64_t w : b) h = mix(h ^ mix(w));
    }
    hash = static_cast<std::size_t>(h);
  }
  std::size_t bytes() const { return states.size() * (states.empty() ? 0 : states[0].size() * 8 + 24) + 48; }
};
struct BeliefHash {
  std::size_t operator()(const Belief& b) const { return b.hash; }
};
struct BitsHash {
  std::size_t operator()(const Bits& b) const {
    std::uint64_t h = 0;
    for (std::uint64_t w : b) h = mix(h ^ mix(w));
    return static_cast<std::size_t>(h);
  }
};

// Replaces atoms whose value is the same in every reachable state (static and
// known initially) by constants, and folds.
GF simplify(const GF& f, const std::vector<std::int8_t>& fixed) {
  GF out;
  switch (f.op) {
    case GF::Op::kTrue:
    case GF::Op::kFalse: return f;
    case GF::Op::kAtom:
      if (fixed[f.atom] == 2) return f;
      out.op = fixed[f.atom] ? GF::Op::kTrue : GF::Op::kFalse;
      return out;
    case GF::Op::kNot: {
      GF k = simplify(f.kids[0], fixed);
      if (k.op == GF::Op::kTrue || k.op == GF::Op::kFalse) {
        out.op = k.op == GF::Op::kTrue ? GF::Op::kFalse : GF::Op::kTrue;
        return out;
      }
      out.op = GF::Op::kNot;
      out.kids.push_back(std::move(k));
      return out;
    }
    case GF::Op::kAnd:
    case GF::Op::kOr: {
      const bool conj = f.op == GF::Op::kAnd;
      out.op = f.op;
      for (const auto& k : f.kids) {
        GF x = simplify(k, fixed);
        if (x.op == (conj ? GF::Op::kTrue : GF::Op::kFalse)) continue;
        if (x.op == (conj ? GF::Op::kFalse : GF::Op::kTrue)) return x;
        out.kids.push_back(std::move(x));
      }
      if (out.kids.empty()) out.op = conj ? GF::Op::kTrue : GF::Op::kFalse;
      if (out.kids.size() == 1) return out.kids[0];
      return out;
    }
  }
  return f;
}

constexpr int kInf = 1 << 28;

// The delete-relaxation cost of a formula (negative literals are free).
int relaxedCost(const GF& f, const std::vector<int>& cost) {
  switch (f.op) {
    case GF::Op::kTrue:
    case GF::Op::kNot: return 0;
    case GF::Op::kFalse: return kInf;
    case GF::Op::kAtom: return cost[f.atom];
    case GF::Op::kAnd: {
      int sum = 0;
      for (const auto& k : f.kids) sum = std::min(kInf, sum + relaxedCost(k, cost));
      return sum;
    }
    case GF::Op::kOr: {
      int best = kInf;
      for (const auto& k : f.kids) best = std::min(best, relaxedCost(k, cost));
      return best;
    }
  }
  return kInf;
}

class BeliefSearch {
 public:
  BeliefSearch(const WorldData& m, const SearchLimits& limits, const WorldLimits& wl, SearchStats& stats)
      : m_(m), limits_(limits), wl_(wl), stats_(stats), g_(m), start_(std::chrono::steady_clock::now()) {}

  PlanResult run() {
    PlanResult r;
    if (!m_.goal) throw ValidationError("problem " + m_.problem_name + " has no :goal");
    InitSpec spec = readInit(m_, g_);
    Bindings none;
    goal_ = g_.formula(*m_.goal, none);
    groundActions();
    const int n = g_.numAtoms();
    words_ = (n + 63) / 64 + 1;
    InitialWorlds init = enumerate(spec, n, words_, wl_.max_worlds, true);
    if (init.too_many) {
      throw UnsupportedError("planning over worlds: the :init allows more than " + std::to_string(wl_.max_worlds) +
                             " initial worlds");
    }
    // Atoms no action changes keep their initial value; where that value is
    // the same in every world, conditions on them fold away.
    std::vector<std::int8_t> fixed(static_cast<std::size_t>(n), 2);
    std::vector<bool> fluent(static_cast<std::size_t>(n), false);
    for (const auto& a : actions_) {
      for (const auto& e : a.effects) {
        for (int x : e.add) fluent[x] = true;
        for (int x : e.del) fluent[x] = true;
        for (int x : e.nondet) fluent[x] = true;
      }
    }
    for (int x = 0; x < n; ++x) {
      if (fluent[x] || init.worlds.empty()) continue;
      bool v = test(init.worlds[0], x), same = true;
      for (const auto& w : init.worlds) same = same && test(w, x) == v;
      if (same) fixed[x] = v ? 1 : 0;
    }
    std::vector<GAction> kept;
    for (auto& a : actions_) {
      a.pre = simplify(a.pre, fixed);
      if (a.pre.op == GF::Op::kFalse) continue;
      for (auto& e : a.effects) e.cond = simplify(e.cond, fixed);
      std::erase_if(a.effects, [](const GEffect& e) { return e.cond.op == GF::Op::kFalse; });
      std::erase_if(a.observe, [&](int o) { return fixed[o] != 2 && !fluent[o]; });
      if (a.effects.empty() && a.observe.empty()) continue;
      kept.push_back(std::move(a));
    }
    actions_ = std::move(kept);
    Belief b0;
    b0.states = std::move(init.worlds);
    b0.finish();
    if (b0.states.empty()) {
      r.status = PlanStatus::kUnsolvable;
      return r;
    }
    try {
      bool path_dependent = false;
      int root = solve(b0, 0, path_dependent);
      if (root >= 0) {
        r.status = PlanStatus::kSolved;
        r.plan = plan_.compacted(root);
      } else {
        r.status = hit_depth_ ? PlanStatus::kLimit : PlanStatus::kUnsolvable;
        if (hit_depth_) r.stats.limit = "depth";
      }
    } catch (const LimitReached& stop) {
      r.status = stop.status;
      r.stats.limit = stop.which;
    }
    return r;
  }

 private:
  const WorldData& m_;
  const SearchLimits& limits_;
  WorldLimits wl_;
  SearchStats& stats_;
  WorldGrounder g_;
  std::chrono::steady_clock::time_point start_;
  GF goal_;
  std::vector<GAction> actions_;
  int words_ = 1;
  Plan plan_;
  std::unordered_map<Belief, int, BeliefHash> memo_;             // solved: node; failed for good: -1
  std::unordered_multimap<std::size_t, const Belief*> on_path_;  // the beliefs on the current path, by hash
  std::unordered_map<Bits, int, BitsHash> h_cache_;
  std::size_t memo_bytes_ = 0;
  bool hit_depth_ = false;

  void groundActions() {
    const std::size_t kMaxGround = 200'000;
    for (const WorldSchema& s : m_.schemas) {
      std::vector<std::vector<int>> domains;
      std::size_t count = 1;
      for (const auto& p : s.params) {
        domains.emplace_back();
        for (int o = 0; o < static_cast<int>(m_.objects.size()); ++o) {
          if (m_.isA(m_.objects[o].type, p.second)) domains.back().push_back(o);
        }
        count *= domains.back().size();
        if (count > kMaxGround) break;
      }
      if (actions_.size() + count > kMaxGround) {
        throw UnsupportedError("planning over worlds: more than " + std::to_string(kMaxGround) + " ground actions",
                               s.where);
      }
      std::vector<std::size_t> idx(domains.size(), 0);
      for (std::size_t c = 0; c < count; ++c) {
        std::size_t rest = c;
        std::string text = s.name + "(";
        for (std::size_t j = domains.size(); j-- > 0;) {
          idx[j] = rest % domains[j].size();
          rest /= domains[j].size();
        }
        for (std::size_t j = 0; j < domains.size(); ++j) text += (j ? ", " : "") + m_.objects[domains[j][idx[j]]].name;
        std::string error;
        auto a = g_.action(text + ")", error);
        if (a) actions_.push_back(std::move(*a));
      }
    }
  }

  void checkLimits() {
    ++stats_.expanded;
    stats_.peak_memory_bytes = std::max(stats_.peak_memory_bytes, memo_bytes_);
    if (stats_.expanded >= limits_.max_nodes) throw LimitReached{PlanStatus::kLimit, "nodes"};
    if (memo_bytes_ > limits_.max_memory_bytes) throw LimitReached{PlanStatus::kLimit, "memory"};
    if (limits_.cancel && limits_.cancel->load(std::memory_order_relaxed)) {
      throw LimitReached{PlanStatus::kCancelled, "cancelled"};
    }
    if (limits_.timeout_ms > 0 &&
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start_).count() >
            static_cast<double>(limits_.timeout_ms)) {
      throw LimitReached{PlanStatus::kLimit, "time"};
    }
  }

  // The additive delete-relaxation estimate from one state (kInf: the goal
  // is unreachable from it even ignoring deletes, so it is a dead end).
  int hState(const Bits& s) {
    auto it = h_cache_.find(s);
    if (it != h_cache_.end()) return it->second;
    std::vector<int> cost(static_cast<std::size_t>(g_.numAtoms()), kInf);
    for (int x = 0; x < g_.numAtoms(); ++x) {
      if (test(s, x)) cost[x] = 0;
    }
    for (bool changed = true; changed;) {
      changed = false;
      for (const auto& a : actions_) {
        int pre = relaxedCost(a.pre, cost);
        if (pre >= kInf) continue;
        for (const auto& e : a.effects) {
          int c = std::min(kInf, pre + relaxedCost(e.cond, cost) + 1);
          if (c >= kInf) continue;
          for (int x : e.add) {
            if (c < cost[x]) cost[x] = c, changed = true;
          }
          for (int x : e.nondet) {
            if (c < cost[x]) cost[x] = c, changed = true;
          }
        }
      }
    }
    int h = relaxedCost(goal_, cost);
    if (h_cache_.size() > 1'000'000) h_cache_.clear();
    h_cache_.emplace(s, h);
    return h;
  }

  // The largest estimate over up to 16 of the belief's states.
  int hBelief(const Belief& b) {
    int h = 0;
    const std::size_t n = b.states.size(), step = std::max<std::size_t>(1, n / 16);
    for (std::size_t i = 0; i < n; i += step) h = std::max(h, hState(b.states[i]));
    if (n > 1) h = std::max(h, hState(b.states.back()));
    return h;
  }

  bool goalIn(const Belief& b) const {
    for (const auto& s : b.states) {
      if (!eval(goal_, s)) return false;
    }
    return true;
  }

  struct Option {
    int action;
    Belief next;  // before observation
    int score;
  };

  int solve(const Belief& b, int depth, bool& path_dependent) {
    path_dependent = false;
    if (goalIn(b)) return doneNode();
    auto it = memo_.find(b);
    if (it != memo_.end()) return it->second;
    for (auto [at, end] = on_path_.equal_range(b.hash); at != end; ++at) {
      if (*at->second == b) {
        path_dependent = true;
        return -1;
      }
    }
    if (depth >= limits_.max_depth) {
      hit_depth_ = true;
      path_dependent = true;
      return -1;
    }
    checkLimits();
    std::vector<Option> options;
    for (int i = 0; i < static_cast<int>(actions_.size()); ++i) {
      const GAction& a = actions_[i];
      bool ok = true;
      for (const auto& s : b.states) {
        if (!eval(a.pre, s)) {
          ok = false;
          break;
        }
      }
      if (!ok) continue;
      Option o{i, {}, 0};
      for (const auto& s : b.states) successors(a, s, o.next.states);
      if (static_cast<std::int64_t>(o.next.states.size()) > wl_.max_worlds) continue;
      o.next.finish();
      if (o.next == b && !splits(a, b)) continue;  // changes nothing, tells nothing
      o.score = hBelief(o.next);
      if (o.score >= kInf) continue;
      options.push_back(std::move(o));
    }
    std::stable_sort(options.begin(), options.end(),
                     [](const Option& x, const Option& y) { return x.score < y.score; });

    auto on_path = on_path_.emplace(b.hash, &b);
    bool below_path = false;
    int result = -1;
    for (const Option& o : options) {
      bool pd = false;
      int sub = observeThen(actions_[o.action], o.next, 0, depth + 1, pd);
      below_path |= pd;
      if (sub >= 0) {
        const GAction& a = actions_[o.action];
        result = plan_.addAction(a.schema, a.args, sub);
        break;
      }
    }
    on_path_.erase(on_path);
    if (result >= 0 || !below_path) {
      memo_.emplace(b, result);
      memo_bytes_ += b.bytes() + 32;
    }
    path_dependent = result < 0 && below_path;
    return result;
  }

  bool splits(const GAction& a, const Belief& b) const {
    for (int o : a.observe) {
      bool first = test(b.states[0], o);
      for (const auto& s : b.states) {
        if (test(s, o) != first) return true;
      }
    }
    return false;
  }

  // After an action observing a.observe[k..]: a branch on each observed atom
  // the belief is divided on, then the plan for each part.
  int observeThen(const GAction& a, const Belief& b, std::size_t k, int depth, bool& path_dependent) {
    if (k == a.observe.size()) return solve(b, depth, path_dependent);
    const int o = a.observe[k];
    Belief yes, no;
    for (const auto& s : b.states) (test(s, o) ? yes : no).states.push_back(s);
    if (yes.states.empty() || no.states.empty()) return observeThen(a, b, k + 1, depth, path_dependent);
    yes.finish();
    no.finish();
    bool pd1 = false, pd2 = false;
    int t = observeThen(a, yes, k + 1, depth, pd1);
    if (t < 0) {
      path_dependent = pd1;
      return -1;
    }
    int f = observeThen(a, no, k + 1, depth, pd2);
    if (f < 0) {
      path_dependent = pd2;
      return -1;
    }
    return plan_.addBranch(g_.atomName(o), false, {{"true", t}, {"false", f}});
  }

  int done_ = -1;
  int doneNode() {
    if (done_ < 0) done_ = plan_.addDone();
    return done_;
  }
};

}  // namespace

PlanResult WorldModel::plan(const SearchLimits& limits, const WorldLimits& world_limits) const {
  auto start = std::chrono::steady_clock::now();
  SearchStats stats;
  PlanResult r = BeliefSearch(*impl_, limits, world_limits, stats).run();
  stats.limit = r.stats.limit;
  r.stats = stats;
  r.stats.time_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return r;
}

WorldPlanner::WorldPlanner(std::shared_ptr<const WorldModel> model, WorldLimits limits)
    : model_(std::move(model)), limits_(limits) {}

PlanResult WorldPlanner::solve(const GroundTask&, const SearchLimits& limits) { return model_->plan(limits, limits_); }

}  // namespace kvp::knowledge
