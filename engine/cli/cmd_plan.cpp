// `kvp plan` and `kvp validate`: the knowledge-level planner on domain and
// problem files (KVP notation, PKS XML or PDDL), and the two plan checks:
// the knowledge-level replay and, for PDDL, the world-level check (--worlds).

#include <chrono>
#include <iostream>
#include <optional>
#include <sstream>

#include "cli/command.h"
#include "cli/scene_plan.h"
#include "core/error.h"
#include "core/timing.h"
#include "knowledge/parser.h"
#include "knowledge/report.h"
#include "knowledge/report_html.h"
#include "knowledge/solve.h"
#include "knowledge/validate.h"
#include "knowledge/world.h"

namespace kvp::cli {
namespace {

using namespace kvp::knowledge;

struct PlanOptions {
  std::vector<std::string> files;
  SearchOptions search;
  bool worlds = false;                                   // also check the plan found in every initial world (PDDL)
  std::string planner = "fast-downward.py";              // --search external: the command
  std::string planner_args = "--search astar(lmcut())";  // and what follows the two files
  std::int64_t max_worlds = std::int64_t{1} << 16;
};

struct ValidateOptions {
  std::vector<std::string> files;
  bool worlds = false;
  std::int64_t max_worlds = std::int64_t{1} << 16;
};

// The world-level model of PDDL files; throws ValidationError for other formats.
WorldModel loadWorlds(const std::vector<std::string>& files) {
  for (const auto& f : files) {
    if (detectFormat(readTextFile(f)) != Format::kPddl) {
      throw ValidationError("--worlds checks PDDL problems only; " + f + " is not PDDL");
    }
  }
  return files.size() > 1 ? WorldModel::load(files[0], files[1]) : WorldModel::load(files[0]);
}

// Files: DOMAIN [PROBLEM]. Externs come from the problem's extern-table.
struct Loaded {
  Task task;
  TableExterns externs;
};

Loaded load(const std::vector<std::string>& files) {
  Loaded l{files.size() > 1 ? loadTask(files[0], files[1]) : loadTask(files[0]), {}};
  l.externs = problemExterns(l.task);
  return l;
}

std::vector<std::string> words(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  for (std::string w; in >> w;) out.push_back(w);
  return out;
}

int runPlan(const PlanOptions& o) {
  SolveOptions so;
  so.search = parseSearchKind(o.search.search);
  so.limits = o.search.limits();
  so.anytime_ms = o.search.anytime_ms;
  so.reorder = o.search.reorder;
  if (o.max_worlds <= 0) throw ValidationError("--max-worlds must be positive");
  so.validate = !o.search.no_validate;
  so.check_worlds = o.worlds;
  so.world_limits.max_worlds = o.max_worlds;
  so.external.command = words(o.planner);
  so.external.args = words(o.planner_args);
  auto timing = std::make_shared<TimingRegistry>();
  auto start = std::chrono::steady_clock::now();
  Loaded l = load(o.files);
  const bool pddl = detectFormat(readTextFile(o.files[0])) == Format::kPddl;
  if (so.search == SearchKind::kWorld || so.check_worlds || (so.search == SearchKind::kAuto && pddl)) {
    so.worlds = std::make_shared<WorldModel>(loadWorlds(o.files));
  }
  timing->add("domain definition", std::chrono::steady_clock::now() - start);
  Solution solution = solveTask(l.task, &l.externs, so, timing);
  const PlanResult& result = solution.result;
  if (solution.world_check) std::cerr << "world check: " << solution.world_check->str() << "\n";
  if (o.search.format == "json") {
    std::cout << toJson(solution).dump(2) << "\n";
  } else if (o.search.format == "dot") {
    std::cout << result.plan.toDot();
  } else if (o.search.format == "html") {
    HtmlPage page;
    page.title = "KVP plan: " + o.files.back();
    std::cout << toHtml(solution, page);
  } else {
    std::cout << summary(solution);
    if (result.status == PlanStatus::kSolved) std::cout << "\n" << result.plan.toText();
    std::cout << "\n" << timing->table();
  }
  return result.status == PlanStatus::kSolved ? kExitOk : kExitNoResult;
}

int runValidate(const ValidateOptions& o) {
  const auto& files = o.files;
  std::vector<std::string> task_files(files.begin(), files.end() - 1);
  if (o.worlds) {
    if (o.max_worlds <= 0) throw ValidationError("--max-worlds must be positive");
    WorldModel model = loadWorlds(task_files);
    Plan plan = Plan::fromJson(readTextFile(files.back()), files.back());
    WorldLimits wl;
    wl.max_worlds = o.max_worlds;
    WorldCheck check = model.validate(plan, wl);
    std::cout << check.str() << "\n";
    return check.valid() ? kExitOk : kExitNoResult;
  }
  Loaded l = load(task_files);
  GroundTask task(l.task.domain, l.task.problem, &l.externs);
  Plan plan = Plan::fromJson(readTextFile(files.back()), files.back());
  PlanCheck check = validatePlan(task, plan);
  std::cout << check.str() << "\n";
  if (check.valid) std::cout << check.leaves << " leaves, " << check.steps << " nodes replayed\n";
  return check.valid ? kExitOk : kExitNoResult;
}

void addPlanCommands(CLI::App& app, int& exit_code) {
  auto opts = std::make_shared<PlanOptions>();
  CLI::App* plan = app.add_subcommand("plan", "Plan on a domain and problem (KVP notation or PKS XML)");
  plan->add_option("files", opts->files, "DOMAIN [PROBLEM]: the problem may also be inside the domain file")
      ->expected(1, 2)
      ->check(CLI::ExistingFile);
  auto scene = std::make_shared<ScenePlanOptions>();
  plan->add_option("--scene", scene->scene, "plan on a scene file (JSON): the problem comes from the scene")
      ->check(CLI::ExistingFile);
  plan->add_option("--domain", scene->domain, "with --scene: the domain (default: domain.kvp next to the scene)")
      ->check(CLI::ExistingFile);
  plan->add_option("--cache", scene->cache, "with --scene: volume cache folder (default: $KVP_CACHE or ~/.cache/kvp)");
  plan->add_flag("--no-cache", scene->no_cache, "with --scene: decompose every mesh again");
  plan->add_option("--goal", scene->goal, "with --scene: a goal in KVP notation instead of the domain's");
  plan->add_option("--prior", scene->prior,
                   "with --scene: the chance a sensed atom is true, ATOM=P or PREDICATE=P (isEmptyBottle=0.3), for the "
                   "expected motion time (default: outcomes equally likely)");
  plan->add_option("--stay-unless", scene->stay_unless,
                   "with --scene: objects stay where they stand unless known PREDICATE (e.g. isEmptyBottle: full "
                   "bottles stay)");
  plan->add_option("--search", opts->search.search,
                   "auto (default: dfs, then for PDDL the world search) | dfs | bfs | best | world (PDDL: over "
                   "explicit belief states) | external (a classical planner on the deterministic fragment)")
      ->check(CLI::IsMember({"auto", "dfs", "bfs", "best", "world", "external"}));
  plan->add_option("--planner", opts->planner,
                   "--search external: the planner command, found on PATH (default fast-downward.py)");
  plan->add_option("--planner-args", opts->planner_args,
                   "--search external: arguments after domain.pddl problem.pddl (default \"--search astar(lmcut())\")");
  plan->add_option("--format", opts->search.format, "text | json | dot | html")
      ->check(CLI::IsMember({"text", "json", "dot", "html"}));
  plan->add_option("--max-nodes", opts->search.max_nodes, "stop after expanding this many knowledge states");
  plan->add_option("--timeout-ms", opts->search.timeout_ms, "stop after this many milliseconds (0: no limit)");
  plan->add_option("--max-depth", opts->search.max_depth, "most actions on one branch");
  plan->add_option("--anytime-ms", opts->search.anytime_ms,
                   "once a plan is found, search on this long for one with a shorter longest branch (0: off)")
      ->check(CLI::Range(std::int64_t{0}, std::int64_t{3'600'000}));
  plan->add_flag("--no-validate", opts->search.no_validate, "skip re-checking the plan found");
  plan->add_flag("--reorder,!--no-reorder", opts->search.reorder,
                 "auto: the improvement pass also re-orders the plan around sensing so that fewer parks are needed "
                 "(fewer actions, the same motion time; the default); --no-reorder keeps the search's order");
  plan->add_flag("--plan-order", scene->plan_order,
                 "with --scene: keep the plan as the search found it, not arranged for the arms at once");
  plan->add_flag("--worlds", opts->worlds, "PDDL: also run the plan found in every initial world the :init allows");
  plan->add_option("--max-worlds", opts->max_worlds, "most initial worlds --worlds enumerates (default 65536)");
  plan->callback([opts, scene, &exit_code] {
    if (scene->scene.empty()) {
      if (opts->files.empty()) throw ValidationError("kvp plan: give DOMAIN [PROBLEM], or --scene FILE");
      if (!scene->goal.empty() || !scene->stay_unless.empty() || !scene->prior.empty() || scene->plan_order) {
        throw ValidationError("kvp plan: --goal, --stay-unless, --prior and --plan-order need --scene");
      }
      exit_code = runPlan(*opts);
      return;
    }
    if (!opts->files.empty()) throw ValidationError("kvp plan: with --scene, give the domain by --domain FILE");
    scene->search = opts->search;
    exit_code = runScenePlan(*scene);
  });

  auto vopts = std::make_shared<ValidateOptions>();
  CLI::App* validate = app.add_subcommand("validate", "Replay a plan (JSON) against a domain and problem");
  validate->add_option("files", vopts->files, "DOMAIN [PROBLEM] PLAN.json")
      ->required()
      ->expected(2, 3)
      ->check(CLI::ExistingFile);
  validate->add_flag("--worlds", vopts->worlds,
                     "PDDL: run the plan in every initial world the :init allows, instead of the "
                     "knowledge-level replay");
  validate->add_option("--max-worlds", vopts->max_worlds, "most initial worlds enumerated (default 65536)");
  validate->callback([vopts, &exit_code] { exit_code = runValidate(*vopts); });
}

Registrar registrar{"plan", &addPlanCommands};

}  // namespace

knowledge::SearchLimits SearchOptions::limits() const {
  if (format != "text" && format != "json" && format != "dot" && format != "html") {
    throw ValidationError("unknown format '" + format + "' (expected text, json, dot or html)");
  }
  if (max_nodes <= 0) throw ValidationError("--max-nodes must be positive, got " + std::to_string(max_nodes));
  if (timeout_ms < 0) throw ValidationError("--timeout-ms must not be negative");
  if (max_depth <= 0) throw ValidationError("--max-depth must be positive");
  knowledge::SearchLimits l;
  l.max_nodes = max_nodes;
  l.timeout_ms = timeout_ms;
  l.max_depth = max_depth;
  return l;
}
}  // namespace kvp::cli
