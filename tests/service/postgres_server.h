#pragma once
// A PostgreSQL server of a test's own: initdb in a temporary folder and
// pg_ctl on a free loopback port (Debian's postgresql, installed by
// deploy/setup.sh; as the postgres user when the test runs as root, since
// initdb refuses root). User "kvp", trusted on loopback.

#include <netinet/in.h>
#include <pwd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <string>

#include "server_process.h"

namespace kvp::test {

namespace pg {
namespace fs = std::filesystem;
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

// A PostgreSQL server in a folder of its own.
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

}  // namespace pg

using pg::freePort;
using pg::havePostgres;
using pg::Postgres;

}  // namespace kvp::test
