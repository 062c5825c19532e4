#pragma once
// What `kvp plan` and `kvp plan --scene` share: the search and its limits
// as given on the command line, and planning with geometry (cmd_scene.cpp).

#include <cstdint>
#include <string>
#include <vector>

#include "knowledge/search/search.h"

namespace kvp::cli {

// --search, --format, --max-nodes, --timeout-ms, --max-depth, --no-validate,
// --anytime-ms, --reorder / --no-reorder.
struct SearchOptions {
  std::string search = "auto";
  std::string format = "text";
  std::int64_t max_nodes = 2'000'000;
  std::int64_t timeout_ms = 0;
  int max_depth = 1024;
  bool no_validate = false;
  std::int64_t anytime_ms = 0;  // knowledge::SolveOptions::anytime_ms
  bool reorder = true;          // knowledge::SolveOptions::reorder

  // The limits, checked. @throws kvp::ValidationError naming the option.
  knowledge::SearchLimits limits() const;
};

struct ScenePlanOptions {
  std::string scene;
  std::string domain;  // default: domain.kvp next to the scene
  SearchOptions search;
  std::string cache;  // volume cache folder; default: $KVP_CACHE, else ~/.cache/kvp
  bool no_cache = false;
  std::string goal;                // a goal in KVP notation instead of the domain's
  std::string stay_unless;         // SceneProblemOptions::stay_unless
  std::vector<std::string> prior;  // ATOM=P or PREDICATE=P (ScenePlanRequest::prior)
  bool plan_order = false;         // --plan-order: not arranged for the arms at once (ScenePlanRequest::arrange)
};

// The volume cache folder: $KVP_CACHE, else $XDG_CACHE_HOME/kvp, else
// ~/.cache/kvp ("" if none of them is set).
std::string defaultCacheFolder();

// Returns the exit code (command.h).
int runScenePlan(const ScenePlanOptions& options);

}  // namespace kvp::cli
