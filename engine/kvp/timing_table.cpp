#include "kvp/timing_table.h"

#include <cstdio>
#include <map>

namespace kvp::timing {

std::string tableII(const TimingRegistry& timing) {
  std::map<std::string, TimingRegistry::Entry> by_name;
  for (const auto& e : timing.entries()) by_name[e.name] = e;
  auto ms = [&](const char* name) {
    auto it = by_name.find(name);
    return it == by_name.end() ? 0.0 : it->second.millis();
  };
  auto count = [&](const char* name) {
    auto it = by_name.find(name);
    return it == by_name.end() ? std::int64_t{0} : it->second.count;
  };
  std::string out;
  char line[160];
  auto row = [&](const char* label, double value) {
    std::snprintf(line, sizeof line, "  %-46s %12.3f ms\n", label, value);
    out += line;
  };
  auto calls = [&](const char* label, std::int64_t value) {
    std::snprintf(line, sizeof line, "  %-46s %12lld\n", label, static_cast<long long>(value));
    out += line;
  };
  out += "timing (KVP paper, Table II)\n";
  row("total domain definition", ms(kDomainDefinition));
  row("  of which volume simplification", ms(kVolumeSimplification));
  row("total planning", ms(kPlanning));
  row("  of which motion planning and inverse kinematics", ms(kMotionPlanning));
  row("  of which robot volume computations", ms(kRobotVolumes));
  row("  of which swept volume simplification", ms(kSweptVolumes));
  row("  of which collision checking", ms(kCollisionChecking));
  row("  of which scheduling the arms at once", ms(kSchedule));
  calls("calls to path generation", count(kPathCalls));
  calls("collision checks", count(kCollisionCalls));
  return out;
}

}  // namespace kvp::timing
