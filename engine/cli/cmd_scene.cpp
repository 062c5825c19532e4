// `kvp plan --scene` (planning with geometry) and `kvp scene generate`
// (larger bartender scenes for benchmarks and tests).

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <string_view>

#include "cli/command.h"
#include "cli/scene_plan.h"
#include "core/error.h"
#include "core/json_reader.h"
#include "core/number_text.h"
#include "core/timing.h"
#include "knowledge/parser.h"
#include "knowledge/report_html.h"
#include "knowledge/search/search.h"
#include "kvp/scene.h"
#include "kvp/scene_generate.h"
#include "kvp/session.h"
#include "kvp/timing_table.h"

namespace kvp::cli {

namespace fs = std::filesystem;

std::string defaultCacheFolder() {
  if (const char* c = std::getenv("KVP_CACHE"); c && *c) return c;
  if (const char* x = std::getenv("XDG_CACHE_HOME"); x && *x) return std::string(x) + "/kvp";
  if (const char* h = std::getenv("HOME"); h && *h) return std::string(h) + "/.cache/kvp";
  return "";
}

int runScenePlan(const ScenePlanOptions& o) {
  ScenePlanRequest request;
  request.search = knowledge::parseSearchKind(o.search.search);
  request.limits = o.search.limits();
  request.anytime_ms = o.search.anytime_ms;
  request.reorder = o.search.reorder;
  request.validate = !o.search.no_validate;
  request.arrange = !o.plan_order;
  request.problem.goal = o.goal;
  request.problem.stay_unless = o.stay_unless;
  for (const auto& p : o.prior) {
    const auto eq = p.rfind('=');
    double chance = -1;
    if (eq != std::string::npos && eq > 0) chance = numberFromText(std::string_view(p).substr(eq + 1)).value_or(-1);
    if (!(chance >= 0 && chance <= 1)) {
      throw ValidationError("--prior '" + p + "': expected ATOM=P or PREDICATE=P with P in [0, 1]");
    }
    request.prior[p.substr(0, eq)] = chance;
  }
  std::string domain_file = o.domain;
  if (domain_file.empty()) {
    domain_file = (fs::path(o.scene).parent_path() / "domain.kvp").string();
    if (!fs::exists(domain_file)) {
      throw NotFoundError("no --domain given and no domain.kvp next to the scene ('" + domain_file + "')");
    }
  }
  knowledge::Domain domain;
  knowledge::parseInto(domain, readInputFile(domain_file, "domain"), domain_file);

  TimingRegistry definition;
  auto scene = std::make_shared<const Scene>(Scene::fromFile(o.scene));
  SessionOptions so;
  if (!o.no_cache) so.cache_folder = o.cache.empty() ? defaultCacheFolder() : o.cache;
  if (!so.cache_folder.empty()) fs::create_directories(so.cache_folder);
  std::shared_ptr<const Session> session = Session::create(scene, so, &definition);

  ScenePlanResult r = session->plan(domain, request);

  const auto& result = r.result;
  if (o.search.format == "json") {
    std::cout << toJson(r).dump() << "\n";
  } else if (o.search.format == "dot") {
    std::cout << result.plan.toDot();
  } else if (o.search.format == "html") {
    knowledge::HtmlPage page;
    page.title = "KVP plan on " + scene->name();
    page.facts.emplace_back("scene", scene->name() + " (" + std::to_string(scene->robots().size()) + " robots, " +
                                         std::to_string(scene->objects().size()) + " objects, " +
                                         std::to_string(scene->locations().size()) + " locations), " +
                                         std::to_string(r.motions.size()) + " distinct motions");
    if (r.cost) {
      std::ostringstream cost;
      cost << std::fixed << std::setprecision(1) << r.cost->worst << " s on the worst branch, " << r.cost->expected
           << " s expected";
      page.facts.emplace_back("motion time", cost.str());
    }
    if (r.schedule && !r.schedule->branches.empty()) {
      std::ostringstream arms;
      const Schedule& sc = *r.schedule;
      arms << std::fixed << std::setprecision(1) << sc.worst_makespan << " s on the slowest branch, "
           << sc.worst_sequential << " s one action at a time; " << sc.overlapping_pairs << " overlapping pairs";
      page.facts.emplace_back("arms at once", arms.str());
    }
    std::cout << knowledge::toHtml(r, page);
  } else {
    auto shape = result.plan.shape();
    std::cout << "status: " << knowledge::toString(result.status);
    if (!result.stats.limit.empty()) std::cout << " (" << result.stats.limit << " limit)";
    std::cout << "\nscene: " << scene->name() << " (" << scene->robots().size() << " robots, "
              << scene->objects().size() << " objects, " << scene->locations().size() << " locations)\n";
    if (result.status == knowledge::PlanStatus::kSolved) {
      std::cout << "plan: " << shape.actions << " actions, " << shape.branches << " branches, " << shape.leaves
                << " leaves, depth " << shape.depth << "; " << r.motions.size() << " distinct motions\n";
      if (r.cost) {
        std::cout << "motion time: " << std::fixed << std::setprecision(1) << r.cost->worst
                  << " s on the worst branch, " << r.cost->expected << " s expected ("
                  << (request.prior.empty() ? "outcomes equally likely" : "--prior") << ")\n"
                  << std::defaultfloat;
      }
      if (r.schedule) std::cout << toText(*r.schedule);
    }
    for (const auto& w : r.warnings) std::cout << "warning: " << w << "\n";
    std::cout << "search: " << knowledge::toString(request.search) << ", " << result.stats.expanded << " expanded, "
              << result.stats.generated << " generated\n";
    if (result.status == knowledge::PlanStatus::kSolved) std::cout << "\n" << result.plan.toText();
    std::cout << "\n" << timing::tableII(*r.timing);
  }
  return result.status == knowledge::PlanStatus::kSolved ? kExitOk : kExitNoResult;
}

namespace {

void addSceneCommands(CLI::App& app, int& exit_code) {
  CLI::App* scene = app.add_subcommand("scene", "Scenes: generate larger bartender scenes");
  scene->require_subcommand(1);
  auto reach_scene = std::make_shared<std::string>();
  CLI::App* reach = scene->add_subcommand("reach", "Which manipulator reaches which location, and why not");
  reach->add_option("scene", *reach_scene, "scene file")->required()->check(CLI::ExistingFile);
  reach->callback([reach_scene, &exit_code] {
    auto s = std::make_shared<const Scene>(Scene::fromFile(*reach_scene));
    SessionOptions so;
    so.cache_folder = defaultCacheFolder();
    if (!so.cache_folder.empty()) fs::create_directories(so.cache_folder);
    auto session = Session::create(s, so);
    for (const auto& l : s->locations()) {
      for (const auto& r : s->robots()) {
        for (const auto& m : r.manipulators) {
          ReachAnswer a = session->reachable(l.name, m.name);
          std::cout << l.name << " " << m.name << ": "
                    << (a.reachable ? "reachable, " + std::to_string(a.path.size()) + " waypoints" : a.reason) << "\n";
        }
      }
    }
    exit_code = kExitOk;
  });

  auto g = std::make_shared<BartenderSceneOptions>();
  auto out = std::make_shared<std::string>();
  CLI::App* gen = scene->add_subcommand("generate", "Write a bartender scene: N bottles, M arms along a bar");
  gen->add_option("--bottles", g->bottles, "bottles on the bar")->required();
  gen->add_option("--arms", g->arms, "arms along the bar (2 or more)")->required();
  gen->add_option("--seed", g->seed, "which places the bottles take");
  gen->add_option("--known-full", g->known_full, "this many bottles are known to be full (the rest are unknown)");
  gen->add_option("-o,--output", *out, "scene file to write (default: standard output)");
  gen->add_option("--models", g->models_dir,
                  "folder with arm.urdf and meshes/ (default: the bartender models of this installation)");
  gen->callback([g, out, &exit_code] {
    BartenderSceneOptions o = *g;
    if (o.models_dir.empty()) o.models_dir = defaultBartenderModels();
    // On standard output the file may land anywhere: absolute model paths.
    std::string base = out->empty() ? std::string() : fs::absolute(*out).parent_path().string();
    std::string text = generateBartenderScene(o, base);
    if (out->empty()) {
      std::cout << text;
    } else {
      std::ofstream f(*out);
      if (!f) throw IoError("cannot write '" + *out + "'");
      f << text;
    }
    exit_code = kExitOk;
  });
}

Registrar registrar{"scene", &addSceneCommands};

}  // namespace
}  // namespace kvp::cli
