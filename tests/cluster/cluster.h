#pragma once
// A KVP cluster on loopback for the cluster tests: a PostgreSQL server of
// the test's own (tests/service/postgres_server.h), kvp-server replicas on
// it (each on a port chosen before it starts, so that it can restart on the
// same one), and nginx in front with deploy/nginx/kvp.conf, its upstream
// and listen lines pointed at them.

#include <httplib.h>
#include <sys/stat.h>

#include <chrono>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "../e2e/child_process.h"
#include "../service/postgres_server.h"

namespace kvp::cluster {

using nlohmann::json;
using namespace std::chrono_literals;
namespace fs = std::filesystem;

inline const std::string kScene = KVP_SOURCE_DIR "/models/bartender/scene.json";
inline const std::string kModels = KVP_SOURCE_DIR "/models";
inline const std::string kBin = KVP_BINARY_DIR "/bin/";
inline const std::string kNginx = "/usr/sbin/nginx";

struct Answer {
  int status = 0;  // 0: no answer
  json body;
};

// One request to 127.0.0.1:`port`.
inline Answer call(int port, const std::string& method, const std::string& path, const json& body = nullptr,
                   int timeout_s = 60) {
  httplib::Client c("127.0.0.1", port);
  c.set_read_timeout(timeout_s, 0);
  c.set_connection_timeout(5, 0);
  httplib::Result r = method == "GET"      ? c.Get(path)
                      : method == "PUT"    ? c.Put(path, body.dump(), "application/json")
                      : method == "DELETE" ? c.Delete(path)
                                           : c.Post(path, body.dump(), "application/json");
  if (!r) return {};
  return {r->status, json::parse(r->body, nullptr, false)};
}

// Polls GET `path` until `ok`; the last answer.
template <class F>
Answer waitFor(int port, const std::string& path, F ok, std::chrono::milliseconds timeout) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  Answer a;
  while (std::chrono::steady_clock::now() < until) {
    a = call(port, "GET", path, nullptr, 10);
    if (ok(a)) return a;
    std::this_thread::sleep_for(50ms);
  }
  return a;
}

// kvp-server as replica `id` of the database at `store`.
class Replica {
 public:
  // `store`: a postgres:// URI (or "memory": a server alone).
  Replica(std::string id, std::string store, fs::path dir, std::vector<std::string> extra = {}, int plan_threads = 1)
      : id_(std::move(id)),
        store_(std::move(store)),
        dir_(std::move(dir)),
        extra_(std::move(extra)),
        port_(test::freePort()),
        plan_threads_(plan_threads) {
    start();
  }
  void start() {
    std::vector<std::string> args{kBin + "kvp-server",
                                  "--store",
                                  store_,
                                  "--replica-id",
                                  id_,
                                  "--listen",
                                  "127.0.0.1:" + std::to_string(port_),
                                  "--scene",
                                  kScene,
                                  "--model-root",
                                  kModels,
                                  "--cache-folder",
                                  (dir_ / ("cache_" + id_)).string(),
                                  "--lease-ms",
                                  "1500",
                                  "--plan-threads",
                                  std::to_string(plan_threads_),
                                  "--max-concurrent-plans",
                                  "400"};
    args.insert(args.end(), extra_.begin(), extra_.end());
    process_ = std::make_unique<e2e::ChildProcess>(args, (dir_ / (id_ + ".log")).string());
  }
  // Waits for /v1/ready; false (and the log in `why`) if it does not come.
  bool ready(std::string& why, std::chrono::milliseconds timeout = 60s) const {
    Answer a = waitFor(
        port_, "/v1/ready", [](const Answer& x) { return x.status == 200; }, timeout);
    if (a.status != 200) why = id_ + " not ready: " + process_->log();
    return a.status == 200;
  }
  void kill() { process_->killNow(); }
  // SIGTERM (a drain), up to 3 s to exit, then SIGKILL: the exit status.
  int terminate() { return process_->stop(); }
  Answer call(const std::string& method, const std::string& path, const json& body = nullptr) const {
    return cluster::call(port_, method, path, body);
  }
  int port() const { return port_; }
  const std::string& id() const { return id_; }
  std::string log() const { return process_->log(); }

 private:
  std::string id_, store_;
  fs::path dir_;
  std::vector<std::string> extra_;
  int port_;
  int plan_threads_;
  std::unique_ptr<e2e::ChildProcess> process_;
};

// nginx with deploy/nginx/kvp.conf in front of `ports`, in `dir`.
class Nginx {
 public:
  Nginx(const fs::path& dir, const std::vector<int>& ports) : port_(test::freePort()) {
    std::string site = test::readFile(KVP_SOURCE_DIR "/deploy/nginx/kvp.conf");
    std::string servers;
    for (int p : ports) servers += "    server 127.0.0.1:" + std::to_string(p) + " max_fails=2 fail_timeout=5s;\n";
    // The file's own upstream lines give way to the test's.
    site = std::regex_replace(site, std::regex(R"((    server 127\.0\.0\.1:808\d[^\n]*\n)+)"), servers);
    site = std::regex_replace(site, std::regex(R"(listen 8080;)"), "listen 127.0.0.1:" + std::to_string(port_) + ";");
    const fs::path root = dir / "nginx";
    fs::create_directories(root / "tmp");
    ::chmod((root / "tmp").c_str(), 0777);  // its workers run as nobody when the test is root
    std::ofstream(root / "site.conf") << site;
    std::ofstream(root / "nginx.conf") << "daemon off;\nworker_processes 1;\npid " << (root / "nginx.pid").string()
                                       << ";\nerror_log " << (root / "error.log").string()
                                       << " warn;\nevents { worker_connections 1024; }\nhttp {\n  access_log off;\n"
                                       << "  client_body_temp_path " << (root / "tmp/body").string() << ";\n"
                                       << "  proxy_temp_path " << (root / "tmp/proxy").string() << ";\n"
                                       << "  fastcgi_temp_path " << (root / "tmp/fastcgi").string() << ";\n"
                                       << "  uwsgi_temp_path " << (root / "tmp/uwsgi").string() << ";\n"
                                       << "  scgi_temp_path " << (root / "tmp/scgi").string() << ";\n"
                                       << "  include " << (root / "site.conf").string() << ";\n}\n";
    valid_ = site.find("127.0.0.1:" + std::to_string(ports.front())) != std::string::npos;
    process_ = std::make_unique<e2e::ChildProcess>(
        std::vector<std::string>{kNginx, "-p", root.string(), "-c", (root / "nginx.conf").string()},
        (root / "nginx.log").string());
    error_log_ = (root / "error.log").string();
  }
  // The config took the test's ports, and nginx answers.
  bool up(std::string& why) const {
    if (!valid_) {
      why = "deploy/nginx/kvp.conf has no upstream server lines to replace";
      return false;
    }
    Answer a = waitFor(
        port_, "/v1/health", [](const Answer& x) { return x.status == 200; }, 20s);
    if (a.status != 200) why = "nginx does not answer: " + test::readFile(error_log_) + process_->log();
    return a.status == 200;
  }
  int port() const { return port_; }

 private:
  int port_;
  bool valid_ = false;
  std::string error_log_;
  std::unique_ptr<e2e::ChildProcess> process_;
};

inline bool haveNginx() { return fs::exists(kNginx); }

}  // namespace kvp::cluster
