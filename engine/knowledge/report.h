#pragma once
// A Solution (solve.h) at the edge: as a JSON value, shared by `kvp plan`
// and kvp-server, and as a short text summary.
//
// {"status": "solved"|"unsolvable"|"limit"|"cancelled", "plan": {...} | null,
//  "stats": {"expanded", "generated", "shared", "time_ms", "actions",
//            "branches", "leaves", "depth", "nodes", "peak_memory_bytes",
//            "limit"?, "externs": {NAME: {"calls", "cache_hits", "ms"}},
//            "timing": {NAME: {"ms", "count"}}},
//  "warnings": [...]?}

#include <nlohmann/json.hpp>
#include <string>

#include "core/timing.h"
#include "knowledge/solve.h"

namespace kvp::knowledge {

nlohmann::ordered_json toJson(const Solution& solution);

// {NAME: {"ms", "count"}} in first-use order.
nlohmann::ordered_json toJson(const TimingRegistry& timing);

// Status, plan shape, search effort, extern calls, the problem's notes
// (what a front end approximated) and the warnings, a line each.
std::string summary(const Solution& solution);

}  // namespace kvp::knowledge
