#pragma once
// Checks of received DDS samples (they come from any process on the domain,
// so nothing is trusted). Each throws kvp::ValidationError whose message
// names the sample ("JointTrajectory arm_left/cmd-3: points[2].positions:
// 5 values for 6 joints") and leaves well-formed samples alone.

#include <cstddef>

#include "dds/types.h"

namespace kvp::dds {

// Bounds on what one sample may carry, so that a sender cannot make a
// receiver keep (or log) megabytes per name.
constexpr std::size_t kMaxNameLength = 256;   // robot, sensor, object, type, joint and attribute names; ids
constexpr std::size_t kMaxTextLength = 4096;  // status messages, fluents, sensed and attribute values
constexpr std::size_t kMaxJoints = 256;       // names per JointState / JointTrajectory
constexpr std::size_t kMaxDetected = 1024;    // objects per Detections sample
constexpr std::size_t kMaxAttributes = 64;    // attributes per detection

// Every check below also bounds string lengths and counts (the constants
// above).
//
// Names non-empty and unique, one finite position per name, velocities
// empty or one finite value per name.
void validate(const JointState& state);
// Robot and command id non-empty; with points: names non-empty and unique,
// positions (and velocities/accelerations when given) one finite value per
// name, times finite, >= 0 and strictly increasing. Zero points (stop) is valid.
void validate(const JointTrajectory& trajectory);
void validate(const GripperCommand& command);
// Robot and command id non-empty, progress finite.
void validate(const CommandStatus& status);
// Sensor non-empty; each detection: object non-empty, pose finite with a
// unit quaternion (±1e-3), confidence in [0, 1], attribute names non-empty.
void validate(const Detections& detections);
void validate(const SenseRequest& request);
void validate(const SenseResult& result);

}  // namespace kvp::dds
