#pragma once
// The interface through which geometry (or any other procedure) answers the
// extern(...) calls of action preconditions. knowledge declares it; the kvp
// module implements it over kinematics, motion and collision.

#include <cstddef>
#include <map>
#include <set>
#include <string>
#include <vector>

namespace kvp::knowledge {

class ExternRegistry {
 public:
  virtual ~ExternRegistry() = default;
  // True if this registry answers `name` with `arity` arguments. Checked for
  // every extern a domain declares, when a task is loaded.
  virtual bool provides(const std::string& name, std::size_t arity) const = 0;
  // The answer to name(args); args are constant names. A cached extern must
  // be a pure function of its arguments (and of the scene version). Throws
  // kvp::Error only for broken configuration, never for "false".
  virtual bool evaluate(const std::string& name, const std::vector<std::string>& args) = 0;
};

// Answers from a table: the listed calls are true, every other call of a
// tabled extern is false (the `extern-table:` section of a problem).
class TableExterns : public ExternRegistry {
 public:
  void declare(const std::string& name, std::size_t arity) { arity_[name] = arity; }
  void addTrue(const std::string& name, std::vector<std::string> args) { true_[name].insert(std::move(args)); }

  bool provides(const std::string& name, std::size_t arity) const override {
    auto it = arity_.find(name);
    return it != arity_.end() && it->second == arity;
  }
  bool evaluate(const std::string& name, const std::vector<std::string>& args) override {
    auto it = true_.find(name);
    return it != true_.end() && it->second.count(args) > 0;
  }

 private:
  std::map<std::string, std::size_t> arity_;
  std::map<std::string, std::set<std::vector<std::string>>> true_;
};

// Answers every call with the same value (tests and benchmarks that need
// externs of constant cost).
class ConstantExterns : public ExternRegistry {
 public:
  explicit ConstantExterns(bool answer) : answer_(answer) {}
  bool provides(const std::string&, std::size_t) const override { return true; }
  bool evaluate(const std::string&, const std::vector<std::string>&) override { return answer_; }

 private:
  bool answer_;
};

}  // namespace kvp::knowledge
