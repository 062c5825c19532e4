// Replicas of kvp-server on one PostgreSQL store (label cluster;
// server/cluster.h, docs/deploy.md): each test starts its own PostgreSQL
// (initdb, pg_ctl on a free loopback port), its replicas and, where it
// needs one, nginx with deploy/nginx/kvp.conf in front.
//
//   - a scene put through one replica is planned on through another, and
//     every replica answers for every plan; named scenes too;
//   - 100 plans at once through nginx: each answered once, valid, by
//     replicas that shared them, none lost or planned twice;
//   - a replica killed mid-plan: another takes its job over and answers;
//   - the database restarted under load: 503s with the error shape, never
//     a crash, and plans again once it is back;
//   - a replica killed mid-execution: another adopts the execution, stops
//     its robots and records it interrupted; while it ran, no other
//     replica could start one; a plan made on one replica is executed
//     through another.

#include <gtest/gtest.h>

#include <atomic>
#include <map>
#include <pqxx/pqxx>
#include <set>
#include <thread>

#include "../service/slow_plan.h"
#include "cluster.h"

namespace kvp::cluster {
namespace {

const json kScenePlan = {{"domain", "bartender/domain.kvp"}, {"problem", "scene"}};

class ClusterTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!test::havePostgres()) GTEST_SKIP() << "no PostgreSQL server binaries (deploy/setup.sh)";
    const std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    pg_ = std::make_unique<test::Postgres>(name);
    dir_ = test::freshDir("cluster_" + name);
  }
  void TearDown() override {
    replicas_.clear();
    nginx_.reset();
    pg_.reset();
    if (!dir_.empty() && !HasFailure()) fs::remove_all(dir_);
  }

  // Starts `n` replicas r1..rn (each waited for), with `extra` flags.
  void startReplicas(int n, const std::vector<std::string>& extra = {}) {
    for (int i = 1; i <= n; ++i) addReplica("r" + std::to_string(i), extra);
  }
  Replica& addReplica(const std::string& id, const std::vector<std::string>& extra = {}) {
    replicas_.push_back(std::make_unique<Replica>(id, pg_->uri(), dir_, extra));
    std::string why;
    if (!replicas_.back()->ready(why)) ADD_FAILURE() << why;
    return *replicas_.back();
  }
  void startNginx() {
    if (!haveNginx()) GTEST_SKIP() << "no nginx (deploy/setup.sh)";
    std::vector<int> ports;
    for (const auto& r : replicas_) ports.push_back(r->port());
    nginx_ = std::make_unique<Nginx>(dir_, ports);
    std::string why;
    ASSERT_TRUE(nginx_->up(why)) << why;
  }
  Replica& replica(const std::string& id) {
    for (auto& r : replicas_)
      if (r->id() == id) return *r;
    throw std::runtime_error("no replica " + id);
  }
  // SELECT ... as one integer.
  long long scalar(const std::string& sql) {
    pqxx::connection c(pg_->uri());
    pqxx::work w(c);
    return w.exec1(sql)[0].as<long long>();
  }

  std::unique_ptr<test::Postgres> pg_;
  fs::path dir_;
  std::vector<std::unique_ptr<Replica>> replicas_;
  std::unique_ptr<Nginx> nginx_;
};

// A solved scene plan's actions, as text.
std::string actionsOf(const json& plan) { return plan.contains("plan") ? plan["plan"].dump() : ""; }

TEST_F(ClusterTest, ASceneThroughOneReplicaIsPlannedOnThroughAnother) {
  startReplicas(3);
  Replica &r1 = replica("r1"), &r2 = replica("r2"), &r3 = replica("r3");
  Answer before = r2.call("POST", "/v1/plan", kScenePlan);
  ASSERT_EQ(before.status, 200) << before.body.dump().substr(0, 500);
  ASSERT_NE(actionsOf(before.body).find("bottle2"), std::string::npos) << actionsOf(before.body);

  // Without bottle2, through r1.
  Answer scene = r1.call("GET", "/v1/scene");
  ASSERT_EQ(scene.status, 200);
  json doc = scene.body["scene"];
  json objects = json::array();
  for (const json& o : doc["objects"])
    if (o["name"] != "bottle2") objects.push_back(o);
  doc["objects"] = objects;
  Answer put = r1.call("PUT", "/v1/scene?base=bartender", doc);
  ASSERT_EQ(put.status, 200) << put.body.dump();
  const int version = put.body.value("version", 0);
  ASSERT_GT(version, scene.body.value("version", 0)) << put.body.dump();

  // r2 plans on it at once (a plan catches up with the newest version).
  Answer after = r2.call("POST", "/v1/plan", kScenePlan);
  ASSERT_EQ(after.status, 200) << after.body.dump().substr(0, 500) << r2.log();
  EXPECT_EQ(after.body.value("status", ""), "solved");
  EXPECT_EQ(actionsOf(after.body).find("bottle2"), std::string::npos) << actionsOf(after.body);
  EXPECT_NE(actionsOf(after.body).find("bottle0"), std::string::npos) << actionsOf(after.body);
  EXPECT_EQ(after.body["scene"].value("version", 0), version);
  // r3 catches up by itself (its heartbeat), and answers for r2's plan.
  Answer r3_scene = waitFor(
      r3.port(), "/v1/scene", [&](const Answer& a) { return a.body.value("version", 0) == version; }, 10s);
  EXPECT_EQ(r3_scene.body.value("version", 0), version) << r3.log();
  Answer got = r3.call("GET", "/v1/plans/" + after.body["plan_id"].get<std::string>());
  ASSERT_EQ(got.status, 200) << got.body.dump();
  EXPECT_EQ(got.body["plan"], after.body["plan"]);
  EXPECT_EQ(got.body.value("replica", ""), after.body.value("replica", "?"));
  // A change made on a version that is no longer the newest is refused,
  // not lost: r3 and r1 both add an object; each is made on the newest.
  Answer add1 = r1.call("POST", "/v1/scene/objects", {{"name", "bottle9"}, {"type", "bottle"}, {"at", "far_right"}});
  Answer add3 = r3.call("POST", "/v1/scene/objects", {{"name", "bottle8"}, {"type", "bottle"}, {"at", "left"}});
  EXPECT_TRUE(add1.status == 200 || add1.status == 201) << add1.body.dump();
  EXPECT_TRUE(add3.status == 200 || add3.status == 201) << add3.body.dump();
  Answer last = r2.call("GET", "/v1/scene");
  Answer plan = r2.call("POST", "/v1/plan", kScenePlan);  // catches up first
  Answer now = r2.call("GET", "/v1/scene");
  std::set<std::string> names;
  for (const json& o : now.body["scene"]["objects"]) names.insert(o["name"].get<std::string>());
  EXPECT_TRUE(names.count("bottle9") && names.count("bottle8")) << now.body["scene"]["objects"].dump();
  EXPECT_EQ(now.body.value("version", 0), version + 2) << last.body.value("version", 0);
  // A named scene (another cell) put through r3 is planned on through r1,
  // and listed by r2; the default scene is not touched.
  json cell = doc;
  cell["objects"] = json::array({doc["objects"][0]});
  Answer made = r3.call("PUT", "/v1/scenes/cell2?base=bartender", cell);
  ASSERT_EQ(made.status, 200) << made.body.dump();
  Answer on_cell =
      r1.call("POST", "/v1/plan", {{"domain", "bartender/domain.kvp"}, {"problem", "scene"}, {"scene", "cell2"}});
  ASSERT_EQ(on_cell.status, 200) << on_cell.body.dump().substr(0, 500);
  EXPECT_EQ(on_cell.body.value("status", ""), "solved");
  Answer listed = r2.call("GET", "/v1/scenes");
  EXPECT_EQ(listed.body["scenes"].size(), 2u) << listed.body.dump();
  EXPECT_EQ(r2.call("GET", "/v1/scene").body.value("version", 0), version + 2);
  // The meshes one replica decomposed are shared with the others.
  EXPECT_GT(scalar("SELECT count(*) FROM volumes"), 0);
  // The replicas know each other.
  Answer replicas = r1.call("GET", "/v1/replicas");
  ASSERT_EQ(replicas.status, 200);
  EXPECT_EQ(replicas.body["replicas"].size(), 3u) << replicas.body.dump();
  for (const json& r : replicas.body["replicas"]) EXPECT_TRUE(r.value("alive", false)) << r.dump();
}

TEST_F(ClusterTest, AHundredPlansAtOnceThroughNginxAreEachAnsweredOnce) {
  startReplicas(3);
  startNginx();
  if (HasFatalFailure() || IsSkipped()) return;
  constexpr int kPlans = 100;
  std::vector<Answer> answers(kPlans);
  std::vector<std::thread> clients;
  for (int i = 0; i < kPlans; ++i) {
    clients.emplace_back([&, i] { answers[i] = call(nginx_->port(), "POST", "/v1/plan", kScenePlan, 120); });
  }
  for (auto& t : clients) t.join();
  std::set<std::string> ids;
  std::map<std::string, int> by_replica;
  for (const Answer& a : answers) {
    ASSERT_EQ(a.status, 200) << a.body.dump().substr(0, 500);
    EXPECT_EQ(a.body.value("status", ""), "solved") << a.body.dump().substr(0, 500);
    EXPECT_FALSE(a.body["plan"].is_null());
    ids.insert(a.body.value("plan_id", ""));
    ++by_replica[a.body.value("replica", "")];
  }
  EXPECT_EQ(ids.size(), static_cast<std::size_t>(kPlans)) << "plan ids repeat";
  std::string spread;
  for (const auto& [r, n] : by_replica) spread += r + ": " + std::to_string(n) + "  ";
  std::cout << "plans by replica: " << spread << "\n";
  EXPECT_EQ(by_replica.count(""), 0u) << spread;
  EXPECT_GE(by_replica.size(), 2u) << "one replica planned them all: " << spread;
  // In the database: each planned once, none left queued.
  EXPECT_EQ(scalar("SELECT count(*) FROM plans WHERE state = 'done' AND request IS NOT NULL"), kPlans);
  EXPECT_EQ(scalar("SELECT count(*) FROM plans WHERE attempts <> 1"), 0);
  EXPECT_EQ(scalar("SELECT count(*) FROM plans WHERE state <> 'done'"), 0);
  // Every answer is what any replica answers for that plan.
  for (int i = 0; i < kPlans; i += 17) {
    const std::string id = answers[i].body["plan_id"];
    Answer again = replicas_[static_cast<std::size_t>(i) % 3]->call("GET", "/v1/plans/" + id);
    ASSERT_EQ(again.status, 200) << id;
    EXPECT_EQ(again.body["plan"], answers[i].body["plan"]) << id;
  }
}

TEST_F(ClusterTest, AReplicaKilledMidPlanHasItsJobTakenOverByAnother) {
  startReplicas(3);
  startNginx();
  if (HasFatalFailure() || IsSkipped()) return;
  const json slow{{"domain", test::kSlowDomain},
                  {"problem", test::slowProblem()},
                  {"wait", false},
                  {"limits", {{"timeout_ms", 3000}}}};
  Answer queued = call(nginx_->port(), "POST", "/v1/plan", slow);
  ASSERT_EQ(queued.status, 202) << queued.body.dump();
  const std::string id = queued.body["plan_id"];
  Answer running = waitFor(
      nginx_->port(), "/v1/plans/" + id,
      [](const Answer& a) { return a.body.value("state", "") == "running" && a.body.contains("replica"); }, 10s);
  ASSERT_EQ(running.body.value("state", ""), "running") << running.body.dump();
  const std::string first = running.body["replica"];
  replica(first).kill();

  // Through nginx (which passes over the dead one): taken over once the
  // lease (1.5 s) runs out, and planned to its end elsewhere.
  Answer done = waitFor(
      nginx_->port(), "/v1/plans/" + id, [](const Answer& a) { return a.body.value("state", "") == "done"; }, 30s);
  ASSERT_EQ(done.body.value("state", ""), "done") << done.body.dump();
  EXPECT_NE(done.body.value("replica", first), first) << done.body.dump();
  EXPECT_NE(done.body.value("status", "error"), "error") << done.body.dump();
  EXPECT_EQ(scalar("SELECT attempts FROM plans WHERE id = '" + id + "'"), 2);
  // And the cluster goes on planning without it.
  Answer next = call(nginx_->port(), "POST", "/v1/plan", kScenePlan);
  ASSERT_EQ(next.status, 200) << next.body.dump();
  EXPECT_NE(next.body.value("replica", first), first);
  // A cancel reaches a job wherever it runs (this one would search for 60 s).
  json slower = slow;
  slower["limits"]["timeout_ms"] = 60000;
  Answer another = call(nginx_->port(), "POST", "/v1/plan", slower);
  ASSERT_EQ(another.status, 202);
  const std::string id2 = another.body["plan_id"];
  waitFor(
      nginx_->port(), "/v1/plans/" + id2, [](const Answer& a) { return a.body.value("state", "") == "running"; }, 10s);
  for (const auto& r : replicas_) {
    if (r->id() == first) continue;
    Answer cancelled = r->call("DELETE", "/v1/plans/" + id2);
    EXPECT_EQ(cancelled.status, 200) << cancelled.body.dump();
    break;
  }
  Answer ended = waitFor(
      nginx_->port(), "/v1/plans/" + id2, [](const Answer& a) { return a.body.value("state", "") == "done"; }, 30s);
  EXPECT_EQ(ended.body.value("status", ""), "cancelled") << ended.body.dump();
}

// SIGTERM on the only replica while a plan runs and another waits queued:
// it stops claiming, answers both waiters (503: the job stays queued), puts
// the running one back at the drain timeout, and exits; a replica started
// later plans both.
TEST_F(ClusterTest, ADrainedReplicaLeavesItsJobsQueuedForTheOthers) {
  Replica& r1 = addReplica("r1", {"--drain-timeout-ms", "500"});
  if (HasFatalFailure()) return;
  const json slow{{"domain", test::kSlowDomain}, {"problem", test::slowProblem()}, {"limits", {{"timeout_ms", 3000}}}};
  std::vector<Answer> answers(2);
  std::vector<std::thread> clients;
  for (int i = 0; i < 2; ++i) clients.emplace_back([&, i] { answers[i] = r1.call("POST", "/v1/plan", slow); });
  // One running, one queued.
  ASSERT_TRUE(waitFor(
                  r1.port(), "/v1/replicas",
                  [&](const Answer&) {
                    return scalar("SELECT count(*) FROM plans WHERE state = 'running'") == 1 &&
                           scalar("SELECT count(*) FROM plans WHERE state = 'queued'") == 1;
                  },
                  10s)
                  .status == 200);
  EXPECT_EQ(r1.terminate(), 0) << r1.log();
  for (auto& t : clients) t.join();
  for (const Answer& a : answers) {
    EXPECT_EQ(a.status, 503) << a.body.dump();
    EXPECT_NE(a.body["error"].value("message", "").find("stays queued"), std::string::npos) << a.body.dump();
  }
  EXPECT_EQ(scalar("SELECT count(*) FROM plans WHERE state = 'queued'"), 2);
  Replica& r2 = addReplica("r2");
  if (HasFatalFailure()) return;
  waitFor(
      r2.port(), "/v1/replicas",
      [&](const Answer&) { return scalar("SELECT count(*) FROM plans WHERE state = 'done'") == 2; }, 30s);
  EXPECT_EQ(scalar("SELECT count(*) FROM plans WHERE state = 'done'"), 2) << r2.log();
  EXPECT_EQ(scalar("SELECT max(attempts) FROM plans"), 1) << "a put-back claim counted as an attempt";
  EXPECT_EQ(
      scalar("SELECT count(*) FROM plans WHERE body LIKE '%\"replica\":\"r2\"%' OR body LIKE '%\"replica\": \"r2\"%'"),
      2);
}

TEST_F(ClusterTest, TheDatabaseRestartedUnderLoadFailsCleanlyAndRecovers) {
  startReplicas(2);
  if (HasFatalFailure()) return;
  std::atomic<bool> stop{false};
  std::atomic<int> ok{0}, unavailable{0}, other{0};
  std::vector<std::string> odd;
  std::mutex odd_mutex;
  std::vector<std::thread> load;
  for (int t = 0; t < 4; ++t) {
    load.emplace_back([&, t] {
      while (!stop) {
        Answer a = replicas_[static_cast<std::size_t>(t) % 2]->call("POST", "/v1/plan", kScenePlan);
        if (a.status == 200 && a.body.value("status", "") == "solved") {
          ++ok;
        } else if (a.status == 503 && a.body.contains("error") && a.body["error"].value("code", "") == "unavailable" &&
                   !a.body["error"].value("message", "").empty()) {
          ++unavailable;
        } else {
          ++other;
          std::lock_guard lock(odd_mutex);
          odd.push_back(std::to_string(a.status) + " " + a.body.dump());
        }
      }
    });
  }
  std::this_thread::sleep_for(1s);
  const int before = ok;
  pg_->stop();
  std::this_thread::sleep_for(4s);
  const int during_ok = ok - before;
  pg_->start();
  // Plans go through again.
  const auto until = std::chrono::steady_clock::now() + 30s;
  const int at_restart = ok;
  while (ok < at_restart + 10 && std::chrono::steady_clock::now() < until) std::this_thread::sleep_for(100ms);
  stop = true;
  for (auto& t : load) t.join();
  std::cout << "solved " << ok << ", 503 " << unavailable << ", other " << other << " (solved while down: " << during_ok
            << ")\n";
  EXPECT_GT(before, 0);
  EXPECT_GT(unavailable, 0) << "no request failed while the database was down";
  EXPECT_GE(ok, at_restart + 10) << "plans did not come back after the database did";
  EXPECT_EQ(other, 0) << (odd.empty() ? "" : odd.front());
  for (const auto& r : replicas_) {
    std::string why;
    EXPECT_TRUE(r->ready(why, 5s)) << why;
  }
}

TEST_F(ClusterTest, AReplicaKilledMidExecutionHasItsRobotsStoppedByAnother) {
  const std::string domain = "121";
  const std::vector<std::string> dds{"--dds-domain", domain};
  // One arm per second: each motion takes seconds.
  e2e::ChildProcess robot({kBin + "kvp-fake-robot", "--scene", kScene, "--dds-domain", domain, "--speed", "1"},
                          (dir_ / "robot.log").string());
  Replica& r2 = addReplica("r2", dds);
  auto live = [](const Answer& a) {
    if (a.status != 200 || a.body["robots"].empty()) return false;
    for (const json& robot : a.body["robots"])
      if (!robot.value("live", false)) return false;
    return true;
  };
  ASSERT_TRUE(live(waitFor(r2.port(), "/v1/robots", live, 20s))) << r2.log();
  // Planned by r2 (the only replica yet), executed through r1: planned
  // again there, to the same plan.
  Answer plan = r2.call("POST", "/v1/plan", kScenePlan);
  ASSERT_EQ(plan.status, 200) << plan.body.dump().substr(0, 500);
  ASSERT_EQ(plan.body.value("replica", ""), "r2");
  const std::string plan_id = plan.body["plan_id"];
  Replica& r1 = addReplica("r1", dds);
  ASSERT_TRUE(live(waitFor(r1.port(), "/v1/robots", live, 20s))) << r1.log();
  Answer started = r1.call("POST", "/v1/execute", {{"plan_id", plan_id}});
  ASSERT_EQ(started.status, 202) << started.body.dump() << r1.log();
  const std::string id = started.body["execution_id"];
  // Never two replicas commanding one robot.
  Answer second = r2.call("POST", "/v1/execute", {{"plan_id", plan_id}});
  EXPECT_EQ(second.status, 409) << second.body.dump();
  EXPECT_NE(second.body["error"].value("message", "").find("running on replica r1"), std::string::npos)
      << second.body.dump();
  // Until the first trajectory has gone to the robot.
  Answer moving = waitFor(
      r1.port(), "/v1/executions/" + id,
      [](const Answer& a) {
        for (const json& e : a.body.value("trace", json::array()))
          if (!e.value("command_id", "").empty()) return true;
        return false;
      },
      30s);
  ASSERT_EQ(moving.body.value("state", ""), "running") << moving.body.dump();
  r1.kill();
  // r2 adopts it once r1 has missed two leases (3 s), stops the robots and
  // records it.
  Answer after = waitFor(
      r2.port(), "/v1/executions/" + id, [](const Answer& a) { return a.body.value("state", "") == "interrupted"; },
      20s);
  EXPECT_EQ(after.body.value("state", ""), "interrupted") << after.body.dump() << r2.log();
  EXPECT_NE(after.body.value("reason", "").find("replica r2 took its robots over"), std::string::npos)
      << after.body.dump();
  EXPECT_TRUE(robot.waitForLog("stop-after-restart", 20s)) << robot.log() << r2.log();
  EXPECT_EQ(scalar("SELECT count(*) FROM executions WHERE state = 'running'"), 0);
}

}  // namespace
}  // namespace kvp::cluster
