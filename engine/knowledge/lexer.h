#pragma once
// Tokens of the KVP notation and of the formula text inside PKS XML files.

#include <string>
#include <string_view>
#include <vector>

#include "core/error.h"

namespace kvp::knowledge {

enum class Tok {
  kIdent,     // names, keywords and integer literals
  kVariable,  // ?name (text holds the name without '?')
  kLParen,
  kRParen,
  kLBrace,
  kRBrace,
  kComma,
  kColon,
  kSemicolon,
  kAnd,       // & or ^ (PKS)
  kOr,        // |
  kNot,       // ! or ¬
  kEqual,     // =
  kNotEqual,  // !=
  kImplies,   // =>
  kEnd,
};

const char* toString(Tok t);

struct Token {
  Tok kind = Tok::kEnd;
  std::string text;
  Location where;
};

// Splits `text` into tokens. `file`, `line` and `column` give the position of
// the text's first character (for text cut out of a larger file). Comments:
// `#` and `//` to the end of the line, `/* ... */`, and `<!-- ... -->`.
// Throws ParseError on a character that starts no token.
std::vector<Token> tokenize(std::string_view text, const std::string& file, int line = 1, int column = 1);

}  // namespace kvp::knowledge
