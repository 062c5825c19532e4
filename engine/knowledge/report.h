#pragma once
// The result of planning as JSON, shared by `kvp plan` and kvp-server:
// {"status": "solved"|"unsolvable"|"limit"|"cancelled", "plan": {...} | null,
//  "stats": {"expanded", "generated", "time_ms", "actions", "branches",
//            "leaves", "depth", "peak_memory_bytes", "limit"?,
//            "externs": {NAME: {"calls", "cache_hits", "ms"}}, "timing": {...}?}}

#include <string>

#include "core/timing.h"
#include "knowledge/search/search.h"

namespace kvp::knowledge {

// `timing`, when given, adds "timing": {name: {"ms", "count"}} in first-use order.
std::string resultToJson(const GroundTask& task, const PlanResult& result, const TimingRegistry* timing = nullptr,
                         int indent = 2);

// A short human summary: status, plan shape, search effort, extern calls, and
// the problem's notes (what a front end approximated).
std::string resultSummary(const GroundTask& task, const PlanResult& result);

}  // namespace kvp::knowledge
