// bench_pddl: every instance of ../shared/benchmarks/contingent and
// ../shared/benchmarks/classical, planned with each search under a
// per-instance time limit, every plan found checked by the knowledge-level
// replay and by the world-level check (knowledge/world.h). Prints a table
// per domain. Each run happens in a child process, killed when it overruns
// its limit, so that grounding a huge instance or a crash cannot stop the
// bench (both are reported).

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "core/error.h"
#include "knowledge/parser.h"
#include "knowledge/search/portfolio.h"
#include "knowledge/search/search.h"
#include "knowledge/task.h"
#include "knowledge/validate.h"
#include "knowledge/world.h"

namespace fs = std::filesystem;
using namespace kvp::knowledge;

namespace {

struct Instance {
  std::string set;     // "contingent/CLG_benchmarks", "classical"
  std::string domain;  // "colorballs"
  std::string name;    // "colorballs2-2" or "probBLOCKS-4-0"
  std::string domain_file, problem_file;
};

// What one run reports back (one line over a pipe).
struct Outcome {
  std::string status = "crash";  // solved | unsolvable | limit | cancelled | unsupported | error | timeout | crash
  double ms = 0;
  long long actions = 0, branches = 0, depth = 0, expanded = 0;
  std::string kcheck = "-";  // knowledge-level replay: valid | INVALID
  std::string wcheck = "-";  // world-level: valid | INVALID | too-many
  std::string note;
};

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// "colorballs-10-1" -> "colorballs", "medpks010" -> "medpks", "elogistics-huge" -> "elogistics".
std::string familyOf(std::string dir) {
  if (dir.size() > 4 && dir.ends_with("huge")) dir.resize(dir.size() - 4);
  while (!dir.empty() && (std::isdigit(static_cast<unsigned char>(dir.back())) || dir.back() == '-')) dir.pop_back();
  return dir;
}

std::vector<Instance> findInstances(const std::string& root, const std::string& only) {
  std::vector<Instance> out;
  for (const char* set : {"contingent/CLG_benchmarks", "contingent/contff-tests"}) {
    fs::path base = fs::path(root) / set;
    if (!fs::exists(base)) continue;
    for (const auto& dir : fs::directory_iterator(base)) {
      if (!dir.is_directory()) continue;
      Instance in{set, familyOf(dir.path().filename().string()), dir.path().filename().string(), "", ""};
      for (const auto& f : fs::directory_iterator(dir.path())) {
        if (f.path().extension() != ".pddl") continue;
        std::string text = lower(readTextFile(f.path().string()));
        (text.find("(problem") != std::string::npos ? in.problem_file : in.domain_file) = f.path().string();
      }
      if (!in.domain_file.empty() && !in.problem_file.empty()) out.push_back(in);
    }
  }
  fs::path classical = fs::path(root) / "classical";
  if (fs::exists(classical)) {
    for (const auto& dir : fs::directory_iterator(classical)) {
      if (!dir.is_directory() || !fs::exists(dir.path() / "domain.pddl")) continue;
      for (const auto& f : fs::directory_iterator(dir.path())) {
        if (f.path().extension() != ".pddl" || f.path().filename() == "domain.pddl") continue;
        out.push_back({"classical", dir.path().filename().string(), f.path().stem().string(),
                       (dir.path() / "domain.pddl").string(), f.path().string()});
      }
    }
  }
  std::sort(out.begin(), out.end(), [](const Instance& a, const Instance& b) {
    return std::tie(a.set, a.domain, a.name) < std::tie(b.set, b.domain, b.name);
  });
  if (!only.empty()) {
    std::erase_if(out, [&](const Instance& in) { return (in.set + "/" + in.name).find(only) == std::string::npos; });
  }
  return out;
}

std::string oneLine(std::string s) {
  for (char& c : s) {
    if (c == '\n' || c == '\t' || c == '|') c = ' ';
  }
  return s.substr(0, 200);
}

// Runs in the child: plan, check, and print the outcome as one tab-separated line.
void emit(int fd, const Outcome& o) {
  std::ostringstream s;
  s << o.status << '\t' << o.ms << '\t' << o.actions << '\t' << o.branches << '\t' << o.depth << '\t' << o.expanded
    << '\t' << o.kcheck << '\t' << o.wcheck << '\t' << o.note << '\n';
  std::string line = s.str();
  ssize_t n = write(fd, line.data(), line.size());
  (void)n;
}

// The world-level check enumerates up to this many initial worlds (doors11
// has 161,051; doors13 4.8 million, beyond it).
constexpr std::int64_t kMaxWorlds = std::int64_t{1} << 20;

// Runs in the child: plan, check, and write the outcome as tab-separated
// lines to `fd` — one as soon as the search ends, the last after the checks.
void runOne(const Instance& in, const std::string& search, std::int64_t timeout_ms, int fd) {
  Outcome o;
  o.status = "error";
  auto start = std::chrono::steady_clock::now();
  try {
    Task task = loadTask(in.domain_file, in.problem_file);
    GroundTask ground(task.domain, task.problem);
    SearchLimits limits;
    limits.timeout_ms = std::max<std::int64_t>(
        1,
        timeout_ms - static_cast<std::int64_t>(
                         std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count()));
    limits.max_nodes = 50'000'000;
    limits.max_memory_bytes = std::size_t{1} << 30;
    PlanResult r;
    if (search == "world") {
      r = WorldModel::load(in.domain_file, in.problem_file).plan(limits);
    } else if (search == "auto") {
      r = PortfolioPlanner(std::make_shared<WorldModel>(WorldModel::load(in.domain_file, in.problem_file)))
              .solve(ground, limits);
    } else {
      r = makePlanner(parseSearchKind(search))->solve(ground, limits);
    }
    o.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    o.status = toString(r.status);
    o.expanded = r.stats.expanded;
    if (r.status == PlanStatus::kLimit) o.note = r.stats.limit;
    if (r.status != PlanStatus::kSolved) {
      // Freeing a large task can take seconds; the outcome is known now.
      emit(fd, o);
      _exit(0);
    }
    if (r.status == PlanStatus::kSolved) {
      PlanShape sh = r.plan.shape();
      o.actions = sh.actions;
      o.branches = sh.branches;
      o.depth = sh.depth;
      o.kcheck = o.wcheck = "timeout";
      o.note = "the checks overran";
      emit(fd, o);
      o.note.clear();
      // A plan found over worlds need not replay at the knowledge level.
      o.kcheck = search == "world" || r.stats.search == "world" ? "-"
                 : validatePlan(ground, r.plan).valid           ? "valid"
                                                                : "INVALID";
      WorldLimits world_limits;
      world_limits.max_worlds = kMaxWorlds;
      WorldCheck w = WorldModel::load(in.domain_file, in.problem_file).validate(r.plan, world_limits);
      o.wcheck = w.status == WorldCheck::Status::kValid     ? "valid"
                 : w.status == WorldCheck::Status::kInvalid ? "INVALID"
                                                            : "too-many";
      if (!w.valid()) o.note = oneLine(w.str());
    }
  } catch (const kvp::Error& e) {
    o.status = e.code() == kvp::ErrorCode::kUnsupported ? "unsupported" : "error";
    o.note = oneLine(e.what());
  } catch (const std::bad_alloc&) {
    o.status = "limit";
    o.note = "out of memory";
  } catch (const std::exception& e) {
    o.status = "error";
    o.note = oneLine(e.what());
  }
  emit(fd, o);
}

Outcome parse(const std::string& line) {
  Outcome o;
  std::vector<std::string> f;
  std::stringstream ss(line);
  std::string x;
  while (std::getline(ss, x, '\t')) f.push_back(x);
  if (f.size() < 8) return o;
  o.status = f[0];
  o.ms = std::stod(f[1]);
  o.actions = std::stoll(f[2]);
  o.branches = std::stoll(f[3]);
  o.depth = std::stoll(f[4]);
  o.expanded = std::stoll(f[5]);
  o.kcheck = f[6];
  o.wcheck = f[7];
  if (f.size() > 8) o.note = f[8];
  if (!o.note.empty() && o.note.back() == '\n') o.note.pop_back();
  return o;
}

// Forks, runs runOne in the child and kills it if it overruns `timeout_ms` by
// more than the world check's share (grounding is not interruptible).
Outcome runIsolated(const Instance& in, const std::string& search, std::int64_t timeout_ms) {
  int fd[2];
  if (pipe(fd) != 0) return Outcome{};
  std::fflush(stdout);
  pid_t pid = fork();
  if (pid == 0) {
    close(fd[0]);
    rlimit mem{std::size_t{3} << 30, std::size_t{3} << 30};
    setrlimit(RLIMIT_AS, &mem);
    runOne(in, search, timeout_ms, fd[1]);
    _exit(0);
  }
  close(fd[1]);
  auto start = std::chrono::steady_clock::now();
  const auto hard = std::chrono::milliseconds(timeout_ms + timeout_ms / 4 + 1000);
  int status = 0;
  bool killed = false;
  while (waitpid(pid, &status, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() - start > hard) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      killed = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  std::string line;
  char buf[4096];
  ssize_t n;
  while ((n = read(fd[0], buf, sizeof buf)) > 0) line.append(buf, static_cast<std::size_t>(n));
  close(fd[0]);
  double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  // The last complete line wins (a solved run whose checks overran has one).
  while (!line.empty() && line.back() == '\n') line.pop_back();
  if (auto nl = line.rfind('\n'); nl != std::string::npos) line = line.substr(nl + 1);
  if (killed && !line.empty()) return parse(line);
  if (killed) {
    Outcome o;
    o.status = "timeout";
    o.ms = ms;
    o.note = "killed after " + std::to_string(static_cast<long long>(ms)) + " ms (grounding or checking overran)";
    return o;
  }
  Outcome o = parse(line);
  if (o.status == "crash") o.note = "child exited with status " + std::to_string(status);
  return o;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  std::size_t n = v.size();
  return n % 2 ? v[n / 2] : (v[n / 2 - 1] + v[n / 2]) / 2;
}

}  // namespace

int main(int argc, char** argv) {
  std::string root = std::string(KVP_SHARED_DIR) + "/benchmarks";
  std::int64_t timeout_ms = 10'000;
  std::vector<std::string> kinds = {"dfs", "bfs", "best", "world", "auto"};
  std::string only;
  bool verbose = false;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--timeout-ms") {
      timeout_ms = std::stoll(value());
    } else if (a == "--search") {
      kinds.clear();
      std::stringstream ss(value());
      std::string k;
      while (std::getline(ss, k, ',')) {
        if (k != "world") parseSearchKind(k);  // throws on a bad name
        kinds.push_back(k);
      }
    } else if (a == "--only") {
      only = value();
    } else if (a == "--root") {
      root = value();
    } else if (a == "--verbose" || a == "-v") {
      verbose = true;
    } else {
      std::fprintf(stderr,
                   "usage: bench_pddl [--timeout-ms T] [--search dfs,bfs,best,world] [--only SUBSTRING] [--root DIR] "
                   "[--verbose]\n");
      return 2;
    }
  }
  std::vector<Instance> instances = findInstances(root, only);
  std::printf("bench_pddl: %zu instances under %s, %lld ms per instance and search (parse + ground + search)\n",
              instances.size(), root.c_str(), static_cast<long long>(timeout_ms));
  int invalid = 0;
  // Per instance: solved by some search, and a plan of it world-validated.
  std::map<const Instance*, std::pair<bool, bool>> any;
  for (const std::string& kind : kinds) {
    std::printf("\n## search: %s\n\n", kind.c_str());
    std::printf(
        "| set | domain | instances | solved | world-valid | too many worlds | median ms | "
        "median actions | median branches | median depth | other outcomes |\n");
    std::printf("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---|\n");
    std::map<std::pair<std::string, std::string>, std::vector<std::pair<const Instance*, Outcome>>> by_domain;
    for (const Instance& in : instances) {
      Outcome o = runIsolated(in, kind, timeout_ms);
      if (verbose || o.kcheck == "INVALID" || o.wcheck == "INVALID" || o.status == "crash") {
        std::fprintf(stderr, "  %s/%s %s: %s %.1f ms %lld actions %lld branches k=%s w=%s %s\n", in.set.c_str(),
                     in.name.c_str(), kind.c_str(), o.status.c_str(), o.ms, o.actions, o.branches, o.kcheck.c_str(),
                     o.wcheck.c_str(), o.note.c_str());
      }
      by_domain[{in.set, in.domain}].emplace_back(&in, o);
      auto& a = any[&in];
      a.first = a.first || o.status == "solved";
      a.second = a.second || (o.status == "solved" && o.wcheck == "valid");
    }
    for (const auto& [key, runs] : by_domain) {
      int solved = 0, wvalid = 0, toomany = 0;
      std::vector<double> ms, acts, brs, dep;
      std::map<std::string, int> other;
      for (const auto& [in, o] : runs) {
        if (o.status == "solved") {
          ++solved;
          ms.push_back(o.ms);
          acts.push_back(static_cast<double>(o.actions));
          brs.push_back(static_cast<double>(o.branches));
          dep.push_back(static_cast<double>(o.depth));
          wvalid += o.wcheck == "valid";
          toomany += o.wcheck == "too-many";
          if (o.wcheck == "INVALID" || o.kcheck == "INVALID") ++invalid;
        } else {
          ++other[o.status];
        }
      }
      std::string others;
      for (const auto& [s, n] : other) others += (others.empty() ? "" : ", ") + std::to_string(n) + " " + s;
      std::printf("| %s | %s | %zu | %d | %d | %d | %.1f | %.0f | %.0f | %.0f | %s |\n", key.first.c_str(),
                  key.second.c_str(), runs.size(), solved, wvalid, toomany, median(ms), median(acts), median(brs),
                  median(dep), others.c_str());
    }
    std::fflush(stdout);
  }
  if (kinds.size() > 1) {
    std::printf("\n## any search\n\n| set | domain | instances | solved by some search | world-valid |\n");
    std::printf("|---|---|---:|---:|---:|\n");
    std::map<std::pair<std::string, std::string>, std::array<int, 3>> rows;
    for (const auto& [in, a] : any) {
      auto& r = rows[{in->set, in->domain}];
      ++r[0];
      r[1] += a.first;
      r[2] += a.second;
    }
    for (const auto& [key, r] : rows) {
      std::printf("| %s | %s | %d | %d | %d |\n", key.first.c_str(), key.second.c_str(), r[0], r[1], r[2]);
    }
  }
  if (invalid > 0) std::printf("\n%d plan(s) failed a check (details on stderr)\n", invalid);
  return invalid > 0 ? 1 : 0;
}
