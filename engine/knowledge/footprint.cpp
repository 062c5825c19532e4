// Footprints of plan pieces (task.h, Footprint): what a subplan can read or
// write of a knowledge state, closed under everything that links one fact
// to another (clauses, LCW patterns, atoms read through function values).

#include <algorithm>

#include "knowledge/task.h"

namespace kvp::knowledge {
namespace {

bool test(const std::vector<std::uint64_t>& set, int i) {
  return (set[static_cast<std::size_t>(i) >> 6] >> (i & 63)) & 1u;
}

// Sets bit i; false if it was already set.
bool mark(std::vector<std::uint64_t>& set, int i) {
  std::uint64_t& w = set[static_cast<std::size_t>(i) >> 6];
  const std::uint64_t m = std::uint64_t{1} << (i & 63);
  if (w & m) return false;
  w |= m;
  return true;
}

void uniteWords(std::vector<std::uint64_t>& into, const std::vector<std::uint64_t>& from) {
  for (std::size_t w = 0; w < into.size(); ++w) into[w] |= from[w];
}

}  // namespace

void Footprint::unite(const Footprint& other) {
  uniteWords(atoms, other.atoms);
  uniteWords(exact, other.exact);
  reaches_goal = reaches_goal || other.reaches_goal;
  closed = false;
  goal_checks.clear();
  uniteWords(fns, other.fns);
  uniteWords(lcw, other.lcw);
}

std::size_t Footprint::hash() const {
  std::uint64_t h = 0x9e3779b97f4a7c15ULL;
  for (const auto* set : {&atoms, &fns, &lcw, &exact}) {
    for (std::uint64_t w : *set) h = (h ^ w) * 0x100000001b3ULL + (h >> 29);
  }
  for (int g : goal_checks) h = (h ^ static_cast<std::uint64_t>(g)) * 0x100000001b3ULL + (h >> 29);
  h ^= (reaches_goal ? 1u : 0u) | (closed ? 2u : 0u);
  return static_cast<std::size_t>(h);
}

Footprint GroundTask::emptyFootprint() const {
  Footprint f;
  f.atoms.assign(m_->words_per_region_atoms, 0);
  f.exact.assign(m_->words_per_region_atoms, 0);
  f.fns.assign(m_->words_fn, 0);
  f.lcw.assign(m_->words_lcw, 0);
  return f;
}

void GroundTask::markAtom(Footprint& f, int atom) const {
  // Inference links every atom of a clause (R1-R3); R6 links an atom to the
  // LCW patterns covering it, and a pattern to every atom it covers.
  // Iterative: clause chains can be as long as the task has atoms.
  if (!mark(f.atoms, atom)) return;
  std::vector<int> todo{atom};
  auto add = [&](int a) {
    if (mark(f.atoms, a)) todo.push_back(a);
  };
  while (!todo.empty()) {
    const int a = todo.back();
    todo.pop_back();
    for (int c : m_->atom_clauses[a]) {
      for (Lit l : m_->clauses[c].lits) add(litAtom(l));
    }
    for (int p : m_->atom_lcw[a]) {
      if (!mark(f.lcw, p)) continue;
      for (int covered : m_->lcw_atoms[p]) add(covered);
    }
  }
}

void GroundTask::markPattern(Footprint& f, int pattern) const {
  if (test(f.lcw, pattern)) return;
  for (int a : m_->lcw_atoms[pattern]) markAtom(f, a);
  mark(f.lcw, pattern);  // also when it covers no atom
}

void GroundTask::markTerm(Footprint& f, const GroundTerm& t) const {
  if (t.is_fn) mark(f.fns, t.id);
}

void GroundTask::markDyn(Footprint& f, int dyn) const {
  // Which instance is meant depends on values, so any of them may be.
  const GroundModel::DynAtom& d = m_->dyn_atoms[dyn];
  for (const GroundTerm& t : d.args) markTerm(f, t);
  for (int a : m_->predicate_atoms[d.predicate]) markAtom(f, a);
}

void GroundTask::touchCondition(const GroundCondition& c, Footprint& f) const {
  for (int i = 0; i < static_cast<int>(c.nodes.size()); ++i) touchConditionNode(c, i, f);
}

void GroundTask::touchConditionNode(const GroundCondition& c, int node, Footprint& f) const {
  using Op = CondNode::Op;
  {
    const CondNode& n = c.nodes[static_cast<std::size_t>(node)];
    switch (n.op) {
      case Op::kPos:
      case Op::kNeg:
      case Op::kWhether: markAtom(f, n.a); break;
      case Op::kPosDyn:
      case Op::kNegDyn:
      case Op::kWhetherDyn: markDyn(f, n.a); break;
      case Op::kValue: mark(f.fns, n.a); break;
      case Op::kEq:
      case Op::kNeq:
        markTerm(f, n.t1);
        markTerm(f, n.t2);
        break;
      case Op::kExtern:
        for (const GroundTerm& t : m_->calls[n.a].args) markTerm(f, t);
        break;
      case Op::kTrue:
      case Op::kFalse: break;
      case Op::kNot:
      case Op::kAnd:
      case Op::kOr: break;  // their children are nodes of their own
    }
  }
}

void GroundTask::splitGoal(GroundModel& model) const {
  // The conjuncts: the leaves of the `and` tree at the goal's root, each
  // with what its subtree reads.
  std::vector<int> todo{m_->goal.root};
  while (!todo.empty()) {
    const int i = todo.back();
    todo.pop_back();
    const CondNode& n = m_->goal.nodes[static_cast<std::size_t>(i)];
    if (n.op == CondNode::Op::kAnd) {
      for (int k = n.count - 1; k >= 0; --k) todo.push_back(n.first + k);
      continue;
    }
    Footprint f = emptyFootprint();
    std::vector<int> sub{i};
    while (!sub.empty()) {
      const int j = sub.back();
      sub.pop_back();
      touchConditionNode(m_->goal, j, f);
      const CondNode& m = m_->goal.nodes[static_cast<std::size_t>(j)];
      if (m.op == CondNode::Op::kNot || m.op == CondNode::Op::kAnd || m.op == CondNode::Op::kOr) {
        for (int k = 0; k < m.count; ++k) sub.push_back(m.first + k);
      }
    }
    model.goal_parts.emplace_back(i, std::move(f));
  }
}

void GroundTask::touchGoal(Footprint& f) const {
  f.reaches_goal = true;
  f.closed = false;
}

Footprint GroundTask::close(const Footprint& f) const {
  Footprint g = f;
  g.closed = true;
  g.goal_checks.clear();
  if (!g.reaches_goal) return g;
  auto meets = [](const std::vector<std::uint64_t>& x, const std::vector<std::uint64_t>& y) {
    for (std::size_t w = 0; w < x.size(); ++w) {
      if (x[w] & y[w]) return true;
    }
    return false;
  };
  std::vector<char> joined(m_->goal_parts.size(), 0);
  for (bool changed = true; changed;) {
    changed = false;
    for (std::size_t k = 0; k < m_->goal_parts.size(); ++k) {
      const Footprint& part = m_->goal_parts[k].second;
      if (joined[k] || !(meets(g.atoms, part.atoms) || meets(g.fns, part.fns) || meets(g.lcw, part.lcw))) continue;
      uniteWords(g.atoms, part.atoms);
      uniteWords(g.fns, part.fns);
      uniteWords(g.lcw, part.lcw);
      uniteWords(g.exact, part.exact);
      joined[k] = 1;
      changed = true;
    }
  }
  for (std::size_t k = 0; k < m_->goal_parts.size(); ++k) {
    if (!joined[k]) g.goal_checks.push_back(m_->goal_parts[k].first);
  }
  return g;
}

void GroundTask::touchEffects(const std::vector<GroundEffect>& effects, Footprint& f) const {
  using K = GroundEffect::Kind;
  for (const GroundEffect& e : effects) {
    switch (e.kind) {
      case K::kAddPos:
      case K::kAddNeg:
      case K::kDelPos:
      case K::kDelNeg:
        if (e.dyn) {
          markDyn(f, e.a);
        } else {
          markAtom(f, e.a);
        }
        break;
      case K::kAddWhether:
      case K::kDelWhether: markAtom(f, e.a); break;
      case K::kAssign:
      case K::kUnassign:
        mark(f.fns, e.a);
        markTerm(f, e.value);
        break;
      case K::kAddValue:
      case K::kDelValue: mark(f.fns, e.a); break;
      case K::kAddXor:
        for (Lit l : m_->clauses[e.a].lits) markAtom(f, litAtom(l));
        break;
      case K::kAddLcw: markPattern(f, e.a); break;
      case K::kDelLcw:
        markPattern(f, e.a);
        for (int a : m_->lcw_atoms[e.a]) mark(f.exact, a);
        break;
      case K::kWhen:
        touchCondition(e.condition, f);
        touchEffects(e.body, f);
        break;
    }
  }
}

void GroundTask::touch(const GroundAction& a, Footprint& f) const {
  if (a.quick_atom >= 0) markAtom(f, a.quick_atom);
  if (a.quick_fn >= 0) mark(f.fns, a.quick_fn);
  touchCondition(a.pre, f);
  touchEffects(a.effects, f);
}

void GroundTask::touch(const BranchPoint& b, Footprint& f) const {
  if (b.on_value) {
    mark(f.fns, b.id);
  } else {
    markAtom(f, b.id);
  }
}

bool GroundTask::agreeOn(const KState& a, const KState& b, const Footprint& fp) const {
  if (fp.reaches_goal && !fp.closed) return agreeOn(a, b, close(fp));
  const Footprint& f = fp;
  for (int g : f.goal_checks) {
    if (!eval(m_->goal, g, a) || !eval(m_->goal, g, b)) return false;
  }
  auto region = [&](Region r, const std::vector<std::uint64_t>& mask) {
    const std::size_t base = m_->region_offset[r];
    for (std::size_t w = 0; w < mask.size(); ++w) {
      if ((a.bits[base + w] ^ b.bits[base + w]) & mask[w]) return false;
    }
    return true;
  };
  if (!region(kPos, f.atoms) || !region(kWhetherBits, f.atoms) || !region(kValueBits, f.fns) ||
      !region(kLcwBits, f.lcw)) {
    return false;
  }
  // Known false as queries see it (R6). The patterns covering the
  // footprint's atoms are in it, and agree, so `a`'s cover serves both.
  const std::size_t pos = m_->region_offset[kPos], neg = m_->region_offset[kNegBits], lcw = m_->region_offset[kLcwBits];
  for (std::size_t w = 0; w < f.atoms.size(); ++w) {
    std::uint64_t cover = 0;
    for (std::size_t p = 0; p < m_->lcw_cover.size(); ++p) {
      if ((a.bits[lcw + (p >> 6)] >> (p & 63)) & 1u) cover |= m_->lcw_cover[p][w];
    }
    const std::uint64_t false_a = a.bits[neg + w] | (cover & ~a.bits[pos + w] & ~f.exact[w]);
    const std::uint64_t false_b = b.bits[neg + w] | (cover & ~b.bits[pos + w] & ~f.exact[w]);
    if ((false_a ^ false_b) & f.atoms[w]) return false;
  }
  for (std::size_t w = 0; w < f.fns.size(); ++w) {
    for (std::uint64_t bits = f.fns[w]; bits; bits &= bits - 1) {
      const std::size_t fn = w * 64 + static_cast<std::size_t>(__builtin_ctzll(bits));
      if (a.values[fn] != b.values[fn]) return false;
    }
  }
  // Open clauses: by the closure a clause is inside or outside as a whole.
  auto inside = [&](int c) {
    return m_->clauses[c].lits.empty() || test(f.atoms, litAtom(m_->clauses[c].lits.front()));
  };
  auto ia = a.xors.begin(), ib = b.xors.begin();
  while (true) {
    while (ia != a.xors.end() && !inside(*ia)) ++ia;
    while (ib != b.xors.end() && !inside(*ib)) ++ib;
    if (ia == a.xors.end() || ib == b.xors.end()) return ia == a.xors.end() && ib == b.xors.end();
    if (*ia != *ib) return false;
    ++ia;
    ++ib;
  }
}

}  // namespace kvp::knowledge
