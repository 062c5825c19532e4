#include "server/config.h"

#include <unistd.h>

#include <cstdlib>

#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <fstream>

#include "core/error.h"
#include "core/number_text.h"

namespace kvp::server {

namespace {

std::int64_t integer(const std::string& key, const std::string& text, std::int64_t min) {
  std::optional<std::int64_t> read = integerFromText(text);
  if (!read) throw ValidationError(key + ": expected an integer, got '" + text + "'");
  std::int64_t v = *read;
  if (v < min) throw ValidationError(key + ": expected at least " + std::to_string(min) + ", got " + text);
  return v;
}

template <class T>
ConfigKey number(const char* name, const char* help, T Config::*member, std::int64_t min) {
  return ConfigKey{
      name, help,
      [name, member, min](Config& c, const std::string& v) { c.*member = static_cast<T>(integer(name, v, min)); },
      false};
}

ConfigKey text(const char* name, const char* help, std::string Config::*member) {
  return ConfigKey{name, help, [member](Config& c, const std::string& v) { c.*member = v; }, false};
}

}  // namespace

std::string Config::host() const {
  auto colon = listen.rfind(':');
  return colon == std::string::npos ? listen : listen.substr(0, colon);
}

int Config::port() const {
  auto colon = listen.rfind(':');
  return colon == std::string::npos ? 8080 : static_cast<int>(integer("listen", listen.substr(colon + 1), 0));
}

std::string Config::advertised() const { return advertise.empty() ? listen : advertise; }

std::string Config::storeSpec() const {
  if (!store.empty()) return store;
  std::string dir = state_dir;
  auto env = [](const char* name) {
    const char* v = std::getenv(name);
    return std::string(v ? v : "");
  };
  if (dir.empty()) dir = env("STATE_DIRECTORY");  // systemd's StateDirectory=
  if (dir.empty() && !env("XDG_STATE_HOME").empty()) dir = env("XDG_STATE_HOME") + "/kvp";
  if (dir.empty() && !env("HOME").empty()) dir = env("HOME") + "/.local/state/kvp";
  if (dir.empty()) dir = "kvp-state";
  return "sqlite:" + dir + "/kvp.db";
}

const std::vector<ConfigKey>& configKeys() {
  static const std::vector<ConfigKey> keys = [] {
    std::vector<ConfigKey> k;
    k.push_back({"listen", "HOST:PORT to listen on (port 0: any free port)",
                 [](Config& c, const std::string& v) {
                   auto colon = v.rfind(':');
                   if (colon == std::string::npos || colon == 0) {
                     throw ValidationError("listen: expected HOST:PORT, got '" + v + "'");
                   }
                   std::int64_t port = integer("listen", v.substr(colon + 1), 0);
                   if (port > 65535) throw ValidationError("listen: port " + std::to_string(port) + " is out of range");
                   c.listen = v;
                 },
                 false});
    k.push_back(number("threads", "HTTP threads kept ready", &Config::threads, 1));
    k.push_back(number("max_connections", "connections served at once (a thread each, made as needed)",
                       &Config::max_connections, 1));
    k.push_back(number("request_timeout_ms", "a request (headers and body) must arrive whole within this (ms)",
                       &Config::request_timeout_ms, 1));
    k.push_back(number("plan_threads", "planning worker threads", &Config::plan_threads, 1));
    k.push_back(number("max_concurrent_plans", "plans queued or running at once; more get 429",
                       &Config::max_concurrent_plans, 1));
    k.push_back(number("max_body_bytes", "largest request body (bytes); more get 413", &Config::max_body_bytes, 1));
    k.push_back(number("max_nodes", "expanded states per plan: default and ceiling", &Config::max_nodes, 1));
    k.push_back(
        number("timeout_ms", "planning time per plan when the request gives none (ms)", &Config::timeout_ms, 1));
    k.push_back(
        number("max_timeout_ms", "largest planning time a request may ask for (ms)", &Config::max_timeout_ms, 1));
    k.push_back(number("max_depth", "most actions on one branch of a plan", &Config::max_depth, 1));
    k.push_back(number("max_stored_plans", "finished plans kept for GET /v1/plans/{id}", &Config::max_stored_plans, 1));
    k.push_back(number("max_stored_plan_bytes", "finished plans kept in memory: their JSON bytes in all",
                       &Config::max_stored_plan_bytes, 1));
    k.push_back(
        text("store",
             "where plans, executions and scene versions are kept: sqlite:PATH, postgres://USER@HOST:PORT/DB or memory "
             "(default: sqlite:STATE_DIR/kvp.db)",
             &Config::store));
    k.push_back(text("state_dir",
                     "the state folder (default: $STATE_DIRECTORY, $XDG_STATE_HOME/kvp or ~/.local/state/kvp)",
                     &Config::state_dir));
    k.push_back({"model_roots", "folders that request paths (domains, scene files, meshes) must lie in",
                 [](Config& c, const std::string& v) { c.model_roots.push_back(v); }, true});
    k.push_back(text("cache_folder", "volume cache folder (empty: in memory)", &Config::cache_folder));
    k.push_back(text("scene", "scene file to load at start", &Config::scene));
    k.push_back(text("token", "bearer token required on every route but health and ready", &Config::token));
    k.push_back(text("token_file", "file whose first line is the bearer token", &Config::token_file));
    k.push_back(text("tls_cert", "PEM certificate: serve HTTPS (with tls_key)", &Config::tls_cert));
    k.push_back(text("tls_key", "PEM private key for tls_cert", &Config::tls_key));
    k.push_back({"log_format", "text | json (JSON lines)",
                 [](Config& c, const std::string& v) {
                   if (v != "text" && v != "json")
                     throw ValidationError("log_format: expected text or json, got '" + v + "'");
                   c.log_format = v;
                 },
                 false});
    k.push_back(text("log_level", "trace | debug | info | warn | error | off", &Config::log_level));
    k.push_back(number("drain_timeout_ms", "on SIGTERM, wait this long for running plans before cancelling them",
                       &Config::drain_timeout_ms, 0));
    k.push_back(text("ui_dir", "the viewer's files served at /ui/ (default: share/kvp/ui beside the binary's bin/)",
                     &Config::ui_dir));
    k.push_back(text("port_file", "write the bound port to this file once listening", &Config::port_file));
    k.push_back({"dds_domain",
                 "DDS domain id (0..232) of the robots and vision; off: no DDS (the execution routes answer 409)",
                 [](Config& c, const std::string& v) {
                   if (v == "off" || v == "-1") {
                     c.dds_domain = -1;
                     return;
                   }
                   std::int64_t d = integer("dds_domain", v, 0);
                   if (d > 232) throw ValidationError("dds_domain: expected 0..232 or off, got " + v);
                   c.dds_domain = static_cast<int>(d);
                 },
                 false});
    k.push_back({"dds_profile",
                 "how robots are spoken to on DDS: kvp (KVP's topics, api/kvp.idl) or ros2 (ROS 2's joint states, "
                 "trajectory and gripper controllers, docs/ros2.md); vision stays on KVP's topics",
                 [](Config& c, const std::string& v) {
                   if (v != "kvp" && v != "ros2")
                     throw ValidationError("dds_profile: expected kvp or ros2, got '" + v + "'");
                   c.dds_profile = v;
                 },
                 false});
    k.push_back(text("replica_id",
                     "this server's id among the replicas sharing a PostgreSQL store (default: the host name)",
                     &Config::replica_id));
    k.push_back(text("advertise", "the HOST:PORT other replicas and operators reach this one at (default: listen)",
                     &Config::advertise));
    k.push_back(
        number("lease_ms",
               "replicas on PostgreSQL: how long a plan job's lease and a replica's heartbeat last (ms); a dead "
               "replica's plans and executions are taken over after it",
               &Config::lease_ms, 500));
    return k;
  }();
  return keys;
}

void applyConfigFile(Config& config, const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw NotFoundError("no such config file '" + path + "'");
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    throw ParseError("config: " + e.msg, Location{path, e.mark.line + 1, e.mark.column + 1, {}});
  }
  if (root.IsNull()) return;
  if (!root.IsMap()) throw ValidationError("config: expected a mapping of keys to values", Location{path, 0, 0, {}});
  bool roots_seen = false;
  // Each entry is copied out of the iterator: yaml-cpp's operator-> hands
  // out a pointer into a temporary (a use after scope under ASan).
  for (const auto& entry : root) {
    const YAML::Node name = entry.first;
    const YAML::Node value = entry.second;
    std::string key = name.as<std::string>();
    const ConfigKey* found = nullptr;
    for (const auto& k : configKeys()) found = k.name == key ? &k : found;
    Location where{path, name.Mark().line + 1, name.Mark().column + 1, key};
    if (!found) throw ValidationError("unknown config key '" + key + "'", where);
    try {
      if (found->list) {
        if (!roots_seen) config.model_roots.clear();
        roots_seen = true;
        if (value.IsSequence()) {
          for (std::size_t i = 0; i < value.size(); ++i) found->set(config, value[i].as<std::string>());
        } else {
          found->set(config, value.as<std::string>());
        }
      } else {
        if (!value.IsScalar()) throw ValidationError(key + ": expected a single value");
        found->set(config, value.as<std::string>());
      }
    } catch (const ValidationError& e) {
      throw ValidationError(e.message(), where);
    } catch (const YAML::Exception& e) {
      throw ValidationError(key + ": " + e.msg, where);
    }
  }
}

void finishConfig(Config& config) {
  if (config.tls_cert.empty() != config.tls_key.empty()) {
    throw ValidationError("TLS needs both tls_cert and tls_key");
  }
  if (config.token.empty() && !config.token_file.empty()) {
    std::ifstream in(config.token_file);
    if (!in) throw IoError("cannot read token file '" + config.token_file + "'");
    std::getline(in, config.token);
    while (!config.token.empty() && (config.token.back() == '\r' || config.token.back() == ' '))
      config.token.pop_back();
    if (config.token.empty()) throw ValidationError("token file '" + config.token_file + "' is empty");
  }
  if (config.model_roots.empty()) throw ValidationError("model_roots: at least one folder is needed");
  for (auto& r : config.model_roots) {
    std::error_code ec;
    auto canon = std::filesystem::weakly_canonical(std::filesystem::absolute(r), ec);
    if (ec || !std::filesystem::is_directory(canon, ec)) {
      throw ValidationError("model_roots: '" + r + "' is not a folder");
    }
    r = canon.string();
  }
  if (config.replica_id.empty()) {
    char host[256] = {};
    config.replica_id = ::gethostname(host, sizeof host - 1) == 0 && host[0] ? host : "kvp";
  }
  if (config.replica_id.size() > 200 || config.replica_id.find_first_of(" \t\r\n") != std::string::npos) {
    throw ValidationError("replica_id: expected at most 200 characters without spaces, got '" +
                          config.replica_id.substr(0, 64) + "'");
  }
  if (config.max_timeout_ms < config.timeout_ms) {
    throw ValidationError("timeout_ms (" + std::to_string(config.timeout_ms) + ") is above max_timeout_ms (" +
                          std::to_string(config.max_timeout_ms) + ")");
  }
}

}  // namespace kvp::server
