#pragma once
// kvp-server's configuration: defaults, then a config file (YAML or JSON),
// then environment variables (KVP_<KEY>), then command-line flags
// (--<key-with-dashes>), each overriding the one before. Every key is
// listed once, in configKeys(), with its help text; `kvp-server --help`
// prints them.

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace kvp::server {

struct Config {
  std::string listen = "127.0.0.1:8080";     // HOST:PORT; port 0 picks a free port
  int threads = 48;                          // HTTP threads kept ready; a waiting plan holds one
  int max_connections = 1024;                // connections served at once (a thread each, made as needed)
  std::int64_t request_timeout_ms = 30'000;  // a request must arrive whole within this
  int plan_threads = 2;                      // planning worker threads
  int max_concurrent_plans = 64;             // queued + running; past it: 429
  std::size_t max_body_bytes = std::size_t{8} << 20;
  std::int64_t max_nodes = 2'000'000;     // per plan: default and ceiling
  std::int64_t timeout_ms = 10'000;       // per plan: default
  std::int64_t max_timeout_ms = 120'000;  // per plan: ceiling
  int max_depth = 1024;
  std::size_t max_stored_plans = 1000;                         // finished plans kept in memory (the store keeps more)
  std::size_t max_stored_plan_bytes = std::size_t{256} << 20;  // ... and their JSON bytes in all
  std::string store;      // "sqlite:PATH" or "memory"; empty: sqlite:<state_dir>/kvp.db
  std::string state_dir;  // empty: $STATE_DIRECTORY, else $XDG_STATE_HOME/kvp, else ~/.local/state/kvp
  std::vector<std::string> model_roots{"models"};  // request paths resolve only inside these
  std::string cache_folder;                        // the volume cache (empty: in memory)
  std::string scene;                               // scene file loaded at start (trusted: not confined)
  std::string token;                               // bearer token (empty: none, unless token_file)
  std::string token_file;                          // file holding the token (first line)
  std::string tls_cert, tls_key;                   // PEM files: serve HTTPS
  std::string log_format = "text";                 // text | json
  std::string log_level = "info";
  std::int64_t drain_timeout_ms = 10'000;  // SIGTERM: wait this long for running plans, then cancel them
  std::string port_file;                   // write the bound port here once listening (tests)
  int dds_domain = -1;                     // DDS domain id 0..232 for robots and vision; -1 ("off"): no DDS
  std::string ui_dir;                      // the viewer's files (empty: share/kvp/ui beside bin/)
  std::string dds_profile = "kvp";         // kvp (api/kvp.idl) | ros2 (ROS 2's topics and actions, docs/ros2.md)
  // Replicas sharing a PostgreSQL store (server/cluster.h, docs/deploy.md):
  std::string replica_id;  // unique per replica (empty: the host name)
  std::string advertise;   // the address other replicas and operators reach it at (empty: listen)
  std::int64_t lease_ms =
      10'000;  // a plan job's lease and a replica's heartbeat; a dead one's work is taken over after it

  std::string host() const;        // of listen
  int port() const;                // of listen
  std::string storeSpec() const;   // `store`, or its default in the state folder
  std::string advertised() const;  // `advertise`, or `listen`
};

// One configuration key: its name in files ("max_nodes"), its help, and how
// to set it from text. Flags are "--max-nodes", variables "KVP_MAX_NODES".
struct ConfigKey {
  std::string name;
  std::string help;
  std::function<void(Config&, const std::string&)> set;  // @throws kvp::ValidationError
  bool list = false;  // model_roots: a list in files, repeatable flag, ':'-separated variable
};

const std::vector<ConfigKey>& configKeys();

// Applies a YAML or JSON config file. Unknown keys are errors.
// @throws kvp::NotFoundError, kvp::ParseError, kvp::ValidationError.
void applyConfigFile(Config& config, const std::string& path);

// Checks values that no single key can (TLS needs both files, ...) and
// reads token_file. @throws kvp::ValidationError, kvp::IoError.
void finishConfig(Config& config);

}  // namespace kvp::server
