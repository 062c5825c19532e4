// The PostgreSQL store (server/store_postgres.cpp) against a PostgreSQL
// server of the test's own: initdb in a temporary folder and pg_ctl on a
// free loopback port (Debian's postgresql, installed by deploy/setup.sh; as
// the postgres user when the test runs as root, since initdb refuses root).
// Counts, records and scene versions survive reopening; a second kvp-server
// on one database is refused; a schema newer than the server's is refused;
// the database going away is a StoreError, and the store works again once
// it is back; kvp-server itself runs on it and a plan survives a kill.

#include <gtest/gtest.h>
#include <httplib.h>
#include <netinet/in.h>
#include <pwd.h>
#include <sys/socket.h>

#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <pqxx/pqxx>
#include <string>

#include "core/error.h"
#include "server/store.h"
#include "server_process.h"
#include "store_contract.h"

namespace kvp {
namespace {

namespace fs = std::filesystem;
using test::freshDir;
using test::ServerProcess;

const std::string kBin = "/usr/lib/postgresql/15/bin/";

int freePort() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t n = sizeof a;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &n);
  ::close(fd);
  return ntohs(a.sin_port);
}

// A PostgreSQL server in a folder of its own, user "kvp" trusted on loopback.
class Postgres {
 public:
  explicit Postgres(const std::string& name) : dir_(freshDir("pg_" + name)), port_(freePort()) {
    as_postgres_ = ::geteuid() == 0;
    if (as_postgres_) {
      const passwd* pw = ::getpwnam("postgres");
      if (!pw) throw std::runtime_error("running as root and there is no postgres user to run initdb as");
      if (::chown(dir_.c_str(), pw->pw_uid, pw->pw_gid) != 0) throw std::runtime_error("cannot chown " + dir_.string());
    }
    run(kBin + "initdb -D " + (dir_ / "data").string() + " -A trust -U kvp > " + (dir_ / "initdb.log").string() +
        " 2>&1");
    start();
  }
  ~Postgres() {
    stop();
    fs::remove_all(dir_);
  }
  void start() {
    run(kBin + "pg_ctl -D " + (dir_ / "data").string() + " -l " + (dir_ / "server.log").string() + " -w -o \"-p " +
        std::to_string(port_) + " -k " + dir_.string() + " -c listen_addresses=127.0.0.1\" start > /dev/null");
  }
  void stop() {
    (void)std::system(
        command(kBin + "pg_ctl -D " + (dir_ / "data").string() + " -m fast -w stop > /dev/null 2>&1").c_str());
  }
  std::string uri(const std::string& db = "postgres") const {
    return "postgresql://kvp@127.0.0.1:" + std::to_string(port_) + "/" + db;
  }
  const fs::path& dir() const { return dir_; }

 private:
  std::string command(const std::string& c) const {
    return as_postgres_ ? "runuser -u postgres -- sh -c '" + c + "'" : c;
  }
  void run(const std::string& c) const {
    const std::string full = command(c);
    if (std::system(full.c_str()) != 0) throw std::runtime_error("failed: " + full);
  }
  fs::path dir_;
  int port_;
  bool as_postgres_ = false;
};

bool havePostgres() { return fs::exists(kBin + "initdb") && fs::exists(kBin + "pg_ctl"); }

class PostgresStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!havePostgres()) GTEST_SKIP() << "no PostgreSQL 15 server binaries in " << kBin << " (deploy/setup.sh)";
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
  for (int v = 3; v <= 5; ++v) store->putScene(v, "{\"a\":" + std::to_string(v) + "}");
  EXPECT_EQ(store->latestScene()->first, 5);
  pqxx::connection c(pg_->uri());
  pqxx::work w(c);
  EXPECT_EQ(w.exec1("SELECT count(*) FROM scenes")[0].as<int>(), 2);
}

TEST_F(PostgresStoreTest, ASecondServerOnOneDatabaseIsRefused) {
  auto first = server::openStore(pg_->uri());
  try {
    server::openStore(pg_->uri());
    FAIL() << "two kvp-servers on one database";
  } catch (const server::StoreError& e) {
    EXPECT_NE(std::string(e.what()).find("is in use by another kvp-server"), std::string::npos) << e.what();
    EXPECT_EQ(e.status(), 503);
  }
  first.reset();
  EXPECT_NO_THROW(server::openStore(pg_->uri()));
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
    EXPECT_NE(std::string(e.what()).find("has schema version 99; this kvp-server knows 1"), std::string::npos)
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
  // The connection is made again (and the one-server lock taken again).
  EXPECT_EQ(store->next("plan"), 2u);
  store->putPlan({"p1", "queued", "{}"});
  EXPECT_TRUE(store->plan("p1"));
  // ... with the one-server lock: a second server is still refused.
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
