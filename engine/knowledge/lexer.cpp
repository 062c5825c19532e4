#include "knowledge/lexer.h"

#include <cctype>

namespace kvp::knowledge {

const char* toString(Tok t) {
  switch (t) {
    case Tok::kIdent: return "a name";
    case Tok::kVariable: return "a variable";
    case Tok::kLParen: return "'('";
    case Tok::kRParen: return "')'";
    case Tok::kLBrace: return "'{'";
    case Tok::kRBrace: return "'}'";
    case Tok::kComma: return "','";
    case Tok::kColon: return "':'";
    case Tok::kSemicolon: return "';'";
    case Tok::kAnd: return "'&'";
    case Tok::kOr: return "'|'";
    case Tok::kNot: return "'!'";
    case Tok::kEqual: return "'='";
    case Tok::kNotEqual: return "'!='";
    case Tok::kImplies: return "'=>'";
    case Tok::kEnd: return "end of input";
  }
  return "?";
}

namespace {
bool isNameStart(unsigned char c) { return std::isalnum(c) || c == '_'; }
bool isNameChar(unsigned char c) { return std::isalnum(c) || c == '_' || c == '-' || c == '.'; }
}  // namespace

std::vector<Token> tokenize(std::string_view text, const std::string& file, int line, int column) {
  std::vector<Token> out;
  std::size_t i = 0;
  auto here = [&] { return Location{file, line, column, {}}; };
  auto advance = [&](std::size_t n) {
    for (std::size_t k = 0; k < n && i < text.size(); ++k, ++i) {
      if (text[i] == '\n') {
        ++line;
        column = 1;
      } else if ((static_cast<unsigned char>(text[i]) & 0xC0) != 0x80) {
        ++column;  // count UTF-8 code points, not bytes
      }
    }
  };
  auto startsWith = [&](std::string_view s) { return text.substr(i, s.size()) == s; };
  auto skipUntil = [&](std::string_view close, const char* what) {
    Location open = here();
    std::size_t end = text.find(close, i);
    if (end == std::string_view::npos) throw ParseError(std::string("unterminated ") + what, open);
    advance(end + close.size() - i);
  };

  while (i < text.size()) {
    unsigned char c = static_cast<unsigned char>(text[i]);
    if (std::isspace(c)) {
      advance(1);
      continue;
    }
    if (c == '#' || startsWith("//")) {
      while (i < text.size() && text[i] != '\n') advance(1);
      continue;
    }
    if (startsWith("/*")) {
      skipUntil("*/", "comment '/*'");
      continue;
    }
    if (startsWith("<!--")) {
      skipUntil("-->", "comment '<!--'");
      continue;
    }
    Token t;
    t.where = here();
    auto single = [&](Tok k, std::size_t n) {
      t.kind = k;
      t.text = std::string(text.substr(i, n));
      advance(n);
    };
    if (startsWith("¬")) {
      single(Tok::kNot, std::string_view("¬").size());
    } else if (startsWith("!=")) {
      single(Tok::kNotEqual, 2);
    } else if (startsWith("=>")) {
      single(Tok::kImplies, 2);
    } else if (c == '?') {
      advance(1);
      std::size_t start = i;
      while (i < text.size() && isNameChar(static_cast<unsigned char>(text[i]))) advance(1);
      if (i == start) throw ParseError("expected a variable name after '?'", t.where);
      t.kind = Tok::kVariable;
      t.text = std::string(text.substr(start, i - start));
    } else if (isNameStart(c)) {
      std::size_t start = i;
      while (i < text.size() && isNameChar(static_cast<unsigned char>(text[i]))) advance(1);
      t.kind = Tok::kIdent;
      t.text = std::string(text.substr(start, i - start));
    } else {
      switch (c) {
        case '(': single(Tok::kLParen, 1); break;
        case ')': single(Tok::kRParen, 1); break;
        case '{': single(Tok::kLBrace, 1); break;
        case '}': single(Tok::kRBrace, 1); break;
        case ',': single(Tok::kComma, 1); break;
        case ':': single(Tok::kColon, 1); break;
        case ';': single(Tok::kSemicolon, 1); break;
        case '&':
        case '^': single(Tok::kAnd, 1); break;
        case '|': single(Tok::kOr, 1); break;
        case '!': single(Tok::kNot, 1); break;
        case '=': single(Tok::kEqual, 1); break;
        default: {
          std::string shown = c >= 0x20 && c < 0x7f ? std::string(1, static_cast<char>(c)) : "\\x" + std::to_string(c);
          throw ParseError("unexpected character '" + shown + "'", t.where);
        }
      }
    }
    out.push_back(std::move(t));
  }
  out.push_back(Token{Tok::kEnd, "", here()});
  return out;
}

}  // namespace kvp::knowledge
