#pragma once
// The reader of the KVP notation (docs/language.md): declarations, actions
// and problems, and the formula, effect and initial-knowledge pieces that
// the PKS reader (pks_reader.h) parses with it inside its XML elements.
// Internal to the knowledge module; parser.h is the front door.

#include <memory>
#include <optional>
#include <vector>

#include "knowledge/domain.h"
#include "knowledge/lexer.h"
#include "knowledge/scope.h"

namespace kvp::knowledge::detail {

class KvpParser {
 public:
  // Reads `tokens` (tokenize()) into `domain`. Every error is a ParseError
  // or TypeError at the offending token.
  KvpParser(std::vector<Token> tokens, Domain& domain);
  ~KvpParser();
  KvpParser(const KvpParser&) = delete;
  KvpParser& operator=(const KvpParser&) = delete;

  // A whole KVP file: its declarations, and its problem if it holds one.
  std::optional<Problem> parseFile();
  // A formula (precondition or goal) over the variables of `scope`.
  Formula parseFormula(Scope& scope);
  // effect { sep effect } where sep is ',' or ';' (a trailing ';' is allowed).
  std::vector<Effect> parseEffectList(Scope& scope);
  // Initial knowledge: add(...) effects or K/Kw/Kv/Kx/LCW literals,
  // separated by ',', ';' or '&'.
  std::vector<Effect> parseInit(Scope& scope);
  // Throws ParseError ("expected end of WHAT") unless every token was read.
  void expectEnd(const char* what);
  bool atEnd() const;

 private:
  class Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace kvp::knowledge::detail
