#pragma once
// kvp-server as a child process for the e2e tests: on a free loopback port,
// with its own store and volume cache, called over HTTP with JSON bodies.

#include <httplib.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "child_process.h"

namespace kvp::e2e {

using nlohmann::json;
using namespace std::chrono_literals;

inline const std::string kScene = KVP_SOURCE_DIR "/models/bartender/scene.json";
inline const std::string kModels = KVP_SOURCE_DIR "/models";
inline const std::string kBin = KVP_BINARY_DIR "/bin/";
inline const std::string kOut = KVP_BINARY_DIR "/tests/e2e/";

struct Reply {
  int status = 0;
  json body;
};

// kvp-server on a free port with `scene` (the bartender's by default);
// `dds_domain` < 0: no DDS.
class Server {
 public:
  // `fresh_store`: start on an empty store (else on what a server of the
  // same name left). `extra`: more flags.
  Server(const std::string& name, int dds_domain, bool fresh_store = true, const std::vector<std::string>& extra = {},
         const std::string& scene = kScene) {
    const std::string port_file = kOut + "server_" + name + ".port";
    std::filesystem::remove(port_file);
    // A store of its own, empty at the start (the scene comes from the file).
    const std::string store = kOut + "server_" + name + ".db";
    if (fresh_store) {
      for (const char* suffix : {"", "-wal", "-shm", ".lock"}) std::filesystem::remove(store + suffix);
    }
    std::vector<std::string> args{kBin + "kvp-server",
                                  "--store",
                                  "sqlite:" + store,
                                  "--listen",
                                  "127.0.0.1:0",
                                  "--port-file",
                                  port_file,
                                  "--scene",
                                  scene,
                                  "--model-root",
                                  kModels,
                                  "--cache-folder",
                                  kOut + "server_volume_cache_" + name};
    if (dds_domain >= 0) args.insert(args.end(), {"--dds-domain", std::to_string(dds_domain)});
    args.insert(args.end(), extra.begin(), extra.end());
    process_ = std::make_unique<ChildProcess>(args, kOut + "server_" + name + ".log");
    const auto until = std::chrono::steady_clock::now() + 20s;
    while (std::chrono::steady_clock::now() < until && port_ == 0) {
      std::ifstream in(port_file);
      if (!(in >> port_)) port_ = 0;
      std::this_thread::sleep_for(10ms);
    }
    if (port_ == 0) throw std::runtime_error("kvp-server did not listen: " + process_->log());
    client_ = std::make_unique<httplib::Client>("127.0.0.1", port_);
    client_->set_read_timeout(60, 0);
  }

  Reply call(const std::string& method, const std::string& path, const json& body = nullptr) {
    httplib::Result r = method == "GET" ? client_->Get(path) : client_->Post(path, body.dump(), "application/json");
    if (!r) return {0, nullptr};
    Reply out{r->status, nullptr};
    out.body = json::parse(r->body, nullptr, false);
    return out;
  }

  // Waits until GET `path` satisfies `ok`; the last reply.
  template <class F>
  Reply waitFor(const std::string& path, F ok, std::chrono::milliseconds timeout) {
    const auto until = std::chrono::steady_clock::now() + timeout;
    Reply r;
    while (std::chrono::steady_clock::now() < until) {
      r = call("GET", path);
      if (ok(r)) return r;
      std::this_thread::sleep_for(20ms);
    }
    return r;
  }

  // GET `path` as text ("" if no answer).
  std::string text(const std::string& path) {
    httplib::Result r = client_->Get(path);
    return r ? r->body : "";
  }

  std::string log() const { return process_->log(); }
  void kill() { process_->killNow(); }
  std::string url() const { return "http://127.0.0.1:" + std::to_string(port_); }

 private:
  std::unique_ptr<ChildProcess> process_;
  int port_ = 0;
  std::unique_ptr<httplib::Client> client_;
};

inline bool ready(const Reply& r) { return r.status == 200; }

inline bool ended(const Reply& r) {
  return r.status == 200 && r.body.is_object() && r.body.value("state", "") != "running" &&
         r.body.value("state", "") != "pending";
}

}  // namespace kvp::e2e
