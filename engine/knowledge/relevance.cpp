// Static relevance (GroundModel::relevance): each ground action's
// regression distance to the goal, and each atom's and function's, computed
// once at grounding. The searches order their successors by it and skip
// what can never matter.

#include <algorithm>

#include "knowledge/grounding.h"
#include "knowledge/task.h"

namespace kvp::knowledge::detail {

namespace {

constexpr std::size_t kMaxFocusParts = 64;

class Relevance {
 public:
  explicit Relevance(GroundModel& m) : m_(m) {}

  // The distances to the whole goal (GroundModel::relevance, ...), and to
  // each of its conjuncts alone (GroundModel::part_relevance).
  void run() {
    setUp();
    std::vector<int> goal_facts;
    touched(m_.goal, goal_facts);
    Distances all = distances(goal_facts);
    m_.relevance = std::move(all.actions);
    m_.atom_relevance = std::move(all.atoms);
    m_.fn_relevance = std::move(all.fns);
  }
  void runParts() {
    m_.part_relevance.clear();
    // One conjunct has nothing to focus on; very many would cost more than
    // focusing saves (every conjunct is a regression over every action).
    if (m_.goal_parts.size() < 2 || m_.goal_parts.size() > kMaxFocusParts) return;
    setUp();
    for (const auto& part : m_.goal_parts) {
      std::vector<int> facts;
      touchedFrom(m_.goal, part.first, facts);
      Distances d = distances(facts);
      // What the search may sense for this conjunct: its facts, and what the
      // actions that achieve them directly read.
      std::vector<int> sense = facts;
      for (std::size_t i = 0; i < m_.actions.size(); ++i) {
        if (d.actions[i] == 0) sense.insert(sense.end(), info_[i].needs.begin(), info_[i].needs.end());
      }
      d.sense_atoms.assign(m_.atoms.size(), 0);
      d.sense_fns.assign(m_.fns.size(), 0);
      for (int f : sense) {
        if (f < numAtoms()) {
          d.sense_atoms[f] = 1;
        } else {
          d.sense_fns[functionOf(f)] = 1;
        }
      }
      m_.part_relevance.push_back(std::move(d));
    }
  }

 private:
  using Distances = GroundModel::Distances;

  void setUp() {
    if (!info_.empty() || m_.actions.empty()) return;
    facts_ = numAtoms();
    value_base_.resize(m_.fns.size());
    for (int f = 0; f < numFunctions(); ++f) {
      value_base_[f] = facts_;
      facts_ += static_cast<int>(m_.fn_values[f].size()) + 1;
    }
    info_.resize(m_.actions.size());
    for (std::size_t i = 0; i < m_.actions.size(); ++i) {
      const auto& a = m_.actions[i];
      touched(a.pre, info_[i].needs);
      effectTargets(a.effects, info_[i].adds, info_[i].needs);
    }
  }

  // Distances by regression from `goal_facts`, level by level.
  Distances distances(const std::vector<int>& goal_facts) const {
    const int inf = GroundTask::kIrrelevant;
    Distances out;
    std::vector<int> dist(static_cast<std::size_t>(facts_), inf);
    out.actions.assign(m_.actions.size(), inf);
    for (int f : goal_facts) dist[f] = 0;
    // Atoms of one exclusive-or clause are linked by inference: equally relevant.
    auto linkClauses = [&](int d) {
      for (int a = 0; a < numAtoms(); ++a) {
        if (dist[a] != d) continue;
        for (int c : m_.atom_clauses[a]) {
          for (Lit l : m_.clauses[c].lits) dist[litAtom(l)] = std::min(dist[litAtom(l)], d);
        }
      }
    };
    linkClauses(0);
    // An action at distance d touches a fact at distance d; its needs are at d + 1.
    for (int d = 0; d <= static_cast<int>(m_.actions.size()); ++d) {
      bool any = false;
      for (std::size_t i = 0; i < m_.actions.size(); ++i) {
        if (out.actions[i] != inf) continue;
        bool hit = false;
        for (int f : info_[i].adds) hit = hit || dist[f] <= d;
        if (!hit) continue;
        out.actions[i] = d;
        any = true;
        for (int f : info_[i].needs) dist[f] = std::min(dist[f], d + 1);
      }
      linkClauses(d + 1);
      if (!any) {
        bool later = false;
        for (int x : dist) later = later || (x > d && x < inf);
        if (!later) break;
      }
    }
    out.atoms.assign(dist.begin(), dist.begin() + numAtoms());
    out.fns.assign(m_.fns.size(), inf);
    for (int f = 0; f < numFunctions(); ++f) {
      for (std::size_t i = 0; i <= m_.fn_values[f].size(); ++i) {
        out.fns[f] = std::min(out.fns[f], dist[value_base_[f] + static_cast<int>(i)]);
      }
    }
    return out;
  }

  // Facts for relevance: every atom, and every value a ground function may
  // take (so that "the bottle is at the dishwasher" and "the bottle is at the
  // hand-off" are told apart). Polarity is ignored, which keeps the analysis
  // an over-approximation: an action it calls irrelevant can never matter.
  int valueFact(int fn, int c) const {
    const auto& vs = m_.fn_values[fn];
    auto it = std::find(vs.begin(), vs.end(), c);
    return it == vs.end() ? -1 : value_base_[fn] + static_cast<int>(it - vs.begin());
  }
  // The function a value fact belongs to.
  int functionOf(int fact) const {
    auto it = std::upper_bound(value_base_.begin(), value_base_.end(), fact);
    return static_cast<int>(it - value_base_.begin()) - 1;
  }
  // Every value fact of `fn`, and its "value known" fact (the last of its
  // range), which exists even for a value type without constants.
  void allValues(int fn, std::vector<int>& out) const {
    for (std::size_t i = 0; i <= m_.fn_values[fn].size(); ++i) out.push_back(value_base_[fn] + static_cast<int>(i));
  }
  void termFacts(const GroundTerm& a, const GroundTerm& b, std::vector<int>& out) const {
    if (a.is_fn && !b.is_fn) {
      int f = valueFact(a.id, b.id);
      if (f >= 0) out.push_back(f);
    } else if (a.is_fn) {
      allValues(a.id, out);
    }
    if (b.is_fn && !a.is_fn) {
      int f = valueFact(b.id, a.id);
      if (f >= 0) out.push_back(f);
    } else if (b.is_fn) {
      allValues(b.id, out);
    }
  }
  void touched(const GroundCondition& c, std::vector<int>& facts) const {
    for (const CondNode& n : c.nodes) touchedNode(n, facts);
  }
  // The facts of the subtree of `c` at `node`.
  void touchedFrom(const GroundCondition& c, int node, std::vector<int>& facts) const {
    std::vector<int> todo{node};
    while (!todo.empty()) {
      const CondNode& n = c.nodes[static_cast<std::size_t>(todo.back())];
      todo.pop_back();
      touchedNode(n, facts);
      if (n.op == CondNode::Op::kNot || n.op == CondNode::Op::kAnd || n.op == CondNode::Op::kOr) {
        for (int k = 0; k < n.count; ++k) todo.push_back(n.first + k);
      }
    }
  }
  void touchedNode(const CondNode& n, std::vector<int>& facts) const {
    using Op = CondNode::Op;
    {
      switch (n.op) {
        case Op::kPos:
        case Op::kNeg:
        case Op::kWhether: facts.push_back(n.a); break;
        case Op::kPosDyn:
        case Op::kNegDyn:
        case Op::kWhetherDyn: dynAtoms(n.a, facts); break;
        case Op::kValue: allValues(n.a, facts); break;
        case Op::kEq:
        case Op::kNeq: termFacts(n.t1, n.t2, facts); break;
        case Op::kExtern:
          for (const auto& g : m_.calls[n.a].args) {
            if (g.is_fn) allValues(g.id, facts);
          }
          break;
        default: break;
      }
    }
  }
  void dynAtoms(int dyn, std::vector<int>& facts) const {
    const auto& da = m_.dyn_atoms[dyn];
    for (const auto& g : da.args) {
      if (g.is_fn) allValues(g.id, facts);
    }
    for (int a = 0; a < numAtoms(); ++a) {
      if (m_.atoms[a][0] == da.predicate) facts.push_back(a);  // coarse: any instance
    }
  }
  void effectTargets(const std::vector<GroundEffect>& effects, std::vector<int>& adds, std::vector<int>& needs) const {
    using K = GroundEffect::Kind;
    for (const auto& e : effects) {
      switch (e.kind) {
        case K::kAddPos:
        case K::kAddNeg:
        case K::kDelPos:
        case K::kDelNeg:
          if (e.dyn) {
            dynAtoms(e.a, adds);
          } else {
            adds.push_back(e.a);
          }
          break;
        case K::kAddWhether:
        case K::kDelWhether: adds.push_back(e.a); break;
        case K::kAssign:
        case K::kUnassign:
          if (e.value.is_fn) {
            allValues(e.a, adds);
            allValues(e.value.id, needs);
          } else if (e.value.id >= 0) {
            int f = valueFact(e.a, e.value.id);
            if (f >= 0) adds.push_back(f);
          } else {
            allValues(e.a, adds);
          }
          break;
        case K::kAddValue:
        case K::kDelValue: allValues(e.a, adds); break;
        case K::kAddXor:
          for (Lit l : m_.clauses[e.a].lits) adds.push_back(litAtom(l));
          break;
        case K::kAddLcw:
        case K::kDelLcw:
          for (int a = 0; a < numAtoms(); ++a) {
            for (int p : m_.atom_lcw[a]) {
              if (p == e.a) adds.push_back(a);
            }
          }
          break;
        case K::kWhen:
          touched(e.condition, needs);
          effectTargets(e.body, adds, needs);
          break;
      }
    }
  }

  GroundModel& m_;
  std::vector<int> value_base_;  // per function: its first value fact
  int facts_ = 0;                // atoms, then each function's value facts
  struct Info {
    std::vector<int> adds, needs;  // per action: the facts it changes and those it reads
  };
  std::vector<Info> info_;

  int numAtoms() const { return static_cast<int>(m_.atoms.size()); }
  int numFunctions() const { return static_cast<int>(m_.fns.size()); }
};

}  // namespace

void computeRelevance(GroundModel& model) { Relevance(model).run(); }

void computePartRelevance(GroundModel& model) { Relevance(model).runParts(); }

}  // namespace kvp::knowledge::detail
