// Service tests: the real kvp-server binary, driven through libkvpclient and
// through raw HTTP. Each test starts its own server (ctest runs every test
// in its own process); only the scene tests load the bartender scene.

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <httplib.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <yaml-cpp/yaml.h>

#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <set>
#include <thread>
#include <tuple>

#include "kvp_client.h"
#include "server_process.h"
#include "slow_plan.h"

namespace kvp::test {
namespace {

namespace fs = std::filesystem;
using client::ApiError;
using client::Client;
using client::PlanRequest;
using nlohmann::json;

const std::string kToken = "service-test-token";

std::string bartender(const std::string& file) {
  return readFile(sourcePath("models/domains/bartender-symbolic/" + file));
}

PlanRequest slowPlan(std::int64_t timeout_ms, bool wait) {
  PlanRequest r;
  r.domain = kSlowDomain;
  r.problem = slowProblem();
  r.timeout_ms = timeout_ms;
  r.wait = wait;
  return r;
}

class ServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = freshDir(::testing::UnitTest::GetInstance()->current_test_info()->name());
    // A second model root with a symbolic link that leads out of it.
    root2_ = dir_ / "root2";
    fs::create_directories(root2_ / "domains" / "lights2");
    fs::copy_file(sourcePath("models/domains/lights/domain.kvp"), root2_ / "domains" / "lights2" / "domain.kvp");
    fs::create_directory_symlink("/etc", root2_ / "escape");
    std::ofstream(dir_ / "token") << kToken << "\n";
    std::vector<std::string> args{"--model-root", sourcePath("models"),      "--model-root", root2_.string(),
                                  "--token-file", (dir_ / "token").string(), "--log-level",  "warn"};
    for (const auto& a : extraArgs()) args.push_back(a);
    server_ = std::make_unique<ServerProcess>(args, dir_);
  }
  void TearDown() override {
    server_.reset();
    std::error_code ec;
    if (!::getenv("KVP_KEEP")) fs::remove_all(dir_, ec);  // KVP_KEEP=1: keep the folder and its server.log
  }
  virtual std::vector<std::string> extraArgs() const { return {}; }

  Client client(const std::string& token = kToken) {
    client::ClientOptions o;
    o.token = token;
    o.timeout_s = 60;
    return Client(server_->url(), o);
  }
  httplib::Client raw() {
    httplib::Client c("127.0.0.1", server_->port());
    c.set_bearer_token_auth(kToken.c_str());
    c.set_read_timeout(30, 0);
    return c;
  }
  // Runs kvpctl against the server; its exit code, its output in dir_/out.
  int kvpctl(const std::string& args, const std::string& token = kToken) {
    std::string cmd = std::string(KVPCTL_BIN) + " --server " + server_->url() + " --token " + token + " " + args +
                      " > " + (dir_ / "out").string() + " 2>&1";
    int rc = std::system(cmd.c_str());
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  }
  std::string kvpctlOutput() const { return readFile((dir_ / "out").string()); }
  void expectHealthy() {
    auto c = client();
    EXPECT_EQ(c.health().value("status", ""), "ok") << "the server stopped serving";
  }
  // A raw reply's error JSON: code and where.path.
  static std::pair<std::string, std::string> errorOf(const std::string& body) {
    json j = json::parse(body, nullptr, false);
    if (!j.is_object() || !j.contains("error")) return {"(no error JSON: " + body.substr(0, 80) + ")", ""};
    const json& e = j["error"];
    EXPECT_TRUE(e.contains("message") && e["message"].is_string() && !e["message"].get<std::string>().empty());
    EXPECT_TRUE(e.contains("where"));
    std::string path = e["where"].is_object() ? e["where"].value("path", "") : "";
    return {e.value("code", ""), path};
  }

  fs::path dir_, root2_;
  std::unique_ptr<ServerProcess> server_;
};

// --- health, version, metrics -------------------------------------------------

TEST_F(ServiceTest, HealthReadyVersionMetrics) {
  auto c = client();
  EXPECT_EQ(c.health()["status"], "ok");
  json ready = c.ready();
  EXPECT_TRUE(ready["ready"].get<bool>());
  EXPECT_TRUE(ready["scene"].is_null());
  json v = c.version();
  EXPECT_EQ(v["api"], "v1");
  EXPECT_FALSE(v["version"].get<std::string>().empty());
  std::string m = c.metrics();
  EXPECT_NE(m.find("# TYPE kvp_http_requests_total counter"), std::string::npos) << m;
  EXPECT_NE(m.find("kvp_http_requests_total{route=\"/v1/health\",method=\"GET\",status=\"200\"} 1"), std::string::npos)
      << m;
  EXPECT_NE(m.find("kvp_http_request_duration_seconds_bucket{route=\"/v1/version\",method=\"GET\",le=\"+Inf\"} 1"),
            std::string::npos)
      << m;
  EXPECT_NE(m.find("kvp_plans_in_flight 0"), std::string::npos);
}

TEST_F(ServiceTest, HealthAndReadyNeedNoTokenTheRestDoes) {
  auto anonymous = client("");
  EXPECT_EQ(anonymous.health()["status"], "ok");
  EXPECT_TRUE(anonymous.ready()["ready"].get<bool>());
  for (const std::string& token : {std::string(), std::string("wrong-token"), kToken + "x"}) {
    auto c = client(token);
    try {
      c.version();
      ADD_FAILURE() << "no 401 for token '" << token << "'";
    } catch (const ApiError& e) {
      EXPECT_EQ(e.status(), 401);
      EXPECT_EQ(e.code(), "unauthorized");
    }
  }
  auto r = raw();
  httplib::Headers basic{{"Authorization", "Basic dXNlcjpwYXNz"}};
  httplib::Client plain("127.0.0.1", server_->port());
  auto res = plain.Get("/metrics", basic);
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 401);
  EXPECT_EQ(res->get_header_value("WWW-Authenticate").rfind("Bearer", 0), 0u);
  expectHealthy();
}

// --- plans --------------------------------------------------------------------

TEST_F(ServiceTest, PlanWithDomainAndProblemText) {
  auto c = client();
  PlanRequest r;
  r.domain = bartender("domain.kvp");
  r.problem = bartender("p02.kvp");
  r.search = "bfs";
  auto reply = c.plan(r);
  EXPECT_EQ(reply.state, "done");
  ASSERT_EQ(reply.status, "solved") << reply.body.dump();
  EXPECT_FALSE(reply.plan_id.empty());
  EXPECT_TRUE(reply.body["plan"]["nodes"].is_array());
  EXPECT_EQ(reply.body["stats"]["depth"], 8);  // models/domains/expected.json: bfs_depth
  EXPECT_TRUE(reply.body["stats"]["timing"].contains("planning"));
  // The same plan, again, in each format.
  auto again = c.getPlan(reply.plan_id);
  EXPECT_EQ(again.body["plan"], reply.body["plan"]);
  std::string text = c.getPlanText(reply.plan_id, "text");
  EXPECT_NE(text.find("senseIfEmpty("), std::string::npos) << text;
  EXPECT_NE(text.find("branch isEmptyBottle"), std::string::npos) << text;
  std::string dot = c.getPlanText(reply.plan_id, "dot");
  EXPECT_EQ(dot.rfind("digraph", 0), 0u) << dot;
}

// "anytime_ms": rounds after the first plan for a shorter longest branch
// (unix p02: dfs's 11 steps become fewer), reported in stats.anytime.
TEST_F(ServiceTest, AnAnytimePlanHasAShorterLongestBranch) {
  httplib::Client c = raw();
  const json request{{"domain", "domains/unix/domain.kvp"},
                     {"problem", "domains/unix/p02.kvp"},
                     {"search", "dfs"},
                     {"anytime_ms", 20000}};
  httplib::Result r = c.Post("/v1/plan", request.dump(), "application/json");
  ASSERT_TRUE(r && r->status == 200) << (r ? r->body : "no answer");
  const json body = json::parse(r->body);
  ASSERT_EQ(body["status"], "solved");
  ASSERT_TRUE(body["stats"].contains("anytime")) << body["stats"].dump();
  EXPECT_EQ(body["stats"]["anytime"]["depth_before"], 11);
  EXPECT_LT(body["stats"]["depth"].get<int>(), 11);
  for (const json& bad : {json(-1), json("fast"), json(1e12)}) {
    json wrong = request;
    wrong["anytime_ms"] = bad;
    httplib::Result e = c.Post("/v1/plan", wrong.dump(), "application/json");
    ASSERT_TRUE(e);
    EXPECT_EQ(e->status, 400) << bad.dump();
    EXPECT_EQ(json::parse(e->body)["error"]["where"]["path"], "anytime_ms") << e->body;
  }
}

TEST_F(ServiceTest, PlanWithDomainByNameAndPathAndGoal) {
  auto c = client();
  PlanRequest r;
  r.domain = "bartender-symbolic";
  r.problem = "domains/bartender-symbolic/p01.kvp";
  EXPECT_EQ(c.plan(r).status, "solved");
  // A domain name found in the second model root; the goal is the request's.
  PlanRequest lights;
  lights.domain = "lights2";
  lights.problem = "problem q for lights\n\nobjects:\n  hall: lamp\n";
  lights.goal = "K(on(hall))";
  auto reply = c.plan(lights);
  ASSERT_EQ(reply.status, "solved") << reply.body.dump();
  EXPECT_NE(c.getPlanText(reply.plan_id).find("toggle(hall)"), std::string::npos);
  // A name means one domain: one both under domains/ and beside a scene is refused.
  fs::create_directories(root2_ / "domains" / "twice");
  fs::create_directories(root2_ / "twice");
  fs::copy_file(sourcePath("models/domains/lights/domain.kvp"), root2_ / "domains" / "twice" / "domain.kvp");
  fs::copy_file(sourcePath("models/domains/lights/domain.kvp"), root2_ / "twice" / "domain.kvp");
  PlanRequest twice = lights;
  twice.domain = "twice";
  auto [status, body] = c.raw("POST", "/v1/plan", twice.toJson().dump());
  EXPECT_EQ(status, 400) << body;
  EXPECT_NE(body.find("ambiguous"), std::string::npos) << body;
  // A domain name whose file links out of the model root is refused.
  fs::create_directories(root2_ / "domains" / "outside");
  fs::create_symlink("/etc/passwd", root2_ / "domains" / "outside" / "domain.kvp");
  PlanRequest outside = lights;
  outside.domain = "outside";
  std::tie(status, body) = c.raw("POST", "/v1/plan", outside.toJson().dump());
  EXPECT_EQ(status, 403) << body;
  EXPECT_EQ(body.find("root:"), std::string::npos) << "quotes the file it must not read: " << body;
  // Unsolvable is an outcome, not an error.
  PlanRequest safe;
  safe.domain = readFile(sourcePath("models/domains/safe/domain.kvp"));
  safe.problem = readFile(sourcePath("models/domains/safe/p03.kvp"));
  EXPECT_EQ(c.plan(safe).status, "unsolvable");
}

TEST_F(ServiceTest, PlanWithoutWaitRunsOnTheWorkers) {
  auto c = client();
  PlanRequest r;
  r.domain = bartender("domain.kvp");
  r.problem = bartender("p03.kvp");
  r.wait = false;
  auto queued = c.plan(r);
  EXPECT_TRUE(queued.state == "queued" || queued.state == "running" || queued.state == "done") << queued.state;
  auto done = c.waitPlan(queued.plan_id, 30);
  EXPECT_EQ(done.state, "done");
  EXPECT_EQ(done.status, "solved") << done.body.dump();
  auto [status, body] = c.raw("POST", "/v1/plan", r.toJson().dump());
  EXPECT_EQ(status, 202) << body;
}

TEST_F(ServiceTest, ThirtyTwoConcurrentPlans) {
  // p05 is left out: its breadth-first search takes seconds.
  const std::map<int, int> depth{{1, 5}, {2, 8}, {3, 13}, {4, 16}};  // models/domains/expected.json
  std::vector<std::thread> threads;
  std::vector<std::string> failures(32), ids(32);
  for (int i = 0; i < 32; ++i) {
    threads.emplace_back([&, i] {
      try {
        auto c = client();
        int p = 1 + i % 4;
        PlanRequest r;
        r.domain = bartender("domain.kvp");
        r.problem = bartender("p0" + std::to_string(p) + ".kvp");
        r.search = "bfs";
        auto reply = c.plan(r);
        ids[i] = reply.plan_id;
        if (reply.status != "solved") {
          failures[i] = "status " + reply.status;
        } else if (reply.body["stats"]["depth"] != depth.at(p)) {
          failures[i] = "depth " + reply.body["stats"]["depth"].dump();
        }
      } catch (const std::exception& e) {
        failures[i] = e.what();
      }
    });
  }
  for (auto& t : threads) t.join();
  for (int i = 0; i < 32; ++i) EXPECT_EQ(failures[i], "") << "plan " << i;
  EXPECT_EQ(std::set<std::string>(ids.begin(), ids.end()).size(), 32u) << "plan ids are not unique";
  EXPECT_NE(client().metrics().find("kvp_plans_total{status=\"solved\"} 32"), std::string::npos);
}

TEST_F(ServiceTest, CancelALongPlan) {
  auto c = client();
  auto queued = c.plan(slowPlan(60'000, false));
  // Wait until it runs, then cancel.
  auto start = std::chrono::steady_clock::now();
  while (c.getPlan(queued.plan_id).state == "queued") std::this_thread::sleep_for(std::chrono::milliseconds(5));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_EQ(c.getPlan(queued.plan_id).state, "running");
  EXPECT_TRUE(c.cancelPlan(queued.plan_id));
  auto done = c.waitPlan(queued.plan_id, 10);
  EXPECT_EQ(done.state, "done");
  EXPECT_EQ(done.status, "cancelled") << done.body.dump();
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(10));
  EXPECT_FALSE(c.cancelPlan(queued.plan_id)) << "a finished plan cannot be cancelled again";
  expectHealthy();
}

TEST_F(ServiceTest, SceneRoutesWithoutAScene) {
  auto c = client();
  try {
    c.scene();
    ADD_FAILURE() << "GET /v1/scene without a scene";
  } catch (const ApiError& e) {
    EXPECT_EQ(e.status(), 404);
  }
  PlanRequest r;
  r.domain = "bartender";
  r.problem = "scene";
  try {
    c.plan(r);
    ADD_FAILURE() << "a scene plan without a scene";
  } catch (const ApiError& e) {
    EXPECT_TRUE(e.status() == 404 || e.status() == 503) << e.what();
  }
  expectHealthy();
}

// --- bad input ------------------------------------------------------------------

struct BadCase {
  std::string name, method, path, body;
  int status;
  std::string code, where;  // where: the expected where.path ("" = not checked)
};

TEST_F(ServiceTest, BadRequestsGetTheRightErrorAndTheServerKeepsServing) {
  std::string domain = json(bartender("domain.kvp")).dump();
  std::string problem = json(bartender("p01.kvp")).dump();
  std::vector<BadCase> cases{
      {"malformed JSON", "POST", "/v1/plan", "{\"domain\": ", 400, "parse", ""},
      {"not an object", "POST", "/v1/plan", "[1, 2]", 400, "validation", ""},
      {"missing field", "POST", "/v1/plan", "{}", 400, "validation", ""},
      {"wrong type", "POST", "/v1/plan", "{\"domain\": 5}", 400, "validation", "domain"},
      {"unknown field", "POST", "/v1/plan", "{\"domain\": " + domain + ", \"colour\": 1}", 400, "validation", "colour"},
      {"bad search", "POST", "/v1/plan",
       "{\"domain\": " + domain + ", \"problem\": " + problem + ", \"search\": \"dfx\"}", 400, "validation", "search"},
      {"limit over the cap", "POST", "/v1/plan",
       "{\"domain\": " + domain + ", \"problem\": " + problem + ", \"limits\": {\"max_nodes\": 999999999999}}", 400,
       "validation", "limits.max_nodes"},
      {"limit of wrong type", "POST", "/v1/plan",
       "{\"domain\": " + domain + ", \"problem\": " + problem + ", \"limits\": {\"timeout_ms\": \"soon\"}}", 400,
       "validation", "limits.timeout_ms"},
      {"unknown limit", "POST", "/v1/plan", "{\"domain\": " + domain + ", \"limits\": {\"depth\": 3}}", 400,
       "validation", "limits.depth"},
      {"wait not a boolean", "POST", "/v1/plan", "{\"domain\": " + domain + ", \"wait\": \"yes\"}", 400, "validation",
       "wait"},
      {"stay_unless off the scene", "POST", "/v1/plan",
       "{\"domain\": " + domain + ", \"problem\": " + problem + ", \"stay_unless\": \"isEmptyBottle\"}", 400,
       "validation", "stay_unless"},
      {"prior off the scene", "POST", "/v1/plan",
       "{\"domain\": " + domain + ", \"problem\": " + problem + ", \"prior\": {\"isEmptyBottle\": 0.5}}", 400,
       "validation", "prior"},
      {"prior out of range", "POST", "/v1/plan",
       "{\"domain\": " + domain + ", \"problem\": \"scene\", \"prior\": {\"isEmptyBottle\": 1.5}}", 400, "validation",
       "prior.isEmptyBottle"},
      {"domain syntax error", "POST", "/v1/plan",
       R"({"domain": "domain d\ntype t\naction a(\n", "problem": "problem p for d\n"})", 400, "parse", "domain"},
      {"extern without table", "POST", "/v1/plan",
       "{\"domain\": " + domain + ", \"problem\": \"problem p for bartender-symbolic\\n\\nobjects:\\n  b: bottle\\n\"}",
       400, "validation", "problem"},
      {"unknown domain name", "POST", "/v1/plan", R"({"domain": "nosuchdomain", "problem": "x y"})", 404, "not_found",
       "domain"},
      {"traversal in domain", "POST", "/v1/plan", R"({"domain": "domains/../../../../etc/passwd"})", 403, "forbidden",
       "domain"},
      {"absolute domain path", "POST", "/v1/plan", R"({"domain": "/etc/passwd"})", 403, "forbidden", "domain"},
      {"symlink escape", "POST", "/v1/plan", R"({"domain": "escape/passwd"})", 403, "forbidden", "domain"},
      {"traversal in problem", "POST", "/v1/plan", "{\"domain\": " + domain + ", \"problem\": \"../../etc/hosts\"}",
       403, "forbidden", "problem"},
      {"unknown plan", "GET", "/v1/plans/p999999", "", 404, "not_found", "id"},
      {"bad plan format", "GET", "/v1/plans/p1?format=pdf", "", 404, "not_found", ""},
      {"unknown route", "GET", "/v1/nothing", "", 404, "not_found", ""},
      {"unknown nested route", "GET", "/v1/plans/p1/extra", "", 404, "not_found", ""},
      {"wrong method", "DELETE", "/v1/health", "", 405, "method_not_allowed", ""},
      {"wrong method on plan", "GET", "/v1/plan", "", 405, "method_not_allowed", ""},
      {"unknown check", "POST", "/v1/check", R"({"query": "teleport"})", 400, "validation", "query"},
      {"check missing field", "POST", "/v1/check", R"({"query": "reachable", "location": "l0"})", 400, "validation",
       ""},
      {"scene document traversal", "PUT", "/v1/scene",
       R"({"name": "s", "robots": [{"name": "r", "urdf": "../../../etc/passwd"}]})", 403, "forbidden",
       "robots[0].urdf"},
      {"scene base outside roots", "PUT", "/v1/scene?base=/etc", R"({"name": "s"})", 403, "forbidden", "base"},
      {"scene mesh via symlink", "PUT", "/v1/scene",
       R"({"name": "s", "obstacles": [{"name": "o", "shapes": [{"mesh": ")" + root2_.string() +
           R"(/escape/hostname"}]}]})",
       403, "forbidden", "obstacles[0].shapes[0].mesh"},
      {"scene with unknown field", "PUT", "/v1/scene", R"({"name": "s", "colour": "red"})", 400, "validation",
       "colour"},
      {"object without a scene", "POST", "/v1/scene/objects", R"({"name": "b9", "type": "bottle", "at": "left"})", 404,
       "not_found", ""},
  };
  auto r = raw();
  for (const auto& c : cases) {
    httplib::Result res = c.method == "GET"      ? r.Get(c.path.c_str())
                          : c.method == "POST"   ? r.Post(c.path.c_str(), c.body, "application/json")
                          : c.method == "PUT"    ? r.Put(c.path.c_str(), c.body, "application/json")
                          : c.method == "DELETE" ? r.Delete(c.path.c_str())
                                                 : r.Patch(c.path.c_str(), c.body, "application/json");
    ASSERT_TRUE(res) << c.name << ": no answer";
    EXPECT_EQ(res->status, c.status) << c.name << ": " << res->body;
    auto [code, where] = errorOf(res->body);
    EXPECT_EQ(code, c.code) << c.name << ": " << res->body;
    if (!c.where.empty()) {
      EXPECT_EQ(where, c.where) << c.name << ": " << res->body;
    }
    EXPECT_EQ(res->get_header_value("Content-Type"), "application/json") << c.name;
    if (c.status == 405) {
      EXPECT_FALSE(res->get_header_value("Allow").empty()) << c.name;
    }
    expectHealthy();
  }
}

TEST_F(ServiceTest, ParseErrorsPointIntoTheDomainText) {
  auto r = raw();
  auto res = r.Post("/v1/plan", R"({"domain": "domain d\n\ntype t\naction a(?x:t\n", "problem": "problem p for d\n"})",
                    "application/json");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 400) << res->body;
  json where = json::parse(res->body)["error"]["where"];
  EXPECT_EQ(where["path"], "domain") << res->body;
  EXPECT_GE(where.value("line", 0), 4) << res->body;
  EXPECT_GT(where.value("column", 0), 0) << res->body;
  // A malformed body: line and column in the body.
  res = r.Post("/v1/plan", "{\n  \"domain\": \"x\",\n  oops\n}", "application/json");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 400);
  where = json::parse(res->body)["error"]["where"];
  EXPECT_EQ(where.value("line", 0), 3) << res->body;
}

// Hostile JSON in request bodies: 100,000 nested brackets (a stack overflow
// when an error message quoted the value), numbers beyond double range
// (nlohmann's out_of_range, a 500), coordinates that corrupted the collision
// tree. Each is a 400 saying what and where, and the server keeps serving.
TEST_F(ServiceTest, HostileJsonIsA400WithItsPlace) {
  const std::string deep = std::string(100000, '[') + std::string(100000, ']');
  const std::string domain = json(bartender("domain.kvp")).dump();
  const std::string problem = json(bartender("p01.kvp")).dump();
  std::vector<BadCase> cases{
      {"deep plan body", "POST", "/v1/plan", "{\"domain\": " + deep + "}", 400, "parse", ""},
      {"deep scene", "PUT", "/v1/scene", "{\"name\": " + deep + "}", 400, "parse", ""},
      {"deep unknown field", "PUT", "/v1/scene", "{\"name\": \"s\", \"colour\": " + deep + "}", 400, "parse", ""},
      {"deep object", "POST", "/v1/scene/objects", "{\"name\": \"b9\", \"attributes\": " + deep + "}", 400, "parse",
       ""},
      {"limit beyond double range", "POST", "/v1/plan",
       "{\"domain\": " + domain + ", \"problem\": " + problem + ", \"limits\": {\"timeout_ms\": 1e400}}", 400, "parse",
       "limits.timeout_ms"},
      {"pose beyond double range", "POST", "/v1/scene/objects",
       R"({"name": "b9", "type": "bottle", "pose": {"position": [0, 0, -1e400]}})", 400, "parse", "pose.position[2]"},
      {"pose beyond the scene bound", "POST", "/v1/scene/objects",
       R"({"name": "b9", "type": "bottle", "pose": {"position": [0, 0, 1e308]}})", 400, "validation",
       "pose.position[2]"},
      {"obstacle beyond the scene bound", "PUT", "/v1/scene",
       R"({"name": "s", "obstacles": [{"name": "o", "pose": {"position": [0, 0, 1e308]}, "shapes": [{"box": [1, 1, 1]}]}]})",
       400, "validation", "obstacles[0].pose.position[2]"},
  };
  auto r = raw();
  for (const auto& c : cases) {
    httplib::Result res = c.method == "POST" ? r.Post(c.path.c_str(), c.body, "application/json")
                                             : r.Put(c.path.c_str(), c.body, "application/json");
    ASSERT_TRUE(res) << c.name << ": no answer (did the server crash?)";
    EXPECT_EQ(res->status, c.status) << c.name << ": " << res->body.substr(0, 300);
    auto [code, where] = errorOf(res->body);
    EXPECT_EQ(code, c.code) << c.name << ": " << res->body.substr(0, 300);
    if (!c.where.empty()) {
      EXPECT_EQ(where, c.where) << c.name << ": " << res->body.substr(0, 300);
    }
    EXPECT_LT(res->body.size(), 2000u) << c.name << ": the error quotes too much";
    expectHealthy();
  }
  // The nesting error names the field, line and column.
  auto res = r.Post("/v1/plan", "{\"domain\": " + deep + "}", "application/json");
  ASSERT_TRUE(res);
  json error = json::parse(res->body)["error"];
  EXPECT_NE(error["message"].get<std::string>().find("nested more than 100 levels deep"), std::string::npos)
      << res->body;
  EXPECT_EQ(error["where"]["path"].get<std::string>().rfind("domain[0][0]", 0), 0u) << res->body;
  EXPECT_EQ(error["where"].value("line", 0), 1) << res->body;
  EXPECT_EQ(error["where"].value("column", 0), 111) << res->body;
  // kvpctl reads its JSON arguments the same way: a usage error (2), not a crash.
  std::ofstream(dir_ / "deep.json") << "{\"name\": \"b9\", \"type\": " << deep << "}";
  EXPECT_EQ(kvpctl("scene add-object " + (dir_ / "deep.json").string()), 2) << kvpctlOutput().substr(0, 300);
  EXPECT_NE(kvpctlOutput().find("nested more than 100 levels deep"), std::string::npos)
      << kvpctlOutput().substr(0, 300);
  EXPECT_EQ(kvpctl("scene add-object '{\"pose\": 1e400}'"), 2) << kvpctlOutput();
  EXPECT_NE(kvpctlOutput().find("out of range"), std::string::npos) << kvpctlOutput();
}

// Model files: a domain given by name is resolved and confined exactly like
// one given by path (a symbolic link out of the root is 403 either way), and
// a file beyond the size bound is refused (413) without being read.
TEST_F(ServiceTest, ModelFilesByNameOrPathAreConfinedAndBounded) {
  auto c = client();
  // A model folder's domain (NAME/domain.kvp) linking out, by name and by path.
  fs::create_directories(root2_ / "linked");
  fs::create_symlink("/etc/passwd", root2_ / "linked" / "domain.kvp");
  fs::create_directories(root2_ / "domains" / "relative");
  fs::create_symlink("../../../../../../../../../../etc/passwd", root2_ / "domains" / "relative" / "domain.kvp");
  for (const std::string domain : {"linked", "linked/domain.kvp", "relative", "domains/relative/domain.kvp"}) {
    auto [status, body] = c.raw("POST", "/v1/plan", json{{"domain", domain}}.dump());
    EXPECT_EQ(status, 403) << domain << ": " << body;
    EXPECT_EQ(errorOf(body), std::make_pair(std::string("forbidden"), std::string("domain"))) << body;
    EXPECT_EQ(body.find("root:"), std::string::npos) << "quotes the file it must not read: " << body;
  }
  // A (sparse) file beyond 64 MiB inside the root: by name, by path, as a mesh.
  fs::create_directories(root2_ / "domains" / "huge");
  const fs::path huge = root2_ / "domains" / "huge" / "domain.kvp";
  std::ofstream(huge) << "domain huge\n";
  fs::resize_file(huge, (64u << 20) + 1);
  for (const std::string& domain : {std::string("huge"), std::string("domains/huge/domain.kvp"), huge.string()}) {
    auto [status, body] = c.raw("POST", "/v1/plan", json{{"domain", domain}}.dump());
    EXPECT_EQ(status, 413) << domain << ": " << body.substr(0, 300);
    EXPECT_EQ(errorOf(body), std::make_pair(std::string("too_large"), std::string("domain"))) << body.substr(0, 300);
    EXPECT_NE(body.find("larger than the server's limit for model files"), std::string::npos) << body.substr(0, 300);
  }
  json scene = {
      {"name", "s"},
      {"obstacles", {{{"name", "o"}, {"pose", {{"position", {0, 0, 0}}}}, {"shapes", {{{"mesh", huge.string()}}}}}}}};
  auto [status, body] = c.raw("PUT", "/v1/scene", scene.dump());
  EXPECT_EQ(status, 413) << body.substr(0, 300);
  EXPECT_EQ(errorOf(body).second, "obstacles[0].shapes[0].mesh") << body.substr(0, 300);
  expectHealthy();
}

TEST_F(ServiceTest, HugeBodyIs413) {
  std::string huge(9u << 20, ' ');
  huge[0] = '{';
  huge[huge.size() - 1] = '}';
  auto r = raw();
  auto res = r.Post("/v1/plan", huge, "application/json");
  ASSERT_TRUE(res) << "no answer: " << httplib::to_string(res.error());
  EXPECT_EQ(res->status, 413);
  EXPECT_EQ(errorOf(res->body).first, "too_large") << res->body;
  expectHealthy();
}

TEST_F(ServiceTest, GarbageOnTheSocketIs400) {
  int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  ASSERT_GE(fd, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(server_->port()));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  const char garbage[] = "THIS IS NOT HTTP\r\n\r\n";
  ASSERT_GT(::send(fd, garbage, sizeof garbage - 1, 0), 0);
  char buf[512] = {};
  ssize_t n = ::recv(fd, buf, sizeof buf - 1, 0);
  ::close(fd);
  ASSERT_GT(n, 0);
  EXPECT_EQ(std::string(buf, 12), "HTTP/1.1 400") << buf;
  expectHealthy();
}

// --- the contract -----------------------------------------------------------------

TEST(ServiceContract, RouteTableMatchesTheSpec) {
  std::set<std::string> spec;
  YAML::Node doc = YAML::LoadFile(sourcePath("api/openapi.yaml"));
  for (auto it = doc["paths"].begin(); it != doc["paths"].end(); ++it) {
    std::string path = it->first.as<std::string>();
    for (auto op = it->second.begin(); op != it->second.end(); ++op) {
      std::string m = op->first.as<std::string>();
      if (m == "parameters" || m == "summary" || m == "description") continue;
      for (char& ch : m) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
      spec.insert(m + " " + path);
    }
  }
  std::set<std::string> routes;
  std::string cmd = std::string(KVP_SERVER_BIN) + " --print-routes";
  FILE* p = ::popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  char line[512];
  while (std::fgets(line, sizeof line, p)) {
    std::string s(line);
    while (!s.empty() && (s.back() == '\n' || s.back() == '\r')) s.pop_back();
    if (!s.empty()) routes.insert(s);
  }
  EXPECT_EQ(::pclose(p), 0);
  ASSERT_GE(routes.size(), 10u);
  for (const auto& r : routes) EXPECT_TRUE(spec.count(r)) << "the server answers '" << r << "' but the spec lacks it";
  for (const auto& s : spec) EXPECT_TRUE(routes.count(s)) << "the spec has '" << s << "' but the server lacks it";
}

// --- limits and shutdown --------------------------------------------------------------

class OnePlanServiceTest : public ServiceTest {
  std::vector<std::string> extraArgs() const override {
    return {"--max-concurrent-plans", "1", "--plan-threads", "1", "--drain-timeout-ms", "20000"};
  }
};

TEST_F(OnePlanServiceTest, TooManyPlansIs429AndSigtermDrains) {
  json first;
  std::thread planner([&] {
    try {
      first = client().plan(slowPlan(1500, true)).body;
    } catch (const std::exception& e) {
      first = {{"exception", e.what()}};
    }
  });
  auto c = client();
  while (c.metrics().find("kvp_plans_in_flight 1") == std::string::npos) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  try {
    c.plan(slowPlan(100, true));
    ADD_FAILURE() << "a second plan past the cap was accepted";
  } catch (const ApiError& e) {
    EXPECT_EQ(e.status(), 429);
    EXPECT_EQ(e.code(), "too_many_requests");
  }
  expectHealthy();
  // SIGTERM while the plan runs: the plan finishes (its own time limit), its
  // answer arrives, the server exits 0.
  server_->signal(SIGTERM);
  planner.join();
  EXPECT_EQ(first.value("status", ""), "limit") << first.dump();
  EXPECT_EQ(server_->wait(15), 0) << server_->log();
}

class FewThreadsServiceTest : public ServiceTest {
  std::vector<std::string> extraArgs() const override { return {"--threads", "4"}; }
};

TEST_F(FewThreadsServiceTest, WaitingPlansLeaveThreadsForHealth) {
  // 4 HTTP threads: one is kept free of waiting plan requests. (The checks
  // below use connections without keep-alive, which would hold a thread.)
  std::vector<std::thread> planners;
  std::atomic<int> answered{0};
  for (int i = 0; i < 3; ++i) {
    planners.emplace_back([&] {
      try {
        client().plan(slowPlan(1500, true));
        ++answered;
      } catch (const std::exception&) {
      }
    });
  }
  auto get = [&](const char* path) {
    httplib::Client once("127.0.0.1", server_->port());
    once.set_bearer_token_auth(kToken.c_str());
    auto res = once.Get(path);
    return res ? res->body : std::string();
  };
  while (get("/metrics").find("kvp_plans_in_flight 3") == std::string::npos) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  // A fourth wait: true plan would take the last thread: refused.
  httplib::Client once("127.0.0.1", server_->port());
  once.set_bearer_token_auth(kToken.c_str());
  auto res = once.Post("/v1/plan", slowPlan(100, true).toJson().dump(), "application/json");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 429) << res->body;
  EXPECT_NE(get("/v1/health").find("ok"), std::string::npos);
  // wait: false needs no thread while the plan runs.
  res = once.Post("/v1/plan", slowPlan(100, false).toJson().dump(), "application/json");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 202) << res->body;
  std::string id = json::parse(res->body)["plan_id"];
  for (auto& t : planners) t.join();
  EXPECT_EQ(answered.load(), 3);
  EXPECT_EQ(client().waitPlan(id, 10).status, "limit");
}

class ByteBoundServiceTest : public ServiceTest {
  std::vector<std::string> extraArgs() const override { return {"--max-stored-plan-bytes", "1"}; }
};

TEST_F(ByteBoundServiceTest, PlansBeyondTheByteBoundAreAnsweredFromTheStore) {
  // Every plan's JSON is more than 1 byte: memory keeps only the newest.
  PlanRequest r;
  r.domain = "bartender-symbolic";
  r.problem = bartender("p01.kvp");
  std::vector<std::string> ids;
  std::vector<json> bodies;
  for (int i = 0; i < 3; ++i) {
    auto solved = client().plan(r);
    ASSERT_EQ(solved.status, "solved");
    ids.push_back(solved.plan_id);
    bodies.push_back(client().getPlan(solved.plan_id).body);
  }
  auto c = client();
  for (std::size_t i = 0; i < ids.size(); ++i) EXPECT_EQ(c.getPlan(ids[i]).body, bodies[i]) << ids[i];
  // Only the JSON of a plan no longer in memory is there; the newest has
  // its text too.
  EXPECT_EQ(c.raw("GET", "/v1/plans/" + ids[0] + "?format=text").first, 409);
  EXPECT_EQ(c.raw("GET", "/v1/plans/" + ids[2] + "?format=text").first, 200);
}

class ShortDrainServiceTest : public ServiceTest {
  std::vector<std::string> extraArgs() const override { return {"--drain-timeout-ms", "200"}; }
};

TEST_F(ShortDrainServiceTest, SigtermCancelsPlansPastTheDrainTimeout) {
  json first;
  std::thread planner([&] {
    try {
      first = client().plan(slowPlan(60'000, true)).body;
    } catch (const std::exception& e) {
      first = {{"exception", e.what()}};
    }
  });
  auto c = client();
  while (c.metrics().find("kvp_plans_in_flight 1") == std::string::npos) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  auto start = std::chrono::steady_clock::now();
  server_->signal(SIGTERM);
  planner.join();
  EXPECT_EQ(first.value("status", ""), "cancelled") << first.dump();
  EXPECT_EQ(server_->wait(10), 0) << server_->log();
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(5));
}

// --- configuration ----------------------------------------------------------------

TEST(ServiceConfig, FileThenEnvironmentThenFlags) {
  auto dir = freshDir("config");
  std::ofstream(dir / "kvp.yaml") << "threads: 3\nmax_nodes: 1000\nmodel_roots: [" << sourcePath("models")
                                  << "]\nlog_level: warn\ntoken: from-file\n";
  ::setenv("KVP_MAX_NODES", "500", 1);
  // The flag beats the variable, which beats the file.
  ServerProcess s({"--config", (dir / "kvp.yaml").string(), "--max-nodes", "50"}, dir);
  ::unsetenv("KVP_MAX_NODES");
  client::ClientOptions o;
  o.token = "from-file";
  Client c(s.url(), o);
  auto [status, body] =
      c.raw("POST", "/v1/plan", json{{"domain", "bartender-symbolic"}, {"limits", {{"max_nodes", 51}}}}.dump());
  EXPECT_EQ(status, 400) << body;
  EXPECT_NE(body.find("50"), std::string::npos) << body;
  std::tie(status, body) =
      c.raw("POST", "/v1/plan",
            json{{"domain", "bartender-symbolic"}, {"problem", bartender("p01.kvp")}, {"limits", {{"max_nodes", 50}}}}
                .dump());
  EXPECT_EQ(status, 200) << body;
  // A bad config file: the server refuses to start with exit code 2.
  std::ofstream(dir / "bad.yaml") << "colour: blue\n";
  std::string cmd = std::string(KVP_SERVER_BIN) + " --config " + (dir / "bad.yaml").string() + " 2>/dev/null";
  EXPECT_EQ(WEXITSTATUS(std::system(cmd.c_str())), 2);
  fs::remove_all(dir);
}

TEST(ServiceTls, ACertificateThatCannotBeUsedStopsTheStartWithTheFileAndTheReason) {
  auto dir = freshDir("tls_bad");
  std::ofstream(dir / "junk.pem") << "not a certificate\n";
  const std::string junk = (dir / "junk.pem").string(), out = (dir / "out").string();
  // A key with a pass phrase fails at once rather than ask for it on the
  // terminal (setsid: none to ask on; timeout: a hang fails the test).
  const std::string locked_key = (dir / "locked.pem").string(), locked_cert = (dir / "locked_cert.pem").string();
  const std::string make =
      "openssl req -x509 -newkey rsa:2048 -passout pass:secret -subj /CN=localhost -days 1 -keyout " + locked_key +
      " -out " + locked_cert + " > /dev/null 2>&1";
  ASSERT_EQ(std::system(make.c_str()), 0) << "openssl could not make a test certificate";
  for (const auto& [cert, key, names] :
       {std::tuple<std::string, std::string, std::string>{junk, junk, "certificate '" + junk + "'"},
        {(dir / "none.pem").string(), junk, "certificate '" + (dir / "none.pem").string() + "'"},
        {locked_cert, locked_key, "key '" + locked_key + "' (a key with a pass phrase is not supported)"}}) {
    const std::string cmd = "timeout 30 " + std::string(KVP_SERVER_BIN) + " --model-root " + sourcePath("models") +
                            " --tls-cert " + cert + " --tls-key " + key + " < /dev/null > " + out + " 2>&1";
    EXPECT_EQ(WEXITSTATUS(std::system(cmd.c_str())), 3) << readFile(out);
    const std::string said = readFile(out);
    EXPECT_NE(said.find("cannot use the TLS " + names), std::string::npos) << said;
    EXPECT_NE(said.find(" routines::"), std::string::npos) << "OpenSSL's reason: " << said;
  }
  fs::remove_all(dir);
}

TEST(ServiceTls, HttpsWithACertificate) {
  auto dir = freshDir("tls");
  std::string gen = "openssl req -x509 -newkey rsa:2048 -nodes -subj /CN=localhost -days 1 -keyout " +
                    (dir / "key.pem").string() + " -out " + (dir / "cert.pem").string() + " > /dev/null 2>&1";
  if (std::system(gen.c_str()) != 0) GTEST_SKIP() << "no openssl command to make a test certificate";
  ServerProcess s({"--model-root", sourcePath("models"), "--tls-cert", (dir / "cert.pem").string(), "--tls-key",
                   (dir / "key.pem").string(), "--log-level", "warn"},
                  dir);
  client::ClientOptions o;
  o.verify_tls = false;  // self-signed
  Client c("https://127.0.0.1:" + std::to_string(s.port()), o);
  EXPECT_EQ(c.health()["status"], "ok");
  EXPECT_TRUE(c.version()["features"]["tls"].get<bool>());
  // Plain HTTP to the HTTPS port gets no answer.
  Client plain(s.url());
  EXPECT_THROW(plain.health(), client::TransportError);
  // A verifying client refuses the self-signed certificate.
  Client verifying("https://127.0.0.1:" + std::to_string(s.port()));
  EXPECT_THROW(verifying.health(), client::TransportError);
  fs::remove_all(dir);
}

// --- the scene ---------------------------------------------------------------------

// The value of an unlabelled metric in Prometheus text, or -1.
double metric(const std::string& text, const std::string& name) {
  std::size_t at = text.find("\n" + name + " ");
  if (at == std::string::npos) return -1;
  return std::stod(text.substr(at + name.size() + 2));
}

class SceneServiceTest : public ServiceTest {
  std::vector<std::string> extraArgs() const override {
    return {"--scene", sourcePath("models/bartender/scene.json"), "--cache-folder",
            std::string(KVP_BINARY_DIR) + "/service_test_cache"};
  }

 protected:
  void waitReady() {
    auto c = client();
    EXPECT_EQ(c.health()["status"], "ok");  // at once, while the scene may still load
    for (int i = 0; i < 600; ++i) {
      try {
        c.ready();
        return;
      } catch (const ApiError& e) {
        ASSERT_EQ(e.status(), 503) << e.what();
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    FAIL() << "the scene did not load";
  }
};

// Named scenes: another cell's scene put and planned on beside the default
// one, listed, kept apart; bad names and unknown scenes are said so; a plan
// on a named scene is not executed (its robots are not this server's).
// "reorder": the improvement pass re-orders the paper's scene around
// sensing, one park fewer on the longest branch; anything but a boolean is
// a 400 naming the field.
TEST_F(SceneServiceTest, AReorderedScenePlanHasAShorterLongestBranch) {
  waitReady();
  httplib::Client c = raw();
  auto plan = [&](const json& request) {
    httplib::Result r = c.Post("/v1/plan", request.dump(), "application/json");
    return std::make_pair(r ? r->status : 0, r ? json::parse(r->body, nullptr, false) : json());
  };
  const json request{{"domain", "bartender/domain.kvp"}, {"problem", "scene"}};
  json in_order = request;
  in_order["reorder"] = false;
  auto [plain_status, plain] = plan(in_order);
  auto [status, reordered] = plan(request);  // re-ordered by default
  ASSERT_EQ(plain_status, 200) << plain.dump().substr(0, 300);
  ASSERT_EQ(status, 200) << reordered.dump().substr(0, 300);
  EXPECT_EQ(plain["stats"]["improved"]["reordered"], 0);
  EXPECT_GT(reordered["stats"]["improved"]["reordered"].get<int>(), 0) << reordered["stats"].dump();
  EXPECT_LT(reordered["stats"]["depth"].get<int>(), plain["stats"]["depth"].get<int>());
  for (const json& bad : {json("yes"), json(1)}) {
    json wrong = request;
    wrong["reorder"] = bad;
    auto [bad_status, error] = plan(wrong);
    EXPECT_EQ(bad_status, 400) << bad.dump();
    EXPECT_EQ(error["error"]["where"]["path"], "reorder") << error.dump();
  }
}

TEST_F(SceneServiceTest, AUrdfInsideTheModelRootsCannotNameAMeshOutside) {
  // A copy of the bartender model in the second root: as it is, it is a
  // scene; with one of its URDF's meshes named outside the roots, it is a
  // 400 at the robot's "urdf" and the scene stays as it was.
  waitReady();
  const fs::path model = root2_ / "outward";
  fs::copy(sourcePath("models/bartender"), model, fs::copy_options::recursive);
  const std::string urdf = readFile((model / "arm.urdf").string());
  const std::string first_mesh = "meshes/link1.obj";
  ASSERT_NE(urdf.find(first_mesh), std::string::npos);
  const std::string put_path = "/v1/scenes/outward?base=" + model.string();
  httplib::Client c = raw();
  httplib::Result good = c.Put(put_path, readFile((model / "scene.json").string()), "application/json");
  ASSERT_TRUE(good && good->status == 200) << (good ? good->body : "no answer");
  for (const std::string outside :
       {"file:///etc/hostname", "/etc/hostname", "../../../../../../../../etc/hostname", "../escape/hostname"}) {
    std::string changed = urdf;
    changed.replace(changed.find(first_mesh), first_mesh.size(), outside);
    std::ofstream(model / "arm.urdf", std::ios::trunc) << changed;
    httplib::Result bad = c.Put(put_path, readFile((model / "scene.json").string()), "application/json");
    ASSERT_TRUE(bad) << outside << ": no answer";
    EXPECT_EQ(bad->status, 400) << outside << ": " << bad->body;
    EXPECT_EQ(errorOf(bad->body), std::make_pair(std::string("validation"), std::string("robots[0].urdf")))
        << outside << ": " << bad->body;
    EXPECT_NE(bad->body.find("outside the folders models may be read from"), std::string::npos) << bad->body;
    expectHealthy();
  }
  httplib::Result kept = c.Get("/v1/scenes/outward");
  ASSERT_TRUE(kept && kept->status == 200) << (kept ? kept->body : "no answer");
  EXPECT_EQ(json::parse(kept->body)["version"], 1) << "a refused scene replaced the stored one";
}

TEST_F(SceneServiceTest, NamedScenesArePlannedOnBesideTheDefaultOne) {
  waitReady();
  httplib::Client c = raw();
  json doc = json::parse(readFile(sourcePath("models/bartender/scene.json")));
  json objects = json::array();
  for (const json& o : doc["objects"])
    if (o["name"] != "bottle0") objects.push_back(o);
  doc["objects"] = objects;
  httplib::Result put = c.Put("/v1/scenes/cell-2?base=bartender", doc.dump(), "application/json");
  ASSERT_TRUE(put && put->status == 200) << (put ? put->body : "no answer");
  EXPECT_EQ(json::parse(put->body)["version"], 1);
  httplib::Result again = c.Put("/v1/scenes/cell-2?base=bartender", doc.dump(), "application/json");
  ASSERT_TRUE(again && again->status == 200);
  EXPECT_EQ(json::parse(again->body)["version"], 2);

  auto plan = [&](const json& request) {
    httplib::Result r = c.Post("/v1/plan", request.dump(), "application/json");
    return std::make_pair(r ? r->status : 0, r ? json::parse(r->body, nullptr, false) : json());
  };
  auto [named_status, named] = plan({{"domain", "bartender/domain.kvp"}, {"problem", "scene"}, {"scene", "cell-2"}});
  ASSERT_EQ(named_status, 200) << named.dump().substr(0, 300);
  EXPECT_EQ(named["status"], "solved");
  EXPECT_EQ(named["plan"].dump().find("bottle0"), std::string::npos);
  EXPECT_EQ(named["scene"]["version"], 2);
  auto [default_status, plain] = plan({{"domain", "bartender/domain.kvp"}, {"problem", "scene"}});
  ASSERT_EQ(default_status, 200);
  EXPECT_NE(plain["plan"].dump().find("bottle0"), std::string::npos) << "the default scene changed too";

  httplib::Result list = c.Get("/v1/scenes");
  ASSERT_TRUE(list && list->status == 200);
  EXPECT_EQ(json::parse(list->body)["scenes"],
            json::parse(R"([{"name": "cell-2", "version": 2}, {"name": "default", "version": 1}])"));
  httplib::Result got = c.Get("/v1/scenes/cell-2");
  ASSERT_TRUE(got && got->status == 200);
  EXPECT_EQ(json::parse(got->body)["scene"]["objects"].size(), objects.size());
  httplib::Result def = c.Get("/v1/scenes/default");
  ASSERT_TRUE(def && def->status == 200);
  EXPECT_EQ(json::parse(def->body)["version"], 1);

  // Errors: unknown, badly named, a scene name on a text plan.
  httplib::Result unknown = c.Get("/v1/scenes/cell-9");
  ASSERT_TRUE(unknown);
  EXPECT_EQ(unknown->status, 404);
  auto [bad_status, bad] = plan({{"domain", "bartender/domain.kvp"}, {"problem", "scene"}, {"scene", "../x"}});
  EXPECT_EQ(bad_status, 400);
  EXPECT_EQ(bad["error"]["where"]["path"], "scene") << bad.dump();
  auto [missing_status, missing] =
      plan({{"domain", "bartender/domain.kvp"}, {"problem", "scene"}, {"scene", "cell-9"}});
  EXPECT_EQ(missing_status, 404) << missing.dump();
  auto [text_status, text] = plan({{"domain", "lights"}, {"problem", "domains/lights/p01.kvp"}, {"scene", "cell-2"}});
  EXPECT_EQ(text_status, 400) << text.dump();
  httplib::Result badput = c.Put("/v1/scenes/.hidden", doc.dump(), "application/json");
  ASSERT_TRUE(badput);
  EXPECT_EQ(badput->status, 400);
}

// The viewer's routes: the plans list, a motion with its swept volume, bad
// motion ids, the page (missing files said so in a page), no walking out of
// its folder, and the event stream's first events.
TEST_F(SceneServiceTest, ViewerRoutes) {
  waitReady();
  httplib::Client c = raw();
  httplib::Result planned =
      c.Post("/v1/plan", R"({"domain": "bartender/domain.kvp", "problem": "scene", "wait": true})", "application/json");
  ASSERT_TRUE(planned && planned->status == 200) << (planned ? planned->body : "no answer");
  const json plan = json::parse(planned->body);
  const std::string id = plan["plan_id"];

  httplib::Result list = c.Get("/v1/plans");
  ASSERT_TRUE(list && list->status == 200);
  const json plans = json::parse(list->body)["plans"];
  ASSERT_FALSE(plans.empty());
  EXPECT_EQ(plans[0]["plan_id"], id);
  EXPECT_EQ(plans[0]["status"], "solved");
  EXPECT_EQ(plans[0]["scene"], true);

  // The motion of a putDown: its path and a swept volume of closed hulls.
  int motion = -1;
  for (const auto& [node, m] : plan["node_motions"].items())
    if (plan["plan"]["nodes"][std::stoi(node)].value("action", "") == "putDown") motion = m.get<int>();
  ASSERT_GE(motion, 0);
  httplib::Result got = c.Get("/v1/plans/" + id + "/motions/" + std::to_string(motion));
  ASSERT_TRUE(got && got->status == 200) << (got ? got->body : "");
  const json m = json::parse(got->body);
  EXPECT_EQ(m["action"], "putDown");
  EXPECT_FALSE(m["moves"].empty());
  EXPECT_EQ(m["moves"][0][0].size(), m["joint_names"].size());
  ASSERT_FALSE(m["swept"]["hulls"].empty());
  for (const json& h : m["swept"]["hulls"]) {
    EXPECT_GE(h["vertices"].size(), 4u);
    for (const json& t : h["triangles"])
      for (const json& i : t) EXPECT_LT(i.get<std::size_t>(), h["vertices"].size());
  }
  for (const std::string bad : {"99999", "-1", "x", "1e3"}) {
    httplib::Result r = c.Get("/v1/plans/" + id + "/motions/" + bad);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 404) << bad;
    EXPECT_EQ(json::parse(r->body)["error"]["where"]["path"], "motion") << r->body;
  }
  EXPECT_EQ(c.Get("/v1/plans/nope/motions/0")->status, 404);
  // Frames for playing it back: as many as asked, each the arm's hulls.
  httplib::Result framed = c.Get("/v1/plans/" + id + "/motions/" + std::to_string(motion) + "?frames=3");
  ASSERT_TRUE(framed && framed->status == 200);
  const json frames = json::parse(framed->body)["frames"];
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_FALSE(frames[0].empty());
  EXPECT_NE(frames[0], frames[2]);  // the arm moved between the first and the last
  httplib::Result too_many = c.Get("/v1/plans/" + id + "/motions/" + std::to_string(motion) + "?frames=61");
  ASSERT_TRUE(too_many);
  EXPECT_EQ(too_many->status, 400);
  EXPECT_EQ(json::parse(too_many->body)["error"]["where"]["path"], "frames");

  // The page (the build's share/kvp/ui), public, and nothing outside its folder.
  httplib::Client anyone("127.0.0.1", server_->port());
  httplib::Result page = anyone.Get("/ui/");
  ASSERT_TRUE(page);
  EXPECT_EQ(page->status, 200);
  EXPECT_NE(page->body.find("<title>KVP viewer</title>"), std::string::npos) << page->body;
  EXPECT_EQ(page->get_header_value("Content-Type"), "text/html; charset=utf-8");
  EXPECT_EQ(anyone.Get("/ui/viewer.js")->get_header_value("Content-Type"), "text/javascript; charset=utf-8");
  for (const char* walk : {"/ui/..%2Fkvp.db", "/ui/.hidden", "/ui/vendor/..", "/ui/a%20b"})
    EXPECT_EQ(c.Get(walk)->status, 404) << walk;

  // The events: an SSE stream whose first events are the robots (no DDS
  // here) and the newest plan.
  std::string events;
  httplib::Client stream = raw();
  stream.Get("/v1/events", [&](const char* data, std::size_t n) {
    events.append(data, n);
    return events.find("event: plan") == std::string::npos;  // stop once the plan came
  });
  EXPECT_NE(events.find("event: robots\ndata: {\"robots\":[],\"dds\":false}"), std::string::npos) << events;
  EXPECT_NE(events.find("event: plan\ndata: {\"plan_id\":\"" + id + "\""), std::string::npos) << events;
}

// A server whose viewer files are not where it looks: /ui says so, in a page.
class NoViewerServiceTest : public ServiceTest {
  std::vector<std::string> extraArgs() const override { return {"--ui-dir", "/nonexistent/kvp/ui"}; }
};

TEST_F(NoViewerServiceTest, TheViewerPageSaysItIsNotInstalled) {
  httplib::Client c("127.0.0.1", server_->port());
  httplib::Result page = c.Get("/ui");
  ASSERT_TRUE(page);
  EXPECT_EQ(page->status, 404);
  EXPECT_EQ(page->get_header_value("Content-Type"), "text/html; charset=utf-8");
  EXPECT_NE(page->body.find("The KVP viewer is not installed here"), std::string::npos) << page->body;
  EXPECT_NE(page->body.find("/nonexistent/kvp/ui"), std::string::npos) << page->body;
  EXPECT_EQ(c.Get("/ui/viewer.js")->status, 404);
}

TEST_F(SceneServiceTest, EditsBumpTheVersion) {
  waitReady();
  auto c = client();
  json s = c.scene();
  EXPECT_EQ(s["name"], "bartender");
  std::uint64_t v = s["version"].get<std::uint64_t>();
  EXPECT_EQ(s["scene"]["objects"].size(), 4u);

  json added = c.addObject({{"name", "bottle9"}, {"type", "bottle"}, {"at", "handoff"}});
  EXPECT_EQ(added["version"], v + 1);
  EXPECT_EQ(added["object"]["at"], "handoff");
  try {
    c.addObject({{"name", "bottle9"}, {"type", "bottle"}, {"at", "left"}});
    ADD_FAILURE() << "a duplicate name was accepted";
  } catch (const ApiError& e) {
    EXPECT_EQ(e.status(), 409);
    EXPECT_EQ(e.where().value("path", ""), "name");
  }
  try {
    c.addObject({{"name", "bottle8"}, {"type", "bottle"}, {"at", "handoff"}});
    ADD_FAILURE() << "two objects at one location";
  } catch (const ApiError& e) {
    EXPECT_EQ(e.status(), 409);
  }
  try {
    c.addObject({{"name", "bottle8"}, {"type", "glass"}, {"at", "left"}});
    ADD_FAILURE() << "an unknown type was accepted";
  } catch (const ApiError& e) {
    EXPECT_EQ(e.status(), 400);
    EXPECT_EQ(e.where().value("path", ""), "type");
  }
  json moved = c.patchObject("bottle9", {{"at", "left"}, {"attributes", {{"isEmptyBottle", true}}}});
  EXPECT_EQ(moved["version"], v + 2);
  EXPECT_EQ(moved["object"]["at"], "left");
  EXPECT_EQ(moved["object"]["attributes"]["isEmptyBottle"], true);
  try {
    c.patchObject("nobottle", {{"at", "left"}});
    ADD_FAILURE();
  } catch (const ApiError& e) {
    EXPECT_EQ(e.status(), 404);
  }
  EXPECT_EQ(c.deleteObject("bottle9")["version"], v + 3);
  json after = c.scene();
  EXPECT_EQ(after["version"], v + 3);
  EXPECT_EQ(after["scene"]["objects"].size(), 4u);
  // The document GET returns is a scene the server reads back.
  json put = c.putScene(after["scene"].dump());
  EXPECT_EQ(put["version"], v + 4);
  json again = c.putScene(readFile(sourcePath("models/bartender/scene.json")), "bartender");
  EXPECT_EQ(again["version"], v + 5);
  expectHealthy();
}

// No scene at start and a cache folder of its own: a PUT /v1/scene prepares
// every volume from nothing.
class ColdSceneServiceTest : public ServiceTest {
  std::vector<std::string> extraArgs() const override { return {"--cache-folder", (dir_ / "cache").string()}; }
};

TEST_F(ColdSceneServiceTest, APutOfASceneHoldsOnlyItsOwnRequest) {
  std::atomic<bool> put_done{false};
  json put;
  std::thread putter([&] {
    try {
      put = client().putScene(readFile(sourcePath("models/bartender/scene.json")), "bartender");
    } catch (const std::exception& e) {
      put = {{"exception", e.what()}};
    }
    put_done = true;
  });
  // Meanwhile the server answers everyone else: health, a plan, the scene
  // (not there until the PUT is done).
  const auto started = std::chrono::steady_clock::now();
  int health_during = 0, plans_during = 0;
  auto c = client();
  while (!put_done) {
    if (c.health().value("status", "") == "ok" && !put_done) ++health_during;
    if (health_during % 20 == 1) {
      PlanRequest r;
      r.domain = "lights";
      r.problem = readFile(sourcePath("models/domains/lights/p01.kvp"));
      if (c.plan(r).status == "solved" && !put_done) ++plans_during;
    }
  }
  putter.join();
  const double put_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  ASSERT_EQ(put.value("version", 0), 1) << put.dump();
  EXPECT_EQ(c.scene()["name"], "bartender");
  if (put_s < 0.2) GTEST_SKIP() << "the cold PUT took only " << put_s << " s: too short to see the others answered";
  // A server held by the PUT would answer nothing until it is done.
  EXPECT_GE(health_during, 10) << "in " << put_s << " s of PUT";
  EXPECT_GE(plans_during, 1) << "in " << put_s << " s of PUT";
}

TEST_F(SceneServiceTest, TheSceneVolumesAreTheHullsOfEveryObstacleObjectAndArm) {
  waitReady();
  auto c = client();
  auto [status, body] = c.raw("GET", "/v1/scene/volumes");
  ASSERT_EQ(status, 200) << body.substr(0, 500);
  const json reply = json::parse(body);
  std::map<std::string, std::string> kinds;
  for (const json& v : reply["volumes"]) {
    kinds[v["name"]] = v["kind"];
    ASSERT_FALSE(v["hulls"].empty()) << v["name"];
    for (const json& h : v["hulls"]) {
      const std::size_t n = h["vertices"].size();
      EXPECT_GE(n, 4u) << v["name"];
      EXPECT_GE(h["triangles"].size(), 4u) << v["name"];
      for (const json& t : h["triangles"])
        for (const json& i : t) EXPECT_LT(i.get<std::size_t>(), n) << v["name"];
    }
    // World frame: bottle0 stands at far_left (-1.2, 0.35) on the counter (z 0.9).
    if (v["name"] == "bottle0") {
      for (const json& h : v["hulls"])
        for (const json& p : h["vertices"]) {
          EXPECT_NEAR(p[0].get<double>(), -1.2, 0.05);
          EXPECT_NEAR(p[1].get<double>(), 0.35, 0.05);
          EXPECT_GE(p[2].get<double>(), 0.9 - 1e-3);
          EXPECT_LE(p[2].get<double>(), 0.9 + 0.31);
        }
    }
  }
  EXPECT_EQ(kinds["counter"], "obstacle");
  EXPECT_EQ(kinds["rack"], "obstacle");
  for (const char* b : {"bottle0", "bottle1", "bottle2", "bottle3"}) EXPECT_EQ(kinds[b], "object") << b;
  EXPECT_EQ(kinds["robotleft"], "arm");
  EXPECT_EQ(kinds["robotright"], "arm");
  // A deleted object is gone from the next answer.
  c.deleteObject("bottle3");
  const json after = json::parse(c.raw("GET", "/v1/scene/volumes").second);
  for (const json& v : after["volumes"]) EXPECT_NE(v["name"], "bottle3");
  EXPECT_GT(after["version"].get<int>(), reply["version"].get<int>());
}

TEST_F(SceneServiceTest, PlanOnTheSceneAndCheck) {
  waitReady();
  auto c = client();
  // Three bottles go; the one left is known not to be empty: a small problem.
  for (const char* b : {"bottle0", "bottle1"}) c.deleteObject(b);
  PlanRequest r;
  r.domain = "bartender";
  r.problem = "scene";
  r.timeout_ms = 20'000;
  auto reply = c.plan(r);
  EXPECT_EQ(reply.state, "done");
  EXPECT_EQ(reply.status, "solved") << reply.body.dump().substr(0, 2000);
  EXPECT_TRUE(reply.body.contains("stats"));
  EXPECT_TRUE(reply.body["stats"].contains("timing"));
  EXPECT_TRUE(reply.body.contains("motions"));
  // The motion time, and its expectation under a prior.
  ASSERT_TRUE(reply.body.contains("cost")) << reply.body.dump().substr(0, 2000);
  EXPECT_GT(reply.body["cost"]["worst_s"].get<double>(), 0.0);
  EXPECT_LE(reply.body["cost"]["expected_s"].get<double>(), reply.body["cost"]["worst_s"].get<double>());
  // "bartender" names the scene's own domain (models/bartender/domain.kvp),
  // whose actions carry motions; no warning.
  EXPECT_FALSE(reply.body["motions"].empty()) << reply.body.dump().substr(0, 2000);
  EXPECT_FALSE(reply.body.contains("warnings")) << reply.body["warnings"].dump();
  // A domain without the arm-location function plans on the scene, with a
  // warning that its actions carry no motions.
  PlanRequest symbolic;
  symbolic.domain = "bartender-symbolic";
  symbolic.problem = "scene";
  symbolic.timeout_ms = 20'000;
  auto warned = c.plan(symbolic);
  ASSERT_EQ(warned.status, "solved") << warned.body.dump().substr(0, 2000);
  EXPECT_TRUE(warned.body["motions"].empty());
  ASSERT_TRUE(warned.body.contains("warnings")) << warned.body.dump().substr(0, 2000);
  EXPECT_NE(warned.body["warnings"][0].get<std::string>().find("no function armAt"), std::string::npos)
      << warned.body["warnings"].dump();

  // Full bottles stay: the goal gains a conjunct per bottle; a predicate
  // the domain lacks is a 400.
  PlanRequest stay = r;
  stay.stay_unless = "isEmptyBottle";
  auto stayed = c.plan(stay);
  EXPECT_EQ(stayed.status, "solved") << stayed.body.dump().substr(0, 2000);
  stay.stay_unless = "isFull";
  try {
    c.plan(stay);
    ADD_FAILURE() << "a predicate the domain lacks";
  } catch (const ApiError& e) {
    EXPECT_EQ(e.status(), 400) << e.what();
    EXPECT_NE(std::string(e.what()).find("isFull"), std::string::npos) << e.what();
  }

  json reach = c.reachable("far_left", "robotleft");
  EXPECT_EQ(reach["query"], "reachable");
  EXPECT_TRUE(reach["reachable"].is_boolean());
  try {
    c.reachable("far_left", "nosucharm");
    ADD_FAILURE() << "an unknown manipulator";
  } catch (const ApiError& e) {
    EXPECT_EQ(e.status(), 404) << e.what();
  }
  json view = c.check({{"query", "in_view"}, {"target", "far_left"}, {"sensor", "camera"}});
  EXPECT_TRUE(view["in_view"].is_boolean());
  // A change that cannot affect geometry keeps the cached extern answers.
  double entries = metric(c.metrics(), "kvp_extern_cache_entries");
  EXPECT_GT(entries, 0);
  json changed = c.patchObject("bottle2", {{"attributes", {{"isEmptyBottle", true}}}});
  std::string m = c.metrics();
  EXPECT_EQ(metric(m, "kvp_scene_version"), changed["version"].get<double>());
  EXPECT_EQ(metric(m, "kvp_extern_cache_entries"), entries);
  EXPECT_GT(metric(m, "kvp_volume_cache_files"), 0);
  expectHealthy();
}

TEST_F(SceneServiceTest, ScenePlansWhileTheSceneChanges) {
  waitReady();
  std::atomic<bool> stop{false};
  std::vector<std::thread> planners;
  std::vector<std::string> failures(8);
  std::vector<int> solved(8, 0);
  for (int i = 0; i < 8; ++i) {
    planners.emplace_back([&, i] {
      try {
        auto c = client();
        PlanRequest r;
        r.domain = "bartender";
        r.problem = "scene";
        r.timeout_ms = 20'000;
        while (!stop) {
          auto reply = c.plan(r);
          if (reply.status != "solved") {
            failures[i] = "status " + reply.status;
            return;
          }
          ++solved[i];
        }
      } catch (const std::exception& e) {
        failures[i] = e.what();
      }
    });
  }
  // Move a bottle back and forth and flip what is known about another while
  // the plans run: each plan keeps the snapshot it started with.
  auto c = client();
  std::this_thread::sleep_for(std::chrono::milliseconds(50));  // the plans are running
  for (int k = 0; k < 10; ++k) {
    c.patchObject("bottle3", {{"at", k % 2 ? "right" : "handoff"}});
    c.patchObject("bottle2", {{"attributes", {{"isEmptyBottle", k % 2 == 0}}}});
  }
  stop = true;
  for (auto& t : planners) t.join();
  for (int i = 0; i < 8; ++i) {
    EXPECT_EQ(failures[i], "") << "planner " << i;
    EXPECT_GT(solved[i], 0) << "planner " << i;
  }
  EXPECT_EQ(c.scene()["version"], 21);
  expectHealthy();
}

// --- kvpctl ---------------------------------------------------------------------

TEST_F(ServiceTest, KvpctlExitCodes) {
  auto run = [&](const std::string& args, const std::string& token = kToken) { return kvpctl(args, token); };
  std::string dom = sourcePath("models/domains/bartender-symbolic/domain.kvp");
  EXPECT_EQ(run("health"), 0);
  EXPECT_EQ(run("plan --domain " + dom + " --problem " + sourcePath("models/domains/bartender-symbolic/p01.kvp")), 0);
  EXPECT_NE(readFile((dir_ / "out").string()).find("pickUp("), std::string::npos) << readFile((dir_ / "out").string());
  EXPECT_EQ(run("plan --domain " + sourcePath("models/domains/safe/domain.kvp") + " --problem " +
                sourcePath("models/domains/safe/p03.kvp")),
            1);
  EXPECT_EQ(run("plan --domain bartender-symbolic --problem domains/bartender-symbolic/p01.kvp --no-wait"), 0);
  std::string id = readFile((dir_ / "out").string());
  id.erase(id.find_last_not_of("\n") + 1);
  client().waitPlan(id, 30);
  EXPECT_EQ(run("plan get " + id + " --format text"), 0);
  EXPECT_NE(readFile((dir_ / "out").string()).find("done"), std::string::npos);
  EXPECT_EQ(run("plan get nosuchplan"), 3);
  EXPECT_EQ(run("plan --search sideways --domain x"), 2);
  EXPECT_EQ(run("version", "wrong"), 3);
  std::string unreachable = std::string(KVPCTL_BIN) + " --server http://127.0.0.1:1 health > /dev/null 2>&1";
  EXPECT_EQ(WEXITSTATUS(std::system(unreachable.c_str())), 5);
}

TEST_F(ServiceTest, KvpctlExecutionCommandsWithoutDdsAre409) {
  for (const char* args :
       {"robots", "knowledge", "execute p1", "execution x1", "cancel x1", "sense x1 'isEmptyBottle(bottle0)' true"}) {
    EXPECT_EQ(kvpctl(args), 3) << args << ": " << kvpctlOutput();
    EXPECT_NE(kvpctlOutput().find("dds-domain"), std::string::npos) << args << ": " << kvpctlOutput();
  }
}

// A server on a DDS domain of its own (226) with no robots or vision on it:
// the execution routes answer, but there is nothing to execute on.
class DdsServiceTest : public ServiceTest {
 protected:
  std::vector<std::string> extraArgs() const override { return {"--dds-domain", "226"}; }
};

TEST_F(DdsServiceTest, ExecutionMethodsOfTheClient) {
  auto c = client();
  json robots = c.robots();
  ASSERT_TRUE(robots["robots"].is_array()) << robots.dump();
  EXPECT_TRUE(robots["robots"].empty()) << robots.dump();
  json knowledge = c.knowledge();
  EXPECT_TRUE(knowledge["objects"].is_array()) << knowledge.dump();
  try {
    c.execute("p999", 2.0);
    ADD_FAILURE() << "executed an unknown plan";
  } catch (const ApiError& e) {
    EXPECT_EQ(e.status(), 404);
    EXPECT_EQ(e.code(), "not_found");
    EXPECT_EQ(e.where().value("path", ""), "plan_id") << e.body().dump();
  }
  // A plan of a problem text, not of the scene, cannot run on the robots.
  PlanRequest pr;
  pr.domain = bartender("domain.kvp");
  pr.problem = bartender("p01.kvp");
  auto plan = c.plan(pr);
  ASSERT_TRUE(plan.solved()) << plan.body.dump();
  try {
    c.execute(plan.plan_id);
    ADD_FAILURE() << "executed a plan that is not on the scene";
  } catch (const ApiError& e) {
    EXPECT_EQ(e.status(), 409) << e.what();
  }
  EXPECT_THROW(c.execute(plan.plan_id, 0.0), std::invalid_argument);
  EXPECT_THROW(c.execute(plan.plan_id, 1001.0), std::invalid_argument);
  EXPECT_THROW(c.execute(plan.plan_id, std::nan("")), std::invalid_argument);
  for (auto call : {+[](Client& k) { k.execution("x9"); }, +[](Client& k) { k.cancelExecution("x9"); },
                    +[](Client& k) { k.sense("x9", "isEmptyBottle(bottle0)", "true"); }}) {
    try {
      call(c);
      ADD_FAILURE() << "an unknown execution answered";
    } catch (const ApiError& e) {
      EXPECT_EQ(e.status(), 404) << e.what();
    }
  }
  EXPECT_THROW(c.sense("x9", "", "true"), std::invalid_argument);
  EXPECT_THROW(c.sense("x9", "isEmptyBottle(bottle0)", ""), std::invalid_argument);
  expectHealthy();
}

TEST_F(DdsServiceTest, KvpctlExecutionCommandExitCodes) {
  EXPECT_EQ(kvpctl("robots"), 0) << kvpctlOutput();
  EXPECT_NE(kvpctlOutput().find("\"robots\""), std::string::npos) << kvpctlOutput();
  EXPECT_EQ(kvpctl("knowledge"), 0) << kvpctlOutput();
  EXPECT_NE(kvpctlOutput().find("\"objects\""), std::string::npos) << kvpctlOutput();
  EXPECT_EQ(kvpctl("execute p999"), 3) << kvpctlOutput();
  EXPECT_NE(kvpctlOutput().find("not_found"), std::string::npos) << kvpctlOutput();
  EXPECT_EQ(kvpctl("execute p999 --wait"), 3) << kvpctlOutput();
  EXPECT_EQ(kvpctl("execution x9"), 3) << kvpctlOutput();
  EXPECT_EQ(kvpctl("cancel x9"), 3) << kvpctlOutput();
  EXPECT_EQ(kvpctl("sense x9 'isEmptyBottle(bottle0)' true"), 3) << kvpctlOutput();
  // Usage errors never reach the server.
  for (const char* args :
       {"execute", "execute p1 --speed 0", "execute p1 --speed -2", "execute p1 --speed 1001",
        "execute p1 --speed fast", "execute p1 --format json", "execute p1 --format xml",
        "execute p1 --wait --wait-timeout 0", "execution", "cancel", "sense x1", "sense x1 'isEmptyBottle(bottle0)'",
        "sense x1 ' ' true", "sense x1 'isEmptyBottle(bottle0)' ''"}) {
    EXPECT_EQ(kvpctl(args), 2) << args << ": " << kvpctlOutput();
  }
  EXPECT_NE(kvpctlOutput().find("the value is empty"), std::string::npos) << kvpctlOutput();
  kvpctl("execute p1 --speed 0");
  EXPECT_NE(kvpctlOutput().find("(0, 1000]"), std::string::npos) << kvpctlOutput();
}

}  // namespace
}  // namespace kvp::test
