// Fault campaign (label soak): the real kvp-server over HTTP, the fake robot
// over DDS, and one fault each. Every test waits for the events it needs
// (log lines, execution states) with generous timeouts rather than sleeping,
// and ends by reading the execution's state and reason over HTTP, /v1/health
// and, where a robot could hear it, the fake robot's "stop <robot> ..." lines.
//
//   robot SIGKILLed mid-trajectory, a new one started  domain 160
//   a robot that stalls (--stall-after)                 domain 161
//   a robot that drops out (--drop-after)               domain 162
//   the left arm rejects (--reject 1 --fault-robot)     domain 163
//   vision silent while the plan senses                 domain 164
//   a flood of JointState for unknown robot names       domain 165
//   the store's file size limit, the store read-only    no DDS
//
// The executor-level versions of the robot faults are in dds_e2e_test.cpp;
// the server killed mid-execution is in server_e2e_test.cpp.

#include <fcntl.h>
#include <gtest/gtest.h>
#include <httplib.h>
#include <linux/fs.h>
#include <sqlite3.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "child_process.h"
#include "dds/dds.h"

namespace kvp::e2e {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

const std::string kScene = KVP_SOURCE_DIR "/models/bartender/scene.json";
const std::string kModels = KVP_SOURCE_DIR "/models";
const std::string kBin = KVP_BINARY_DIR "/bin/";
const std::string kOut = KVP_BINARY_DIR "/tests/e2e/";

double secondsSince(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

struct Reply {
  int status = 0;  // 0: no answer
  json body;
};

// Field `key` of `j` if `j` is an object that has it as a string / number,
// else "" / `fallback` (a reply may be no JSON at all).
std::string str(const json& j, const std::string& key) {
  return j.is_object() && j.contains(key) && j[key].is_string() ? j[key].get<std::string>() : "";
}
double num(const json& j, const std::string& key, double fallback = 0.0) {
  return j.is_object() && j.contains(key) && j[key].is_number() ? j[key].get<double>() : fallback;
}
// The error object of an error reply ({"error": {"code", "message", "where"}}), or null.
json errorOf(const Reply& r) { return r.body.is_object() && r.body.contains("error") ? r.body["error"] : json(); }

// kvp-server on a free port with the bartender scene and the store
// sqlite:`store` (and a volume cache of that store's name); `dds_domain` < 0:
// no DDS. `wrapper` goes before the binary on the command line (prlimit
// --fsize=N). The log is fault_server_`name`.log.
class Server {
 public:
  Server(const std::string& name, const std::string& store, int dds_domain,
         const std::vector<std::string>& wrapper = {}) {
    const std::string port_file = kOut + "fault_server_" + name + ".port";
    fs::remove(port_file);
    std::vector<std::string> args = wrapper;
    args.insert(args.end(), {kBin + "kvp-server", "--store", "sqlite:" + store, "--listen", "127.0.0.1:0",
                             "--port-file", port_file, "--scene", kScene, "--model-root", kModels, "--cache-folder",
                             kOut + "fault_volume_cache_" + fs::path(store).stem().string()});
    if (dds_domain >= 0) args.insert(args.end(), {"--dds-domain", std::to_string(dds_domain)});
    process_ = std::make_unique<ChildProcess>(args, kOut + "fault_server_" + name + ".log");
    const auto until = Clock::now() + 20s;
    while (Clock::now() < until && port_ == 0) {
      std::ifstream in(port_file);
      if (!(in >> port_)) port_ = 0;
      if (port_ == 0 && !process_->running()) break;
      std::this_thread::sleep_for(10ms);
    }
    if (port_ == 0) throw std::runtime_error("kvp-server did not listen: " + process_->log());
    client_ = std::make_unique<httplib::Client>("127.0.0.1", port_);
    client_->set_read_timeout(30, 0);
    client_->set_connection_timeout(5, 0);
  }

  Reply call(const std::string& method, const std::string& path, const json& body = nullptr) {
    httplib::Result r = method == "GET"   ? client_->Get(path)
                        : method == "PUT" ? client_->Put(path, body.dump(), "application/json")
                                          : client_->Post(path, body.dump(), "application/json");
    if (!r) return {0, nullptr};
    return {r->status, json::parse(r->body, nullptr, false)};
  }
  bool healthy() { return call("GET", "/v1/health").status == 200; }
  // Waits (up to 30 s) for GET /v1/ready to be 200.
  bool ready() {
    const auto ok = [](const Reply& r) { return r.status == 200; };
    return waitFor("/v1/ready", ok, 30s).status == 200;
  }

  // Waits until GET `path` satisfies `ok`; the last reply.
  template <class F>
  Reply waitFor(const std::string& path, F ok, std::chrono::milliseconds timeout) {
    const auto until = Clock::now() + timeout;
    Reply r;
    while (Clock::now() < until) {
      r = call("GET", path);
      if (ok(r)) return r;
      std::this_thread::sleep_for(20ms);
    }
    return r;
  }

  std::string log() const { return process_->log(); }
  bool running() { return process_->running(); }
  // Waits for it to exit by itself: its exit code, -signal, or -1000 if it did not.
  int waitExit(std::chrono::milliseconds timeout) { return process_->wait(timeout); }
  void kill() { process_->killNow(); }
  int stop() { return process_->stop(); }

 private:
  std::unique_ptr<ChildProcess> process_;
  int port_ = 0;
  std::unique_ptr<httplib::Client> client_;
};

bool ended(const Reply& r) {
  const std::string state = r.status == 200 ? str(r.body, "state") : "";
  return !state.empty() && state != "running" && state != "pending";
}

// Whether robot `name` is in a GET /v1/robots reply and live.
bool live(const Reply& r, const std::string& name) {
  if (r.status != 200 || !r.body.contains("robots")) return false;
  for (const json& robot : r.body["robots"])
    if (str(robot, "robot") == name) return robot.value("live", false);
  return false;
}
bool armsLive(const Reply& r) { return live(r, "arm_left") && live(r, "arm_right"); }

// Whether the trace of `execution` has an entry of `kind` whose `field` matches `pattern`.
bool traced(const json& execution, const std::string& kind, const std::regex& pattern,
            const std::string& field = "text") {
  if (!execution.is_object() || !execution.contains("trace")) return false;
  for (const json& e : execution["trace"])
    if (e.value("kind", "") == kind && std::regex_search(e.value(field, ""), pattern)) return true;
  return false;
}

std::vector<std::string> fakeRobotArgs(int domain, const std::string& speed, const std::vector<std::string>& flags) {
  std::vector<std::string> args{kBin + "kvp-fake-robot", "--scene", kScene, "--dds-domain",
                                std::to_string(domain),  "--speed", speed};
  args.insert(args.end(), flags.begin(), flags.end());
  return args;
}

std::string freshStore(const std::string& name) {
  const std::string store = kOut + "fault_" + name + ".db";
  for (const char* suffix : {"", "-wal", "-shm", ".lock"}) fs::remove(store + suffix);
  return store;
}

// "" once the server is ready with both arms live and `plan_id` is a solved
// plan on the scene; else what is not.
std::string prepare(Server& server, std::string& plan_id) {
  if (!server.ready()) return "kvp-server not ready: " + server.log();
  if (!armsLive(server.waitFor("/v1/robots", armsLive, 20s))) return "robots not live: " + server.log();
  Reply plan = server.call("POST", "/v1/plan", {{"domain", "bartender/domain.kvp"}, {"problem", "scene"}});
  if (plan.status != 200 || str(plan.body, "status") != "solved") return "no plan: " + plan.body.dump();
  plan_id = plan.body["plan_id"];
  return "";
}

// Starts `plan_id` at `speed` and posts the bottles' values (bottle0 and
// bottle2 empty, bottle1 full: the left arm moves first, taking bottle0).
// The execution id, or "" (then `why` says why).
std::string execute(Server& server, const std::string& plan_id, double speed, std::string& why) {
  Reply started = server.call("POST", "/v1/execute", {{"plan_id", plan_id}, {"speed", speed}});
  if (started.status != 202) {
    why = "execute: " + std::to_string(started.status) + " " + started.body.dump();
    return "";
  }
  const std::string id = started.body["execution_id"];
  for (const auto& [bottle, empty] :
       std::map<std::string, bool>{{"bottle0", true}, {"bottle1", false}, {"bottle2", true}}) {
    server.call("POST", "/v1/sense",
                {{"execution_id", id}, {"fluent", "isEmptyBottle(" + bottle + ")"}, {"value", empty}});
  }
  return id;
}

// Waits for execution `id` to end, asking /v1/health on every poll; the last
// reply, and how many health checks went unanswered or were not 200.
struct Ending {
  Reply done;
  int health_misses = 0;
  double seconds = 0;  // from the call until it was seen ended
};
Ending waitEnded(Server& server, const std::string& id, std::chrono::milliseconds timeout) {
  Ending out;
  const auto from = Clock::now();
  const auto until = from + timeout;
  while (Clock::now() < until) {
    out.health_misses += !server.healthy();
    out.done = server.call("GET", "/v1/executions/" + id);
    if (ended(out.done)) break;
    std::this_thread::sleep_for(50ms);
  }
  out.seconds = secondsSince(from);
  return out;
}

void report(const std::string& fault, const Ending& e) {
  std::printf("[fault] %s: state %s, reason \"%s\", seen ended after %.1f s, %d health misses\n", fault.c_str(),
              str(e.done.body, "state").c_str(), str(e.done.body, "reason").c_str(), e.seconds, e.health_misses);
}

// --- 1. the robot process killed mid-trajectory ----------------------------------

TEST(Fault, RobotKilledMidTrajectoryFailsTheExecutionAndANewRobotWorks) {
  const int domain = 160;
  // Real time on both sides: the first trajectory (the left arm to bottle0) takes about 3 s.
  auto robot = std::make_unique<ChildProcess>(fakeRobotArgs(domain, "1", {}), kOut + "fault_robot_killed.log");
  Server server("killed", freshStore("killed"), domain);
  std::string plan_id, why;
  ASSERT_EQ(prepare(server, plan_id), "");
  const std::string id = execute(server, plan_id, 1.0, why);
  ASSERT_FALSE(id.empty()) << why;
  ASSERT_TRUE(robot->waitForLog("trajectory arm_left " + id + "/", 30s)) << robot->log() << server.log();
  robot->killNow();

  Ending e = waitEnded(server, id, 30s);
  report("robot SIGKILLed mid-trajectory", e);
  ASSERT_EQ(str(e.done.body, "state"), "failed") << e.done.body.dump(1) << server.log();
  const std::string reason = str(e.done.body, "reason");
  EXPECT_TRUE(
      std::regex_search(reason, std::regex(R"(robot arm_(left|right): no joint state for [0-9.]+ s \(dropped out\))")))
      << reason;
  // Stops are sent to both arms (no one is there to hear them).
  EXPECT_TRUE(traced(e.done.body, "stop", std::regex("^arm_left$"), "robot")) << e.done.body.dump(1);
  EXPECT_TRUE(traced(e.done.body, "stop", std::regex("^arm_right$"), "robot")) << e.done.body.dump(1);
  EXPECT_EQ(e.health_misses, 0);
  EXPECT_TRUE(server.healthy());
  Reply robots = server.call("GET", "/v1/robots");
  EXPECT_FALSE(live(robots, "arm_left")) << robots.body.dump();
  EXPECT_FALSE(live(robots, "arm_right")) << robots.body.dump();

  // A new robot process (at home, as the next plan expects after a failed execution).
  robot = std::make_unique<ChildProcess>(fakeRobotArgs(domain, "50", {}), kOut + "fault_robot_killed_again.log");
  const auto from = Clock::now();
  ASSERT_TRUE(armsLive(server.waitFor("/v1/robots", armsLive, 30s))) << server.log() << robot->log();
  std::printf("[fault] the new robot process live again after %.1f s\n", secondsSince(from));
  Reply plan = server.call("POST", "/v1/plan", {{"domain", "bartender/domain.kvp"}, {"problem", "scene"}});
  ASSERT_EQ(str(plan.body, "status"), "solved") << plan.body.dump();
  const std::string second = execute(server, plan.body["plan_id"], 1.0, why);
  ASSERT_FALSE(second.empty()) << why;
  Ending again = waitEnded(server, second, 45s);
  report("a new execution on the new robot", again);
  EXPECT_EQ(str(again.done.body, "state"), "succeeded") << again.done.body.dump(1) << server.log() << robot->log();
  EXPECT_EQ(again.health_misses, 0);
}

// --- 2. robot faults at the server level ------------------------------------------

struct RobotFaultRun {
  Ending ending;
  std::string robot_log, logs;
};

// The fake robot with `flags` (real time) and kvp-server on `domain`; the
// plan executed at speed 1 until it ends, then until the robot has logged
// the stop of each of `stopped`.
RobotFaultRun runWithRobotFault(const std::string& name, int domain, const std::vector<std::string>& flags,
                                const std::vector<std::string>& stopped) {
  RobotFaultRun out;
  ChildProcess robot(fakeRobotArgs(domain, "1", flags), kOut + "fault_robot_" + name + ".log");
  Server server(name, freshStore(name), domain);
  std::string plan_id, why;
  if (why = prepare(server, plan_id); !why.empty()) {
    out.logs = why + robot.log();
    return out;
  }
  const std::string id = execute(server, plan_id, 1.0, why);
  if (id.empty()) {
    out.logs = why;
    return out;
  }
  out.ending = waitEnded(server, id, 40s);
  for (const std::string& r : stopped) robot.waitForLog("stop " + r + " " + id + "/stop/", 5s);
  if (!ended(out.ending.done)) {
    out.logs = server.log() + robot.log();
    return out;
  }
  out.ending.health_misses += !server.healthy();
  out.robot_log = robot.log();
  out.logs = server.log() + out.robot_log;
  return out;
}

std::string reasonOf(const RobotFaultRun& run) { return str(run.ending.done.body, "reason"); }

TEST(Fault, AStalledRobotFailsTheExecutionAndBothArmsAreStopped) {
  // The left arm stops moving 0.3 s into each motion and goes on reporting EXECUTING.
  const RobotFaultRun run =
      runWithRobotFault("stall", 161, {"--stall-after", "0.3", "--fault-robot", "arm_left"}, {"arm_left", "arm_right"});
  report("robot stalls", run.ending);
  ASSERT_EQ(str(run.ending.done.body, "state"), "failed") << run.ending.done.body.dump(1) << run.logs;
  EXPECT_TRUE(
      std::regex_search(reasonOf(run), std::regex(R"(robot arm_left: no SUCCEEDED for x\d+/\S+ within [0-9.]+ s)")))
      << reasonOf(run);
  const std::string id = str(run.ending.done.body, "execution_id");
  EXPECT_NE(run.robot_log.find("stop arm_left " + id + "/stop/"), std::string::npos) << run.robot_log;
  EXPECT_NE(run.robot_log.find("stop arm_right " + id + "/stop/"), std::string::npos) << run.robot_log;
  EXPECT_EQ(run.ending.health_misses, 0);
}

TEST(Fault, ARobotDroppingOutFailsTheExecutionAndTheOtherArmIsStopped) {
  // 0.3 s after its first trajectory the left arm publishes nothing more and ignores commands.
  const RobotFaultRun run =
      runWithRobotFault("drop", 162, {"--drop-after", "0.3", "--fault-robot", "arm_left"}, {"arm_right"});
  report("robot drops out", run.ending);
  ASSERT_EQ(str(run.ending.done.body, "state"), "failed") << run.ending.done.body.dump(1) << run.logs;
  EXPECT_TRUE(
      std::regex_search(reasonOf(run), std::regex(R"(robot arm_left: no joint state for [0-9.]+ s \(dropped out\))")))
      << reasonOf(run);
  const std::string id = str(run.ending.done.body, "execution_id");
  EXPECT_NE(run.robot_log.find("stop arm_right " + id + "/stop/"), std::string::npos) << run.robot_log;
  // The dropped arm is sent one too (it does not listen any more).
  EXPECT_TRUE(traced(run.ending.done.body, "stop", std::regex("^arm_left$"), "robot")) << run.ending.done.body.dump(1);
  EXPECT_EQ(run.robot_log.find("stop arm_left"), std::string::npos) << run.robot_log;
  EXPECT_EQ(run.ending.health_misses, 0);
}

TEST(Fault, ARejectedTrajectoryFailsTheExecutionAndBothArmsAreStopped) {
  // (server_e2e_test's KvpctlExecuteOfAFailingExecutionExitsOne checks the
  // reason through kvpctl; here: the stops and health.) Both arms move at
  // once, so which arm's first trajectory comes first is a matter of timing:
  // the fault is the left arm's.
  const RobotFaultRun run =
      runWithRobotFault("reject", 163, {"--reject", "1", "--fault-robot", "arm_left"}, {"arm_left", "arm_right"});
  report("robot rejects", run.ending);
  ASSERT_EQ(str(run.ending.done.body, "state"), "failed") << run.ending.done.body.dump(1) << run.logs;
  EXPECT_TRUE(std::regex_search(
      reasonOf(run), std::regex(R"(robot arm_left: trajectory x\d+/\S+ REJECTED: fault injection: --reject 1)")))
      << reasonOf(run);
  const std::string id = str(run.ending.done.body, "execution_id");
  EXPECT_NE(run.robot_log.find("stop arm_left " + id + "/stop/"), std::string::npos) << run.robot_log;
  EXPECT_NE(run.robot_log.find("stop arm_right " + id + "/stop/"), std::string::npos) << run.robot_log;
  EXPECT_EQ(run.ending.health_misses, 0);
}

// --- 3. vision silent ---------------------------------------------------------------

TEST(Fault, SilentVisionFailsTheExecutionAtTheSenseTimeoutUnlessAValueIsPosted) {
  // docs/dds.md: an unanswered sense request is sent again (same id) every
  // second until the sense timeout (ExecutionOptions::sense_timeout, 10 s;
  // the server keeps the default); POST /v1/sense answers it meanwhile. No
  // vision runs: a reader here only counts the requests.
  const int domain = 164;
  std::mutex mutex;
  std::map<std::string, int> requests;  // request id -> times sent
  dds::Participant participant(domain, "kvp-fault-observer");
  dds::Reader<dds::SenseRequest> sense_requests(participant, [&](const dds::SenseRequest& r) {
    std::lock_guard lock(mutex);
    ++requests[r.request_id];
  });
  auto sent = [&](const std::string& prefix) {
    std::lock_guard lock(mutex);
    int most = 0;
    for (const auto& [id, n] : requests)
      if (id.rfind(prefix, 0) == 0) most = std::max(most, n);
    return most;
  };
  ChildProcess robot(fakeRobotArgs(domain, "50", {}), kOut + "fault_robot_sense.log");
  Server server("sense", freshStore("sense"), domain);
  std::string plan_id;
  ASSERT_EQ(prepare(server, plan_id), "");

  // Nothing answers: the execution waits, then fails naming the fluent.
  Reply started = server.call("POST", "/v1/execute", {{"plan_id", plan_id}});
  ASSERT_EQ(started.status, 202) << started.body.dump();
  const std::string id = started.body["execution_id"];
  Reply waiting = server.waitFor(
      "/v1/executions/" + id,
      [](const Reply& r) { return ended(r) || traced(r.body, "sense request", std::regex(".")); }, 10s);
  EXPECT_EQ(str(waiting.body, "state"), "running") << waiting.body.dump(1);
  Ending e = waitEnded(server, id, 40s);
  report("vision silent, nothing posted", e);
  ASSERT_EQ(str(e.done.body, "state"), "failed") << e.done.body.dump(1) << server.log();
  const std::string reason = str(e.done.body, "reason");
  EXPECT_TRUE(std::regex_search(reason, std::regex(R"(^senseIfEmpty\(bottle\d, \w+, camera\): no value for )"
                                                   R"(isEmptyBottle\(bottle\d\) within 10 s$)")))
      << reason;
  EXPECT_GE(num(e.done.body, "duration"), 10.0) << e.done.body.dump(1);
  EXPECT_GE(sent(id + "/sense/"), 5) << "the request was not repeated every second";
  EXPECT_TRUE(robot.waitForLog("stop arm_left " + id + "/stop/", 5s)) << robot.log();
  EXPECT_TRUE(robot.waitForLog("stop arm_right " + id + "/stop/", 5s)) << robot.log();
  EXPECT_EQ(e.health_misses, 0);
  // Ended: a value posted now is a conflict.
  EXPECT_EQ(
      server.call("POST", "/v1/sense", {{"execution_id", id}, {"fluent", "isEmptyBottle(bottle0)"}, {"value", true}})
          .status,
      409);

  // Again, and once the request has been sent twice (the walk has waited a
  // second), a person posts the values: the execution goes on and succeeds.
  started = server.call("POST", "/v1/execute", {{"plan_id", plan_id}});
  ASSERT_EQ(started.status, 202) << started.body.dump();
  const std::string second = started.body["execution_id"];
  const auto until = Clock::now() + 20s;
  while (Clock::now() < until && sent(second + "/sense/") < 2) std::this_thread::sleep_for(20ms);
  ASSERT_GE(sent(second + "/sense/"), 2) << server.log();
  EXPECT_EQ(str(server.call("GET", "/v1/executions/" + second).body, "state"), "running");
  for (const auto& [bottle, empty] :
       std::map<std::string, bool>{{"bottle0", true}, {"bottle1", false}, {"bottle2", false}}) {
    Reply r = server.call("POST", "/v1/sense",
                          {{"execution_id", second}, {"fluent", "isEmptyBottle(" + bottle + ")"}, {"value", empty}});
    EXPECT_EQ(r.status, 202) << r.body.dump();
  }
  Ending posted = waitEnded(server, second, 40s);
  report("vision silent, values posted while it waits", posted);
  EXPECT_EQ(str(posted.done.body, "state"), "succeeded") << posted.done.body.dump(1) << server.log();
  EXPECT_TRUE(traced(posted.done.body, "sensed", std::regex("^injected$"), "source")) << posted.done.body.dump(1);
}

// --- 4. the store cannot write --------------------------------------------------------

// A GET /v1/scene version, or -1.
long sceneVersion(Server& server) {
  Reply r = server.call("GET", "/v1/scene");
  return r.status == 200 ? static_cast<long>(num(r.body, "version", -1)) : -1L;
}

json sceneDocument(Server& server) { return server.call("GET", "/v1/scene").body["scene"]; }

// A store with a plan and one scene edit, the server stopped; the plan's GET answer.
json seedStore(const std::string& name, const std::string& store) {
  Server server(name + "_seed", store, -1);
  if (!server.ready()) throw std::runtime_error("not ready: " + server.log());
  Reply plan = server.call("POST", "/v1/plan", {{"domain", "bartender/domain.kvp"}, {"problem", "scene"}});
  if (str(plan.body, "status") != "solved") throw std::runtime_error("no plan: " + plan.body.dump());
  if (server.call("PUT", "/v1/scene", sceneDocument(server)).status != 200)
    throw std::runtime_error("PUT /v1/scene: " + server.log());
  Reply stored = server.call("GET", "/v1/plans/" + str(plan.body, "plan_id"));
  if (server.stop() != 0) throw std::runtime_error("kvp-server did not stop cleanly: " + server.log());
  return stored.body;
}

// "ok" or what PRAGMA integrity_check says.
std::string integrity(const std::string& path) {
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) {
    std::string why = db ? sqlite3_errmsg(db) : "cannot open";
    sqlite3_close(db);
    return why;
  }
  std::string out;
  sqlite3_exec(
      db, "PRAGMA integrity_check",
      [](void* text, int n, char** values, char**) {
        for (int i = 0; i < n; ++i) *static_cast<std::string*>(text) += values[i] ? values[i] : "";
        return 0;
      },
      &out, nullptr);
  sqlite3_close(db);
  return out;
}

// Write requests against a store that cannot write: each a 503 with the
// store's error, nothing changed, reads and health still answered.
void expectWritesRefused(Server& server, const std::string& plan_id, long version) {
  Reply put = server.call("PUT", "/v1/scene", sceneDocument(server));
  EXPECT_EQ(put.status, 503) << put.body.dump();
  EXPECT_EQ(str(errorOf(put), "code"), "unavailable") << put.body.dump();
  EXPECT_EQ(str(errorOf(put), "message").rfind("the store: ", 0), 0u) << put.body.dump();
  Reply plan = server.call("POST", "/v1/plan", {{"domain", "bartender/domain.kvp"}, {"problem", "scene"}});
  EXPECT_EQ(plan.status, 503) << plan.body.dump();
  EXPECT_EQ(str(errorOf(plan), "code"), "unavailable") << plan.body.dump();
  Reply added = server.call("POST", "/v1/scene/objects", {{"name", "bottle9"}, {"type", "bottle"}, {"at", "handoff"}});
  EXPECT_EQ(added.status, 503) << added.body.dump();
  EXPECT_EQ(sceneVersion(server), version);
  EXPECT_TRUE(server.healthy());
  EXPECT_EQ(server.call("GET", "/v1/ready").status, 200);
  EXPECT_EQ(str(server.call("GET", "/v1/plans/" + plan_id).body, "status"), "solved");
  std::printf("[fault] store cannot write: PUT /v1/scene %d %s; POST /v1/plan %d; POST /v1/scene/objects %d\n",
              put.status, put.body.dump().c_str(), plan.status, added.status);
}

// After the fault, without it: the store opens, the plan of before answers,
// the scene is the last version written, and writes work again.
void expectStoreIntact(const std::string& name, const std::string& store, const json& seeded, long version) {
  {
    Server server(name + "_after", store, -1);
    ASSERT_TRUE(server.ready()) << server.log();
    EXPECT_EQ(server.call("GET", "/v1/plans/" + seeded["plan_id"].get<std::string>()).body, seeded);
    EXPECT_EQ(sceneVersion(server), version);
    Reply plan = server.call("POST", "/v1/plan", {{"domain", "bartender/domain.kvp"}, {"problem", "scene"}});
    EXPECT_EQ(str(plan.body, "status"), "solved") << plan.body.dump();
    EXPECT_EQ(server.call("PUT", "/v1/scene", sceneDocument(server)).status, 200);
    EXPECT_EQ(server.stop(), 0) << server.log();
  }
  EXPECT_EQ(integrity(store), "ok");
}

// The argv that runs a program with files limited to `bytes` (RLIMIT_FSIZE);
// empty without prlimit(1).
std::vector<std::string> fileSizeLimit(std::uint64_t bytes) {
  for (const char* p : {"/usr/bin/prlimit", "/bin/prlimit"})
    if (::access(p, X_OK) == 0) return {p, "--fsize=" + std::to_string(bytes)};
  return {};
}

// PUT /v1/scene until one is refused (at most `tries`); the first refusal
// and the version of the last accepted one.
std::pair<Reply, long> fillStore(Server& server, int tries) {
  const json doc = sceneDocument(server);
  long version = sceneVersion(server);
  for (int i = 0; i < tries; ++i) {
    Reply r = server.call("PUT", "/v1/scene", doc);
    if (r.status != 200) return {r, version};
    version = static_cast<long>(num(r.body, "version", static_cast<double>(version)));
  }
  return {Reply{200, nullptr}, version};
}

constexpr std::uint64_t kFileLimit = 160 * 1024;  // bytes: above the seeded store, below 40 scene versions

TEST(Fault, AFileSizeLimitReachedByTheStoreIsA503NotACrash) {
  // As a service manager's LimitFSIZE= (or ulimit -f) would start it:
  // SIGXFSZ at its default action, which terminates the process, as the
  // server inherits it from here. kvp-server must ignore SIGXFSZ so that the
  // write fails with EFBIG and the request gets its 503.
  std::vector<std::string> limit = fileSizeLimit(kFileLimit);
  if (limit.empty()) GTEST_SKIP() << "no prlimit(1) to set RLIMIT_FSIZE";
  ASSERT_NE(std::signal(SIGXFSZ, SIG_DFL), SIG_ERR);
  const std::string store = freshStore("fsize_default");
  const json seeded = seedStore("fsize_default", store);
  long version = 0;
  {
    Server server("fsize_default", store, -1, limit);
    ASSERT_TRUE(server.ready()) << server.log();
    auto [refused, last] = fillStore(server, 100);
    version = last;
    if (refused.status == 0) {
      const int status = server.waitExit(5s);
      ADD_FAILURE() << "kvp-server stopped answering at a store write past RLIMIT_FSIZE; exit status " << status
                    << (status == -SIGXFSZ ? " (killed by SIGXFSZ: it does not ignore the signal)" : "")
                    << "; its log:\n"
                    << server.log();
    } else {
      EXPECT_EQ(refused.status, 503) << refused.body.dump();
      expectWritesRefused(server, seeded["plan_id"], version);
      server.kill();
    }
  }
  // Either way, the store survives.
  expectStoreIntact("fsize_default", store, seeded, version);
}

TEST(Fault, AFullStoreAnswers503AndOpensIntactAfterACrash) {
  // The write errors themselves: SIGXFSZ ignored (inherited), so a write
  // past the limit fails with EFBIG as on a full disk. Then SIGKILL, and a
  // start without the limit.
  std::vector<std::string> limit = fileSizeLimit(kFileLimit);
  if (limit.empty()) GTEST_SKIP() << "no prlimit(1) to set RLIMIT_FSIZE";
  const std::string store = freshStore("fsize");
  const json seeded = seedStore("fsize", store);
  long version = 0;
  {
    ASSERT_NE(std::signal(SIGXFSZ, SIG_IGN), SIG_ERR);
    Server server("fsize", store, -1, limit);
    std::signal(SIGXFSZ, SIG_DFL);
    ASSERT_TRUE(server.ready()) << server.log();
    auto [refused, last] = fillStore(server, 100);
    version = last;
    ASSERT_TRUE(server.running()) << server.log();
    ASSERT_EQ(refused.status, 503) << "no write refused below " << kFileLimit << " bytes: " << server.log();
    EXPECT_EQ(str(errorOf(refused), "code"), "unavailable") << refused.body.dump();
    expectWritesRefused(server, seeded["plan_id"], version);
    std::printf("[fault] store file size limit %llu bytes: scene versions accepted up to %ld\n",
                static_cast<unsigned long long>(kFileLimit), version);
    server.kill();
  }
  EXPECT_EQ(integrity(store), "ok");
  expectStoreIntact("fsize", store, seeded, version);
}

// chattr +i / -i (FS_IOC_SETFLAGS). False when the file system or the
// capabilities do not allow it.
bool setImmutable(const std::string& path, bool on) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return false;
  int flags = 0;
  bool ok = ::ioctl(fd, FS_IOC_GETFLAGS, &flags) == 0;
  if (ok) {
    flags = on ? (flags | FS_IMMUTABLE_FL) : (flags & ~FS_IMMUTABLE_FL);
    ok = ::ioctl(fd, FS_IOC_SETFLAGS, &flags) == 0;
  }
  ::close(fd);
  return ok;
}

TEST(Fault, AReadOnlyStoreAnswers503AndServesWhatItHas) {
  // Root ignores file permissions: the file is made immutable instead.
  const std::string store = kOut + "fault_readonly.db";
  setImmutable(store, false);  // a run that died before undoing it
  freshStore("readonly");
  const json seeded = seedStore("readonly", store);
  if (!setImmutable(store, true))
    GTEST_SKIP() << "cannot make " << store << " immutable (chattr +i): " << std::strerror(errno);
  struct Undo {
    std::string path;
    ~Undo() { setImmutable(path, false); }
  } undo{store};
  long version = 0;
  {
    Server server("readonly", store, -1);
    ASSERT_TRUE(server.ready()) << server.log();
    version = sceneVersion(server);
    // A server that had just started answers p1 from the store itself.
    EXPECT_EQ(server.call("GET", "/v1/plans/" + seeded["plan_id"].get<std::string>()).body, seeded);
    Reply put = server.call("PUT", "/v1/scene", sceneDocument(server));
    EXPECT_NE(str(errorOf(put), "message").find("readonly"), std::string::npos) << put.body.dump();
    expectWritesRefused(server, seeded["plan_id"], version);
    EXPECT_EQ(server.stop(), 0) << server.log();
  }
  ASSERT_TRUE(setImmutable(store, false));
  expectStoreIntact("readonly", store, seeded, version);
}

// --- 5. a DDS flood -----------------------------------------------------------------

// `participants` DDS participants, each publishing JointState for `names`
// robots no scene has, every `period`, until the object goes.
class StateFlood {
 public:
  StateFlood(int domain, int participants, int names, std::chrono::milliseconds period) {
    for (int p = 0; p < participants; ++p) {
      participants_.push_back(std::make_unique<dds::Participant>(domain, "kvp-fault-flood-" + std::to_string(p)));
      writers_.push_back(std::make_unique<dds::Writer<dds::JointState>>(*participants_.back()));
    }
    thread_ = std::thread([this, names, period] {
      auto next = Clock::now();
      while (!stop_.load()) {
        for (std::size_t p = 0; p < writers_.size(); ++p) {
          for (int i = 0; i < names; ++i) {
            dds::JointState s{"flood_" + std::to_string(p) + "_" + std::to_string(i),
                              {"j0", "j1", "j2", "j3", "j4", "j5"},
                              {0.0, -1.5, 1.5, 0.0, 0.0, 0.0},
                              {},
                              dds::nowNs()};
            try {
              writers_[p]->write(s);
              ++written_;
            } catch (const std::exception&) {
              ++refused_;
            }
          }
        }
        next += period;
        std::this_thread::sleep_until(next);
      }
    });
  }
  ~StateFlood() {
    stop_.store(true);
    thread_.join();
  }
  long written() const { return written_.load(); }
  long refused() const { return refused_.load(); }

 private:
  std::vector<std::unique_ptr<dds::Participant>> participants_;
  std::vector<std::unique_ptr<dds::Writer<dds::JointState>>> writers_;  // destroyed before their participants
  std::atomic<bool> stop_{false};
  std::atomic<long> written_{0}, refused_{0};
  std::thread thread_;
};

TEST(Fault, AFloodOfUnknownRobotsLeavesTheServerHealthyAndTheRealRobotWorking) {
  const int domain = 165;
  // Robot speed 5: the execution runs for some seconds under the flood.
  ChildProcess robot(fakeRobotArgs(domain, "5", {}), kOut + "fault_robot_flood.log");
  Server server("flood", freshStore("flood"), domain);
  std::string plan_id, why;
  ASSERT_EQ(prepare(server, plan_id), "");
  // 20 participants x 20 names at 20 Hz: 400 robots, 8000 samples/s (the
  // server tracks 64 robots, DdsBridge::kMaxRobots, and counts the rest).
  const auto from = Clock::now();
  auto flood = std::make_unique<StateFlood>(domain, 20, 20, 50ms);
  std::printf("[fault] flood: 20 participants made in %.1f s\n", secondsSince(from));
  Reply knowledge = server.waitFor(
      "/v1/knowledge", [](const Reply& r) { return r.status == 200 && num(r.body, "dropped_samples") > 0; }, 30s);
  EXPECT_GT(num(knowledge.body, "dropped_samples"), 0) << knowledge.body.dump() << server.log();
  Reply robots = server.call("GET", "/v1/robots");
  EXPECT_TRUE(armsLive(robots));
  std::printf("[fault] flood: %zu robots tracked, %.0f dropped samples, /v1/robots %zu bytes\n",
              robots.body.is_object() ? robots.body.value("robots", json::array()).size() : 0,
              num(knowledge.body, "dropped_samples"), robots.body.dump().size());

  const std::string id = execute(server, plan_id, 1.0, why);
  ASSERT_FALSE(id.empty()) << why;
  int not_live = 0;
  Ending e;
  const auto until = Clock::now() + 50s;
  const auto started = Clock::now();
  while (Clock::now() < until) {
    e.health_misses += !server.healthy();
    not_live += !armsLive(server.call("GET", "/v1/robots"));
    e.done = server.call("GET", "/v1/executions/" + id);
    if (ended(e.done)) break;
    std::this_thread::sleep_for(50ms);
  }
  e.seconds = secondsSince(started);
  const long written = flood->written(), refused = flood->refused();
  knowledge = server.call("GET", "/v1/knowledge");
  flood.reset();
  report("flood of 400 unknown robots", e);
  std::printf(
      "[fault] flood: %ld samples written (%ld refused by the writers), %.0f dropped by the server, arms not "
      "live in %d polls\n",
      written, refused, num(knowledge.body, "dropped_samples"), not_live);
  EXPECT_EQ(str(e.done.body, "state"), "succeeded") << e.done.body.dump(1) << server.log();
  EXPECT_EQ(e.health_misses, 0);
  EXPECT_EQ(not_live, 0);
  EXPECT_TRUE(server.healthy());
  EXPECT_NE(server.log().find("DDS: dropped state of robot 'flood_"), std::string::npos) << server.log();
}

}  // namespace
}  // namespace kvp::e2e
