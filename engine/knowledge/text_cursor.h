#pragma once
// A read position in a text with its line and column, for the hand-written
// readers (PKS XML, PDDL s-expressions): what every error needs to say
// where it is. Columns count UTF-8 code points, as the lexer's do. And the
// nesting guard every reader (KVP notation too) keeps its recursion under.

#include <string>
#include <string_view>

#include "core/error.h"

namespace kvp::knowledge::detail {

// How deep the readers let formulas, effects, lists and elements nest: far
// beyond any domain, and far below what would overflow the stack.
constexpr int kMaxNesting = 200;

// One level of nesting for as long as it lives; one level too many is a
// ParseError at `where` (the readers recurse, and a hostile text must not
// overflow the stack).
class NestingGuard {
 public:
  NestingGuard(int& depth, const Location& where) : depth_(depth) {
    if (depth_ >= kMaxNesting) {
      throw ParseError("nested more than " + std::to_string(kMaxNesting) + " levels deep", where);
    }
    ++depth_;
  }
  ~NestingGuard() { --depth_; }
  NestingGuard(const NestingGuard&) = delete;
  NestingGuard& operator=(const NestingGuard&) = delete;

 private:
  int& depth_;
};

class TextCursor {
 public:
  TextCursor(std::string_view text, std::string file) : s_(text), file_(std::move(file)) {}

  Location here() const { return Location{file_, line_, column_, {}}; }
  bool done() const { return i_ >= s_.size(); }
  // The character at the cursor; '\0' at the end.
  char peek() const { return done() ? '\0' : s_[i_]; }
  bool startsWith(std::string_view prefix) const { return s_.substr(i_, prefix.size()) == prefix; }
  std::size_t offset() const { return i_; }
  std::string_view text() const { return s_; }

  // Moves `n` bytes on (at most to the end), keeping line and column.
  void advance(std::size_t n = 1) {
    for (std::size_t k = 0; k < n && i_ < s_.size(); ++k, ++i_) {
      if (s_[i_] == '\n') {
        ++line_;
        column_ = 1;
      } else if ((static_cast<unsigned char>(s_[i_]) & 0xC0) != 0x80) {
        ++column_;
      }
    }
  }

 private:
  std::string_view s_;
  std::string file_;
  std::size_t i_ = 0;
  int line_ = 1, column_ = 1;
};

}  // namespace kvp::knowledge::detail
