#include "knowledge/sexp.h"

#include <cctype>

namespace kvp::knowledge::detail {

std::string describe(const Sexp& e) {
  if (!e.list) return "'" + e.atom + "'";
  if (e.kids.empty()) return "'()'";
  return e.head().empty() ? "a list" : "'(" + e.head() + " ...)'";
}

namespace {

class SexpReader {
 public:
  SexpReader(std::string_view text, std::string file) : s_(text), file_(std::move(file)) {}

  std::vector<Sexp> readAll() {
    std::vector<Sexp> out;
    while (true) {
      skip();
      if (i_ >= s_.size()) return out;
      if (s_[i_] == ')') throw ParseError("unexpected ')'", here());
      out.push_back(read());
    }
  }

 private:
  std::string_view s_;
  std::string file_;
  std::size_t i_ = 0;
  int line_ = 1, col_ = 1;

  Location here() const { return Location{file_, line_, col_, {}}; }
  void advance() {
    if (s_[i_] == '\n') {
      ++line_;
      col_ = 1;
    } else if ((static_cast<unsigned char>(s_[i_]) & 0xC0) != 0x80) {
      ++col_;  // count code points
    }
    ++i_;
  }
  void skip() {
    while (i_ < s_.size()) {
      if (std::isspace(static_cast<unsigned char>(s_[i_]))) {
        advance();
      } else if (s_[i_] == ';') {
        while (i_ < s_.size() && s_[i_] != '\n') advance();
      } else {
        return;
      }
    }
  }
  Sexp read() {
    Sexp e;
    e.where = here();
    if (s_[i_] == '(') {
      e.list = true;
      advance();
      while (true) {
        skip();
        if (i_ >= s_.size()) throw ParseError("'(' is not closed", e.where);
        if (s_[i_] == ')') {
          advance();
          return e;
        }
        e.kids.push_back(read());
      }
    }
    while (i_ < s_.size() && !std::isspace(static_cast<unsigned char>(s_[i_])) && s_[i_] != '(' && s_[i_] != ')' &&
           s_[i_] != ';') {
      e.atom.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(s_[i_]))));
      advance();
    }
    if (e.atom == "?") throw ParseError("expected a variable name after '?'", e.where);
    return e;
  }
};

}  // namespace

bool isVariable(const Sexp& e) { return !e.list && !e.atom.empty() && e.atom[0] == '?'; }

std::vector<Sexp> readSexps(std::string_view text, const std::string& file) { return SexpReader(text, file).readAll(); }

}  // namespace kvp::knowledge::detail
