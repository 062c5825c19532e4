#include "knowledge/pks_reader.h"

#include "core/number_text.h"
#include "knowledge/kvp_parser.h"
#include "knowledge/xml.h"

namespace kvp::knowledge::detail {

namespace {

// The text of an element as KVP tokens, positioned where it stands in the file.
std::vector<Token> tokensOf(const XmlElement& e) {
  return tokenize(decodeEntities(e.text), e.text_start.file, e.text_start.line, e.text_start.column);
}

// The largest arity a PKS symbol may declare: no real predicate comes near
// it, and the arity sizes a vector (p/2000000000 would allocate gigabytes).
constexpr std::int64_t kMaxArity = 64;

// "name/arity" in a PKS <symbols> list.
struct Signature {
  std::string name;
  int arity;
  Location where;
};

class PksReader {
 public:
  PksReader(const XmlElement& root, Domain& d) : root_(root), d_(d) {}

  std::optional<Problem> read() {
    if (root_.name != "pks")
      throw ParseError("expected the root element <pks>, found <" + root_.name + ">", root_.where);
    std::optional<Problem> problem;
    for (const auto& el : root_.children) {
      if (el.name == "domain") {
        readDomain(el);
      } else if (el.name == "problem") {
        if (problem) throw ParseError("a file holds at most one problem", el.where);
        problem = readProblem(el);
      } else {
        throw ParseError("unexpected element <" + el.name + "> in <pks> (expected <domain> or <problem>)", el.where);
      }
    }
    return problem;
  }

 private:
  const XmlElement& root_;
  Domain& d_;

  // "p/1, q/2" with positions; '/' is not a KVP token, so this reads raw text.
  std::vector<Signature> signatures(const XmlElement& e) {
    std::vector<Signature> out;
    std::string text = e.text;
    // Blank out comments, keeping positions.
    for (std::size_t p = text.find("<!--"); p != std::string::npos; p = text.find("<!--", p)) {
      std::size_t q = text.find("-->", p);
      if (q == std::string::npos) throw ParseError("unterminated XML comment", e.text_start);
      for (std::size_t k = p; k < q + 3; ++k) {
        if (text[k] != '\n') text[k] = ' ';
      }
    }
    for (char& c : text) {
      if (c == '/') c = ':';  // "p/1" → "p:1": name, colon, arity
    }
    auto toks = tokenize(text, e.text_start.file, e.text_start.line, e.text_start.column);
    std::size_t i = 0;
    while (toks[i].kind != Tok::kEnd) {
      if (toks[i].kind != Tok::kIdent) {
        throw ParseError("expected a symbol such as name/2, found '" + toks[i].text + "'", toks[i].where);
      }
      Signature sig{toks[i].text, 0, toks[i].where};
      ++i;
      if (toks[i].kind == Tok::kColon) {
        ++i;
        if (toks[i].kind != Tok::kIdent || toks[i].text.find_first_not_of("0123456789") != std::string::npos) {
          throw ParseError("expected an arity after '" + sig.name + "/', found '" + toks[i].text + "'", toks[i].where);
        }
        sig.arity = static_cast<int>(parseInteger(toks[i].text, 0, kMaxArity, "an arity", toks[i].where));
        ++i;
      }
      out.push_back(sig);
      if (toks[i].kind == Tok::kComma) {
        ++i;
      } else if (toks[i].kind != Tok::kEnd) {
        throw ParseError("expected ',' between symbols, found '" + toks[i].text + "'", toks[i].where);
      }
    }
    return out;
  }

  void readDomain(const XmlElement& el) {
    d_.name = el.attr("name");
    d_.where = el.where;
    if (const auto* sym = el.child("symbols")) {
      for (const auto& part : sym->children) {
        if (part.name == "predicates") {
          for (const auto& s : signatures(part)) d_.addPredicate({s.name, std::vector<int>(s.arity, 0), s.where});
        } else if (part.name == "functions") {
          for (const auto& s : signatures(part)) d_.addFunction({s.name, std::vector<int>(s.arity, 0), 0, s.where});
        } else if (part.name == "constants") {
          for (const auto& s : signatures(part)) d_.addConstant({s.name, 0, s.where});
        } else if (part.name == "externs") {
          for (const auto& s : signatures(part)) d_.addExtern({s.name, std::vector<int>(s.arity, 0), true, s.where});
        } else {
          throw ParseError("unexpected element <" + part.name + "> in <symbols>", part.where);
        }
      }
    }
    if (const auto* acts = el.child("actions")) {
      for (const auto& a : acts->children) {
        if (a.name != "action") throw ParseError("unexpected element <" + a.name + "> in <actions>", a.where);
        readAction(a);
      }
    }
  }

  void readAction(const XmlElement& el) {
    ActionDecl a;
    a.name = el.attr("name");
    a.where = el.where;
    if (a.name.empty()) throw ParseError("<action> needs a name attribute", el.where);
    Scope scope;
    scope.slots = &a.slots;
    if (const auto* params = el.child("params")) {
      auto toks = tokensOf(*params);
      std::size_t i = 0;
      while (toks[i].kind != Tok::kEnd) {
        if (toks[i].kind != Tok::kVariable)
          throw ParseError("expected a parameter such as ?x, found '" + toks[i].text + "'", toks[i].where);
        if (scope.find(toks[i].text)) throw TypeError("duplicate parameter ?" + toks[i].text, toks[i].where);
        scope.bind(toks[i].text, 0);
        a.params.push_back({toks[i].text, 0, toks[i].where});
        ++i;
        if (toks[i].kind == Tok::kComma) ++i;
      }
    }
    a.precondition.op = Formula::Op::kTrue;
    if (const auto* pre = el.child("preconds")) {
      KvpParser p(tokensOf(*pre), d_);
      if (!p.atEnd()) a.precondition = p.parseFormula(scope);
      p.expectEnd("<preconds>");
    }
    if (const auto* eff = el.child("effects")) {
      KvpParser p(tokensOf(*eff), d_);
      a.effects = p.parseEffectList(scope);
      p.expectEnd("<effects> (effects are separated by ';')");
    }
    d_.addAction(std::move(a));
  }

  Problem readProblem(const XmlElement& el) {
    Problem pr;
    pr.name = el.attr("name");
    pr.domain = el.attr("domain");
    pr.where = el.where;
    if (!pr.domain.empty() && !d_.name.empty() && pr.domain != d_.name) {
      throw TypeError("problem " + pr.name + " is for domain '" + pr.domain + "', but the domain is '" + d_.name + "'",
                      el.where);
    }
    for (const auto& part : el.children) {
      if (part.name == "objects" || part.name == "constants") {
        for (const auto& s : signatures(part)) d_.addConstant({s.name, 0, s.where});
      }
    }
    if (const auto* init = el.child("init")) {
      Scope scope;
      scope.slots = &pr.init_slots;
      scope.wildcards = true;
      KvpParser p(tokensOf(*init), d_);
      pr.init = p.parseInit(scope);
      p.expectEnd("<init>");
    }
    if (const auto* goal = el.child("goal")) {
      Scope scope;
      scope.slots = &pr.goal_slots;
      KvpParser p(tokensOf(*goal), d_);
      pr.goal = p.parseFormula(scope);
      p.expectEnd("<goal>");
    }
    if (const auto* upd = el.child("updates")) {
      if (!tokensOf(*upd).front().text.empty()) {
        throw UnsupportedError("<updates> in PKS problems is not supported", upd->where);
      }
    }
    return pr;
  }
};

}  // namespace

std::optional<Problem> readPks(std::string_view text, const std::string& file, Domain& domain) {
  XmlElement root = readXml(text, file);
  return PksReader(root, domain).read();
}

}  // namespace kvp::knowledge::detail
