#pragma once
// `kvp plan --scene`: planning with geometry (cmd_scene.cpp).

#include <cstdint>
#include <string>

namespace kvp::cli {

struct ScenePlanOptions {
  std::string scene;
  std::string domain;  // default: domain.kvp next to the scene file
  std::string search = "dfs";
  std::string format = "text";
  std::int64_t max_nodes = 2'000'000;
  std::int64_t timeout_ms = 0;
  int max_depth = 1024;
  bool no_validate = false;
  std::string cache;  // volume cache folder; default: $KVP_CACHE, else ~/.cache/kvp
  bool no_cache = false;
};

// Returns the exit code (command.h).
int runScenePlan(const ScenePlanOptions& options);

}  // namespace kvp::cli
