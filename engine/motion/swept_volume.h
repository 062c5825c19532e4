#pragma once
// Swept volumes of arm motions (the KVP paper's reference [23]): the space a
// manipulator's links (and a held object) pass through along a joint path.
//
// Construction: the parts are grouped (group_radius); the path is sampled
// finely enough for every group (one FK per sample); then, per group,
// neighbouring sample intervals are merged while the chord-error bound of the
// merged interval stays within `tolerance`; each merged interval becomes one
// support-only body, the union of the group's (containing) points at its ends
// and at any waypoint it spans. Faces are never computed here.
//
// Guarantee (docs/robots.md): at every configuration on the path's straight
// joint-space segments, every point of every part lies within `margin` of the
// volume, margin = the largest chord error of any body <= tolerance. With
// `inflate`, each body is grown by its own error (Minkowski sum with a cube),
// so the volume contains the parts exactly and margin is 0.

#include <Eigen/Core>
#include <vector>

#include "core/timing.h"
#include "motion/arm_body.h"
#include "motion/path.h"

namespace kvp::motion {

struct SweptVolumeOptions {
  double tolerance = 0.01;  // m, largest allowed chord error per body
  bool inflate = false;     // grow bodies so that containment is exact (8x points)
  // Consecutive parts (in chain order) whose points always lie within this
  // distance (m) of the first one's joint are swept as one group, e.g. the
  // wrist links, the flange and a held object; 0 = one group per part.
  double group_radius = 0.2;
};

struct SweptVolumeStats {
  int samples = 0;  // FK evaluations
  int bodies = 0;
  double sampling_ms = 0;  // FK at the samples
  double merging_ms = 0;   // choosing the intervals of each part
  double hulls_ms = 0;     // building the bodies' point sets
};

struct SweptVolume {
  geometry::ConvexSet volume;                    // world frame
  std::vector<std::vector<std::size_t>> groups;  // indices into ArmBody::parts()
  std::vector<int> group_of;                     // per body: index into groups
  double margin = 0.0;                           // m, see the guarantee above
  SweptVolumeStats stats;
};

// @throws kvp::ValidationError on an empty path, wrong sizes, or a
//   non-positive tolerance. Stage times go to `timing` (may be null) under
//   "motion/swept/{sampling,merging,bodies}".
SweptVolume sweptVolume(const ArmBody& arm, const JointPath& path, const SweptVolumeOptions& options = {},
                        TimingRegistry* timing = nullptr);

}  // namespace kvp::motion
