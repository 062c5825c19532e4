#pragma once
// Helpers for knowledge tests: tasks from text, planning with validation.

#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "knowledge/parser.h"
#include "knowledge/search/search.h"
#include "knowledge/solve.h"
#include "knowledge/task.h"
#include "knowledge/validate.h"

namespace kvp::knowledge::testing {

inline std::string sourcePath(const std::string& rel) { return std::string(KVP_SOURCE_DIR) + "/" + rel; }
inline std::string sharedPath(const std::string& rel) { return std::string(KVP_SHARED_DIR) + "/" + rel; }

// A loaded and grounded task that owns everything it refers to.
struct Fixture {
  Task task;
  TableExterns externs;
  std::unique_ptr<GroundTask> ground;

  static std::unique_ptr<Fixture> fromText(const std::string& domain, const std::string& problem = "",
                                           GroundingOptions options = {}) {
    auto f = std::make_unique<Fixture>();
    f->task = problem.empty() ? parseTask(domain, "domain.kvp")
                              : parseTask(domain, "domain.kvp", std::string_view(problem), "problem.kvp");
    f->externs = tableExterns(f->task.domain, f->task.problem);
    f->ground = std::make_unique<GroundTask>(f->task.domain, f->task.problem, &f->externs, nullptr, options);
    return f;
  }
  static std::unique_ptr<Fixture> fromFiles(const std::string& domain, const std::string& problem = "") {
    auto f = std::make_unique<Fixture>();
    f->task = problem.empty() ? loadTask(domain) : loadTask(domain, problem);
    f->externs = tableExterns(f->task.domain, f->task.problem);
    f->ground = std::make_unique<GroundTask>(f->task.domain, f->task.problem, &f->externs);
    return f;
  }
};

// Plans and, when solved, checks the plan with the validator.
inline PlanResult planChecked(const GroundTask& task, SearchKind kind, SearchLimits limits = {}) {
  PlanResult r = plan(task, kind, limits);
  if (r.status == PlanStatus::kSolved) {
    PlanCheck check = validatePlan(task, r.plan);
    EXPECT_TRUE(check.valid) << check.str() << "\n" << r.plan.toText();
  }
  return r;
}

}  // namespace kvp::knowledge::testing
