// The bartender scenario's timing table (KVP paper, Table II) for each search
// and scene size, with a cold and a warm volume cache. Prints tables; see
// README.md. Figures are medians over --repeat runs of a fresh session.

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "knowledge/heuristics/relaxed_plan.h"
#include "knowledge/parser.h"
#include "knowledge/task.h"
#include "kvp/scene_generate.h"
#include "kvp/scene_problem.h"
#include "kvp/session.h"
#include "kvp/timing_table.h"

namespace fs = std::filesystem;
using namespace kvp;

namespace {

std::string readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

struct Row {
  std::string status;
  std::map<std::string, std::vector<double>> ms;
  std::map<std::string, std::vector<double>> counts;
  std::string shape;
};

const char* kRows[] = {
    timing::kDomainDefinition, timing::kVolumeSimplification, timing::kPlanning,          timing::kMotionPlanning,
    timing::kRobotVolumes,     timing::kSweptVolumes,         timing::kCollisionChecking, timing::kSchedule};

void record(Row& row, const TimingRegistry& t) {
  std::map<std::string, TimingRegistry::Entry> by;
  for (const auto& e : t.entries()) by[e.name] = e;
  for (const char* r : kRows) row.ms[r].push_back(by.count(r) ? by[r].millis() : 0.0);
  for (const char* r : {timing::kPathCalls, timing::kCollisionCalls}) {
    row.counts[r].push_back(by.count(r) ? static_cast<double>(by[r].count) : 0.0);
  }
}

// One fresh session and plan; `cache` empty for no disk cache.
void runOnce(const std::string& scene_text, const std::string& base, const knowledge::Domain& domain,
             knowledge::SearchKind search, const std::string& cache, Row& row) {
  SessionOptions so;
  so.cache_folder = cache;
  auto scene = std::make_shared<const Scene>(Scene::fromJson(scene_text, "bench.json", base));
  auto session = Session::create(scene, so);
  ScenePlanRequest request;
  request.search = search;
  request.limits.max_nodes = 2'000'000;
  request.limits.timeout_ms = 60'000;
  request.validate = false;  // timed separately below, once
  ScenePlanResult r = session->plan(domain, request);
  row.status = knowledge::toString(r.result.status);
  if (!r.result.stats.limit.empty()) row.status += " (" + r.result.stats.limit + ")";
  auto s = r.result.plan.shape();
  char buf[160];
  std::snprintf(buf, sizeof buf, "%lld actions, %lld leaves, depth %d, %lld expanded",
                static_cast<long long>(s.actions), static_cast<long long>(s.leaves), s.depth,
                static_cast<long long>(r.result.stats.expanded));
  row.shape = buf;
  record(row, *r.timing);
}

void printTable(const std::string& title, const std::vector<std::pair<std::string, Row>>& rows) {
  std::printf("\n%s\n", title.c_str());
  std::printf("%-46s", "");
  for (const auto& [name, row] : rows) std::printf(" %14s", name.c_str());
  std::printf("\n");
  const char* labels[] = {"total domain definition (ms)",
                          "  of which volume simplification",
                          "total planning (ms)",
                          "  of which motion planning and IK",
                          "  of which robot volume computations",
                          "  of which swept volume simplification",
                          "  of which collision checking",
                          "  of which scheduling the arms at once"};
  for (std::size_t i = 0; i < std::size(kRows); ++i) {
    std::printf("%-46s", labels[i]);
    for (const auto& [name, row] : rows) std::printf(" %14.3f", median(row.ms.at(kRows[i])));
    std::printf("\n");
  }
  std::printf("%-46s", "calls to path generation");
  for (const auto& [name, row] : rows) std::printf(" %14.0f", median(row.counts.at(timing::kPathCalls)));
  std::printf("\n%-46s", "collision checks");
  for (const auto& [name, row] : rows) std::printf(" %14.0f", median(row.counts.at(timing::kCollisionCalls)));
  std::printf("\n");
  for (const auto& [name, row] : rows)
    std::printf("  %-12s %s; %s\n", name.c_str(), row.status.c_str(), row.shape.c_str());
}

// The schedules with the arms at once (kvp/schedule.h): per scene, the
// slowest branch's makespan against its sequential time in the plan's own
// order and arranged for the arms at once (side by side, one session), the
// branch that gains most, the episodes swapped, and what scheduling
// (arranging included) costs against the whole of planning — in a fresh
// session (the swept volumes prepared for it) and in a second plan on the
// same session (warm, as in kvp-server).
void armsAtOnce(const std::vector<std::pair<std::string, std::pair<std::string, std::string>>>& cases,
                const knowledge::Domain& domain, const std::string& cache) {
  std::printf("\nArms at once (schedules; depth-first plans, warm volume cache; makespan / one at a time)\n");
  std::printf("%-12s %8s %10s %10s %10s %7s %7s %6s %6s %9s %9s %10s %10s\n", "scene", "branches", "one-by-one",
              "in order", "arranged", "ratio", "arr.", "best", "swaps", "sched ms", "plan ms", "warm sched",
              "warm plan");
  for (const auto& [name, scene] : cases) {
    SessionOptions so;
    so.cache_folder = cache;
    auto session =
        Session::create(std::make_shared<const Scene>(Scene::fromJson(scene.first, "bench.json", scene.second)), so);
    ScenePlanRequest request;
    request.search = knowledge::SearchKind::kDepthFirst;
    request.limits.timeout_ms = 60'000;
    request.validate = false;
    double ms[2][2] = {{0, 0}, {0, 0}};
    ScenePlanResult r;
    for (int pass = 0; pass < 2; ++pass) {
      r = session->plan(domain, request);
      for (const auto& e : r.timing->entries()) {
        if (e.name == timing::kSchedule) ms[pass][0] = e.millis();
        if (e.name == timing::kPlanning) ms[pass][1] = e.millis();
      }
    }
    request.arrange = false;
    const ScenePlanResult in_order = session->plan(domain, request);
    if (!r.schedule || !in_order.schedule) {
      std::printf("%-12s %s\n", name.c_str(), knowledge::toString(r.result.status));
      continue;
    }
    double best = 1.0;
    for (const BranchSchedule& b : r.schedule->branches)
      if (b.sequential > 0) best = std::min(best, b.makespan / b.sequential);
    auto ratio = [](const Schedule& x) { return x.worst_sequential > 0 ? x.worst_makespan / x.worst_sequential : 1; };
    std::printf("%-12s %8lld %10.1f %10.1f %10.1f %7.2f %7.2f %6.2f %6d %9.3f %9.3f %10.3f %10.3f\n", name.c_str(),
                static_cast<long long>(r.schedule->branch_count), r.schedule->worst_sequential,
                in_order.schedule->worst_makespan, r.schedule->worst_makespan, ratio(*in_order.schedule),
                ratio(*r.schedule), best, r.schedule->episode_swaps, ms[0][0], ms[0][1], ms[1][0], ms[1][1]);
    if (!r.schedule->kept_in_plan_order.empty())
      std::printf("  %-10s kept in plan order: %s\n", "", r.schedule->kept_in_plan_order.c_str());
  }
}

std::string generated(const std::string& models, const fs::path& work, int bottles, int arms, int known_full,
                      std::uint64_t seed) {
  BartenderSceneOptions o;
  o.bottles = bottles;
  o.arms = arms;
  o.known_full = known_full;
  o.seed = seed;
  o.models_dir = models;
  return generateBartenderScene(o, work.string());
}

// One `kvp plan --scene` on a warm volume cache: the session, then the plan.
struct Whole {
  ScenePlanResult result;
  double ms = 0;  // session and plan
};
Whole planWhole(const std::string& text, const fs::path& work, const knowledge::Domain& domain,
                knowledge::SearchKind search, const std::string& cache, std::int64_t timeout_ms, bool reorder = true) {
  const auto start = std::chrono::steady_clock::now();
  SessionOptions so;
  so.cache_folder = cache;
  auto session = Session::create(std::make_shared<const Scene>(Scene::fromJson(text, "bench.json", work.string())), so);
  ScenePlanRequest request;
  request.search = search;
  request.limits.timeout_ms = timeout_ms;
  request.reorder = reorder;
  Whole w{session->plan(domain, request), 0};
  w.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return w;
}

// Bars of a real size, every bottle unknown, on the default search: the
// plan DAG and its longest branch per bottle, and the whole time; with the
// improvement pass's re-ordering around sensing (the default) and without
// it (--no-reorder: the search's order), side by side, with the slowest
// branch's time with the arms at once.
void barsAtScale(const knowledge::Domain& domain, const std::string& models, const fs::path& work,
                 const std::string& cache, bool quick) {
  std::printf(
      "\nBars at scale: every bottle unknown, auto, warm volume cache (session + plan + checks);\n"
      "re-ordered around sensing (the default) and as the search ordered it (--no-reorder)\n");
  std::printf("%-6s %4s %-7s %8s %7s %7s %9s %9s %8s %9s %9s %9s %9s %9s\n", "scene", "seed", "status", "ms", "nodes",
              "depth", "nodes/b", "depth/b", "saved", "ms order", "order n/b", "order d/b", "at once s", "order s");
  for (int bottles : {12, 16}) {
    for (std::uint64_t seed = 1; seed <= (quick ? 2u : 5u); ++seed) {
      const std::string text = generated(models, work, bottles, 4, 0, seed);
      Whole w = planWhole(text, work, domain, knowledge::SearchKind::kAuto, cache, 60'000);
      Whole k = planWhole(text, work, domain, knowledge::SearchKind::kAuto, cache, 60'000, false);
      const auto& r = w.result.result;
      const auto& rk = k.result.result;
      auto at_once = [](const Whole& x) { return x.result.schedule ? x.result.schedule->worst_makespan : -1.0; };
      const double n = bottles;
      std::printf("%-6s %4llu %-7s %8.1f %7zu %7d %9.1f %9.2f %8lld %9.1f %9.1f %9.2f %9.1f %9.1f\n",
                  (std::to_string(bottles) + "x4").c_str(), static_cast<unsigned long long>(seed),
                  knowledge::toString(r.status), w.ms, r.plan.nodes.size(), r.plan.shape().depth,
                  static_cast<double>(r.plan.nodes.size()) / n, static_cast<double>(r.plan.shape().depth) / n,
                  static_cast<long long>(w.result.improved ? w.result.improved->reordered : 0), k.ms,
                  static_cast<double>(rk.plan.nodes.size()) / n, static_cast<double>(rk.plan.shape().depth) / n,
                  at_once(w), at_once(k));
    }
  }
}

// A lower bound on the longest branch of any plan for a scene: on the
// branch where every unknown bottle is empty, each one is sensed and then
// held by at least as many arms as the shortest chain of arms that reach
// from where it stands to the rack (one pick-up and one put-down each).
int longestBranchBound(const std::string& text, const fs::path& base, const std::string& cache) {
  SessionOptions so;
  so.cache_folder = cache;
  auto session = Session::create(std::make_shared<const Scene>(Scene::fromJson(text, "bound.json", base.string())), so);
  const Scene& scene = session->scene();
  const auto& locations = scene.locations();
  std::vector<std::vector<int>> reaches;  // per arm: the locations it reaches
  for (const auto& robot : scene.robots()) {
    for (const auto& m : robot.manipulators) {
      std::vector<int> out;
      for (int l = 0; l < static_cast<int>(locations.size()); ++l) {
        if (session->reachable(locations[static_cast<std::size_t>(l)].name, m.name).reachable) out.push_back(l);
      }
      reaches.push_back(std::move(out));
    }
  }
  int bound = 0;
  for (const SceneObject& o : scene.objects()) {
    if (o.attributes.count("isEmptyBottle") || o.location < 0) continue;
    std::vector<int> holds(locations.size(), -1);  // breadth-first over hand-overs
    std::vector<int> queue{o.location};
    holds[static_cast<std::size_t>(o.location)] = 0;
    int to_rack = -1;
    for (std::size_t q = 0; q < queue.size() && to_rack < 0; ++q) {
      const int at = queue[q];
      if (locations[static_cast<std::size_t>(at)].rack) to_rack = holds[static_cast<std::size_t>(at)];
      for (const auto& arm : reaches) {
        if (std::find(arm.begin(), arm.end(), at) == arm.end()) continue;
        for (int next : arm) {
          if (holds[static_cast<std::size_t>(next)] >= 0) continue;
          holds[static_cast<std::size_t>(next)] = holds[static_cast<std::size_t>(at)] + 1;
          queue.push_back(next);
        }
      }
    }
    if (to_rack < 0) return -1;  // no way to the rack: no bound (the plan leaves it, known full or not)
    bound += 1 + 2 * to_rack;
  }
  return bound;
}

// The default search's longest branch against the shortest one bfs or
// best-first find (where they finish within 30 s).
void againstTheShortest(const knowledge::Domain& domain, const std::string& models, const fs::path& work,
                        const std::string& cache, bool quick) {
  std::printf(
      "\nThe default search's longest branch against the shortest (bfs, best; 30 s each), in actions and in\n"
      "motion time on the worst branch (s); 'bound': no plan's longest branch is shorter (every unknown\n"
      "bottle sensed, picked up and put down once per arm on its shortest chain of arms to the rack)\n");
  std::printf("%-12s %7s %9s %7s %7s %6s %6s %7s %9s %9s %9s\n", "scene", "auto", "auto ms", "bfs", "best", "ratio",
              "bound", "/bound", "auto s", "bfs s", "best s");
  struct Scene_ {
    std::string name, text;
  };
  std::vector<Scene_> scenes{{"bartender", readFile(models + "/scene.json")}};
  for (std::uint64_t seed = 1; seed <= (quick ? 2u : 5u); ++seed) {
    scenes.push_back({"4x3/2u s" + std::to_string(seed), generated(models, work, 4, 3, 2, seed)});
  }
  for (std::uint64_t seed = 1; seed <= (quick ? 1u : 5u); ++seed) {
    scenes.push_back({"8x3/4u s" + std::to_string(seed), generated(models, work, 8, 3, 4, seed)});
  }
  struct Found {
    int depth = -1;       // -1: no plan within the limit
    double seconds = -1;  // the worst branch's motion time
  };
  auto found = [](const Whole& w) {
    Found f;
    if (w.result.result.status != knowledge::PlanStatus::kSolved) return f;
    f.depth = w.result.result.plan.shape().depth;
    if (w.result.cost) f.seconds = w.result.cost->worst;
    return f;
  };
  for (const auto& sc : scenes) {
    const fs::path base = sc.name == "bartender" ? fs::path(models) : work;
    Whole a = planWhole(sc.text, base, domain, knowledge::SearchKind::kAuto, cache, 60'000);
    const Found ours = found(a);
    const Found bfs = found(planWhole(sc.text, base, domain, knowledge::SearchKind::kBreadthFirst, cache, 30'000));
    const Found best = found(planWhole(sc.text, base, domain, knowledge::SearchKind::kBestFirst, cache, 30'000));
    const int shortest = bfs.depth < 0 ? best.depth : (best.depth < 0 ? bfs.depth : std::min(bfs.depth, best.depth));
    auto show = [](int d) { return d < 0 ? std::string("limit") : std::to_string(d); };
    auto time = [](double t) {
      char b[32];
      std::snprintf(b, sizeof b, "%.1f", t);
      return t < 0 ? std::string("-") : std::string(b);
    };
    const int bound = longestBranchBound(sc.text, base, cache);
    auto ratio = [&](int of) {
      return of > 0 && ours.depth > 0 ? std::to_string(static_cast<double>(ours.depth) / of).substr(0, 4) : "-";
    };
    std::printf("%-12s %7d %9.1f %7s %7s %6s %6s %7s %9s %9s %9s\n", sc.name.c_str(), ours.depth, a.ms,
                show(bfs.depth).c_str(), show(best.depth).c_str(), ratio(shortest).c_str(), show(bound).c_str(),
                ratio(bound).c_str(), time(ours.seconds).c_str(), time(bfs.seconds).c_str(),
                time(best.seconds).c_str());
  }
}

// What one relaxed-plan evaluation costs on a 12x4 bar (its initial state):
// the propagation the searches use (cheapest first) beside the reference
// (every operator again until nothing changes), with the same estimate.
void heuristicCost(const knowledge::Domain& domain, const std::string& models, const fs::path& work,
                   const std::string& cache) {
  const std::string text = generated(models, work, 12, 4, 0, 1);
  SessionOptions so;
  so.cache_folder = cache;
  auto scene = std::make_shared<const Scene>(Scene::fromJson(text, "bench.json", work.string()));
  auto session = Session::create(scene, so);
  knowledge::Task task = sceneTask(*scene, domain);
  auto externs = session->externs();
  knowledge::GroundTask ground(task.domain, task.problem, externs.get());
  auto perEvaluation = [&](knowledge::RelaxedPlanHeuristic::Propagation propagation, int n, int& value) {
    knowledge::RelaxedPlanHeuristic h(ground, propagation);
    h.evaluate(ground.initial());  // answers the externs it needs once
    const auto start = std::chrono::steady_clock::now();
    for (int i = 0; i < n; ++i) value = h.evaluate(ground.initial());
    return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count() / n;
  };
  int value = 0, reference = 0;
  const double us = perEvaluation(knowledge::RelaxedPlanHeuristic::Propagation::kCheapestFirst, 1000, value);
  const double sweep_us = perEvaluation(knowledge::RelaxedPlanHeuristic::Propagation::kSweep, 50, reference);
  std::printf(
      "\nRelaxed-plan heuristic on 12x4 (%zu ground actions): %.1f us per evaluation (h = %d); "
      "the reference propagation %.1f us (h = %d), %.1fx\n",
      ground.actions().size(), us, value, sweep_us, reference, sweep_us / us);
}

}  // namespace

int main(int argc, char** argv) {
  int repeat = 5;
  bool quick = false;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--repeat") && i + 1 < argc) repeat = std::max(1, std::atoi(argv[++i]));
    if (!std::strcmp(argv[i], "--quick")) quick = true;
  }
  const std::string models = std::string(KVP_SOURCE_DIR) + "/models/bartender";
  knowledge::Domain domain;
  knowledge::parseInto(domain, readFile(models + "/domain.kvp"), models + "/domain.kvp");
  const fs::path work = fs::temp_directory_path() / "kvp_bench_bartender";
  fs::remove_all(work);
  fs::create_directories(work);
  const std::string warm_cache = (work / "warm").string();

  struct Case {
    std::string name, text, base;
  };
  std::vector<Case> cases{{"bartender", readFile(models + "/scene.json"), models}};
  struct Gen {
    int bottles, arms, unknown;
  };
  std::vector<Gen> gens{{4, 2, 4}, {8, 3, 4}, {12, 4, 4}};
  if (!quick) gens.push_back({8, 3, 8});
  for (const auto& g : gens) {
    BartenderSceneOptions o;
    o.bottles = g.bottles;
    o.arms = g.arms;
    o.known_full = g.bottles - g.unknown;
    o.models_dir = models;
    char name[64];
    std::snprintf(name, sizeof name, "%dx%d/%du", g.bottles, g.arms, g.unknown);
    cases.push_back({name, generateBartenderScene(o, work.string()), work.string()});
  }

  std::printf("bench_bartender: median of %d runs; generated scenes named bottles x arms / unknown bottles\n", repeat);
  // Domain definition, cold (fresh cache folder each run) and warm.
  {
    std::vector<std::pair<std::string, Row>> rows;
    for (const char* mode : {"cold", "warm"}) {
      Row row;
      for (int k = 0; k < repeat; ++k) {
        std::string cache = !std::strcmp(mode, "cold") ? (work / ("cold" + std::to_string(k))).string() : warm_cache;
        if (!std::strcmp(mode, "cold")) fs::remove_all(cache);
        fs::create_directories(cache);
        if (!std::strcmp(mode, "warm") && k == 0) {  // fill it, unrecorded
          Row fill;
          runOnce(cases[0].text, cases[0].base, domain, knowledge::SearchKind::kDepthFirst, cache, fill);
        }
        TimingRegistry t;
        SessionOptions so;
        so.cache_folder = cache;
        Session::create(std::make_shared<const Scene>(Scene::fromJson(cases[0].text, "bench.json", cases[0].base)), so,
                        &t);
        record(row, t);
      }
      row.status = "domain definition only";
      rows.emplace_back(std::string("cache ") + mode, row);
    }
    printTable("Domain definition of models/bartender/scene.json (volume cache cold vs warm)", rows);
  }
  for (auto search : {knowledge::SearchKind::kAuto, knowledge::SearchKind::kDepthFirst,
                      knowledge::SearchKind::kBreadthFirst, knowledge::SearchKind::kBestFirst}) {
    std::vector<std::pair<std::string, Row>> rows;
    for (const auto& c : cases) {
      // The uninformed and best-first searches on the paper's scene only:
      // on the generated ones they run into the limits.
      const bool depth_first = search == knowledge::SearchKind::kDepthFirst || search == knowledge::SearchKind::kAuto;
      if (!depth_first && c.name != "bartender") continue;
      Row row;
      for (int k = 0; k < repeat; ++k) runOnce(c.text, c.base, domain, search, warm_cache, row);
      rows.emplace_back(c.name, row);
    }
    printTable(std::string("Table II, ") + knowledge::toString(search) + ", warm volume cache", rows);
  }
  {
    std::vector<std::pair<std::string, std::pair<std::string, std::string>>> scenes;
    for (const auto& c : cases) scenes.push_back({c.name, {c.text, c.base}});
    armsAtOnce(scenes, domain, warm_cache);
  }
  barsAtScale(domain, models, work, warm_cache, quick);
  againstTheShortest(domain, models, work, warm_cache, quick);
  heuristicCost(domain, models, work, warm_cache);
  return 0;
}
