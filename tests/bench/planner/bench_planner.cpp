// Expansions per second and peak memory of dfs, bfs and best-first on
// generated bartender problems (N bottles, M arms, table externs).

#include <cstdio>
#include <cstring>
#include <string>

#include "knowledge/parser.h"
#include "knowledge/search/search.h"
#include "knowledge/solve.h"
#include "knowledge/task.h"
#include "knowledge/validate.h"

using namespace kvp::knowledge;

namespace {

std::string problem(int bottles, int arms) {
  std::string p = "problem bench for bartender-symbolic\nobjects:\n  ";
  for (int i = 0; i < bottles; ++i) p += (i ? ", " : "") + ("bottle" + std::to_string(i));
  p += ": bottle;\n  ";
  for (int a = 0; a < arms; ++a) p += (a ? ", " : "") + ("arm" + std::to_string(a));
  p += ": robot;\n  ";
  for (int i = 0; i < bottles; ++i) p += "l" + std::to_string(i) + ", ";
  for (int h = 0; h + 1 < arms; ++h) p += "h" + std::to_string(h) + (h + 2 < arms ? ", " : "");
  if (arms == 1) p.erase(p.size() - 2);
  p += ": location\ninit:\n  LCW(rack(?l)), K(rack(dishwasher))";
  for (int a = 0; a < arms; ++a) p += ", K(handEmpty(arm" + std::to_string(a) + "))";
  for (int h = 0; h + 1 < arms; ++h) p += ", K(free(h" + std::to_string(h) + "))";
  for (int i = 0; i < bottles; ++i) {
    p += ", K(getObjectLocation(bottle" + std::to_string(i) + ") = l" + std::to_string(i) + ")";
  }
  p += "\nextern-table:\n  isReachable(dishwasher, arm" + std::to_string(arms - 1) + ")";
  for (int i = 0; i < bottles; ++i) {
    int arm = i * arms / bottles;
    p += ", isReachable(l" + std::to_string(i) + ", arm" + std::to_string(arm) + ")";
  }
  for (int h = 0; h + 1 < arms; ++h) {
    p += ", isReachable(h" + std::to_string(h) + ", arm" + std::to_string(h) + ")";
    p += ", isReachable(h" + std::to_string(h) + ", arm" + std::to_string(h + 1) + ")";
  }
  return p + "\n";
}

}  // namespace

int main(int argc, char** argv) {
  SearchLimits limits;
  limits.max_nodes = 2'000'000;
  limits.timeout_ms = 5'000;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--timeout-ms")) limits.timeout_ms = std::atoll(argv[i + 1]);
    if (!std::strcmp(argv[i], "--max-nodes")) limits.max_nodes = std::atoll(argv[i + 1]);
  }
  std::string domain = readTextFile(std::string(KVP_SOURCE_DIR) + "/models/domains/bartender-symbolic/domain.kvp");
  std::printf("bartender, table externs; limits: %lld nodes, %lld ms per run\n\n",
              static_cast<long long>(limits.max_nodes), static_cast<long long>(limits.timeout_ms));
  std::printf("%7s %4s %6s %-10s %10s %11s %12s %9s %6s %7s %6s\n", "bottles", "arms", "search", "status", "expanded",
              "time_ms", "expand/s", "peak_MB", "depth", "leaves", "valid");
  for (int bottles : {2, 4, 8, 16}) {
    for (int arms : {2, 3, 4}) {
      std::string text = problem(bottles, arms);
      Task task = parseTask(domain, "bartender/domain.kvp", std::string_view(text), "generated");
      TableExterns externs = tableExterns(task.domain, task.problem);
      for (SearchKind kind : {SearchKind::kDepthFirst, SearchKind::kBreadthFirst, SearchKind::kBestFirst}) {
        GroundTask ground(task.domain, task.problem, &externs);
        PlanResult r = plan(ground, kind, limits);
        PlanShape shape = r.plan.shape();
        std::string valid = "-";
        if (r.status == PlanStatus::kSolved && shape.leaves <= 70'000)
          valid = validatePlan(ground, r.plan).valid ? "yes" : "NO";
        double rate = r.stats.time_ms > 0 ? r.stats.expanded / (r.stats.time_ms / 1000.0) : 0;
        std::printf("%7d %4d %6s %-10s %10lld %11.2f %12.0f %9.2f %6d %7lld %6s\n", bottles, arms, toString(kind),
                    toString(r.status), static_cast<long long>(r.stats.expanded), r.stats.time_ms, rate,
                    r.stats.peak_memory_bytes / 1048576.0, shape.depth, static_cast<long long>(shape.leaves),
                    valid.c_str());
        std::fflush(stdout);
      }
    }
  }
  return 0;
}
