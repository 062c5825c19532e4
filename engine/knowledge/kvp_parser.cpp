// The KVP notation's recursive-descent parser (docs/language.md). One file,
// over 700 lines, for one reason: it is one grammar, and its productions
// (declarations, terms, formulas, effects, initial knowledge) call each
// other and share the token cursor; split, the grammar would no longer read
// top to bottom.

#include "knowledge/kvp_parser.h"

#include <set>

#include "knowledge/text_cursor.h"

namespace kvp::knowledge::detail {

namespace {

// Names that open a top-level section of a KVP file; a list ends before one.
const std::set<std::string> kSectionWords = {
    "domain", "type",    "types",  "predicate", "predicates", "function", "functions", "constant",    "constants",
    "extern", "externs", "action", "goal",      "problem",    "objects",  "init",      "extern-table"};

}  // namespace

class KvpParser::Impl {
 public:
  Impl(std::vector<Token> tokens, Domain& domain) : toks_(std::move(tokens)), d_(domain) {}

  // --- KVP notation top level ---------------------------------------------
  std::optional<Problem> parseKvpFile() {
    std::optional<Problem> problem;
    while (!at(Tok::kEnd)) {
      if (accept(Tok::kSemicolon)) continue;
      const Token& t = expectKind(Tok::kIdent,
                                  "a declaration (type, predicate, function, constant, extern, action, "
                                  "goal or problem)");
      const std::string& w = t.text;
      if (w == "domain") {
        if (!d_.name.empty()) {
          throw TypeError("duplicate domain name (already '" + d_.name + "' at " + d_.where.str() + ")", t.where);
        }
        d_.name = expectKind(Tok::kIdent, "a domain name").text;
        d_.where = t.where;
      } else if (w == "type" || w == "types") {
        parseTypes();
      } else if (w == "predicate" || w == "predicates") {
        do parsePredicate();
        while (accept(Tok::kComma));
      } else if (w == "function" || w == "functions") {
        do parseFunction();
        while (accept(Tok::kComma));
      } else if (w == "constant" || w == "constants") {
        parseConstantGroups(t.where);
      } else if (w == "extern" || w == "externs") {
        do parseExtern();
        while (accept(Tok::kComma));
      } else if (w == "action") {
        parseAction(t.where);
      } else if (w == "goal") {
        if (d_.goal) throw TypeError("duplicate goal: the domain already has one", t.where);
        expect(Tok::kColon);
        Scope scope;
        scope.slots = &d_.goal_slots;
        d_.goal = parseFormula(scope);
      } else if (w == "problem") {
        if (problem) throw ParseError("a file holds at most one problem (first one: " + problem->name + ")", t.where);
        problem = parseKvpProblem(t.where);
      } else {
        throw ParseError(
            "expected a declaration (type, predicate, function, constant, extern, action, goal or "
            "problem), found '" +
                w + "'",
            t.where);
      }
    }
    return problem;
  }

  // --- pieces shared with the PKS front end --------------------------------
  Formula parseFormula(Scope& s) {
    Formula left = parseConjunction(s);
    if (!at(Tok::kOr)) return left;
    Formula f;
    f.op = Formula::Op::kOr;
    f.where = left.where;
    f.kids.push_back(std::move(left));
    while (accept(Tok::kOr)) f.kids.push_back(parseConjunction(s));
    return f;
  }

  // effect { sep effect } where sep is ',' or ';' (a trailing ';' is allowed).
  std::vector<Effect> parseEffectList(Scope& s) {
    std::vector<Effect> out;
    if (!startsEffect()) return out;
    out.push_back(parseEffect(s));
    while (at(Tok::kComma) || at(Tok::kSemicolon)) {
      next();
      if (!startsEffect()) break;
      out.push_back(parseEffect(s));
    }
    return out;
  }

  // Initial knowledge: add(...) effects or K(...)/Kw/Kv/Kx/LCW literals,
  // separated by ',', ';' or '&'.
  std::vector<Effect> parseInit(Scope& s) {
    std::vector<Effect> out;
    while (startsInitItem()) {
      parseInitItem(s, out);
      if (!(accept(Tok::kComma) || accept(Tok::kSemicolon) || accept(Tok::kAnd))) break;
    }
    return out;
  }

  void expectEnd(const char* what) {
    if (!at(Tok::kEnd))
      throw ParseError(std::string("expected end of ") + what + ", found " + describe(peek()), peek().where);
  }

  bool atEnd() const { return at(Tok::kEnd); }

 private:
  std::vector<Token> toks_;
  int depth_ = 0;  // queries and effects open around the one being read
  std::size_t pos_ = 0;
  Domain& d_;

  // --- token helpers -----------------------------------------------------
  const Token& peek(std::size_t ahead = 0) const {
    std::size_t i = std::min(pos_ + ahead, toks_.size() - 1);
    return toks_[i];
  }
  bool at(Tok k) const { return peek().kind == k; }
  bool atWord(const char* w) const { return at(Tok::kIdent) && peek().text == w; }
  const Token& next() {
    const Token& t = toks_[pos_];
    if (pos_ + 1 < toks_.size()) ++pos_;
    return t;
  }
  bool accept(Tok k) {
    if (!at(k)) return false;
    next();
    return true;
  }
  static std::string describe(const Token& t) {
    switch (t.kind) {
      case Tok::kIdent: return "'" + t.text + "'";
      case Tok::kVariable: return "'?" + t.text + "'";
      case Tok::kEnd: return "end of input";
      default: return "'" + t.text + "'";
    }
  }
  const Token& expectKind(Tok k, const std::string& what) {
    if (!at(k)) throw ParseError("expected " + what + ", found " + describe(peek()), peek().where);
    return next();
  }
  const Token& expect(Tok k) { return expectKind(k, toString(k)); }
  // After the query word: '(' body ')', the body's result.
  template <class Body>
  Formula inParens(Body body) {
    next();
    expect(Tok::kLParen);
    Formula f = body();
    expect(Tok::kRParen);
    return f;
  }
  void expectWord(const char* w) {
    if (!atWord(w)) throw ParseError(std::string("expected '") + w + "', found " + describe(peek()), peek().where);
    next();
  }
  bool atSectionWord() const { return at(Tok::kIdent) && kSectionWords.count(peek().text) > 0; }

  // --- declarations --------------------------------------------------------
  int typeRef() {
    const Token& t = expectKind(Tok::kIdent, "a type name");
    int id = d_.findType(t.text);
    if (id < 0) throw TypeError("unknown type '" + t.text + "'", t.where);
    return id;
  }

  void parseTypes() {
    do {
      const Token& n = expectKind(Tok::kIdent, "a type name");
      int parent = 0;
      if (accept(Tok::kColon)) parent = typeRef();
      if (d_.findType(n.text) == 0) continue;  // "any" is predeclared
      d_.addType({n.text, parent, n.where});
    } while (accept(Tok::kComma));
  }

  // '(' [ [?v ':'] TYPE {',' ...} ] ')'
  std::vector<int> parseTypeList() {
    std::vector<int> out;
    expect(Tok::kLParen);
    if (accept(Tok::kRParen)) return out;
    do {
      if (at(Tok::kVariable)) {
        next();
        expect(Tok::kColon);
      }
      out.push_back(typeRef());
    } while (accept(Tok::kComma));
    expect(Tok::kRParen);
    return out;
  }

  void parsePredicate() {
    const Token& n = expectKind(Tok::kIdent, "a predicate name");
    d_.addPredicate({n.text, parseTypeList(), n.where});
  }

  void parseFunction() {
    const Token& n = expectKind(Tok::kIdent, "a function name");
    auto args = parseTypeList();
    expect(Tok::kColon);
    int value = typeRef();
    d_.addFunction({n.text, std::move(args), value, n.where});
  }

  void parseExtern() {
    bool cached = true;
    if (atWord("cached")) {
      next();
    } else if (atWord("uncached")) {
      next();
      cached = false;
    }
    const Token& n = expectKind(Tok::kIdent, "an extern name");
    d_.addExtern({n.text, parseTypeList(), cached, n.where});
  }

  // NAME {',' NAME} ':' TYPE { ';' NAME ... }  (the ';' groups continue
  // while a name follows that opens no section)
  std::vector<std::pair<Token, int>> parseNameGroups() {
    std::vector<std::pair<Token, int>> out;
    while (true) {
      std::vector<Token> names;
      do names.push_back(expectKind(Tok::kIdent, "a constant name"));
      while (accept(Tok::kComma));
      int type = 0;
      if (accept(Tok::kColon)) type = typeRef();
      for (auto& n : names) out.emplace_back(std::move(n), type);
      if (at(Tok::kSemicolon) && peek(1).kind == Tok::kIdent && !kSectionWords.count(peek(1).text)) {
        next();
        continue;
      }
      return out;
    }
  }

  void parseConstantGroups(const Location&) {
    for (auto& [tok, type] : parseNameGroups()) d_.addConstant({tok.text, type, tok.where});
  }

  void parseAction(const Location& where) {
    ActionDecl a;
    const Token& n = expectKind(Tok::kIdent, "an action name");
    a.name = n.text;
    a.where = n.where.empty() ? where : n.where;
    Scope scope;
    scope.slots = &a.slots;
    expect(Tok::kLParen);
    if (!accept(Tok::kRParen)) {
      do {
        const Token& v = expectKind(Tok::kVariable, "a parameter such as ?r:robot");
        int type = 0;
        if (accept(Tok::kColon)) type = typeRef();
        if (scope.find(v.text)) throw TypeError("duplicate parameter ?" + v.text + " in action " + a.name, v.where);
        scope.bind(v.text, type);
        a.params.push_back({v.text, type, v.where});
      } while (accept(Tok::kComma));
      expect(Tok::kRParen);
    }
    a.precondition.op = Formula::Op::kTrue;
    if (atWord("preconds") || atWord("preconditions") || atWord("precondition")) {
      next();
      expect(Tok::kColon);
      a.precondition = parseFormula(scope);
    }
    if (atWord("effects") || atWord("effect")) {
      next();
      expect(Tok::kColon);
      a.effects = parseEffectList(scope);
    }
    d_.addAction(std::move(a));
  }

  Problem parseKvpProblem(const Location& where) {
    Problem p;
    p.where = where;
    p.name = expectKind(Tok::kIdent, "a problem name").text;
    if (atWord("for")) {
      next();
      const Token& dn = expectKind(Tok::kIdent, "a domain name");
      if (!d_.name.empty() && dn.text != d_.name) {
        throw TypeError("problem " + p.name + " is for domain '" + dn.text + "', but the domain is '" + d_.name + "'",
                        dn.where);
      }
      p.domain = dn.text;
    }
    while (true) {
      accept(Tok::kSemicolon);
      if (atWord("objects")) {
        next();
        expect(Tok::kColon);
        for (auto& [tok, type] : parseNameGroups()) d_.addConstant({tok.text, type, tok.where});
      } else if (atWord("init")) {
        next();
        expect(Tok::kColon);
        Scope scope;
        scope.slots = &p.init_slots;
        scope.wildcards = true;
        auto items = parseInit(scope);
        p.init.insert(p.init.end(), items.begin(), items.end());
      } else if (atWord("goal")) {
        if (p.goal) throw TypeError("duplicate goal in problem " + p.name, peek().where);
        next();
        expect(Tok::kColon);
        Scope scope;
        scope.slots = &p.goal_slots;
        p.goal = parseFormula(scope);
      } else if (atWord("extern-table")) {
        next();
        expect(Tok::kColon);
        p.has_extern_table = true;
        parseExternTable(p);
      } else {
        return p;
      }
    }
  }

  // NAME '(' constants ')' { ',' ... }
  void parseExternTable(Problem& p) {
    Scope none;
    int unused = 0;
    none.slots = &unused;
    while (at(Tok::kIdent) && !atSectionWord() && peek(1).kind == Tok::kLParen) {
      const Token& n = next();
      int e = d_.findExtern(n.text);
      if (e < 0) throw TypeError("unknown extern '" + n.text + "'", n.where);
      auto args = parseArgs(none, false);
      checkArgs("extern", n.text, d_.externs[e].arg_types, args, none, n.where);
      Problem::ExternFact fact{e, {}, n.where};
      for (const auto& a : args) {
        if (a.kind != Term::Kind::kConstant) throw TypeError("extern-table entries take constants only", a.where);
        fact.args.push_back(a.id);
      }
      p.extern_table.push_back(std::move(fact));
      if (!accept(Tok::kComma)) break;
    }
  }

  // --- terms and atoms ---------------------------------------------------
  int termType(const Term& t, const Scope& s) const {
    switch (t.kind) {
      case Term::Kind::kConstant: return d_.constants[t.id].type;
      case Term::Kind::kFunction: return d_.functions[t.id].value_type;
      case Term::Kind::kVariable:
        for (const auto& v : s.vars) {
          if (v.slot == t.id) return v.type;
        }
        return 0;
    }
    return 0;
  }

  void checkArgs(const std::string& what, const std::string& name, const std::vector<int>& types,
                 const std::vector<Term>& args, const Scope& s, const Location& where) {
    if (types.size() != args.size()) {
      throw TypeError(what + " '" + name + "' takes " + std::to_string(types.size()) + " argument(s), found " +
                          std::to_string(args.size()),
                      where);
    }
    for (std::size_t i = 0; i < args.size(); ++i) {
      if (args[i].kind == Term::Kind::kVariable && args[i].id < 0) continue;  // wildcard
      int have = termType(args[i], s);
      if (!d_.typesRelated(have, types[i])) {
        auto names = s.names();
        throw TypeError("argument " + std::to_string(i + 1) + " of " + what + " '" + name + "' must be of type " +
                            d_.types[types[i]].name + ", found " + termToString(d_, args[i], &names) + " of type " +
                            d_.types[have].name,
                        args[i].where);
      }
    }
  }

  // A variable, a constant, or f(args) with simple (variable/constant) args.
  Term parseTerm(Scope& s, bool nested = false) {
    const Token& t = peek();
    if (t.kind == Tok::kVariable) {
      next();
      if (const auto* v = s.find(t.text)) return Term::variable(v->slot, t.where);
      if (s.wildcards) return Term::variable(s.bind(t.text, 0), t.where);
      throw TypeError("unbound variable ?" + t.text, t.where);
    }
    if (t.kind != Tok::kIdent) throw ParseError("expected a term, found " + describe(t), t.where);
    next();
    if (at(Tok::kLParen)) {
      int f = d_.findFunction(t.text);
      if (f < 0) {
        if (d_.findPredicate(t.text) >= 0) {
          throw TypeError("'" + t.text + "' is a predicate, but a term is expected here", t.where);
        }
        throw TypeError("unknown function '" + t.text + "'", t.where);
      }
      if (nested)
        throw UnsupportedError("nested function terms are not supported ('" + t.text +
                                   "(...)' inside a "
                                   "function's arguments)",
                               t.where);
      Term term{Term::Kind::kFunction, f, parseArgs(s, true), t.where};
      checkArgs("function", t.text, d_.functions[f].arg_types, term.args, s, t.where);
      return term;
    }
    int c = d_.findConstant(t.text);
    if (c < 0) {
      if (d_.findFunction(t.text) >= 0) throw TypeError("function '" + t.text + "' needs its arguments", t.where);
      throw TypeError("unknown constant '" + t.text + "'", t.where);
    }
    return Term::constant(c, t.where);
  }

  std::vector<Term> parseArgs(Scope& s, bool nested) {
    std::vector<Term> args;
    expect(Tok::kLParen);
    if (accept(Tok::kRParen)) return args;
    do args.push_back(parseTerm(s, nested));
    while (accept(Tok::kComma));
    expect(Tok::kRParen);
    return args;
  }

  Atom parseAtom(Scope& s) {
    const Token& n = expectKind(Tok::kIdent, "a predicate");
    int p = d_.findPredicate(n.text);
    if (p < 0) {
      if (d_.findFunction(n.text) >= 0) {
        throw TypeError("'" + n.text + "' is a function, but a predicate is expected here", n.where);
      }
      throw TypeError("unknown predicate '" + n.text + "'", n.where);
    }
    Atom a{p, {}, n.where};
    if (at(Tok::kLParen)) a.args = parseArgs(s, false);
    checkArgs("predicate", n.text, d_.predicates[p].arg_types, a.args, s, n.where);
    return a;
  }

  bool atPredicate() const { return at(Tok::kIdent) && d_.findPredicate(peek().text) >= 0; }

  // Where a predicate or a function may stand: a name that is neither.
  void rejectUnknownCall() const {
    if (!at(Tok::kIdent) || atPredicate() || d_.findFunction(peek().text) >= 0) return;
    if (peek(1).kind == Tok::kLParen || d_.findConstant(peek().text) < 0) {
      throw TypeError("unknown predicate or function '" + peek().text + "'", peek().where);
    }
  }

  void checkComparable(const Term& a, const Term& b, const Scope& s, const Location& where) {
    int ta = termType(a, s), tb = termType(b, s);
    if (!d_.typesRelated(ta, tb)) {
      auto names = s.names();
      throw TypeError("cannot compare " + termToString(d_, a, &names) + " of type " + d_.types[ta].name + " with " +
                          termToString(d_, b, &names) + " of type " + d_.types[tb].name,
                      where);
    }
  }

  // --- formulas ------------------------------------------------------------
  Formula parseConjunction(Scope& s) {
    Formula left = parseUnary(s);
    if (!at(Tok::kAnd)) return left;
    Formula f;
    f.op = Formula::Op::kAnd;
    f.where = left.where;
    f.kids.push_back(std::move(left));
    while (accept(Tok::kAnd)) f.kids.push_back(parseUnary(s));
    return f;
  }

  Formula parseUnary(Scope& s) {
    const detail::NestingGuard level(depth_, peek().where);  // every nested query passes here
    if (at(Tok::kNot)) {
      Location where = next().where;
      Formula f;
      f.op = Formula::Op::kNot;
      f.where = where;
      f.kids.push_back(parseUnary(s));
      return f;
    }
    return parsePrimary(s);
  }

  Formula parseExternCall(Scope& s, const Location& where) {
    expect(Tok::kLParen);
    const Token& n = expectKind(Tok::kIdent, "an extern procedure name");
    int e = d_.findExtern(n.text);
    if (e < 0)
      throw TypeError("unknown extern '" + n.text + "' (declare it with 'extern " + n.text + "(...)')", n.where);
    Formula f;
    f.op = Formula::Op::kExtern;
    f.where = where;
    f.extern_id = e;
    f.extern_args = at(Tok::kLParen) ? parseArgs(s, false) : std::vector<Term>{};
    checkArgs("extern", n.text, d_.externs[e].arg_types, f.extern_args, s, n.where);
    expect(Tok::kRParen);
    return f;
  }

  Formula parseQuantified(Scope& s, Formula::Op op, const Location& where) {
    expect(Tok::kLParen);
    const Token& v = expectKind(Tok::kVariable, "a variable such as ?x:type");
    expect(Tok::kColon);
    int type = typeRef();
    expect(Tok::kRParen);
    Formula f;
    f.op = op;
    f.where = where;
    f.var_type = type;
    f.var = s.bind(v.text, type);
    f.kids.push_back(parseUnary(s));
    s.vars.pop_back();
    return f;
  }

  // The inside of K(...): !p, p, t1 = t2, t1 != t2, extern(...).
  Formula parseKnowLiteral(Scope& s, const Location& where) {
    Formula f;
    f.where = where;
    if (accept(Tok::kNot)) {
      if (atWord("extern")) {
        Location w = next().where;
        Formula inner = parseExternCall(s, w);
        f.op = Formula::Op::kNot;
        f.kids.push_back(std::move(inner));
        return f;
      }
      f.op = Formula::Op::kKnowAtom;
      f.negative = true;
      f.atom = parseAtom(s);
      return f;
    }
    if (atWord("extern")) {
      Location w = next().where;
      return parseExternCall(s, w);
    }
    rejectUnknownCall();
    if (atPredicate()) {
      f.op = Formula::Op::kKnowAtom;
      f.atom = parseAtom(s);
      if (at(Tok::kEqual) || at(Tok::kNotEqual)) {
        throw TypeError("'" + d_.predicates[f.atom.predicate].name + "' is a predicate and cannot be compared with '='",
                        peek().where);
      }
      return f;
    }
    f.op = Formula::Op::kKnowEqual;
    f.lhs = parseTerm(s);
    if (accept(Tok::kNotEqual)) {
      f.negative = true;
    } else if (!accept(Tok::kEqual)) {
      throw ParseError("expected '=' or '!=' after the term " + termToString(d_, f.lhs) + " (or a predicate), found " +
                           describe(peek()),
                       peek().where);
    }
    f.rhs = parseTerm(s);
    checkComparable(f.lhs, f.rhs, s, where);
    return f;
  }

  Formula parsePrimary(Scope& s) {
    const Token& t = peek();
    if (accept(Tok::kLParen)) {
      Formula f = parseFormula(s);
      expect(Tok::kRParen);
      return f;
    }
    if (t.kind != Tok::kIdent) {
      throw ParseError("expected a knowledge query (K, Kw, Kv, forallK, existsK, extern), found " + describe(t),
                       t.where);
    }
    Location where = t.where;
    const std::string w = t.text;
    if (w == "true") {
      next();
      return Formula{};
    }
    if (w == "K") return inParens([&] { return parseKnowLiteral(s, where); });
    if (w == "Kw") {
      return inParens([&] {
        Formula f;
        f.op = Formula::Op::kKnowWhether;
        f.where = where;
        f.atom = parseAtom(s);
        return f;
      });
    }
    if (w == "Kv") {
      return inParens([&] {
        Formula f;
        f.op = Formula::Op::kKnowValue;
        f.where = where;
        f.lhs = parseTerm(s);
        if (f.lhs.kind != Term::Kind::kFunction) {
          throw TypeError("Kv(...) needs a function term, found " + termToString(d_, f.lhs), f.lhs.where);
        }
        return f;
      });
    }
    if (w == "forallK") {
      next();
      return parseQuantified(s, Formula::Op::kForall, where);
    }
    if (w == "existsK") {
      next();
      return parseQuantified(s, Formula::Op::kExists, where);
    }
    if (w == "extern") {
      next();
      return parseExternCall(s, where);
    }
    throw ParseError("expected a knowledge query (K, Kw, Kv, forallK, existsK, extern), found " + describe(t), t.where);
  }

  // --- effects ---------------------------------------------------------------
  bool startsEffect() const {
    if (at(Tok::kIdent)) return !atSectionWord() && !atWord("effects") && !atWord("preconds");
    return at(Tok::kNot) || at(Tok::kLParen);
  }

  Database parseDatabase() {
    const Token& t = expectKind(Tok::kIdent, "a database (Kf, Kw, Kv, Kx or LCW)");
    if (t.text == "Kf") return Database::kKf;
    if (t.text == "Kw") return Database::kKw;
    if (t.text == "Kv") return Database::kKv;
    if (t.text == "Kx") return Database::kKx;
    if (t.text == "LCW") return Database::kLcw;
    throw ParseError("expected a database (Kf, Kw, Kv, Kx or LCW), found '" + t.text + "'", t.where);
  }

  std::pair<Atom, bool> parseLiteral(Scope& s) {
    bool neg = accept(Tok::kNot);
    return {parseAtom(s), neg};
  }

  // Payload of add/del(D, ...), after "D,".
  void parsePayload(Effect& e, Scope& s) {
    switch (e.db) {
      case Database::kKf: {
        if (accept(Tok::kNot)) {
          e.kind = Effect::Kind::kAtom;
          e.negative = true;
          e.atom = parseAtom(s);
          return;
        }
        if (atPredicate()) {
          e.kind = Effect::Kind::kAtom;
          e.atom = parseAtom(s);
          return;
        }
        rejectUnknownCall();
        Term a = parseTerm(s);
        Location eq = peek().where;
        expectKind(Tok::kEqual, "'=' in a function assignment");
        Term b = parseTerm(s);
        checkComparable(a, b, s, eq);
        // Table I writes "?l = getObjectLocation(?o)": the function side is assigned.
        if (a.kind != Term::Kind::kFunction && b.kind == Term::Kind::kFunction) std::swap(a, b);
        if (a.kind != Term::Kind::kFunction) {
          throw TypeError("an assignment in Kf needs a function term on one side, found " + termToString(d_, a) +
                              " = " + termToString(d_, b),
                          eq);
        }
        e.kind = Effect::Kind::kAssign;
        e.lhs = std::move(a);
        e.rhs = std::move(b);
        return;
      }
      case Database::kKw:
        e.kind = Effect::Kind::kAtom;
        e.atom = parseAtom(s);
        return;
      case Database::kKv:
        e.kind = Effect::Kind::kValue;
        e.lhs = parseTerm(s);
        if (e.lhs.kind != Term::Kind::kFunction) {
          throw TypeError("Kv needs a function term, found " + termToString(d_, e.lhs), e.lhs.where);
        }
        return;
      case Database::kKx:
        e.kind = Effect::Kind::kXor;
        e.literals.push_back(parseLiteral(s));
        while (accept(Tok::kOr)) e.literals.push_back(parseLiteral(s));
        if (e.literals.size() < 2) throw TypeError("Kx needs at least two literals joined by '|'", e.where);
        return;
      case Database::kLcw: {
        bool saved = s.wildcards;
        s.wildcards = true;  // free variables of an LCW pattern range over everything
        std::size_t before = s.vars.size();
        e.kind = Effect::Kind::kAtom;
        e.atom = parseAtom(s);
        // Wildcards are not bound outside the pattern; mark their slots -1.
        for (auto& arg : e.atom.args) {
          if (arg.kind != Term::Kind::kVariable) continue;
          for (std::size_t i = before; i < s.vars.size(); ++i) {
            if (s.vars[i].slot == arg.id) arg.id = -1;
          }
        }
        s.vars.resize(before);
        s.wildcards = saved;
        return;
      }
    }
  }

  Effect parseEffect(Scope& s) {
    Location where = peek().where;
    const detail::NestingGuard level(depth_, where);
    if (atWord("add") || atWord("del")) {
      Effect e;
      e.where = where;
      e.add = next().text == "add";
      expect(Tok::kLParen);
      e.db = parseDatabase();
      expect(Tok::kComma);
      parsePayload(e, s);
      expect(Tok::kRParen);
      if (!e.add && e.db == Database::kKx) throw UnsupportedError("del(Kx, ...) is not supported", where);
      return e;
    }
    if (atWord("forallK")) {
      next();
      expect(Tok::kLParen);
      const Token& v = expectKind(Tok::kVariable, "a variable such as ?x:type");
      expect(Tok::kColon);
      Effect e;
      e.kind = Effect::Kind::kForall;
      e.where = where;
      e.var_type = typeRef();
      expect(Tok::kRParen);
      e.var = s.bind(v.text, e.var_type);
      e.body = parseEffectBlock(s);
      s.vars.pop_back();
      return e;
    }
    Effect e;
    e.kind = Effect::Kind::kWhen;
    e.where = where;
    e.condition = parseFormula(s);
    expectKind(Tok::kImplies,
               "'=>' after an effect condition (an effect is add(...), del(...), forallK(...) or "
               "'condition => effects')");
    e.body = parseEffectBlock(s);
    return e;
  }

  // '(' effects ')'  |  effect { '&' effect }
  std::vector<Effect> parseEffectBlock(Scope& s) {
    std::vector<Effect> body;
    if (at(Tok::kLParen) && (peek(1).kind == Tok::kIdent && (peek(1).text == "add" || peek(1).text == "del"))) {
      next();
      body = parseEffectList(s);
      expect(Tok::kRParen);
      return body;
    }
    body.push_back(parseEffect(s));
    while (accept(Tok::kAnd)) body.push_back(parseEffect(s));
    return body;
  }

  // --- initial knowledge ---------------------------------------------------
  bool startsInitItem() const {
    if (!at(Tok::kIdent)) return false;
    const std::string& w = peek().text;
    return w == "add" || w == "K" || w == "Kw" || w == "Kv" || w == "Kx" || w == "LCW";
  }

  void parseInitItem(Scope& s, std::vector<Effect>& out) {
    Location where = peek().where;
    if (atWord("add")) {
      Effect e = parseEffect(s);
      out.push_back(std::move(e));
      return;
    }
    const std::string w = next().text;
    Effect e;
    e.where = where;
    expect(Tok::kLParen);
    if (w == "K") {
      e.db = Database::kKf;
      parsePayload(e, s);
    } else if (w == "Kw") {
      e.db = Database::kKw;
      parsePayload(e, s);
    } else if (w == "Kv") {
      e.db = Database::kKv;
      parsePayload(e, s);
    } else if (w == "Kx") {
      e.db = Database::kKx;
      parsePayload(e, s);
    } else {
      e.db = Database::kLcw;
      parsePayload(e, s);
    }
    expect(Tok::kRParen);
    out.push_back(std::move(e));
  }
};

KvpParser::KvpParser(std::vector<Token> tokens, Domain& domain)
    : impl_(std::make_unique<Impl>(std::move(tokens), domain)) {}
KvpParser::~KvpParser() = default;
std::optional<Problem> KvpParser::parseFile() { return impl_->parseKvpFile(); }
Formula KvpParser::parseFormula(Scope& scope) { return impl_->parseFormula(scope); }
std::vector<Effect> KvpParser::parseEffectList(Scope& scope) { return impl_->parseEffectList(scope); }
std::vector<Effect> KvpParser::parseInit(Scope& scope) { return impl_->parseInit(scope); }
void KvpParser::expectEnd(const char* what) { impl_->expectEnd(what); }
bool KvpParser::atEnd() const { return impl_->atEnd(); }

}  // namespace kvp::knowledge::detail
