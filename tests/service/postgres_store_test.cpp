// The PostgreSQL store (server/store_postgres.cpp) against a PostgreSQL
// server of the test's own (postgres_server.h). Counts, records and scene
// versions survive reopening; a second kvp-server with the same replica id
// on one database is refused, one with another id is not; a schema newer than the server's is refused;
// the database going away is a StoreError, and the store works again once
// it is back; kvp-server itself runs on it and a plan survives a kill.

// Before httplib.h, whose <resolv.h> defines _res, a name Eigen uses.
#include "geometry/volume_cache.h"

#include <gtest/gtest.h>
#include <httplib.h>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <pqxx/pqxx>
#include <string>
#include <thread>

#include "core/error.h"
#include "postgres_server.h"
#include "server/cluster.h"
#include "server/store.h"
#include "server_process.h"
#include "store_contract.h"

namespace kvp {
namespace {

namespace fs = std::filesystem;
using test::freshDir;
using test::havePostgres;
using test::Postgres;
using test::ServerProcess;

class PostgresStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!havePostgres())
      GTEST_SKIP() << "no PostgreSQL 15 server binaries in " << test::pg::kBin << " (deploy/setup.sh)";
    pg_ = std::make_unique<Postgres>(::testing::UnitTest::GetInstance()->current_test_info()->name());
  }
  std::unique_ptr<Postgres> pg_;
};

TEST_F(PostgresStoreTest, CountsRecordsAndScenesSurviveReopening) {
  {
    auto store = server::openStore(pg_->uri());
    EXPECT_EQ(store->describe(), pg_->uri());
    test::writeRecords(*store);
  }
  auto store = server::openStore(pg_->uri());
  test::expectRecords(*store);
  // Only the newest keep_scenes versions are kept.
  store->keep_scenes = 2;
  for (int v = 3; v <= 5; ++v) store->putScene("default", v, "{\"a\":" + std::to_string(v) + "}");
  EXPECT_EQ(store->latestScene("default")->first, 5);
  pqxx::connection c(pg_->uri());
  pqxx::work w(c);
  EXPECT_EQ(w.exec1("SELECT count(*) FROM scenes WHERE name = 'default'")[0].as<int>(), 2);
}

TEST_F(PostgresStoreTest, ReplicasShareADatabaseButNotAReplicaId) {
  auto first = server::openStore(pg_->uri(), {"a", 10'000});
  try {
    server::openStore(pg_->uri(), {"a", 10'000});
    FAIL() << "two kvp-servers with one replica id";
  } catch (const server::StoreError& e) {
    EXPECT_NE(std::string(e.what()).find("is in use by another kvp-server with replica id 'a'"), std::string::npos)
        << e.what();
    EXPECT_EQ(e.status(), 503);
  }
  auto second = server::openStore(pg_->uri(), {"b", 10'000});
  ASSERT_NE(second->cluster(), nullptr);
  EXPECT_EQ(second->cluster()->replica(), "b");
  // One count for both.
  EXPECT_EQ(first->next("plan"), 1u);
  EXPECT_EQ(second->next("plan"), 2u);
  first.reset();
  EXPECT_NO_THROW(server::openStore(pg_->uri(), {"a", 10'000}));
}

TEST_F(PostgresStoreTest, ADatabaseOfTheFirstSchemaIsMigrated) {
  {
    // Schema version 1, as the first servers made it, with a plan and a scene.
    pqxx::connection c(pg_->uri());
    pqxx::work w(c);
    w.exec(
        "CREATE TABLE kvp_schema (version INTEGER NOT NULL); INSERT INTO kvp_schema VALUES (1);"
        "CREATE TABLE counters (name TEXT PRIMARY KEY, value BIGINT NOT NULL);"
        "CREATE TABLE plans (id TEXT PRIMARY KEY, state TEXT NOT NULL, body TEXT NOT NULL, updated_ms BIGINT NOT NULL,"
        "  seq BIGSERIAL);"
        "CREATE TABLE executions (id TEXT PRIMARY KEY, state TEXT NOT NULL, body TEXT NOT NULL,"
        "  updated_ms BIGINT NOT NULL, seq BIGSERIAL);"
        "CREATE TABLE scenes (version BIGINT PRIMARY KEY, document TEXT NOT NULL, saved_ms BIGINT NOT NULL);"
        "INSERT INTO plans (id, state, body, updated_ms) VALUES ('p1', 'done', '{\"old\":1}', 0);"
        "INSERT INTO scenes VALUES (4, '{\"old\":true}', 0);");
    w.commit();
  }
  auto store = server::openStore(pg_->uri());
  ASSERT_TRUE(store->plan("p1"));
  EXPECT_EQ(store->plan("p1")->body, "{\"old\":1}");
  ASSERT_TRUE(store->latestScene("default"));
  EXPECT_EQ(store->latestScene("default")->first, 4);
  store->putScene("cell2", 4, "{}");  // a version number of its own
  EXPECT_EQ(store->sceneNames(), (std::vector<std::string>{"cell2", "default"}));
  EXPECT_THROW(store->putScene("default", 4, "{}"), server::SceneVersionTaken);
}

// The plan queue at the store: claims under leases, a lease that ran out
// taken over, the first owner then neither renewing nor finishing it, a
// job put back, cancels, the cluster-wide limit.
TEST_F(PostgresStoreTest, PlanJobsAreClaimedOnceUnderLeases) {
  auto a = server::openStore(pg_->uri(), {"a", 2000});
  auto b = server::openStore(pg_->uri(), {"b", 2000});
  server::Cluster& ca = *a->cluster();
  server::Cluster& cb = *b->cluster();
  ca.enqueuePlan({"p1", "queued", "{}"}, "{\"r\":1}", 10);
  ca.enqueuePlan({"p2", "queued", "{}"}, "{\"r\":2}", 10);
  EXPECT_EQ(ca.plansInFlight(), 2);
  try {
    ca.enqueuePlan({"p3", "queued", "{}"}, "{}", 2);
    ADD_FAILURE() << "past the limit";
  } catch (const server::HttpError& e) {
    EXPECT_EQ(e.status(), 429);
  }
  auto first = ca.claimPlan();
  ASSERT_TRUE(first);
  EXPECT_EQ(first->id, "p1");  // oldest first
  EXPECT_EQ(first->request, "{\"r\":1}");
  auto second = cb.claimPlan();
  ASSERT_TRUE(second);
  EXPECT_EQ(second->id, "p2");  // p1 is a's
  EXPECT_FALSE(cb.claimPlan());
  // a stops renewing p1: after the lease, b takes it over.
  std::this_thread::sleep_for(std::chrono::milliseconds(2300));
  cb.renewPlans({"p2"});
  auto taken = cb.claimPlan();
  ASSERT_TRUE(taken);
  EXPECT_EQ(taken->id, "p1");
  EXPECT_EQ(taken->attempt, 2);
  const server::Cluster::Renewal renewal = ca.renewPlans({"p1"});
  EXPECT_EQ(renewal.lost, std::vector<std::string>{"p1"});
  EXPECT_FALSE(ca.finishPlan({"p1", "done", "{\"by\":\"a\"}"}, 200)) << "a finished a job b holds";
  EXPECT_TRUE(cb.finishPlan({"p1", "done", "{\"by\":\"b\"}"}, 200));
  EXPECT_EQ(ca.finishedPlan("p1")->body, "{\"by\":\"b\"}");
  // Put back: queued again, the claim not counted, the time of the change kept.
  {
    pqxx::connection c(pg_->uri());
    pqxx::work w(c);
    w.exec("UPDATE plans SET updated_ms = 0 WHERE id = 'p2'");
    w.commit();
  }
  EXPECT_TRUE(cb.releasePlan("p2"));
  EXPECT_FALSE(ca.releasePlan("p2"));
  {
    pqxx::connection c(pg_->uri());
    pqxx::work w(c);
    EXPECT_GT(w.exec1("SELECT updated_ms FROM plans WHERE id = 'p2'")[0].as<long long>(), 0);
  }
  auto again = ca.claimPlan();
  ASSERT_TRUE(again);
  EXPECT_EQ(again->id, "p2");
  EXPECT_EQ(again->attempt, 1);
  // A cancel is seen by the owner's renewal; a queued job is cancelled at once.
  EXPECT_TRUE(cb.cancelPlan("p2"));
  EXPECT_EQ(ca.renewPlans({"p2"}).cancelled, std::vector<std::string>{"p2"});
  ca.enqueuePlan({"p4", "queued", "{}"}, "{}", 10);
  EXPECT_TRUE(cb.cancelPlan("p4"));
  ASSERT_TRUE(ca.finishedPlan("p4"));
  EXPECT_NE(ca.finishedPlan("p4")->body.find("cancelled"), std::string::npos);
  EXPECT_FALSE(cb.cancelPlan("p4"));
  // A scene version at or below the newest is refused, not written.
  a->putScene("default", 5, "{}");
  EXPECT_THROW(b->putScene("default", 3, "{}"), server::SceneVersionTaken);
}

TEST_F(PostgresStoreTest, DecompositionsAreSharedByEveryReplica) {
  const std::string mesh = test::sourcePath("models/bartender/meshes/link5.obj");
  const auto dir = freshDir("pg_volumes");
  auto a = server::openStore(pg_->uri(), {"a", 10'000});
  auto b = server::openStore(pg_->uri(), {"b", 10'000});
  auto shared = [](server::Store& s) {
    return std::shared_ptr<geometry::SharedVolumes>(std::shared_ptr<void>(), s.cluster()->sharedVolumes());
  };
  geometry::VolumeCache first((dir / "a").string(), shared(*a));
  const geometry::Decomposition cold = first.decomposeFile(mesh);
  EXPECT_EQ(first.misses(), 1);
  geometry::VolumeCache second((dir / "b").string(), shared(*b));
  const geometry::Decomposition found = second.decomposeFile(mesh);
  EXPECT_EQ(second.misses(), 0);
  EXPECT_EQ(second.sharedHits(), 1);
  ASSERT_EQ(found.volume.bodies.size(), cold.volume.bodies.size());
  for (std::size_t i = 0; i < cold.volume.bodies.size(); ++i)
    EXPECT_EQ(found.volume.bodies[i].points(), cold.volume.bodies[i].points());
  pqxx::connection c(pg_->uri());
  pqxx::work w(c);
  EXPECT_EQ(w.exec1("SELECT count(*) FROM volumes")[0].as<int>(), 1);
  fs::remove_all(dir);
}

TEST_F(PostgresStoreTest, ASchemaNewerThanTheServerIsRefused) {
  server::openStore(pg_->uri()).reset();  // made at the current version
  {
    pqxx::connection c(pg_->uri());
    pqxx::work w(c);
    w.exec("UPDATE kvp_schema SET version = 99");
    w.commit();
  }
  try {
    server::openStore(pg_->uri());
    FAIL() << "a newer schema was taken";
  } catch (const server::StoreError& e) {
    EXPECT_NE(std::string(e.what()).find("has schema version 99; this kvp-server knows 4"), std::string::npos)
        << e.what();
  }
}

TEST_F(PostgresStoreTest, TheDatabaseGoingAwayIsAStoreErrorUntilItIsBack) {
  auto store = server::openStore(pg_->uri());
  EXPECT_EQ(store->next("plan"), 1u);
  pg_->stop();
  try {
    store->next("plan");
    FAIL() << "a count without a database";
  } catch (const server::StoreError& e) {
    EXPECT_EQ(e.status(), 503);
    EXPECT_NE(std::string(e.what()).find("127.0.0.1"), std::string::npos) << e.what();
  }
  EXPECT_THROW(store->putPlan({"p1", "queued", "{}"}), server::StoreError);
  pg_->start();
  // The connection is made again (and the replica lock taken again), once
  // the 200 ms after the last failed attempt are over (in which calls fail
  // at once rather than queue up behind connection attempts).
  std::uint64_t next = 0;
  for (int i = 0; i < 20 && next == 0; ++i) {
    try {
      next = store->next("plan");
    } catch (const server::StoreError&) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  }
  EXPECT_EQ(next, 2u);
  store->putPlan({"p1", "queued", "{}"});
  EXPECT_TRUE(store->plan("p1"));
  // ... with the replica lock: a second server with the same id is still refused.
  EXPECT_THROW(server::openStore(pg_->uri()), server::StoreError);
}

TEST_F(PostgresStoreTest, NoDatabaseThereIsAStoreErrorThatSaysWhere) {
  const std::string uri = "postgresql://kvp@127.0.0.1:1/none";
  try {
    server::openStore(uri);
    FAIL() << "opened a database that is not there";
  } catch (const server::StoreError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot connect to " + uri), std::string::npos) << e.what();
  }
  // A password in the URI never shows, as user:PASSWORD@ or ?password=.
  for (const auto& [given, shown] :
       {std::pair<std::string, std::string>{"postgresql://kvp:secret@127.0.0.1:1/none", "kvp:***@127.0.0.1"},
        {"postgresql://kvp@127.0.0.1:1/none?sslmode=disable&password=secret", "&password=***"}}) {
    try {
      server::openStore(given);
      ADD_FAILURE() << given;
    } catch (const server::StoreError& e) {
      EXPECT_EQ(std::string(e.what()).find("secret"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(shown), std::string::npos) << e.what();
    }
  }
}

TEST_F(PostgresStoreTest, KvpServerRunsOnItAndAPlanSurvivesAKill) {
  const auto dir = freshDir("pg_server");
  const std::string plan_body =
      R"({"domain": "domains/lights/domain.kvp", "problem": "domains/lights/p01.kvp", "wait": true})";
  std::string id;
  {
    ServerProcess server({"--store", pg_->uri(), "--model-root", test::sourcePath("models")}, dir);
    httplib::Client c("127.0.0.1", server.port());
    httplib::Result r = c.Post("/v1/plan", plan_body, "application/json");
    ASSERT_TRUE(r && r->status == 200) << (r ? r->body : "no answer") << test::readFile((dir / "server.log").string());
    id = nlohmann::json::parse(r->body)["plan_id"];
  }  // SIGKILL
  ServerProcess again({"--store", pg_->uri(), "--model-root", test::sourcePath("models")}, dir);
  httplib::Client c("127.0.0.1", again.port());
  httplib::Result r = c.Get("/v1/plans/" + id);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200) << r->body;
  EXPECT_EQ(nlohmann::json::parse(r->body)["status"], "solved") << r->body;
  // The ids go on.
  httplib::Result next = c.Post("/v1/plan", plan_body, "application/json");
  ASSERT_TRUE(next && next->status == 200);
  EXPECT_NE(nlohmann::json::parse(next->body)["plan_id"], id);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace kvp
