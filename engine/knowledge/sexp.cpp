#include "knowledge/sexp.h"

#include <cctype>

#include "knowledge/text_cursor.h"

namespace kvp::knowledge::detail {

std::string describe(const Sexp& e) {
  if (!e.list) return "'" + e.atom + "'";
  if (e.kids.empty()) return "'()'";
  return e.head().empty() ? "a list" : "'(" + e.head() + " ...)'";
}

namespace {

class SexpReader {
 public:
  SexpReader(std::string_view text, std::string file) : c_(text, std::move(file)) {}

  std::vector<Sexp> readAll() {
    std::vector<Sexp> out;
    while (true) {
      skip();
      if (c_.done()) return out;
      if (c_.peek() == ')') throw ParseError("unexpected ')'", c_.here());
      out.push_back(read());
    }
  }

 private:
  TextCursor c_;
  int depth_ = 0;  // lists open around the one being read

  void skip() {
    while (!c_.done()) {
      if (std::isspace(static_cast<unsigned char>(c_.peek()))) {
        c_.advance();
      } else if (c_.peek() == ';') {
        while (!c_.done() && c_.peek() != '\n') c_.advance();
      } else {
        return;
      }
    }
  }
  static bool endsAtom(char c) {
    return std::isspace(static_cast<unsigned char>(c)) || c == '(' || c == ')' || c == ';';
  }
  Sexp read() {
    Sexp e;
    e.where = c_.here();
    const NestingGuard level(depth_, e.where);
    if (c_.peek() == '(') {
      e.list = true;
      c_.advance();
      while (true) {
        skip();
        if (c_.done()) throw ParseError("'(' is not closed", e.where);
        if (c_.peek() == ')') {
          c_.advance();
          return e;
        }
        e.kids.push_back(read());
      }
    }
    while (!c_.done() && !endsAtom(c_.peek())) {
      e.atom.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(c_.peek()))));
      c_.advance();
    }
    if (e.atom == "?") throw ParseError("expected a variable name after '?'", e.where);
    return e;
  }
};

}  // namespace

bool isVariable(const Sexp& e) { return !e.list && !e.atom.empty() && e.atom[0] == '?'; }

std::vector<Sexp> readSexps(std::string_view text, const std::string& file) { return SexpReader(text, file).readAll(); }

}  // namespace kvp::knowledge::detail
