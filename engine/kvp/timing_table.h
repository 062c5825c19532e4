#pragma once
// The rows of the KVP paper's Table II, as names in a plan's TimingRegistry,
// and the table they print as. Times nest: "planning/collision checking" is
// part of "planning". Counts are the number of measurements (or events).

#include <string>

#include "core/timing.h"

namespace kvp::timing {

inline constexpr const char* kDomainDefinition = "domain definition";
inline constexpr const char* kVolumeSimplification = "domain definition/volume simplification";
inline constexpr const char* kRobotSetup = "domain definition/robots";
inline constexpr const char* kPlanning = "planning";
inline constexpr const char* kSceneProblem = "planning/scene problem";
inline constexpr const char* kSearch = "planning/search";
inline constexpr const char* kMotionPlanning = "planning/motion planning and inverse kinematics";
inline constexpr const char* kRobotVolumes = "planning/robot volume computations";
inline constexpr const char* kSweptVolumes = "planning/swept volume simplification";
inline constexpr const char* kCollisionChecking = "planning/collision checking";
inline constexpr const char* kPathCalls = "planning/path generation calls";
inline constexpr const char* kCollisionCalls = "planning/collision check calls";
inline constexpr const char* kMotions = "planning/motions";
inline constexpr const char* kSchedule = "planning/schedule";

// Table II as text: the two totals with what they contain, times in ms, and
// the call counts of path generation and collision checks.
std::string tableII(const TimingRegistry& timing);

}  // namespace kvp::timing
