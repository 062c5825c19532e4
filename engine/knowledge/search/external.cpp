#include "knowledge/search/external.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cctype>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <thread>
#include <unordered_map>

#include "core/error.h"
#include "knowledge/parser.h"
#include "knowledge/pddl_export.h"
#include "knowledge/validate.h"

namespace kvp::knowledge {

namespace fs = std::filesystem;

namespace {

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string tail(const std::string& path, std::size_t n = 600) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  std::string s = ss.str();
  return s.size() > n ? "..." + s.substr(s.size() - n) : s;
}

// Removes the folder it made when it goes out of scope.
struct TempDir {
  fs::path path;
  bool owned = false;
  ~TempDir() {
    if (owned) {
      std::error_code ec;
      fs::remove_all(path, ec);
    }
  }
};

}  // namespace

Plan readSasPlan(const GroundTask& task, const std::string& text, const std::string& file) {
  const Domain& d = task.domain();
  std::unordered_map<std::string, int> actions, constants;
  for (int i = 0; i < static_cast<int>(d.actions.size()); ++i) actions[lower(d.actions[i].name)] = i;
  for (int i = 0; i < static_cast<int>(d.constants.size()); ++i) constants[lower(d.constants[i].name)] = i;
  std::vector<std::pair<std::string, std::vector<std::string>>> steps;
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    std::size_t c = line.find(';');
    if (c != std::string::npos) line.resize(c);
    std::size_t open = line.find('(');
    if (open == std::string::npos) {
      bool blank = true;
      for (char ch : line) blank = blank && std::isspace(static_cast<unsigned char>(ch));
      if (!blank)
        throw ValidationError("expected '(action arg ...)', found '" + line + "'", Location{file, line_no, 1, {}});
      continue;
    }
    std::size_t close = line.find(')', open);
    if (close == std::string::npos) throw ValidationError("')' missing", Location{file, line_no, 1, {}});
    std::istringstream words(line.substr(open + 1, close - open - 1));
    std::string name, w;
    words >> name;
    auto a = actions.find(lower(name));
    if (a == actions.end()) {
      throw ValidationError("'" + name + "' is not an action of domain " + d.name, Location{file, line_no, 1, {}});
    }
    std::vector<std::string> args;
    while (words >> w) {
      auto k = constants.find(lower(w));
      if (k == constants.end())
        throw ValidationError("'" + w + "' is not an object of the task", Location{file, line_no, 1, {}});
      args.push_back(d.constants[k->second].name);
    }
    steps.emplace_back(d.actions[a->second].name, std::move(args));
  }
  Plan p;
  int next = p.addDone();
  for (auto it = steps.rbegin(); it != steps.rend(); ++it) next = p.addAction(it->first, it->second, next);
  p.root = next;
  return p;
}

PlanResult ExternalPlanner::solve(const GroundTask& task, const SearchLimits& limits) {
  if (options_.command.empty() || options_.command[0].empty())
    throw ValidationError("the external planner command is empty");
  auto start = std::chrono::steady_clock::now();
  PlanResult r;
  PddlExport files = exportPddl(task.domain(), task.problem());

  TempDir dir;
  if (options_.work_dir.empty()) {
    std::random_device rd;
    dir.path = fs::temp_directory_path() / ("kvp-external-" + std::to_string(getpid()) + "-" + std::to_string(rd()));
    dir.owned = true;
  } else {
    dir.path = options_.work_dir;
  }
  fs::create_directories(dir.path);
  for (const char* stale : {"sas_plan", "sas_plan.1"}) fs::remove(dir.path / stale);
  {
    std::ofstream(dir.path / "domain.pddl") << files.domain;
    std::ofstream(dir.path / "problem.pddl") << files.problem;
  }
  const fs::path log = dir.path / "planner.log";

  std::vector<std::string> argv_s = options_.command;
  argv_s.push_back("domain.pddl");
  argv_s.push_back("problem.pddl");
  argv_s.insert(argv_s.end(), options_.args.begin(), options_.args.end());
  std::vector<char*> argv;
  for (auto& s : argv_s) argv.push_back(s.data());
  argv.push_back(nullptr);

  pid_t pid = fork();
  if (pid < 0) throw IoError("cannot start the external planner (fork failed)");
  if (pid == 0) {
    setpgid(0, 0);
    if (chdir(dir.path.c_str()) != 0) _exit(126);
    int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) {
      dup2(fd, 1);
      dup2(fd, 2);
      close(fd);
    }
    execvp(argv[0], argv.data());
    _exit(127);
  }
  int status = 0;
  bool timed_out = false;
  while (true) {
    pid_t w = waitpid(pid, &status, WNOHANG);
    if (w == pid) break;
    double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    bool cancel = limits.cancel && limits.cancel->load();
    if ((limits.timeout_ms > 0 && ms > static_cast<double>(limits.timeout_ms)) || cancel) {
      kill(-pid, SIGKILL);
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      timed_out = true;
      r.status = cancel ? PlanStatus::kCancelled : PlanStatus::kLimit;
      r.stats.limit = cancel ? "cancelled" : "time";
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  r.stats.time_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  if (timed_out) return r;
  const int code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
  if (code == 127) {
    throw NotFoundError("external planner '" + options_.command[0] + "' not found on PATH (or not executable)");
  }
  fs::path plan_file = dir.path / "sas_plan";
  if (!fs::exists(plan_file)) {
    for (int i = 1; fs::exists(dir.path / ("sas_plan." + std::to_string(i))); ++i) {
      plan_file = dir.path / ("sas_plan." + std::to_string(i));
    }
  }
  if (fs::exists(plan_file)) {
    Plan plan = readSasPlan(task, readTextFile(plan_file.string()), plan_file.filename().string());
    PlanCheck check = validatePlan(task, plan);
    if (!check.valid) {
      r.status = PlanStatus::kUnsolvable;
      r.stats.limit = "the external plan does not hold at the knowledge level: " + check.str();
      return r;
    }
    r.status = PlanStatus::kSolved;
    r.plan = std::move(plan);
    return r;
  }
  if (code == 10 || code == 11) {
    r.status = PlanStatus::kUnsolvable;
    return r;
  }
  if (code == 12 || (code >= 20 && code <= 23)) {
    r.status = PlanStatus::kLimit;
    r.stats.limit = code == 12 ? "external: incomplete search failed" : code == 22 || code == 20 ? "memory" : "time";
    return r;
  }
  throw ValidationError("external planner '" + options_.command[0] + "' exited with status " + std::to_string(code) +
                        " and wrote no plan; its output ends: " + tail(log.string()));
}

}  // namespace kvp::knowledge
