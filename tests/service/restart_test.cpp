// kvp-server killed (SIGKILL) and started again on the same SQLite store:
// the plans, their ids and the scene with its edits come back; a plan that
// was running is recorded as interrupted. And the store on its own: counts
// that go on, records replaced in place, a newer schema and a second server
// on one file refused.

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <filesystem>
#include <memory>
#include <string>
#include <thread>

#include "core/error.h"
#include "kvp_client.h"
#include "server/store.h"
#include "server_process.h"
#include "slow_plan.h"
#include "store_contract.h"

namespace kvp::test {
namespace {

namespace fs = std::filesystem;
using client::Client;
using client::PlanRequest;
using nlohmann::json;

std::string bartender(const std::string& file) {
  return readFile(sourcePath("models/domains/bartender-symbolic/" + file));
}

class RestartTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = freshDir(::testing::UnitTest::GetInstance()->current_test_info()->name()); }
  void TearDown() override {
    server_.reset();
    std::error_code ec;
    if (!::getenv("KVP_KEEP")) fs::remove_all(dir_, ec);
  }
  void start() {
    server_ = std::make_unique<ServerProcess>(
        std::vector<std::string>{"--model-root", sourcePath("models"), "--store",
                                 "sqlite:" + (dir_ / "kvp.db").string(), "--scene",
                                 sourcePath("models/bartender/scene.json"), "--cache-folder",
                                 std::string(KVP_BINARY_DIR) + "/service_test_cache", "--log-level", "warn"},
        dir_);
    Client c = client();
    for (int i = 0; i < 600; ++i) {
      try {
        c.ready();
        return;
      } catch (const client::ApiError&) {
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    FAIL() << "the scene did not load: " << server_->log();
  }
  void kill() {
    server_->signal(SIGKILL);
    EXPECT_EQ(server_->wait(10), 128 + SIGKILL);
    server_.reset();
  }
  Client client() {
    client::ClientOptions o;
    o.timeout_s = 60;
    return Client(server_->url(), o);
  }

  fs::path dir_;
  std::unique_ptr<ServerProcess> server_;
};

TEST_F(RestartTest, PlansIdsAndTheSceneSurviveAKill) {
  start();
  PlanRequest r;
  r.domain = "bartender-symbolic";
  r.problem = bartender("p01.kvp");
  r.wait = true;
  auto solved = client().plan(r);
  ASSERT_EQ(solved.status, "solved");
  const std::string first_id = solved.plan_id;
  const json first_body = client().getPlan(first_id).body;
  json added = client().addObject({{"name", "bottle9"}, {"type", "bottle"}, {"at", "handoff"}});
  const auto version = added["version"].get<std::uint64_t>();

  kill();
  start();

  // The plan: the same answer.
  EXPECT_EQ(client().getPlan(first_id).body, first_body);
  // The ids go on.
  auto next = client().plan(r);
  EXPECT_NE(next.plan_id, first_id);
  EXPECT_EQ(std::stoi(next.plan_id.substr(1)), std::stoi(first_id.substr(1)) + 1) << next.plan_id;
  // The scene: the edited version, not the file.
  json scene = client().scene();
  EXPECT_EQ(scene["version"].get<std::uint64_t>(), version);
  bool found = false;
  for (const auto& o : scene["scene"]["objects"]) found = found || o["name"] == "bottle9";
  EXPECT_TRUE(found) << scene["scene"]["objects"].dump();
  // Text of a plan from before the restart: only its JSON is kept.
  auto [status, body] = client().raw("GET", "/v1/plans/" + first_id + "?format=text");
  EXPECT_EQ(status, 409) << body;
}

TEST_F(RestartTest, APlanRunningAtTheKillIsInterrupted) {
  start();
  // A plan that searches until its time runs out.
  PlanRequest r;
  r.domain = kSlowDomain;
  r.problem = slowProblem();
  r.timeout_ms = 60'000;
  r.wait = false;
  auto queued = client().plan(r);
  ASSERT_FALSE(queued.plan_id.empty());
  while (client().getPlan(queued.plan_id).body.value("state", "") != "running") {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  kill();
  start();
  auto after = client().getPlan(queued.plan_id);
  EXPECT_EQ(after.body.value("status", ""), "error") << after.body.dump();
  EXPECT_EQ(after.body["error"].value("code", ""), "interrupted") << after.body.dump();
}

// --- the store itself ----------------------------------------------------------

TEST(SqliteStore, CountsAndRecordsSurviveReopening) {
  auto dir = freshDir("sqlite_store");
  const std::string path = (dir / "kvp.db").string();
  {
    auto store = server::openStore("sqlite:" + path);
    test::writeRecords(*store);
    // A second server on the same file is refused while this one has it.
    try {
      server::openStore("sqlite:" + path);
      ADD_FAILURE() << "two stores on one file";
    } catch (const server::StoreError& e) {
      EXPECT_NE(std::string(e.what()).find("in use"), std::string::npos) << e.what();
    }
  }
  auto store = server::openStore("sqlite:" + path);
  test::expectRecords(*store);
  store.reset();
  fs::remove_all(dir);
}

TEST(SqliteStore, ASchemaNewerThanTheServerIsRefused) {
  auto dir = freshDir("sqlite_newer");
  const std::string path = (dir / "kvp.db").string();
  server::openStore("sqlite:" + path).reset();  // made at the current version
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db, "PRAGMA user_version = 99", nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(db);
  try {
    server::openStore("sqlite:" + path);
    ADD_FAILURE() << "a newer schema was opened";
  } catch (const server::StoreError& e) {
    EXPECT_NE(std::string(e.what()).find("schema version 99"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

TEST(SqliteStore, AFileOfTheFirstSchemaIsMigratedWithItsSceneAsTheDefaultOne) {
  auto dir = freshDir("sqlite_migrate");
  const std::string path = (dir / "kvp.db").string();
  server::openStore("sqlite:" + path).reset();  // made at the current version
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  // Back to schema version 1: scenes without names, with one version.
  const char* v1 =
      "DROP TABLE scenes;"
      "CREATE TABLE scenes (version INTEGER PRIMARY KEY, document TEXT NOT NULL, saved_ms INTEGER NOT NULL);"
      "INSERT INTO scenes VALUES (7, '{\"old\":true}', 0);"
      "PRAGMA user_version = 1;";
  ASSERT_EQ(sqlite3_exec(db, v1, nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(db);
  auto store = server::openStore("sqlite:" + path);
  auto scene = store->latestScene("default");
  ASSERT_TRUE(scene);
  EXPECT_EQ(scene->first, 7);
  EXPECT_EQ(scene->second, "{\"old\":true}");
  store->putScene("cell2", 1, "{}");
  EXPECT_EQ(store->sceneNames(), (std::vector<std::string>{"cell2", "default"}));
  store.reset();
  fs::remove_all(dir);
}

TEST(SqliteStore, AWriteThatCannotBeMadeIsAStoreError) {
  // Another connection holds the write lock past the store's 5 s wait: the
  // write fails with a StoreError (503 to a client), and leaves no row.
  auto dir = freshDir("sqlite_locked");
  const std::string path = (dir / "kvp.db").string();
  auto store = server::openStore("sqlite:" + path);
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db, "BEGIN EXCLUSIVE", nullptr, nullptr, nullptr), SQLITE_OK);
  try {
    store->putPlan({"p1", "done", "{}"});
    ADD_FAILURE() << "a write through a held lock";
  } catch (const server::StoreError& e) {
    EXPECT_EQ(e.status(), 503);
    EXPECT_NE(std::string(e.what()).find("locked"), std::string::npos) << e.what();
  }
  sqlite3_exec(db, "ROLLBACK", nullptr, nullptr, nullptr);
  sqlite3_close(db);
  EXPECT_FALSE(store->plan("p1"));
  store->putPlan({"p1", "done", "{}"});  // and works again once the lock is gone
  EXPECT_TRUE(store->plan("p1"));
  store.reset();
  fs::remove_all(dir);
}

TEST(Store, AnUnknownKindIsAValidationError) {
  EXPECT_THROW(server::openStore("postgres://"), kvp::ValidationError);
  EXPECT_THROW(server::openStore("sqlite:"), kvp::ValidationError);
  EXPECT_NO_THROW(server::openStore("memory"));
}

}  // namespace
}  // namespace kvp::test
