// kvpctl: the command line of kvp-server, over libkvpclient (docs/cli.md).
//
// Exit codes:
//   0  done (the plan is solved, the check is true, the server is ready, the
//      execution succeeded or is running)
//   1  answered, but negative (no plan: unsolvable/limit/cancelled; check false; not ready;
//      the execution failed or was cancelled, or still runs when --wait gives up)
//   2  usage error (bad flags, unreadable local file)
//   3  the server rejected the request (4xx)
//   4  the server failed (5xx)
//   5  the server cannot be reached

#include <CLI/CLI.hpp>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>

#include "core/error.h"
#include "core/json_reader.h"
#include "kvp_client.h"

namespace {

using kvp::client::ApiError;
using kvp::client::Client;
using nlohmann::json;

constexpr int kOk = 0, kNegative = 1, kUsage = 2, kRejected = 3, kServerError = 4, kUnreachable = 5;

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

std::string readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw UsageError("cannot read '" + path + "'");
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

bool isFile(const std::string& path) {
  std::ifstream in(path);
  return static_cast<bool>(in);
}

// A local file's text, or the argument itself (a name or path the server resolves).
std::string fileOrValue(const std::string& arg) { return isFile(arg) ? readFile(arg) : arg; }

json jsonArg(const std::string& arg) {
  const bool file = isFile(arg);
  std::string text = file ? readFile(arg) : arg;
  try {
    return kvp::parseJson(text, file ? arg : "(argument)");
  } catch (const kvp::ParseError& e) {
    throw UsageError("'" + arg + "' is neither a JSON file nor JSON text: " + e.what());
  }
}

int planExit(const kvp::client::PlanReply& r) { return r.solved() ? kOk : kNegative; }

int executionExit(const kvp::client::ExecutionReply& r) { return r.succeeded() || !r.ended() ? kOk : kNegative; }

std::string fixed(double v, int digits) {
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(digits);
  o << v;
  return o.str();
}

// An execution as text: a heading, then one line per trace entry
// ("    0.006  sensed        n6   isEmptyBottle(bottle0) = true  (sense request x1/sense/1)").
std::string executionText(const kvp::client::ExecutionReply& r) {
  const json& b = r.body;
  std::ostringstream out;
  out << "execution " << r.execution_id << " of plan " << r.plan_id << ": " << r.state;
  if (!r.reason.empty()) out << " (" << r.reason << ")";
  if (b.contains("duration") && b["duration"].is_number()) out << ", " << fixed(b["duration"].get<double>(), 2) << " s";
  if (b.contains("replans") && b["replans"].is_number()) out << ", " << b["replans"].get<int>() << " replans";
  out << "\n";
  if (!b.contains("trace") || !b["trace"].is_array()) return out.str();
  for (const json& e : b["trace"]) {
    std::string t = fixed(e.value("t", 0.0), 3), kind = e.value("kind", "");
    std::string node = e.contains("node") ? "n" + std::to_string(e["node"].get<int>()) : "";
    out << std::string(t.size() < 9 ? 9 - t.size() : 0, ' ') << t << "  " << kind
        << std::string(kind.size() < 14 ? 14 - kind.size() : 1, ' ') << node
        << std::string(node.size() < 5 ? 5 - node.size() : 1, ' ');
    std::string line;
    auto add = [&line](const std::string& part) {
      if (!part.empty()) line += (line.empty() ? "" : "  ") + part;
    };
    add(e.value("text", ""));
    if (e.contains("value")) line += (kind == "sensed" ? " = " : line.empty() ? "" : ": ") + e.value("value", "");
    add(e.value("robot", ""));
    add(e.value("command_id", ""));
    if (e.contains("source")) add("(" + e.value("source", "") + ")");
    if (e.contains("duration")) add(fixed(e.value("duration", 0.0), 3) + " s");
    out << line << "\n";
  }
  return out.str();
}

}  // namespace

int main(int argc, char** argv) {
  // A server that answers before it has read the whole body (a 413) closes
  // the connection: the write fails with EPIPE instead of killing kvpctl.
  std::signal(SIGPIPE, SIG_IGN);
  CLI::App app{
      "kvpctl: talk to a kvp-server (docs/cli.md). Exit codes: 0 ok, 1 negative answer, 2 usage,\n"
      "3 request rejected (4xx), 4 server error (5xx), 5 server unreachable."};
  app.require_subcommand(1);
  std::string server = std::getenv("KVP_SERVER") ? std::getenv("KVP_SERVER") : "http://127.0.0.1:8080";
  std::string token = std::getenv("KVP_TOKEN") ? std::getenv("KVP_TOKEN") : "";
  std::string token_file;
  double timeout = 120;
  bool insecure = false;
  app.add_option("--server", server, "server URL  [KVP_SERVER]");
  app.add_option("--token", token, "bearer token  [KVP_TOKEN]");
  app.add_option("--token-file", token_file, "file whose first line is the bearer token");
  app.add_option("--timeout", timeout, "seconds to wait for a reply");
  app.add_flag("--insecure", insecure, "https: do not verify the server certificate");

  auto* health = app.add_subcommand("health", "GET /v1/health");
  auto* ready = app.add_subcommand("ready", "GET /v1/ready (exit 1 while not ready)");
  auto* version = app.add_subcommand("version", "GET /v1/version");
  auto* metrics = app.add_subcommand("metrics", "GET /metrics");

  auto* scene = app.add_subcommand("scene", "the server's scene");
  scene->require_subcommand(1);
  auto* scene_get = scene->add_subcommand("get", "print the current scene document and version");
  std::string scene_file, scene_base;
  auto* scene_put = scene->add_subcommand("put", "replace the scene with a scene document");
  scene_put->add_option("file", scene_file, "scene JSON file")->required();
  scene_put->add_option("--base", scene_base,
                        "folder (inside the server's model roots) relative paths resolve against");
  std::string object_arg, object_id;
  auto* scene_add = scene->add_subcommand("add-object", "add an object: JSON text or file");
  scene_add->add_option("object", object_arg, "{\"name\", \"type\", \"at\"|\"pose\", \"attributes\"?}")->required();
  auto* scene_patch = scene->add_subcommand("patch-object", "change an object's at, pose or attributes");
  scene_patch->add_option("id", object_id)->required();
  scene_patch->add_option("change", object_arg, "JSON text or file")->required();
  auto* scene_delete = scene->add_subcommand("delete-object", "remove an object");
  scene_delete->add_option("id", object_id)->required();

  auto* plan = app.add_subcommand("plan", "plan (or, with get/cancel, look after a plan)");
  std::string domain, problem, goal, stay_unless, search = "auto", format = "text", plan_id;
  bool on_scene = false, no_wait = false;
  std::int64_t max_nodes = 0, timeout_ms = 0;
  plan->add_option("--domain", domain, "domain file, or a domain name / path on the server");
  plan->add_option("--problem", problem, "problem file, or a path on the server");
  plan->add_flag("--scene", on_scene, "plan on the server's scene");
  plan->add_option("--goal", goal, "goal in KVP notation");
  plan->add_option("--stay-unless", stay_unless,
                   "with --scene: objects stay where they stand unless known PREDICATE (e.g. isEmptyBottle)");
  plan->add_option("--search", search, "auto (default) | dfs | bfs | best | world (PDDL)")
      ->check(CLI::IsMember({"auto", "dfs", "bfs", "best", "world"}));
  plan->add_option("--max-nodes", max_nodes, "expanded states at most");
  plan->add_option("--timeout-ms", timeout_ms, "planning time at most");
  plan->add_flag("--no-wait", no_wait, "return the plan id at once (the plan runs on the server)");
  plan->add_option("--format", format, "text | json | dot")->check(CLI::IsMember({"text", "json", "dot"}));
  auto* plan_get = plan->add_subcommand("get", "a plan by id");
  plan_get->add_option("id", plan_id)->required();
  plan_get->add_option("--format", format, "text | json | dot")->check(CLI::IsMember({"text", "json", "dot"}));
  auto* plan_cancel = plan->add_subcommand("cancel", "cancel a running plan");
  plan_cancel->add_option("id", plan_id)->required();

  auto* check = app.add_subcommand("check", "geometric checks on the server's scene");
  check->require_subcommand(1);
  std::vector<std::string> args;
  auto* reach = check->add_subcommand("reachable", "can MANIPULATOR reach LOCATION");
  reach->add_option("args", args, "LOCATION MANIPULATOR")->expected(2)->required();
  auto* in_view = check->add_subcommand("in-view", "does SENSOR see TARGET");
  in_view->add_option("args", args, "TARGET SENSOR")->expected(2)->required();
  auto* clear = check->add_subcommand("hands-clear", "do two arms' motions keep clear");
  clear->add_option("args", args, "MOVING TO OTHER OTHER_AT")->expected(4)->required();
  auto* swept = check->add_subcommand("swept-volume", "the swept volume of a motion");
  swept->add_option("args", args, "MANIPULATOR LOCATION")->expected(2)->required();

  auto* execute = app.add_subcommand("execute", "run a solved scene plan on the robots (POST /v1/execute)");
  std::string execution_id, fluent, sensed_value;
  double speed = 1.0;
  bool wait = false;
  double wait_timeout = 600;
  std::string execution_format = "text";
  execute->add_option("plan_id", plan_id, "a solved plan on the server's scene")->required();
  auto* speed_option = execute->add_option(
      "--speed", speed, "time scale of the trajectories, (0, 1000]; above 1 only for simulated robots");
  execute->add_flag("--wait", wait, "wait until it ends, print the trace; exit 1 if it failed or was cancelled");
  execute->add_option("--wait-timeout", wait_timeout, "seconds --wait waits at most")->check(CLI::Range(0.1, 86400.0));
  execute->add_option("--format", execution_format, "text | json (with --wait)")
      ->check(CLI::IsMember({"text", "json"}));
  auto* execution = app.add_subcommand("execution", "an execution's state and trace (exit 1 if it failed)");
  execution->add_option("id", execution_id)->required();
  execution->add_option("--format", execution_format, "text | json")->check(CLI::IsMember({"text", "json"}));
  auto* cancel = app.add_subcommand("cancel", "cancel a running execution (every robot is stopped)");
  cancel->add_option("id", execution_id)->required();
  auto* sense = app.add_subcommand("sense", "tell a running execution a sensed value");
  sense->add_option("execution_id", execution_id)->required();
  sense->add_option("fluent", fluent, "as the plan's branch names it, e.g. 'isEmptyBottle(bottle0)'")->required();
  sense->add_option("value", sensed_value, "true | false, or a constant")->required();
  auto* robots = app.add_subcommand("robots", "the robots heard from over DDS (GET /v1/robots)");
  auto* home = app.add_subcommand(
      "home", "bring every arm that is not home there, from its live joint state (POST /v1/robots/home)");
  auto* move = app.add_subcommand(
      "move", "move a robot's arms to joint positions, from its live joint state (POST /v1/robots/{robot}/move)");
  std::string move_robot;
  std::vector<std::string> move_joints;
  move->add_option("robot", move_robot, "a robot of the server's scene")->required();
  move->add_option("joints", move_joints, "JOINT=POSITION ... (rad or m); joints not named stay")->required();
  CLI::Option* home_speed = nullptr;
  CLI::Option* move_speed = nullptr;
  for (auto [sub, option] : {std::pair{home, &home_speed}, std::pair{move, &move_speed}}) {
    *option = sub->add_option("--speed", speed, "time scale of the trajectories, (0, 1000]");
    sub->add_flag("--wait", wait, "wait until the arms are there; exit 1 if that failed or was cancelled");
    sub->add_option("--wait-timeout", wait_timeout, "seconds --wait waits at most")->check(CLI::Range(0.1, 86400.0));
  }
  auto* knowledge = app.add_subcommand("knowledge", "the objects vision reports (GET /v1/knowledge)");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? kOk : kUsage;
  }

  try {
    if (!token_file.empty()) {
      std::istringstream in(readFile(token_file));
      std::getline(in, token);
    }
    kvp::client::ClientOptions co;
    co.token = token;
    co.timeout_s = timeout;
    co.verify_tls = !insecure;
    Client c(server, co);
    auto print = [](const json& j) { std::cout << j.dump(2) << "\n"; };

    if (health->parsed()) {
      print(c.health());
    } else if (ready->parsed()) {
      try {
        print(c.ready());
      } catch (const ApiError& e) {
        if (e.status() != 503) throw;
        std::cout << "not ready: " << e.serverMessage() << "\n";
        return kNegative;
      }
    } else if (version->parsed()) {
      print(c.version());
    } else if (metrics->parsed()) {
      std::cout << c.metrics();
    } else if (scene_get->parsed()) {
      print(c.scene());
    } else if (scene_put->parsed()) {
      print(c.putScene(readFile(scene_file), scene_base));
    } else if (scene_add->parsed()) {
      print(c.addObject(jsonArg(object_arg)));
    } else if (scene_patch->parsed()) {
      print(c.patchObject(object_id, jsonArg(object_arg)));
    } else if (scene_delete->parsed()) {
      print(c.deleteObject(object_id));
    } else if (plan_get->parsed()) {
      if (format == "json") {
        auto r = c.getPlan(plan_id);
        print(r.body);
        return r.done() ? planExit(r) : kOk;
      }
      std::cout << c.getPlanText(plan_id, format);
    } else if (plan_cancel->parsed()) {
      bool was = c.cancelPlan(plan_id);
      std::cout << (was ? "cancelled " : "already finished: ") << plan_id << "\n";
    } else if (plan->parsed()) {
      if (domain.empty()) throw UsageError("plan: --domain is required");
      if (on_scene && !problem.empty()) throw UsageError("plan: give --problem or --scene, not both");
      kvp::client::PlanRequest pr;
      pr.domain = fileOrValue(domain);
      if (on_scene) pr.problem = "scene";
      if (!problem.empty()) pr.problem = fileOrValue(problem);
      if (!goal.empty()) pr.goal = goal;
      if (!stay_unless.empty()) {
        if (!on_scene) throw UsageError("plan: --stay-unless needs --scene");
        pr.stay_unless = stay_unless;
      }
      pr.search = search;
      if (max_nodes > 0) pr.max_nodes = max_nodes;
      if (timeout_ms > 0) pr.timeout_ms = timeout_ms;
      pr.wait = !no_wait;
      auto r = c.plan(pr);
      if (no_wait) {
        std::cout << r.plan_id << "\n";
        return kOk;
      }
      if (r.body.contains("warnings") && r.body["warnings"].is_array()) {
        for (const auto& w : r.body["warnings"]) {
          if (w.is_string()) std::cerr << "kvpctl: warning: " << w.get<std::string>() << "\n";
        }
      }
      if (format == "json") {
        print(r.body);
      } else {
        std::cout << "plan " << r.plan_id << ": " << r.status << "\n";
        if (r.body.contains("cost") && r.body["cost"].is_object()) {
          const auto& cost = r.body["cost"];
          std::cout << "motion time: " << fixed(cost.value("worst_s", 0.0), 1) << " s on the worst branch, "
                    << fixed(cost.value("expected_s", 0.0), 1) << " s expected\n";
        }
        if (r.solved()) std::cout << c.getPlanText(r.plan_id, format);
      }
      return planExit(r);
    } else if (execute->parsed()) {
      std::optional<double> given;
      if (speed_option->count() > 0) {
        if (!(speed > 0.0 && speed <= 1000.0))
          throw UsageError("execute: --speed " + fixed(speed, 3) + " must be in (0, 1000]");
        given = speed;
      }
      if (execution_format != "text" && !wait) throw UsageError("execute: --format needs --wait");
      auto started = c.execute(plan_id, given);
      if (!wait) {
        std::cout << started.execution_id << "\n";
        return kOk;
      }
      auto r = c.waitExecution(started.execution_id, wait_timeout);
      if (execution_format == "json")
        print(r.body);
      else
        std::cout << executionText(r);
      if (!r.ended()) {
        std::cerr << "kvpctl: execution " << r.execution_id << " still " << r.state << " after " << wait_timeout
                  << " s\n";
        return kNegative;
      }
      return executionExit(r);
    } else if (execution->parsed()) {
      auto r = c.execution(execution_id);
      if (execution_format == "json")
        print(r.body);
      else
        std::cout << executionText(r);
      return executionExit(r);
    } else if (cancel->parsed()) {
      bool was = c.cancelExecution(execution_id).value("cancelled", false);
      std::cout << (was ? "cancelled " : "already ended: ") << execution_id << "\n";
    } else if (sense->parsed()) {
      if (fluent.find_first_not_of(" \t") == std::string::npos) throw UsageError("sense: the fluent is empty");
      if (sensed_value.find_first_not_of(" \t") == std::string::npos) throw UsageError("sense: the value is empty");
      print(c.sense(execution_id, fluent, sensed_value));
    } else if (robots->parsed()) {
      print(c.robots());
    } else if (home->parsed() || move->parsed()) {
      std::optional<double> given;
      if ((home->parsed() ? home_speed : move_speed)->count() > 0) given = speed;
      json started;
      if (home->parsed()) {
        started = c.home(given);
      } else {
        std::map<std::string, double> joints;
        for (const std::string& j : move_joints) {
          const auto eq = j.find('=');
          if (eq == std::string::npos || eq == 0) throw UsageError("move: '" + j + "' is not JOINT=POSITION");
          try {
            std::size_t used = 0;
            const double v = std::stod(j.substr(eq + 1), &used);
            if (used != j.size() - eq - 1 || !std::isfinite(v)) throw std::invalid_argument("not a number");
            joints[j.substr(0, eq)] = v;
          } catch (const std::exception&) {
            throw UsageError("move: '" + j + "': the position is not a finite number");
          }
        }
        started = c.move(move_robot, joints, given);
      }
      if (!started["execution_id"].is_string()) {
        std::cout << (home->parsed() ? "every arm is home" : "already there") << "\n";
        return kOk;
      }
      const std::string id = started["execution_id"];
      std::cout << id << ": moving " << started["moving"].dump() << (home->parsed() ? " home" : "") << "\n";
      if (!wait) return kOk;
      auto r = c.waitExecution(id, wait_timeout);
      std::cout << executionText(r);
      if (!r.ended()) {
        std::cerr << "kvpctl: execution " << id << " still " << r.state << " after " << wait_timeout << " s\n";
        return kNegative;
      }
      return executionExit(r);
    } else if (knowledge->parsed()) {
      print(c.knowledge());
    } else if (reach->parsed()) {
      json a = c.reachable(args[0], args[1]);
      print(a);
      return a.value("reachable", false) ? kOk : kNegative;
    } else if (in_view->parsed()) {
      json a = c.check({{"query", "in_view"}, {"target", args[0]}, {"sensor", args[1]}});
      print(a);
      return a.value("in_view", false) ? kOk : kNegative;
    } else if (clear->parsed()) {
      json a = c.check(
          {{"query", "hands_clear"}, {"moving", args[0]}, {"to", args[1]}, {"other", args[2]}, {"other_at", args[3]}});
      print(a);
      return a.value("clear", false) ? kOk : kNegative;
    } else if (swept->parsed()) {
      print(c.check({{"query", "swept_volume"}, {"manipulator", args[0]}, {"location", args[1]}}));
    }
    return kOk;
  } catch (const UsageError& e) {
    std::cerr << "kvpctl: " << e.what() << "\n";
    return kUsage;
  } catch (const std::invalid_argument& e) {
    std::cerr << "kvpctl: " << e.what() << "\n";
    return kUsage;
  } catch (const ApiError& e) {
    std::cerr << "kvpctl: " << e.what() << "\n";
    return e.status() >= 500 ? kServerError : kRejected;
  } catch (const kvp::client::TransportError& e) {
    std::cerr << "kvpctl: " << server << ": " << e.what() << "\n";
    return kUnreachable;
  } catch (const std::exception& e) {
    std::cerr << "kvpctl: " << e.what() << "\n";
    return kServerError;
  }
}
