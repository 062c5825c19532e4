#include "knowledge/solve.h"

#include <algorithm>
#include <chrono>

#include "core/error.h"
#include "knowledge/search/belief_search.h"
#include "knowledge/search/portfolio.h"

namespace kvp::knowledge {

namespace {

// The planner for `o.search`; world and external searches need more than the task.
std::unique_ptr<Planner> plannerFor(const SolveOptions& o) {
  switch (o.search) {
    case SearchKind::kWorld:
      if (!o.worlds) throw ValidationError("the world search plans over PDDL problems only");
      return std::make_unique<WorldPlanner>(o.worlds, o.world_limits);
    case SearchKind::kExternal: return std::make_unique<ExternalPlanner>(o.external);
    case SearchKind::kAuto: return std::make_unique<PortfolioPlanner>(o.worlds, o.world_limits);
    default: return makePlanner(o.search);
  }
}

std::vector<ExternCount> externCounts(const GroundTask& ground, const TimingRegistry& timing) {
  std::vector<ExternCount> out;
  for (const auto& [name, counts] : ground.externCountsByName()) {
    out.push_back({name, counts.first, counts.second, timing.get("planning/externs/" + name).millis()});
  }
  return out;
}

// With a plan in `out`: rounds of `planner` with the depth bound below its
// longest branch, within the anytime budget; the shortest kept.
void anytime(Planner& planner, const GroundTask& ground, const SolveOptions& options, Solution& out) {
  TimingRegistry& t = *out.timing;
  ScopedTimer timer(t, "planning/anytime");
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  std::int64_t budget = options.anytime_ms;
  if (options.limits.timeout_ms > 0) {
    budget = std::min(budget, options.limits.timeout_ms - static_cast<std::int64_t>(t.get("planning").millis()));
  }
  AnytimeStats stats;
  stats.depth_before = stats.depth_after = out.result.plan.shape().depth;
  for (;;) {
    const double spent = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
    if (spent >= static_cast<double>(budget) || stats.depth_after <= 1 ||
        (options.limits.cancel && options.limits.cancel->load()))
      break;
    SearchLimits limits = options.limits;
    limits.max_depth = stats.depth_after - 1;
    limits.timeout_ms = std::max<std::int64_t>(1, budget - static_cast<std::int64_t>(spent));
    PlanResult r = planner.solve(ground, limits);
    ++stats.rounds;
    const int depth = r.plan.shape().depth;
    // A plan over worlds would need the world check instead of the replay
    // the first plan gets: not taken.
    if (r.status != PlanStatus::kSolved || depth >= stats.depth_after ||
        r.stats.search == toString(SearchKind::kWorld)) {
      // None within the bound: the search was exhaustive there.
      stats.complete =
          r.status == PlanStatus::kUnsolvable || (r.status == PlanStatus::kLimit && r.stats.limit == "depth");
      break;
    }
    stats.depth_after = depth;
    r.stats.expanded += out.result.stats.expanded;
    r.stats.generated += out.result.stats.generated;
    if (r.stats.search.empty()) r.stats.search = out.result.stats.search;
    out.result = std::move(r);
  }
  stats.time_ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  out.anytime = stats;
}

}  // namespace

Solution solveTask(const Task& task, ExternRegistry* externs, const SolveOptions& options,
                   std::shared_ptr<TimingRegistry> timing) {
  Solution out;
  out.search = options.search;
  out.timing = timing ? std::move(timing) : std::make_shared<TimingRegistry>();
  TimingRegistry& t = *out.timing;
  if (options.check_worlds && !options.worlds) {
    throw ValidationError("the check in every world runs on PDDL problems only");
  }
  std::unique_ptr<Planner> planner = plannerFor(options);
  std::optional<GroundTask> ground;
  {
    ScopedTimer planning(t, "planning");
    ground.emplace(task.domain, task.problem, externs, &t, options.grounding);
    if (options.keep_ground) out.ground = ground->model();
    ScopedTimer search(t, "planning/search");
    out.result = planner->solve(*ground, options.limits);
  }
  if (out.result.stats.search.empty()) out.result.stats.search = toString(options.search);
  out.externs = externCounts(*ground, t);
  out.notes = task.problem.notes;
  if (out.result.status != PlanStatus::kSolved) return out;

  // A plan over worlds is checked in every world: the knowledge level may
  // not be able to follow it (that is why it was found over worlds).
  const bool world_search = out.result.stats.search == toString(SearchKind::kWorld);
  if (options.anytime_ms > 0 && !world_search) anytime(*planner, *ground, options, out);
  if (options.improve.value_or(options.search == SearchKind::kAuto) && !world_search) {
    ScopedTimer improving(t, "planning/improve");
    ImproveOptions io;
    io.timeout_ms = options.improve_ms;
    if (options.limits.timeout_ms > 0) {
      const auto left = options.limits.timeout_ms - static_cast<std::int64_t>(t.get("planning").millis());
      io.timeout_ms = std::max<std::int64_t>(1, std::min(io.timeout_ms, left));
    }
    io.cancel = options.limits.cancel;
    io.reorder = options.reorder;
    ImproveStats stats;
    out.result.plan = improvePlan(*ground, out.result.plan, io, &stats);
    out.improved = stats;
  }
  if (options.validate && !world_search) {
    ScopedTimer v(t, "validation");
    out.check = validatePlan(*ground, out.result.plan);
    if (!out.check->valid) throw Error(ErrorCode::kInternal, "the plan found does not validate: " + out.check->str());
  }
  if (options.check_worlds || (world_search && options.validate)) {
    ScopedTimer w(t, "world check");
    out.world_check = options.worlds->validate(out.result.plan, options.world_limits);
    if (out.world_check->status == WorldCheck::Status::kInvalid) {
      throw Error(ErrorCode::kInternal,
                  "the plan found fails in a world the problem allows: " + out.world_check->str());
    }
  }
  return out;
}

TableExterns tableExterns(const Domain& domain, const Problem& problem) {
  TableExterns t;
  for (const auto& e : domain.externs) t.declare(e.name, e.arg_types.size());
  for (const auto& f : problem.extern_table) {
    std::vector<std::string> args;
    for (int c : f.args) args.push_back(domain.constants[c].name);
    t.addTrue(domain.externs[f.extern_id].name, std::move(args));
  }
  return t;
}

TableExterns problemExterns(const Task& task) {
  if (!task.domain.externs.empty() && !task.problem.has_extern_table) {
    throw ValidationError("the domain declares extern '" + task.domain.externs[0].name +
                              "' but the problem has no 'extern-table:' to answer it (or plan on a scene, whose "
                              "geometry answers the externs)",
                          task.problem.where);
  }
  return tableExterns(task.domain, task.problem);
}

}  // namespace kvp::knowledge
