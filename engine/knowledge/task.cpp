#include "knowledge/task.h"

#include "knowledge/grounding.h"

#include <algorithm>
#include <chrono>
#include <deque>
#include <functional>
#include <optional>
#include <set>

namespace kvp::knowledge {

namespace {

inline std::uint64_t mix(std::uint64_t h, std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL + h;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

}  // namespace

GroundTask::~GroundTask() = default;

bool GroundTask::inFocus(int part, int action) const {
  const GroundModel::Distances& d = m_->part_relevance[part];
  const GroundAction& a = m_->actions[action];
  if (d.actions[action] >= kIrrelevant) return false;
  if (!a.sensing) return true;
  // Sensing (possibly under a condition): what it makes known-whether or known-value.
  std::vector<const GroundEffect*> todo;
  for (const auto& e : a.effects) todo.push_back(&e);
  while (!todo.empty()) {
    const GroundEffect& e = *todo.back();
    todo.pop_back();
    if (e.kind == GroundEffect::Kind::kAddWhether && !e.dyn && d.sense_atoms[e.a]) return true;
    if (e.kind == GroundEffect::Kind::kAddValue && d.sense_fns[e.a]) return true;
    if (e.kind == GroundEffect::Kind::kWhen) {
      for (const auto& b : e.body) todo.push_back(&b);
    }
  }
  return false;
}

std::string GroundTask::atomName(int atom) const {
  const auto& k = m_->atoms[atom];
  std::string s = m_->domain.predicates[k[0]].name + "(";
  for (std::size_t i = 1; i < k.size(); ++i) s += (i > 1 ? ", " : "") + m_->domain.constants[k[i]].name;
  return s + ")";
}

std::string GroundTask::functionName(int fn) const {
  const auto& k = m_->fns[fn];
  std::string s = m_->domain.functions[k[0]].name + "(";
  for (std::size_t i = 1; i < k.size(); ++i) s += (i > 1 ? ", " : "") + m_->domain.constants[k[i]].name;
  return s + ")";
}

std::string GroundTask::actionName(const GroundAction& a) const {
  std::string s = m_->domain.actions[a.schema].name + "(";
  for (std::size_t i = 0; i < a.args.size(); ++i) s += (i ? ", " : "") + m_->domain.constants[a.args[i]].name;
  return s + ")";
}

int GroundTask::findAtom(const std::string& predicate, const std::vector<int>& args) const {
  int p = m_->domain.findPredicate(predicate);
  if (p < 0) return -1;
  std::vector<int> k{p};
  k.insert(k.end(), args.begin(), args.end());
  auto it = m_->atom_index.find(detail::groundKey(k));
  return it == m_->atom_index.end() ? -1 : it->second;
}

int GroundTask::findFunction(const std::string& function, const std::vector<int>& args) const {
  int f = m_->domain.findFunction(function);
  if (f < 0) return -1;
  std::vector<int> k{f};
  k.insert(k.end(), args.begin(), args.end());
  auto it = m_->fn_index.find(detail::groundKey(k));
  return it == m_->fn_index.end() ? -1 : it->second;
}

int GroundTask::findGroundAction(const std::string& name, const std::vector<int>& args) const {
  auto it = m_->action_index.find(name + detail::groundKey(args));
  return it == m_->action_index.end() ? -1 : it->second;
}

GroundAction GroundTask::instantiate(int schema, const std::vector<int>& args) const {
  int found = findGroundAction(m_->domain.actions[schema].name, args);
  if (found >= 0) return m_->actions[found];
  // Grounding dropped it: its precondition can never hold.
  GroundAction a;
  a.schema = schema;
  a.args = args;
  a.pre.nodes.push_back(CondNode{CondNode::Op::kFalse, 0, {}, {}, 0, 0});
  return a;
}

bool GroundTask::knownFalse(const KState& s, int atom) const {
  if (bit(s, kNegBits, atom)) return true;
  if (bit(s, kPos, atom)) return false;
  for (int p : m_->atom_lcw[atom]) {
    if (bit(s, kLcwBits, p)) return true;
  }
  return false;
}

bool GroundTask::resolve(const GroundTerm& t, const KState& s, int& constant) const {
  constant = t.is_fn ? s.values[t.id] : t.id;
  return constant >= 0;
}

int GroundTask::resolveDyn(int dyn, const KState& s) const {
  const GroundModel::DynAtom& da = m_->dyn_atoms[dyn];
  std::vector<int> k{da.predicate};
  for (const auto& g : da.args) {
    int c;
    if (!resolve(g, s, c)) return -1;
    k.push_back(c);
  }
  auto it = m_->atom_index.find(detail::groundKey(k));
  return it == m_->atom_index.end() ? -1 : it->second;
}

bool GroundTask::callExtern(int call_index, const KState& s) const {
  const GroundModel::ExternCall& call = m_->calls[call_index];
  thread_local std::vector<int> args;
  args.clear();
  for (const auto& g : call.args) {
    int c;
    if (!resolve(g, s, c)) return false;  // an argument whose value is not known
    args.push_back(c);
  }
  return callExternOn(call.extern_id, args);
}

const std::vector<GroundTask::ExternAssignment>* GroundTask::externAssignments(int call_index) const {
  if (assignments_done_.size() != m_->calls.size()) {
    assignments_done_.assign(m_->calls.size(), 0);
    assignments_.clear();
    assignments_.resize(m_->calls.size());
  }
  auto slot = static_cast<std::size_t>(call_index);
  if (assignments_done_[slot]) return assignments_[slot].get();
  assignments_done_[slot] = 1;
  const GroundModel::ExternCall& call = m_->calls[slot];
  if (!m_->domain.externs[call.extern_id].cached || externIsStatic(call_index)) return nullptr;
  std::size_t combos = 1;
  std::vector<std::size_t> fn_args;
  for (std::size_t i = 0; i < call.args.size(); ++i) {
    if (!call.args[i].is_fn) continue;
    fn_args.push_back(i);
    combos *= std::max<std::size_t>(1, m_->fn_values[call.args[i].id].size());
    if (combos > kMaxExternAssignments) return nullptr;
  }
  auto out = std::make_unique<std::vector<ExternAssignment>>();
  std::vector<int> args(call.args.size());
  for (std::size_t i = 0; i < call.args.size(); ++i) args[i] = call.args[i].is_fn ? -1 : call.args[i].id;
  std::vector<std::size_t> pick(fn_args.size(), 0);
  for (std::size_t n = 0; n < combos; ++n) {
    ExternAssignment a;
    bool complete = true;
    for (std::size_t k = 0; k < fn_args.size(); ++k) {
      const auto& values = m_->fn_values[call.args[fn_args[k]].id];
      if (values.empty()) {
        complete = false;
        break;
      }
      args[fn_args[k]] = values[pick[k]];
      a.emplace_back(call.args[fn_args[k]].id, values[pick[k]]);
    }
    if (complete && callExternOn(call.extern_id, args)) out->push_back(std::move(a));
    for (std::size_t k = 0; k < pick.size(); ++k) {  // next combination
      if (++pick[k] < m_->fn_values[call.args[fn_args[k]].id].size()) break;
      pick[k] = 0;
    }
  }
  assignments_[slot] = std::move(out);
  return assignments_[slot].get();
}

std::size_t GroundTask::IntsHash::operator()(const std::vector<int>& v) const {
  std::uint64_t h = v.size();
  for (int x : v) h = mix(h, static_cast<std::uint64_t>(static_cast<std::uint32_t>(x)));
  return static_cast<std::size_t>(h);
}

bool GroundTask::callExternOn(int extern_id, const std::vector<int>& args) const {
  // The key: packed into 64 bits where the extern and its (at most three)
  // constants fit 16 bits each, as the search asks often; else in a buffer
  // (a lookup allocates nothing).
  const bool packed = args.size() <= 3 && extern_id < 0xffff &&
                      std::all_of(args.begin(), args.end(), [](int c) { return c >= 0 && c < 0xffff; });
  std::uint64_t key = 0;
  thread_local std::vector<int> k;
  if (packed) {
    key = static_cast<std::uint64_t>(extern_id + 1);
    for (int c : args) key = (key << 16) | static_cast<std::uint64_t>(c + 1);
  } else {
    k.assign(1, extern_id);
    k.insert(k.end(), args.begin(), args.end());
  }
  const ExternDecl& decl = m_->domain.externs[extern_id];
  if (decl.cached) {
    std::optional<bool> known;
    if (packed) {
      if (auto it = extern_packed_.find(key); it != extern_packed_.end()) known = it->second;
    } else if (auto it = extern_cache_.find(k); it != extern_cache_.end()) {
      known = it->second;
    }
    if (known) {
      ++extern_hits_;
      ++extern_counts_[extern_id].second;
      return *known;
    }
  }
  std::vector<std::string> names;
  names.reserve(args.size());
  for (int c : args) names.push_back(m_->domain.constants[c].name);
  auto start = std::chrono::steady_clock::now();
  bool answer = externs_->evaluate(decl.name, names);
  if (extern_slots_[extern_id]) extern_slots_[extern_id]->add(std::chrono::steady_clock::now() - start);
  ++extern_calls_;
  ++extern_counts_[extern_id].first;
  if (decl.cached) {
    if (packed) {
      extern_packed_.emplace(key, answer);
    } else {
      extern_cache_.emplace(k, answer);
    }
  }
  return answer;
}

std::vector<std::pair<std::string, std::pair<std::int64_t, std::int64_t>>> GroundTask::externCountsByName() const {
  std::vector<std::pair<std::string, std::pair<std::int64_t, std::int64_t>>> out;
  for (std::size_t e = 0; e < m_->domain.externs.size(); ++e)
    out.emplace_back(m_->domain.externs[e].name, extern_counts_[e]);
  return out;
}

bool GroundTask::eval(const GroundCondition& c, int node, const KState& s) const {
  using Op = CondNode::Op;
  const CondNode& n = c.nodes[node];
  switch (n.op) {
    case Op::kTrue: return true;
    case Op::kFalse: return false;
    case Op::kPos: return bit(s, kPos, n.a);
    case Op::kNeg: return knownFalse(s, n.a);
    case Op::kWhether: return knownWhether(s, n.a);
    case Op::kPosDyn: {
      int a = resolveDyn(n.a, s);
      return a >= 0 && bit(s, kPos, a);
    }
    case Op::kNegDyn: {
      int a = resolveDyn(n.a, s);
      return a >= 0 && knownFalse(s, a);
    }
    case Op::kWhetherDyn: {
      int a = resolveDyn(n.a, s);
      return a >= 0 && knownWhether(s, a);
    }
    case Op::kValue: return s.values[n.a] >= 0 || bit(s, kValueBits, n.a);
    case Op::kEq:
    case Op::kNeq: {
      int x, y;
      if (!resolve(n.t1, s, x) || !resolve(n.t2, s, y)) return false;
      return (x == y) == (n.op == Op::kEq);
    }
    case Op::kExtern: return callExtern(n.a, s);
    case Op::kNot: return !eval(c, n.first, s);
    case Op::kAnd:
      for (int i = 0; i < n.count; ++i) {
        if (!eval(c, n.first + i, s)) return false;
      }
      return true;
    case Op::kOr:
      for (int i = 0; i < n.count; ++i) {
        if (eval(c, n.first + i, s)) return true;
      }
      return false;
  }
  return false;
}

bool GroundTask::holds(const GroundCondition& c, const KState& s) const { return eval(c, c.root, s); }

void GroundTask::collectEffects(const std::vector<GroundEffect>& effects, const KState& pre,
                                std::vector<const GroundEffect*>& out) const {
  for (const auto& e : effects) {
    if (e.kind == GroundEffect::Kind::kWhen) {
      if (holds(e.condition, pre)) collectEffects(e.body, pre, out);
    } else {
      out.push_back(&e);
    }
  }
}

bool GroundTask::apply(const GroundAction& a, const KState& s, KState& out) const {
  using K = GroundEffect::Kind;
  thread_local std::vector<const GroundEffect*> effects;
  effects.clear();
  collectEffects(a.effects, s, effects);
  out = s;
  // Values and dynamic atoms are resolved in the state before the action.
  auto target = [&](const GroundEffect& e) { return e.dyn ? resolveDyn(e.a, s) : e.a; };
  auto dropClauses = [&](int atom) {
    if (m_->atom_clauses[atom].empty() || out.xors.empty()) return;
    out.xors.erase(std::remove_if(out.xors.begin(), out.xors.end(),
                                  [&](int c) {
                                    const auto& cl = m_->atom_clauses[atom];
                                    return std::find(cl.begin(), cl.end(), c) != cl.end();
                                  }),
                   out.xors.end());
  };
  // Phases: deletes, then additions, then new exclusive-or clauses (so that
  // a clause added with a literal of its own is not dropped by that literal).
  for (int phase = 0; phase < 3; ++phase) {
    for (const GroundEffect* ep : effects) {
      const GroundEffect& e = *ep;
      bool is_del = e.kind == K::kDelPos || e.kind == K::kDelNeg || e.kind == K::kDelWhether ||
                    e.kind == K::kUnassign || e.kind == K::kDelValue || e.kind == K::kDelLcw;
      int want = is_del ? 0 : (e.kind == K::kAddXor ? 2 : 1);
      if (want != phase) continue;
      switch (e.kind) {
        case K::kAddPos:
        case K::kAddNeg:
        case K::kDelPos:
        case K::kDelNeg: {
          int atom = target(e);
          if (atom < 0) break;
          dropClauses(atom);
          if (e.kind == K::kAddPos) {
            setBit(out, kPos, atom, true);
            setBit(out, kNegBits, atom, false);
          } else if (e.kind == K::kAddNeg) {
            setBit(out, kNegBits, atom, true);
            setBit(out, kPos, atom, false);
          } else {
            setBit(out, e.kind == K::kDelPos ? kPos : kNegBits, atom, false);
          }
          break;
        }
        case K::kAddWhether: setBit(out, kWhetherBits, e.a, true); break;
        case K::kDelWhether: setBit(out, kWhetherBits, e.a, false); break;
        case K::kAssign: {
          int v;
          out.values[e.a] = resolve(e.value, s, v) ? v : -1;
          break;
        }
        case K::kUnassign: {
          int v;
          if (e.value.id < 0 && !e.value.is_fn) {
            out.values[e.a] = -1;
          } else if (resolve(e.value, s, v) && out.values[e.a] == v) {
            out.values[e.a] = -1;
          }
          break;
        }
        case K::kAddValue: setBit(out, kValueBits, e.a, true); break;
        case K::kDelValue: setBit(out, kValueBits, e.a, false); break;
        case K::kAddXor: {
          auto it = std::lower_bound(out.xors.begin(), out.xors.end(), e.a);
          if (it == out.xors.end() || *it != e.a) out.xors.insert(it, e.a);
          break;
        }
        case K::kAddLcw: setBit(out, kLcwBits, e.a, true); break;
        case K::kDelLcw: setBit(out, kLcwBits, e.a, false); break;
        case K::kWhen: break;
      }
    }
  }
  bool ok = infer(out);
  rehash(out);
  return ok;
}

bool GroundTask::infer(KState& s) const {
  // R1-R3 over the open exclusive-or clauses, to a fixed point.
  bool changed = !s.xors.empty();
  while (changed) {
    changed = false;
    for (std::size_t i = 0; i < s.xors.size();) {
      const Clause& c = m_->clauses[s.xors[i]];
      int trues = 0, falses = 0, unknown_lit = -1;
      for (Lit l : c.lits) {
        int a = litAtom(l);
        bool t = litNegative(l) ? knownFalse(s, a) : bit(s, kPos, a);
        bool f = litNegative(l) ? bit(s, kPos, a) : knownFalse(s, a);
        if (t) {
          ++trues;
        } else if (f) {
          ++falses;
        } else {
          unknown_lit = l;
        }
      }
      int n = static_cast<int>(c.lits.size());
      if ((c.exclusive && trues > 1) || falses == n) return false;  // R3
      if (!c.exclusive && trues >= 1) {  // an at-least-one clause is satisfied: nothing more follows
        s.xors.erase(s.xors.begin() + static_cast<std::ptrdiff_t>(i));
        continue;
      }
      auto setLit = [&](Lit l, bool value) {
        bool positive = litNegative(l) ? !value : value;
        setBit(s, kPos, litAtom(l), positive);
        setBit(s, kNegBits, litAtom(l), !positive);
      };
      if (trues == 1) {  // R1
        for (Lit l : c.lits) {
          int a = litAtom(l);
          bool t = litNegative(l) ? knownFalse(s, a) : bit(s, kPos, a);
          if (!t) setLit(l, false);
        }
      } else if (falses == n - 1) {  // R2
        setLit(unknown_lit, true);
      } else {
        ++i;
        continue;
      }
      s.xors.erase(s.xors.begin() + static_cast<std::ptrdiff_t>(i));  // resolved
      changed = true;
    }
  }
  // R7: known atoms leave Kw, known values leave Kv.
  std::size_t wa = m_->words_per_region_atoms;
  for (std::size_t w = 0; w < wa; ++w) {
    s.bits[m_->region_offset[kWhetherBits] + w] &=
        ~(s.bits[m_->region_offset[kPos] + w] | s.bits[m_->region_offset[kNegBits] + w]);
  }
  if (!m_->lcw_patterns.empty()) {
    for (int a = 0; a < numAtoms(); ++a) {
      if (bit(s, kWhetherBits, a) && knownFalse(s, a)) setBit(s, kWhetherBits, a, false);
    }
  }
  for (int f = 0; f < numFunctions(); ++f) {
    if (s.values[f] >= 0) setBit(s, kValueBits, f, false);
  }
  return true;
}

void GroundTask::rehash(KState& s) const {
  std::uint64_t h = 0x243f6a8885a308d3ULL;
  for (std::uint64_t w : s.bits) h = mix(h, w);
  for (std::int32_t v : s.values) h = mix(h, static_cast<std::uint64_t>(static_cast<std::uint32_t>(v)));
  for (int x : s.xors) h = mix(h, static_cast<std::uint64_t>(x) | (1ULL << 40));
  s.hash = static_cast<std::size_t>(h);
}

void GroundTask::branchPoints(const KState& s, std::vector<BranchPoint>& out) const {
  out.clear();
  for (std::size_t w = 0; w < m_->words_per_region_atoms; ++w) {
    std::uint64_t bits = s.bits[m_->region_offset[kWhetherBits] + w];
    while (bits) {
      int b = __builtin_ctzll(bits);
      bits &= bits - 1;
      out.push_back({false, static_cast<int>(w * 64) + b});
    }
  }
  for (std::size_t w = 0; w < m_->words_fn; ++w) {
    std::uint64_t bits = s.bits[m_->region_offset[kValueBits] + w];
    while (bits) {
      int b = __builtin_ctzll(bits);
      bits &= bits - 1;
      int f = static_cast<int>(w * 64) + b;
      if (m_->finite_fn[f]) out.push_back({true, f});
    }
  }
}

void GroundTask::branchOutcomes(const KState& s, const BranchPoint& b,
                                std::vector<std::pair<std::string, KState>>& out) const {
  out.clear();
  if (!b.on_value) {
    for (bool value : {true, false}) {
      KState child = s;
      setBit(child, kPos, b.id, value);
      setBit(child, kNegBits, b.id, !value);
      if (!infer(child)) continue;  // an outcome the exclusive-or knowledge rules out
      rehash(child);
      out.emplace_back(value ? "true" : "false", std::move(child));
    }
    return;
  }
  for (int v : m_->fn_values[b.id]) {
    KState child = s;
    child.values[b.id] = v;
    if (!infer(child)) continue;
    rehash(child);
    out.emplace_back(m_->domain.constants[v].name, std::move(child));
  }
}

std::string GroundTask::describe(const KState& s) const {
  std::string out;
  auto line = [&](const std::string& db, const std::string& what) { out += db + ": " + what + "\n"; };
  for (int a = 0; a < numAtoms(); ++a) {
    if (bit(s, kPos, a)) line("Kf", atomName(a));
    if (bit(s, kNegBits, a)) line("Kf", "!" + atomName(a));
    if (bit(s, kWhetherBits, a)) line("Kw", atomName(a));
  }
  for (int f = 0; f < numFunctions(); ++f) {
    if (s.values[f] >= 0) line("Kf", functionName(f) + " = " + constantName(s.values[f]));
    if (bit(s, kValueBits, f)) line("Kv", functionName(f));
  }
  for (int c : s.xors) {
    std::string lits;
    for (Lit l : m_->clauses[c].lits)
      lits += (lits.empty() ? "" : " | ") + std::string(litNegative(l) ? "!" : "") + atomName(litAtom(l));
    line(m_->clauses[c].exclusive ? "Kx" : "K(or)", lits);
  }
  for (std::size_t p = 0; p < m_->lcw_patterns.size(); ++p) {
    if (!bit(s, kLcwBits, static_cast<int>(p))) continue;
    const auto& pat = m_->lcw_patterns[p];
    std::string t = m_->domain.predicates[pat[0]].name + "(";
    for (std::size_t i = 1; i < pat.size(); ++i)
      t += (i > 1 ? ", " : "") + (pat[i] < 0 ? std::string("?") : constantName(pat[i]));
    line("LCW", t + ")");
  }
  return out;
}

}  // namespace kvp::knowledge
