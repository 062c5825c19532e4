// kvp-server: the KVP planning service over plain HTTP/JSON (docs/service.md).
//
// Exit codes: 0 after a clean shutdown (SIGTERM/SIGINT drain), 2 bad flags or
// configuration, 3 the listening address cannot be bound.

#include <pthread.h>
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>
#include <csignal>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <thread>

#include "core/error.h"
#include "core/log.h"
#include "kvp/version.h"
#include "server/config.h"
#include "server/http.h"
#include "server/service.h"

namespace {

using namespace kvp::server;

std::string flagName(const std::string& key) {
  std::string f = key;
  for (char& c : f) c = c == '_' ? '-' : c;
  return "--" + (key == "model_roots" ? std::string("model-root") : f);
}

std::string envName(const std::string& key) {
  std::string e = "KVP_";
  for (char c : key) e += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return e;
}

int run(int argc, char** argv) {
  CLI::App app{
      "kvp-server: the KVP planning service over HTTP/JSON (docs/service.md).\n"
      "Every setting comes from, in rising priority: its default, the --config file (YAML or JSON, keys as\n"
      "below with '_'), the environment variable KVP_<KEY>, the flag."};
  std::string config_file;
  bool print_routes = false, show_version = false;
  app.add_option("--config", config_file, "configuration file (YAML or JSON)  [KVP_CONFIG]");
  app.add_flag("--print-routes", print_routes, "print the route table (METHOD PATH per line) and exit");
  app.add_flag("--version", show_version, "print the version and exit");
  kvp::server::Config defaults;
  std::map<std::string, std::string> values;
  std::vector<std::string> roots;
  std::map<std::string, CLI::Option*> options;
  for (const auto& k : configKeys()) {
    std::string help = k.help + "  [" + envName(k.name) + "]";
    if (k.list) {
      options[k.name] = app.add_option(flagName(k.name), roots, help + " (repeatable; the variable is ':'-separated)");
    } else {
      options[k.name] = app.add_option(flagName(k.name), values[k.name], help);
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  if (show_version) {
    std::cout << "kvp-server " << kvp::versionString() << "\n";
    return 0;
  }

  Config config;
  try {
    if (config_file.empty()) {
      if (const char* c = std::getenv("KVP_CONFIG")) config_file = c;
    }
    if (!config_file.empty()) applyConfigFile(config, config_file);
    for (const auto& k : configKeys()) {
      if (const char* v = std::getenv(envName(k.name).c_str()); v && *v) {
        if (k.list) {
          config.model_roots.clear();
          std::string s = v;
          for (std::size_t i = 0, j; i <= s.size(); i = j + 1) {
            j = s.find(':', i);
            if (j == std::string::npos) j = s.size();
            if (j > i) k.set(config, s.substr(i, j - i));
          }
        } else {
          k.set(config, v);
        }
      }
    }
    for (const auto& k : configKeys()) {
      if (options[k.name]->count() == 0) continue;
      if (k.list) {
        config.model_roots.clear();
        for (const auto& r : roots) k.set(config, r);
      } else {
        k.set(config, values[k.name]);
      }
    }
    if (!print_routes) finishConfig(config);
    kvp::configureLogging(config.log_format == "json" ? kvp::LogFormat::kJson : kvp::LogFormat::kText,
                          config.log_level);
  } catch (const kvp::Error& e) {
    std::cerr << "kvp-server: " << e.what() << "\n";
    return 2;
  }

  // Signals are taken by one thread with sigwait, so that the drain runs as
  // ordinary code (not in a signal handler). Block them before any thread starts.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  std::signal(SIGPIPE, SIG_IGN);
  // A write past a file size limit (LimitFSIZE=, ulimit -f) fails with EFBIG,
  // and the store answers 503, instead of the signal ending the server.
  std::signal(SIGXFSZ, SIG_IGN);

  if (print_routes) config.store = "memory";
  Service service(config);  // opens the store: a failure ends here (exit 1, the reason on stderr)
  if (print_routes) {
    for (const auto& r : service.routes()) std::cout << r.method << " " << r.pattern << "\n";
    return 0;
  }
  HttpOptions ho;
  ho.host = config.host();
  ho.port = config.port();
  ho.threads = config.threads;
  ho.max_connections = config.max_connections;
  ho.request_timeout = std::chrono::milliseconds(config.request_timeout_ms);
  ho.max_body_bytes = config.max_body_bytes;
  ho.token = config.token;
  ho.tls_cert = config.tls_cert;
  ho.tls_key = config.tls_key;
  HttpServer http(ho, service.routes(),
                  [&service](const Request& q, const Response& r, double ms) { service.observe(q, r, ms); });
  try {
    http.bind();
  } catch (const kvp::Error& e) {
    std::cerr << "kvp-server: " << e.what() << "\n";
    return 3;
  }
  service.startLoading(ho.host + ":" + std::to_string(http.port()));
  kvp::log()->info("kvp-server {} listening on {}://{}:{} ({} HTTP threads, {} plan workers{})", kvp::versionString(),
                   config.tls_cert.empty() ? "http" : "https", ho.host, http.port(), config.threads,
                   config.plan_threads, config.token.empty() ? "" : ", bearer token required");
  if (!config.port_file.empty()) {
    std::string tmp = config.port_file + ".tmp";
    std::ofstream(tmp) << http.port() << "\n";
    std::rename(tmp.c_str(), config.port_file.c_str());
  }

  std::thread waiter([&] {
    int sig = 0;
    sigwait(&signals, &sig);
    kvp::log()->info("signal {}: draining ({} plans in flight)", sig, service.plansInFlight());
    service.stopEvents();
    // Requests under way have the drain, and kAnswerGrace more for the
    // answers of plans cancelled at its end, to be read and answered.
    constexpr std::int64_t kAnswerGrace = 5'000;
    http.stop(std::chrono::milliseconds(config.drain_timeout_ms + kAnswerGrace));
    if (!service.waitForPlans(config.drain_timeout_ms)) {
      kvp::log()->warn("drain timeout ({} ms): cancelling {} plans", config.drain_timeout_ms, service.plansInFlight());
      service.cancelAll();
    }
  });
  http.serve();
  waiter.join();
  kvp::log()->info("kvp-server stopped");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::cerr << "kvp-server: " << e.what() << "\n";
    return 1;
  }
}
