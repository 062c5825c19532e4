// The demo path through the real kvp-server binary (deploy/demo.sh does the
// same by hand): kvp-server --dds-domain N with kvp-fake-robot and
// kvp-fake-vision as child processes; POST /v1/plan on the scene, POST
// /v1/execute, GET /v1/executions/{id} until it ends. Also: a value posted
// with POST /v1/sense drives the branch, vision detections change the
// scene (attributes, new objects, moved objects), and a server without DDS
// answers the execution routes with 409; kvpctl execute, execution, cancel,
// sense and robots against it; a bottle vision sees moved during an
// execution is replanned for; a second execution starts where the first
// left the arms; kvp-server killed mid-execution and started again on its
// store; after a cancel mid-motion the arms are brought home. Each test has
// its own DDS domain id (101, 199, 200, 212, 213, 217..220, 223..225, 228..230).

#include <gtest/gtest.h>
#include <httplib.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <thread>

#include "child_process.h"
#include "server_process.h"

namespace kvp::e2e {
namespace {

// Where each bottle ends per the trace: the last putDown(robot, object, place).
std::map<std::string, std::string> placesAfter(const json& execution) {
  std::map<std::string, std::string> at{
      {"bottle0", "far_left"}, {"bottle1", "left_back"}, {"bottle2", "far_right"}, {"bottle3", "right"}};
  static const std::regex put(R"(^putDown\((\w+), (\w+), (\w+)\)$)");
  for (const json& e : execution["trace"]) {
    std::smatch m;
    const std::string text = e.value("text", "");
    if (e.value("kind", "") == "action" && std::regex_match(text, m, put)) at[m[2]] = m[3];
  }
  return at;
}

std::string truthFile(const std::string& name, const std::string& text) {
  const std::string path = kOut + "server_truth_" + name + ".json";
  std::ofstream(path) << text;
  return path;
}

// Object `name` of a GET /v1/scene reply, or null.
json sceneObject(const Reply& r, const std::string& name) {
  if (r.status != 200) return nullptr;
  for (const json& o : r.body["scene"]["objects"])
    if (o.value("name", "") == name) return o;
  return nullptr;
}

// Waits for the robots to be live in GET /v1/robots.
bool robotsLive(Server& server) {
  Reply r = server.waitFor(
      "/v1/robots",
      [](const Reply& x) {
        if (x.status != 200 || !x.body.contains("robots") || x.body["robots"].empty()) return false;
        for (const json& robot : x.body["robots"])
          if (!robot.value("live", false)) return false;
        return true;
      },
      15s);
  return r.status == 200 && !r.body["robots"].empty();
}

// kvp-fake-robot (--speed `robot_speed`, then `robot_flags`) and kvp-server
// on `domain`, logs named after `name`; prepare() waits for the server to be
// ready and the robots live, and plans on the scene.
struct Stage {
  Stage(const std::string& name, int domain, const std::string& robot_speed = "50",
        const std::vector<std::string>& robot_flags = {})
      : robot(robotArgs(domain, robot_speed, robot_flags), kOut + "server_robot_" + name + ".log"),
        server(name, domain) {}
  static std::vector<std::string> robotArgs(int domain, const std::string& speed,
                                            const std::vector<std::string>& flags) {
    std::vector<std::string> args{kBin + "kvp-fake-robot", "--scene", kScene, "--dds-domain",
                                  std::to_string(domain),  "--speed", speed};
    args.insert(args.end(), flags.begin(), flags.end());
    return args;
  }
  // "" once all is set (plan_id: a solved plan on the scene, by `search` if
  // given, with the `extra` fields of the plan request), else what is not.
  std::string prepare(const std::string& search = "", const json& extra = json::object()) {
    if (server.waitFor("/v1/ready", ready, 30s).status != 200) return "kvp-server not ready: " + server.log();
    if (!robotsLive(server)) return "robots not live: " + server.log() + robot.log();
    json request{{"domain", "bartender/domain.kvp"}, {"problem", "scene"}};
    request.update(extra);
    if (!search.empty()) request["search"] = search;
    Reply plan = server.call("POST", "/v1/plan", request);
    if (plan.status != 200 || plan.body.value("status", "") != "solved") return "no plan: " + plan.body.dump();
    plan_id = plan.body["plan_id"];
    return "";
  }

  ChildProcess robot;
  Server server;
  std::string plan_id;
};

TEST(ServerOverDds, ScenePlanRequestedOverHttpIsExecutedOnTheFakeRobot) {
  const int domain = 217;
  ChildProcess robot(
      {kBin + "kvp-fake-robot", "--scene", kScene, "--dds-domain", std::to_string(domain), "--speed", "50"},
      kOut + "server_robot_plan.log");
  ChildProcess vision({kBin + "kvp-fake-vision", "--scene", kScene, "--truth",
                       truthFile("plan", R"({"isEmptyBottle": {"bottle0": true, "bottle1": false, "bottle2": true}})"),
                       "--dds-domain", std::to_string(domain)},
                      kOut + "server_vision_plan.log");
  Server server("plan", domain);
  ASSERT_EQ(server.waitFor("/v1/ready", ready, 30s).status, 200) << server.log();
  ASSERT_TRUE(robotsLive(server)) << server.log() << robot.log();

  Reply plan = server.call("POST", "/v1/plan", {{"domain", "bartender/domain.kvp"}, {"problem", "scene"}});
  ASSERT_EQ(plan.status, 200) << plan.body.dump();
  ASSERT_EQ(plan.body["status"], "solved") << plan.body.dump();
  EXPECT_TRUE(plan.body["stats"]["timing"].contains("planning")) << plan.body["stats"].dump();

  // Errors first: an unknown plan, a missing field, a bad speed.
  EXPECT_EQ(server.call("POST", "/v1/execute", {{"plan_id", "p999"}}).status, 404);
  EXPECT_EQ(server.call("POST", "/v1/execute", json::object()).status, 400);
  Reply bad_speed = server.call("POST", "/v1/execute", {{"plan_id", plan.body["plan_id"]}, {"speed", -1}});
  EXPECT_EQ(bad_speed.status, 400);
  EXPECT_EQ(bad_speed.body["error"]["where"]["path"], "speed") << bad_speed.body.dump();

  Reply started = server.call("POST", "/v1/execute", {{"plan_id", plan.body["plan_id"]}});
  ASSERT_EQ(started.status, 202) << started.body.dump();
  const std::string id = started.body["execution_id"];
  // One execution at a time: the robots are shared.
  Reply second = server.call("POST", "/v1/execute", {{"plan_id", plan.body["plan_id"]}});
  EXPECT_EQ(second.status, 409) << second.body.dump();

  Reply done = server.waitFor("/v1/executions/" + id, ended, 30s);
  ASSERT_EQ(done.status, 200);
  ASSERT_EQ(done.body["state"], "succeeded") << done.body.dump(1) << server.log();
  EXPECT_EQ(done.body["plan_id"], plan.body["plan_id"]);
  EXPECT_EQ(done.body["sensed"]["isEmptyBottle(bottle0)"], "true");
  EXPECT_EQ(done.body["sensed"]["isEmptyBottle(bottle1)"], "false");
  EXPECT_EQ(done.body["sensed"]["isEmptyBottle(bottle2)"], "true");
  std::map<std::string, std::string> at = placesAfter(done.body);
  EXPECT_EQ(at["bottle0"], "dishwasher");
  EXPECT_EQ(at["bottle1"], "left_back");
  EXPECT_EQ(at["bottle2"], "dishwasher");
  EXPECT_EQ(at["bottle3"], "right");

  // Ended: cancelling changes nothing (as a finished plan's); unknown ids are 404.
  Reply late = server.call("POST", "/v1/executions/" + id + "/cancel");
  EXPECT_EQ(late.status, 200);
  EXPECT_EQ(late.body.value("cancelled", true), false) << late.body.dump();
  EXPECT_EQ(server.call("GET", "/v1/executions/" + id).body.value("state", ""), "succeeded");
  EXPECT_EQ(server.call("GET", "/v1/executions/x999").status, 404);
  EXPECT_EQ(server.call("POST", "/v1/executions/x999/cancel").status, 404);

  // The world model: the robots and the objects vision reports.
  Reply knowledge = server.call("GET", "/v1/knowledge");
  ASSERT_EQ(knowledge.status, 200);
  std::set<std::string> seen;
  for (const json& o : knowledge.body["objects"]) seen.insert(o.value("object", ""));
  EXPECT_TRUE(seen.count("bottle0")) << knowledge.body.dump();
}

TEST(ServerOverDds, ValuesPostedToSenseDriveTheBranch) {
  // No vision: the values come only from POST /v1/sense, opposite to the
  // run above (bottle0 full, bottle1 and bottle2 empty).
  Stage stage("sense", 218);
  ASSERT_EQ(stage.prepare(), "");
  Server& server = stage.server;

  EXPECT_EQ(server.call("POST", "/v1/sense", {{"execution_id", "x999"}, {"fluent", "f"}, {"value", "true"}}).status,
            404);
  Reply started = server.call("POST", "/v1/execute", {{"plan_id", stage.plan_id}});
  ASSERT_EQ(started.status, 202) << started.body.dump();
  const std::string id = started.body["execution_id"];
  EXPECT_EQ(server.call("POST", "/v1/sense", {{"execution_id", id}, {"fluent", ""}, {"value", "true"}}).status, 400);
  const std::map<std::string, bool> posted{{"bottle0", false}, {"bottle1", true}, {"bottle2", true}};
  for (const auto& [bottle, empty] : posted) {
    Reply r = server.call("POST", "/v1/sense",
                          {{"execution_id", id}, {"fluent", "isEmptyBottle(" + bottle + ")"}, {"value", empty}});
    ASSERT_EQ(r.status, 202) << r.body.dump();
  }
  Reply done = server.waitFor("/v1/executions/" + id, ended, 30s);
  ASSERT_EQ(done.body["state"], "succeeded") << done.body.dump(1) << server.log();
  std::map<std::string, std::string> at = placesAfter(done.body);
  EXPECT_EQ(at["bottle0"], "far_left");
  EXPECT_EQ(at["bottle1"], "dishwasher");
  EXPECT_EQ(at["bottle2"], "dishwasher");
  int injected = 0;
  for (const json& e : done.body["trace"])
    injected += e.value("kind", "") == "sensed" && e.value("source", "") == "injected";
  EXPECT_EQ(injected, 3) << done.body.dump(1);
}

TEST(ServerOverDds, ASecondExecutionStartsWhereTheFirstLeftTheArms) {
  // No vision: the values are posted. After the first execution the arms
  // are not at home and the bottles not where the scene file has them; the
  // second plan must start from there, or its first motion fails the
  // robots' start check.
  Stage stage("twice", 213);
  ASSERT_EQ(stage.prepare(), "");
  Server& server = stage.server;
  auto run = [&](const std::string& plan_id, const std::map<std::string, bool>& empty) {
    Reply started = server.call("POST", "/v1/execute", {{"plan_id", plan_id}});
    if (started.status != 202) return started.body;
    const std::string id = started.body["execution_id"];
    for (const auto& [bottle, value] : empty) {
      server.call("POST", "/v1/sense",
                  {{"execution_id", id}, {"fluent", "isEmptyBottle(" + bottle + ")"}, {"value", value}});
    }
    return server.waitFor("/v1/executions/" + id, ended, 30s).body;
  };
  json first = run(stage.plan_id, {{"bottle0", false}, {"bottle1", true}, {"bottle2", true}});
  ASSERT_EQ(first.value("state", ""), "succeeded") << first.dump(1) << server.log();
  // The scene knows what the execution did.
  Reply scene = server.call("GET", "/v1/scene");
  EXPECT_EQ(sceneObject(scene, "bottle1")["at"], "dishwasher") << scene.body.dump();
  EXPECT_EQ(sceneObject(scene, "bottle0")["at"], "far_left") << scene.body.dump();
  // A new bottle where bottle1 stood, and a plan for it.
  ASSERT_EQ(
      server.call("POST", "/v1/scene/objects", {{"name", "bottle9"}, {"type", "bottle"}, {"at", "left_back"}}).status,
      201);
  Reply plan = server.call("POST", "/v1/plan", {{"domain", "bartender/domain.kvp"}, {"problem", "scene"}});
  ASSERT_EQ(plan.body.value("status", ""), "solved") << plan.body.dump();
  json second = run(plan.body["plan_id"], {{"bottle9", true}});
  EXPECT_EQ(second.value("state", ""), "succeeded") << second.dump(1) << server.log();
  EXPECT_EQ(placesAfter(second)["bottle9"], "dishwasher") << second.dump(1);
}

TEST(ServerOverDds, AfterACancelMidMotionTheArmsAreBroughtHomeAndTheNextPlanRuns) {
  // The robot plays trajectories in real time, so that the cancel lands
  // while an arm moves and leaves it between places.
  Stage stage("home", 101, "1");
  ASSERT_EQ(stage.prepare(), "");
  Server& server = stage.server;
  const std::map<std::string, bool> empty{{"bottle0", false}, {"bottle1", true}, {"bottle2", true}, {"bottle3", false}};
  auto start = [&](const std::string& plan_id, double speed) -> std::string {
    Reply started = server.call("POST", "/v1/execute", {{"plan_id", plan_id}, {"speed", speed}});
    if (started.status != 202) return "";
    const std::string id = started.body["execution_id"];
    for (const auto& [bottle, value] : empty) {
      server.call("POST", "/v1/sense",
                  {{"execution_id", id}, {"fluent", "isEmptyBottle(" + bottle + ")"}, {"value", value}});
    }
    return id;
  };
  auto moves = [](const json& execution) {
    int n = 0;
    for (const json& e : execution.value("trace", json::array())) n += e.value("kind", "") == "move";
    return n;
  };
  // Every joint of every robot, as GET /v1/robots has it.
  auto joints = [](const Reply& r) {
    std::map<std::string, double> out;
    for (const json& robot : r.body.value("robots", json::array()))
      for (const json& j : robot.value("joints", json::array()))
        out[robot.value("robot", "") + "/" + j.value("name", "")] = j.value("position", 0.0);
    return out;
  };
  const std::map<std::string, double> at_home = joints(server.call("GET", "/v1/robots"));
  const std::string first = start(stage.plan_id, 1);
  ASSERT_FALSE(first.empty());
  // Cancelled once an arm is well on its way: 0.3 rad from where it began,
  // beyond the executor's start tolerance (0.1 rad).
  auto on_its_way = [&](const Reply& r) {
    for (const auto& [joint, position] : joints(r))
      if (at_home.count(joint) && std::abs(position - at_home.at(joint)) > 0.3) return true;
    return false;
  };
  ASSERT_TRUE(on_its_way(server.waitFor("/v1/robots", on_its_way, 30s))) << server.log();
  ASSERT_EQ(server.call("POST", "/v1/executions/" + first + "/cancel").body.value("cancelled", false), true);
  EXPECT_EQ(server.waitFor("/v1/executions/" + first, ended, 30s).body.value("state", ""), "cancelled");

  // A plan now starts that arm at home: its execution stops before anything
  // moves, and says why.
  Reply plan = server.call("POST", "/v1/plan", {{"domain", "bartender/domain.kvp"}, {"problem", "scene"}});
  ASSERT_EQ(plan.body.value("status", ""), "solved") << plan.body.dump();
  const std::string refused = start(plan.body["plan_id"], 8);
  ASSERT_FALSE(refused.empty());
  json second = server.waitFor("/v1/executions/" + refused, ended, 30s).body;
  EXPECT_EQ(second.value("state", ""), "failed") << second.dump(1);
  EXPECT_NE(second.value("reason", "").find("from the planned start"), std::string::npos) << second.dump(1);
  EXPECT_NE(second.value("reason", "").find("bring it there first"), std::string::npos) << second.dump(1);
  EXPECT_EQ(moves(second), 0) << second.dump(1);

  // Home: one motion for each arm that stopped on its way (with the arms at
  // once, both may have been moving), none for an arm at home.
  std::set<std::string> away;
  for (const auto& [joint, position] : joints(server.call("GET", "/v1/robots")))
    if (at_home.count(joint) && std::abs(position - at_home.at(joint)) > 1e-3)
      away.insert(joint.substr(0, joint.find('/')));
  ASSERT_FALSE(away.empty());
  Reply home = server.call("POST", "/v1/robots/home", {{"speed", 8}});
  ASSERT_EQ(home.status, 202) << home.body.dump();
  ASSERT_EQ(home.body["moving"].size(), away.size()) << home.body.dump();
  EXPECT_EQ(home.body["unmoved"].size(), 2 - away.size()) << home.body.dump();
  json homed = server.waitFor("/v1/executions/" + home.body["execution_id"].get<std::string>(), ended, 60s).body;
  ASSERT_EQ(homed.value("state", ""), "succeeded") << homed.dump(1) << server.log();
  EXPECT_EQ(homed.value("plan_id", ""), "home");
  // Every arm is home now: nothing to do.
  Reply again = server.call("POST", "/v1/robots/home", json::object());
  EXPECT_EQ(again.status, 200) << again.body.dump();
  EXPECT_TRUE(again.body["execution_id"].is_null()) << again.body.dump();
  EXPECT_TRUE(again.body["moving"].empty()) << again.body.dump();

  // And the next plan runs to its end.
  plan = server.call("POST", "/v1/plan", {{"domain", "bartender/domain.kvp"}, {"problem", "scene"}});
  ASSERT_EQ(plan.body.value("status", ""), "solved") << plan.body.dump();
  const std::string third = start(plan.body["plan_id"], 8);
  ASSERT_FALSE(third.empty());
  json done = server.waitFor("/v1/executions/" + third, ended, 120s).body;
  EXPECT_EQ(done.value("state", ""), "succeeded") << done.dump(1) << server.log();
  EXPECT_EQ(placesAfter(done)["bottle1"], "dishwasher") << done.dump(1);

  // A move request: the left arm's first joint 0.2 rad on from where it stands.
  const json robots = server.call("GET", "/v1/robots").body;
  json left;
  for (const json& r : robots["robots"])
    if (r.value("robot", "") == "arm_left") left = r;
  ASSERT_TRUE(left.is_object()) << robots.dump();
  const std::string joint = left["joints"][0]["name"];
  const double target = left["joints"][0]["position"].get<double>() + 0.2;
  Reply move = server.call("POST", "/v1/robots/arm_left/move", {{"joints", {{joint, target}}}, {"speed", 8}});
  ASSERT_EQ(move.status, 202) << move.body.dump();
  EXPECT_EQ(move.body["moving"], json::array({"robotleft"})) << move.body.dump();
  json moved = server.waitFor("/v1/executions/" + move.body["execution_id"].get<std::string>(), ended, 60s).body;
  ASSERT_EQ(moved.value("state", ""), "succeeded") << moved.dump(1) << server.log();
  EXPECT_EQ(moved.value("plan_id", ""), "move");
  Reply after = server.waitFor(
      "/v1/robots",
      [&](const Reply& r) {
        for (const json& robot : r.body.value("robots", json::array()))
          if (robot.value("robot", "") == "arm_left")
            return std::abs(robot["joints"][0]["position"].get<double>() - target) < 0.01;
        return false;
      },
      5s);
  EXPECT_EQ(after.status, 200);
  // Bad moves say what is wrong and where.
  Reply unknown = server.call("POST", "/v1/robots/arm_left/move", {{"joints", {{"no_such_joint", 0.0}}}});
  EXPECT_EQ(unknown.status, 400) << unknown.body.dump();
  EXPECT_NE(unknown.body.dump().find("has no arm joint 'no_such_joint'"), std::string::npos) << unknown.body.dump();
  EXPECT_EQ(server.call("POST", "/v1/robots/nobody/move", {{"joints", {{joint, 0.0}}}}).status, 404);
  EXPECT_EQ(server.call("POST", "/v1/robots/arm_left/move", {{"joints", {{joint, 1e6}}}}).status, 400);
  EXPECT_EQ(server.call("POST", "/v1/robots/arm_left/move", {{"joints", json::object()}}).status, 400);
  EXPECT_EQ(server.call("POST", "/v1/robots/arm_left/move", {{"joints", {{std::string(300, 'j'), 0.0}}}}).status, 400);
  // And home again, from there.
  Reply back = server.call("POST", "/v1/robots/home", json::object());
  ASSERT_EQ(back.status, 202) << back.body.dump();
  EXPECT_EQ(server.waitFor("/v1/executions/" + back.body["execution_id"].get<std::string>(), ended, 60s)
                .body.value("state", ""),
            "succeeded");
}

TEST(ServerOverDds, AnExecutionOfAPlanWithoutMotionsSaysSo) {
  // The geometry-free bartender on the scene: a solved plan that moves no
  // robot. It "succeeds" at once; the answers say why nothing moved.
  Stage stage("nomotion", 199);
  ASSERT_EQ(stage.prepare(), "");
  Reply plan = stage.server.call("POST", "/v1/plan", {{"domain", "bartender-symbolic"}, {"problem", "scene"}});
  if (plan.status != 200 || plan.body.value("status", "") != "solved") GTEST_SKIP() << plan.body.dump();
  ASSERT_TRUE(plan.body["motions"].empty()) << plan.body["motions"].dump();
  Reply started = stage.server.call("POST", "/v1/execute", {{"plan_id", plan.body["plan_id"]}});
  ASSERT_EQ(started.status, 202) << started.body.dump();
  ASSERT_TRUE(started.body.contains("warnings")) << started.body.dump();
  EXPECT_NE(started.body["warnings"][0].get<std::string>().find("no motions"), std::string::npos);
  Reply done = stage.server.waitFor("/v1/executions/" + started.body["execution_id"].get<std::string>(), ended, 30s);
  EXPECT_TRUE(done.body.contains("warnings")) << done.body.dump(1);
}

TEST(ServerOverDds, DetectionsBecomeSceneKnowledgeAndNewObjects) {
  const int domain = 219;
  ChildProcess vision(
      {kBin + "kvp-fake-vision", "--scene", kScene, "--truth",
       truthFile("detect", R"({"isEmptyBottle": {"bottle0": true, "bottle1": false}})"), "--with-attributes",
       "--add-object", "bottle9:bottle:left@0.2", "--dds-domain", std::to_string(domain)},
      kOut + "server_vision_detect.log");
  Server server("detect", domain);
  ASSERT_EQ(server.waitFor("/v1/ready", ready, 30s).status, 200) << server.log();
  Reply scene = server.waitFor(
      "/v1/scene",
      [&](const Reply& r) {
        json b0 = sceneObject(r, "bottle0"), b1 = sceneObject(r, "bottle1");
        return !sceneObject(r, "bottle9").is_null() && b0.is_object() && b1.is_object() &&
               b0.value("attributes", json::object()).value("isEmptyBottle", false) &&
               !b1.value("attributes", json::object()).value("isEmptyBottle", true);
      },
      15s);
  EXPECT_TRUE(sceneObject(scene, "bottle9").is_object()) << scene.body.dump() << server.log();
  EXPECT_EQ(sceneObject(scene, "bottle0")["attributes"]["isEmptyBottle"], true) << scene.body.dump();
  EXPECT_EQ(sceneObject(scene, "bottle1")["attributes"]["isEmptyBottle"], false) << scene.body.dump();
  // bottle2 is not in the truth file: still unknown.
  EXPECT_FALSE(sceneObject(scene, "bottle2").value("attributes", json::object()).contains("isEmptyBottle"));
  // The plan on the changed scene knows bottle0 and bottle1 and senses only bottle2 (and bottle9).
  Reply plan = server.call("POST", "/v1/plan", {{"domain", "bartender/domain.kvp"}, {"problem", "scene"}});
  ASSERT_EQ(plan.status, 200) << plan.body.dump();
  EXPECT_EQ(plan.body["status"], "solved") << plan.body.dump();
}

TEST(ServerOverDds, ABottleVisionSeesElsewhereMovesInTheScene) {
  // Vision reports bottle1 moved from left_back to left, and bottle0 2 mm
  // off its place (within the 5 mm tolerance: the scene keeps it).
  const int domain = 223;
  Server server("move", domain);
  ASSERT_EQ(server.waitFor("/v1/ready", ready, 30s).status, 200) << server.log();
  // The scene as it is before vision starts (its moves are timed from its
  // own start, so starting it first would race this read).
  const json before = server.call("GET", "/v1/scene").body;
  ChildProcess vision(
      {kBin + "kvp-fake-vision", "--scene", kScene, "--truth", truthFile("move", "{}"), "--move", "bottle1:left@0.3",
       "--move", "bottle0:-1.198,0.35,0.9@0.3", "--dds-domain", std::to_string(domain)},
      kOut + "server_vision_move.log");
  Reply scene = server.waitFor(
      "/v1/scene",
      [&](const Reply& r) {
        json b1 = sceneObject(r, "bottle1");
        return b1.is_object() && b1.value("at", "") == "left";
      },
      15s);
  const json b1 = sceneObject(scene, "bottle1");
  ASSERT_TRUE(b1.is_object()) << scene.body.dump() << server.log();
  ASSERT_EQ(b1.value("at", ""), "left") << b1.dump() << server.log() << vision.log();
  EXPECT_NEAR(b1["pose"]["position"][0].get<double>(), -0.75, 1e-9) << b1.dump();
  EXPECT_NEAR(b1["pose"]["position"][1].get<double>(), 0.45, 1e-9) << b1.dump();
  // The detections go on at 10 Hz: bottle0's 2 mm never moves it, and
  // bottle1's move is one new scene version, not one per detection.
  std::this_thread::sleep_for(1s);
  scene = server.call("GET", "/v1/scene");
  EXPECT_EQ(scene.body["version"].get<int>(), before["version"].get<int>() + 1) << scene.body.dump();
  const json b0 = sceneObject(scene, "bottle0");
  EXPECT_EQ(b0.value("at", ""), "far_left");
  EXPECT_NEAR(b0["pose"]["position"][0].get<double>(), -1.2, 1e-9) << b0.dump();

  // GET /v1/knowledge has what vision reports: both where they were seen.
  Reply knowledge = server.call("GET", "/v1/knowledge");
  ASSERT_EQ(knowledge.status, 200);
  std::map<std::string, json> seen;
  for (const json& o : knowledge.body["objects"]) seen[o.value("object", "")] = o;
  ASSERT_TRUE(seen.count("bottle1") && seen.count("bottle0")) << knowledge.body.dump();
  EXPECT_NEAR(seen["bottle1"]["pose"]["position"][0].get<double>(), -0.75, 1e-9);
  EXPECT_NEAR(seen["bottle0"]["pose"]["position"][0].get<double>(), -1.198, 1e-9);

  // A plan on the scene looks for bottle1 where it now stands.
  Reply plan = server.call("POST", "/v1/plan", {{"domain", "bartender/domain.kvp"}, {"problem", "scene"}});
  ASSERT_EQ(plan.status, 200) << plan.body.dump();
  ASSERT_EQ(plan.body["status"], "solved") << plan.body.dump();
  const std::string text = server.text("/v1/plans/" + plan.body["plan_id"].get<std::string>() + "?format=text");
  EXPECT_NE(text.find("senseIfEmpty(bottle1, left, camera)"), std::string::npos) << text;
  EXPECT_EQ(text.find("senseIfEmpty(bottle1, left_back"), std::string::npos) << text;
  EXPECT_NE(server.log().find("object 'bottle1' moved"), std::string::npos) << server.log();
}

TEST(ServerOverDds, ABottleAddedDuringExecutionIsReplannedForAndCleared) {
  // bottle0 is empty and goes the long way (a hand-off); vision starts once
  // the execution runs and then reports a new, empty bottle9 on the bar.
  const int domain = 220;
  Stage stage("replan", domain, "200");
  ASSERT_EQ(stage.prepare(), "");
  Server& server = stage.server;
  Reply started = server.call("POST", "/v1/execute", {{"plan_id", stage.plan_id}});
  ASSERT_EQ(started.status, 202) << started.body.dump();
  ChildProcess vision({kBin + "kvp-fake-vision", "--scene", kScene, "--truth",
                       truthFile("replan", R"({"isEmptyBottle": {"bottle0": true, "bottle1": false, "bottle2": false,
                                              "bottle9": true}})"),
                       "--add-object", "bottle9:bottle:left@0.3", "--dds-domain", std::to_string(domain)},
                      kOut + "server_vision_replan.log");
  Reply done = server.waitFor("/v1/executions/" + started.body["execution_id"].get<std::string>(), ended, 60s);
  ASSERT_EQ(done.status, 200);
  ASSERT_EQ(done.body["state"], "succeeded") << done.body.dump(1) << server.log();
  EXPECT_GE(done.body["replans"].get<int>(), 1) << done.body.dump(1);
  std::map<std::string, std::string> at = placesAfter(done.body);
  EXPECT_EQ(at["bottle0"], "dishwasher") << done.body.dump(1);
  EXPECT_EQ(at["bottle9"], "dishwasher") << done.body.dump(1);
  EXPECT_EQ(at["bottle1"], "left_back");
  EXPECT_EQ(at["bottle2"], "far_right");
}

TEST(ServerOverDds, AKnownObjectMovedDuringAnExecutionIsInItsTrace) {
  // A slow execution; vision starts once it runs and sees bottle3 (which the
  // plan never touches) 12 mm further along the bar.
  const int domain = 228;
  Stage stage("moved", domain);
  ASSERT_EQ(stage.prepare(), "");
  Server& server = stage.server;
  Reply started = server.call("POST", "/v1/execute", {{"plan_id", stage.plan_id}, {"speed", 0.05}});
  ASSERT_EQ(started.status, 202) << started.body.dump();
  const std::string id = started.body["execution_id"];
  ChildProcess vision({kBin + "kvp-fake-vision", "--scene", kScene, "--truth",
                       truthFile("moved", R"({"isEmptyBottle": {"bottle0": true, "bottle1": true, "bottle2": true}})"),
                       "--move", "bottle3:0.762,0.45,0.9@0", "--dds-domain", std::to_string(domain)},
                      kOut + "server_vision_moved.log");
  auto traced = [](const Reply& r) {
    if (r.status != 200 || !r.body.contains("trace")) return false;
    for (const json& e : r.body["trace"])
      if (e.value("kind", "") == "object moved" && e.value("text", "") == "bottle3") return true;
    return false;
  };
  Reply running = server.waitFor("/v1/executions/" + id, traced, 20s);
  EXPECT_TRUE(traced(running)) << running.body.dump(1) << server.log();
  EXPECT_EQ(running.body.value("state", ""), "running") << running.body.dump(1);
  for (const json& e : running.body["trace"]) {
    if (e.value("kind", "") != "object moved") continue;
    EXPECT_NE(e.value("value", "").find("to [0.762, 0.450, 0.900] at right"), std::string::npos) << e.dump();
  }
  const json b3 = sceneObject(server.call("GET", "/v1/scene"), "bottle3");
  ASSERT_TRUE(b3.is_object());
  EXPECT_NEAR(b3["pose"]["position"][0].get<double>(), 0.762, 1e-9) << b3.dump();
  EXPECT_EQ(server.call("POST", "/v1/executions/" + id + "/cancel").status, 200);
  EXPECT_TRUE(ended(server.waitFor("/v1/executions/" + id, ended, 10s)));
}

// Where `object` ends per the trace of `execution`, from `from`: the place
// of its last putDown, "hand" if picked up and not put down since.
std::string endsAt(const json& execution, const std::string& object, std::string from) {
  static const std::regex act(R"(^(pickUp|putDown)\((\w+), (\w+), (\w+)\)$)");
  for (const json& e : execution["trace"]) {
    std::smatch m;
    const std::string text = e.value("text", "");
    if (e.value("kind", "") == "action" && std::regex_match(text, m, act) && m[3] == object)
      from = m[1] == "pickUp" ? "hand" : std::string(m[4]);
  }
  return from;
}

// Whether the trace of `execution` has an entry of `kind` whose text matches `text`.
bool traced(const json& execution, const std::string& kind, const std::regex& text) {
  if (!execution.is_object() || !execution.contains("trace")) return false;
  for (const json& e : execution["trace"])
    if (e.value("kind", "") == kind && std::regex_search(e.value("text", ""), text)) return true;
  return false;
}

// A run of the plan (by `search`) with bottle0 and
// bottle2 empty and bottle1 full (posted values, no vision at first): the
// left arm takes bottle0 first, then the right arm clears bottle2. Once
// bottle0's pickUp has begun, vision starts and reports `moved` at
// `location`; the execution must replan from there. The ended execution,
// the scene after it and the logs.
struct MovedRun {
  json done, scene;
  std::string logs;
};
MovedRun runWithAMove(const std::string& name, int domain, const std::string& search, const std::string& moved,
                      const std::string& location, const json& plan_extra = json::object()) {
  MovedRun out;
  Stage stage(name, domain, "2");
  if (std::string why = stage.prepare(search, plan_extra); !why.empty()) {
    out.logs = why;
    return out;
  }
  Server& server = stage.server;
  Reply started = server.call("POST", "/v1/execute", {{"plan_id", stage.plan_id}});
  if (started.status != 202) {
    out.logs = started.body.dump();
    return out;
  }
  const std::string id = started.body["execution_id"];
  for (const auto& [bottle, empty] :
       std::map<std::string, bool>{{"bottle0", true}, {"bottle1", false}, {"bottle2", true}})
    server.call("POST", "/v1/sense",
                {{"execution_id", id}, {"fluent", "isEmptyBottle(" + bottle + ")"}, {"value", empty}});
  const std::regex first_pick(R"(^pickUp\(robotleft, bottle0, far_left\)$)");
  Reply picking = server.waitFor(
      "/v1/executions/" + id, [&](const Reply& r) { return ended(r) || traced(r.body, "action", first_pick); }, 30s);
  std::unique_ptr<ChildProcess> vision;
  if (!ended(picking)) {
    vision = std::make_unique<ChildProcess>(
        std::vector<std::string>{
            kBin + "kvp-fake-vision", "--scene", kScene, "--truth",
            truthFile(name, R"({"isEmptyBottle": {"bottle0": true, "bottle1": false, "bottle2": true}})"), "--move",
            moved + ":" + location + "@0", "--dds-domain", std::to_string(domain)},
        kOut + "server_vision_" + name + ".log");
  }
  out.done = server.waitFor("/v1/executions/" + id, ended, 120s).body;
  out.scene = server.call("GET", "/v1/scene").body;
  out.logs = server.log() + (vision ? vision->log() : "") + stage.robot.log();
  return out;
}

// The run succeeded, `object`'s move is in its trace and it replanned for it.
::testing::AssertionResult replannedFor(const MovedRun& run, const std::string& object) {
  const json& done = run.done;
  if (done.value("state", "") != "succeeded")
    return ::testing::AssertionFailure() << "not succeeded: " << done.dump(1) << run.logs;
  if (!traced(done, "object moved", std::regex("^" + object + "$")))
    return ::testing::AssertionFailure() << "no 'object moved' " << object << ": " << done.dump(1);
  if (done.value("replans", 0) < 1 || !traced(done, "replan", std::regex("^object moved " + object + "$")))
    return ::testing::AssertionFailure() << "no replan for " << object << ": " << done.dump(1);
  return ::testing::AssertionSuccess();
}

TEST(ServerOverDds, AnEmptyBottleMovedDuringAnExecutionIsReplannedForAndCleared) {
  // bottle2 (empty, not yet touched) is seen at "left" while the left arm
  // picks up bottle0: the replan starts with bottle0 in the left hand and
  // bottle2 at left, and both end in the dishwasher.
  // The default search (auto) replans. The plan keeps its own order
  // ("arrange": false): arranged for the arms at once, the right arm would
  // fetch bottle2 while the left one picks up bottle0.
  const MovedRun run = runWithAMove("move_empty", 229, "", "bottle2", "left", {{"arrange", false}});
  ASSERT_TRUE(replannedFor(run, "bottle2"));
  const json& done = run.done;
  // The old plan picked bottle2 up at far_right; the new one where it is now.
  EXPECT_FALSE(traced(done, "action", std::regex(R"(^pickUp\(\w+, bottle2, far_right\)$)"))) << done.dump(1);
  EXPECT_TRUE(traced(done, "action", std::regex(R"(^pickUp\(\w+, bottle2, left\)$)"))) << done.dump(1);
  // The replan knows what is in a hand: with bottle0 held when it replans
  // (the move is usually seen during that first pickUp; on a loaded machine
  // it can land after bottle0 was put down), the new plan puts it down
  // before any pickUp of it.
  bool replanned = false, held = false, put = false;
  for (const json& e : done["trace"]) {
    const std::string kind = e.value("kind", ""), text = e.value("text", "");
    if (!replanned && kind == "action" && text.find(", bottle0,") != std::string::npos) {
      held = text.rfind("pickUp(", 0) == 0;  // the last action on bottle0 before the replan
    }
    replanned |= kind == "replan";
    if (!replanned || !held || kind != "action") continue;
    if (text.rfind("putDown(robotleft, bottle0,", 0) == 0) put = true;
    if (text.find("pickUp(") == 0 && text.find(", bottle0,") != std::string::npos) {
      EXPECT_TRUE(put) << "picks up bottle0 from its hand: " << done.dump(1);
    }
  }
  std::map<std::string, std::string> at = placesAfter(done);
  EXPECT_EQ(at["bottle0"], "dishwasher") << done.dump(1);
  EXPECT_EQ(at["bottle2"], "dishwasher") << done.dump(1);
  EXPECT_EQ(at["bottle1"], "left_back");
  EXPECT_EQ(at["bottle3"], "right");
  EXPECT_EQ(endsAt(done, "bottle2", "left"), "dishwasher") << done.dump(1);
  // The replan knows the values sensed so far: what was sensed before it
  // is not sensed again after it (the plan senses each bottle when it needs
  // to, so the bottles not yet reached are sensed after the replan).
  replanned = false;
  std::set<std::string> sensed_before;
  for (const json& e : done["trace"]) {
    const std::string kind = e.value("kind", ""), text = e.value("text", "");
    replanned |= kind == "replan";
    if (!replanned && kind == "sensed") sensed_before.insert(text);
    if (replanned && kind == "action" && text.rfind("senseIfEmpty(", 0) == 0) {
      const std::string bottle = text.substr(13, text.find(',') - 13);
      EXPECT_EQ(sensed_before.count("isEmptyBottle(" + bottle + ")"), 0u) << "sensed again: " << e.dump();
    }
  }
  EXPECT_FALSE(sensed_before.empty()) << done.dump(1);
  for (const json& e : done["trace"]) {
    if (e.value("kind", "") == "replan") {
      std::printf("[figure] replan for a moved empty bottle (default search): %.1f ms, %s\n",
                  1000 * e.value("duration", 0.0), e.value("value", "").c_str());
    }
  }
}

TEST(ServerOverDds, AFullBottleMovedDuringAnExecutionStaysWhereItWasMoved) {
  // bottle1 (full) is seen at "left" while the left arm picks up bottle0:
  // the execution replans, leaves bottle1 there and clears the empty ones.
  // The default search (auto): its replan leaves bottle1 alone.
  const MovedRun run = runWithAMove("move_full", 230, "", "bottle1", "left");
  ASSERT_TRUE(replannedFor(run, "bottle1"));
  const json& done = run.done;
  EXPECT_FALSE(traced(done, "action", std::regex(R"(bottle1, left_back\))"))) << done.dump(1);
  EXPECT_EQ(endsAt(done, "bottle1", "left"), "left") << done.dump(1);
  std::map<std::string, std::string> at = placesAfter(done);
  EXPECT_EQ(at["bottle0"], "dishwasher") << done.dump(1);
  EXPECT_EQ(at["bottle2"], "dishwasher") << done.dump(1);
  const json b1 = sceneObject(Reply{200, run.scene}, "bottle1");
  ASSERT_TRUE(b1.is_object()) << run.scene.dump();
  EXPECT_EQ(b1.value("at", ""), "left") << b1.dump();
}

TEST(ServerOverDds, AnObjectMovedToNoNamedLocationFailsTheExecutionWithTheReason) {
  // bottle1 is seen on the bar between places: the replan's scene has an
  // object on no location, which the scene problem refuses, so the
  // execution stops with that reason rather than plan without bottle1.
  const MovedRun run = runWithAMove("move_nowhere", 200, "", "bottle1", "-0.5,0.0,0.9");
  const json& done = run.done;
  ASSERT_EQ(done.value("state", ""), "failed") << done.dump(1) << run.logs;
  const std::string reason = done.value("reason", "");
  EXPECT_NE(reason.find("cannot replan for moved object bottle1"), std::string::npos) << reason;
  EXPECT_NE(reason.find("stands at no named location"), std::string::npos) << reason;
  EXPECT_TRUE(traced(done, "replan", std::regex("^object moved bottle1$"))) << done.dump(1);
  EXPECT_TRUE(traced(done, "stop", std::regex("^"))) << done.dump(1);
}

// kvpctl against `server`: its exit code and output.
std::pair<int, std::string> kvpctl(const Server& server, const std::string& args, const std::string& name) {
  const std::string out = kOut + "kvpctl_" + name + ".out";
  const std::string cmd = std::string(KVPCTL_BIN) + " --server " + server.url() + " " + args + " > " + out + " 2>&1";
  const int rc = std::system(cmd.c_str());
  std::ifstream in(out);
  std::stringstream text;
  text << in.rdbuf();
  return {WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, text.str()};
}

TEST(ServerOverDds, KvpctlExecuteWaitsAndPrintsTheTrace) {
  const int domain = 224;
  ChildProcess vision(
      {kBin + "kvp-fake-vision", "--scene", kScene, "--truth",
       truthFile("kvpctl", R"({"isEmptyBottle": {"bottle0": true, "bottle1": false, "bottle2": false}})"),
       "--dds-domain", std::to_string(domain)},
      kOut + "server_vision_kvpctl.log");
  Stage stage("kvpctl", domain);
  ASSERT_EQ(stage.prepare(), "");
  Server& server = stage.server;
  const std::string plan_id = stage.plan_id;
  auto [robots_rc, robots] = kvpctl(server, "robots", "robots");
  EXPECT_EQ(robots_rc, 0) << robots;
  EXPECT_NE(robots.find("\"live\": true"), std::string::npos) << robots;

  auto [rc, out] = kvpctl(server, "execute " + plan_id + " --speed 2 --wait", "execute");
  EXPECT_EQ(rc, 0) << out << server.log();
  EXPECT_NE(out.find("of plan " + plan_id + ": succeeded"), std::string::npos) << out;
  EXPECT_NE(out.find("putDown(robotright, bottle0, dishwasher)"), std::string::npos) << out;
  EXPECT_NE(out.find("isEmptyBottle(bottle1) = false"), std::string::npos) << out;
  static const std::regex heading(R"(^execution (x\d+) of plan)");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(out, m, heading)) << out;
  const std::string id = m[1];

  auto [json_rc, json_out] = kvpctl(server, "execution " + id + " --format json", "execution");
  EXPECT_EQ(json_rc, 0) << json_out;
  const json j = json::parse(json_out, nullptr, false);
  EXPECT_EQ(j.value("state", ""), "succeeded") << json_out;
  EXPECT_EQ(j.value("speed", 0.0), 2.0) << json_out;
  // It has ended: cancelling leaves it be (exit 0, as plan cancel); a sensed value is a conflict.
  auto [late_rc, late] = kvpctl(server, "cancel " + id, "cancel");
  EXPECT_EQ(late_rc, 0) << late;
  EXPECT_NE(late.find("already ended: " + id), std::string::npos) << late;
  EXPECT_EQ(kvpctl(server, "sense " + id + " 'isEmptyBottle(bottle0)' true", "sense").first, 3);

  // The arms stand where the plan left them, not where it starts them: home
  // brings them there, then has nothing to do.
  auto [home_rc, homed] = kvpctl(server, "home --speed 8 --wait", "home");
  EXPECT_EQ(home_rc, 0) << homed << server.log();
  EXPECT_NE(homed.find(": moving [\"robot"), std::string::npos) << homed;
  EXPECT_NE(homed.find("of plan home: succeeded"), std::string::npos) << homed;
  auto [idle_rc, idle] = kvpctl(server, "home", "home_idle");
  EXPECT_EQ(idle_rc, 0) << idle;
  EXPECT_NE(idle.find("every arm is home"), std::string::npos) << idle;
  EXPECT_EQ(kvpctl(server, "home --speed 0", "home_bad").first, 2);
  EXPECT_EQ(kvpctl(server, "move arm_left elbow", "move_bad").first, 2);
  EXPECT_EQ(kvpctl(server, "move arm_left elbow=x", "move_nan").first, 2);

  // A slow one: --wait gives up while it runs (exit 1); then cancel it.
  auto [slow_rc, slow] = kvpctl(server, "execute " + plan_id + " --speed 0.05 --wait --wait-timeout 0.5", "slow");
  EXPECT_EQ(slow_rc, 1) << slow;
  EXPECT_NE(slow.find(": running"), std::string::npos) << slow;
  EXPECT_NE(slow.find("still running after 0.5 s"), std::string::npos) << slow;
  ASSERT_TRUE(std::regex_search(slow, m, heading)) << slow;
  const std::string second = m[1];
  EXPECT_NE(second, id);
  auto [cancel_rc, cancelled] = kvpctl(server, "cancel " + second, "cancel2");
  EXPECT_EQ(cancel_rc, 0) << cancelled;
  server.waitFor("/v1/executions/" + second, ended, 10s);
  auto [after_rc, after] = kvpctl(server, "execution " + second, "after");
  EXPECT_EQ(after_rc, 1) << after;
  EXPECT_NE(after.find(": cancelled"), std::string::npos) << after;
}

TEST(ServerOverDds, KvpctlExecuteOfAFailingExecutionExitsOne) {
  // No vision: kvpctl sense gives the bottles' values; the robot rejects
  // the first trajectory.
  Stage stage("kvpctl_fail", 225, "50", {"--reject", "1"});
  ASSERT_EQ(stage.prepare(), "");
  Server& server = stage.server;
  auto [start_rc, started] = kvpctl(server, "execute " + stage.plan_id, "fail_start");
  ASSERT_EQ(start_rc, 0) << started;
  const std::string id = started.substr(0, started.find('\n'));
  // The plan senses a bottle when it needs to: the first value drives it to
  // the first motion, which the robot rejects; values posted after the
  // execution has ended are a conflict (exit 3).
  bool first = true;
  for (const char* bottle : {"bottle0", "bottle1", "bottle2"}) {
    auto [sense_rc, sensed] =
        kvpctl(server, "sense " + id + " 'isEmptyBottle(" + bottle + ")' true", std::string("fail_sense_") + bottle);
    if (first) {
      EXPECT_EQ(sense_rc, 0) << sensed;
    } else if (sense_rc != 0) {
      EXPECT_EQ(sense_rc, 3) << sensed;
    }
    first = false;
  }
  server.waitFor("/v1/executions/" + id, ended, 20s);
  auto [rc, out] = kvpctl(server, "execution " + id, "fail_execution");
  EXPECT_EQ(rc, 1) << out;
  EXPECT_NE(out.find(": failed"), std::string::npos) << out;
  EXPECT_NE(out.find("REJECTED"), std::string::npos) << out;
  EXPECT_NE(out.find("isEmptyBottle(bottle0) = true  (injected)"), std::string::npos) << out;
}

TEST(ServerOverDds, AServerKilledMidExecutionComesBackWithItInterruptedAndTheRobotsStopped) {
  const int domain = 212;
  Stage stage("restart", domain, "1");  // real time: each motion takes seconds
  ASSERT_EQ(stage.prepare(), "");
  Reply started = stage.server.call("POST", "/v1/execute", {{"plan_id", stage.plan_id}});
  ASSERT_EQ(started.status, 202) << started.body.dump();
  const std::string id = started.body["execution_id"];
  // Until the first trajectory has gone to the robot.
  Reply moving = stage.server.waitFor(
      "/v1/executions/" + id,
      [](const Reply& r) {
        if (r.status != 200) return false;
        for (const json& e : r.body.value("trace", json::array()))
          if (!e.value("command_id", "").empty()) return true;
        return false;
      },
      30s);
  ASSERT_EQ(moving.body.value("state", ""), "running") << moving.body.dump(1);
  stage.server.kill();

  Server again("restart", domain, /*fresh_store=*/false);
  ASSERT_EQ(again.waitFor("/v1/ready", ready, 30s).status, 200) << again.log();
  Reply after = again.call("GET", "/v1/executions/" + id);
  ASSERT_EQ(after.status, 200) << after.body.dump();
  EXPECT_EQ(after.body.value("state", ""), "interrupted") << after.body.dump(1);
  EXPECT_EQ(after.body.value("plan_id", ""), stage.plan_id);
  // The robot, still moving on its own, is sent a stop once it is heard.
  EXPECT_TRUE(stage.robot.waitForLog("stop-after-restart", 20s)) << stage.robot.log() << again.log();
  // Cancelling what ended before the restart changes nothing, as for any ended execution.
  Reply late = again.call("POST", "/v1/executions/" + id + "/cancel");
  EXPECT_EQ(late.status, 200);
  EXPECT_EQ(late.body.value("cancelled", true), false) << late.body.dump();
  // The plan of before answers; a new plan gets a new id.
  EXPECT_EQ(again.call("GET", "/v1/plans/" + stage.plan_id).body.value("status", ""), "solved");
  Reply next = again.call("POST", "/v1/plan", {{"domain", "bartender/domain.kvp"}, {"problem", "scene"}});
  ASSERT_EQ(next.status, 200) << next.body.dump();
  EXPECT_NE(next.body.value("plan_id", ""), stage.plan_id);
}

TEST(ServerWithoutDds, ExecutionRoutesAnswer409) {
  Server server("nodds", -1);
  for (const auto& [method, path] :
       std::vector<std::pair<std::string, std::string>>{{"POST", "/v1/execute"},
                                                        {"GET", "/v1/executions/x1"},
                                                        {"POST", "/v1/executions/x1/cancel"},
                                                        {"POST", "/v1/sense"},
                                                        {"GET", "/v1/robots"},
                                                        {"GET", "/v1/knowledge"}}) {
    Reply r = server.call(method, path, {{"plan_id", "p1"}});
    EXPECT_EQ(r.status, 409) << method << " " << path;
    EXPECT_EQ(r.body["error"]["code"], "conflict") << r.body.dump();
  }
}

}  // namespace
}  // namespace kvp::e2e
