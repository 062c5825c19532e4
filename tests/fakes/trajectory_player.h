#pragma once
// Plays a dds::JointTrajectory: the joint positions and velocities at time t
// (seconds from the start). Between points with velocities and accelerations
// it is the quintic Hermite spline through them (exact for the executor's
// quintic segments); without them, straight lines.

#include <algorithm>
#include <cstddef>
#include <vector>

#include "dds/types.h"

namespace kvp::fakes {

struct PlayedState {
  std::vector<double> positions, velocities;
};

inline PlayedState play(const dds::JointTrajectory& t, double time) {
  const std::vector<dds::TrajectoryPoint>& pts = t.points;
  const std::size_t n = t.names.size();
  PlayedState out{pts.back().positions, std::vector<double>(n, 0.0)};
  if (time <= pts.front().time_from_start) {
    out.positions = pts.front().positions;
    return out;
  }
  if (time >= pts.back().time_from_start) return out;
  std::size_t i = 1;
  while (pts[i].time_from_start < time) ++i;
  const dds::TrajectoryPoint &a = pts[i - 1], &b = pts[i];
  const double h = b.time_from_start - a.time_from_start;
  const double s = (time - a.time_from_start) / h;
  const double s2 = s * s, s3 = s2 * s, s4 = s3 * s, s5 = s4 * s;
  const bool hermite = a.velocities.size() == n && b.velocities.size() == n && a.accelerations.size() == n &&
                       b.accelerations.size() == n;
  for (std::size_t j = 0; j < n; ++j) {
    if (!hermite) {
      out.positions[j] = a.positions[j] + s * (b.positions[j] - a.positions[j]);
      out.velocities[j] = (b.positions[j] - a.positions[j]) / h;
      continue;
    }
    const double p0 = a.positions[j], p1 = b.positions[j];
    const double v0 = a.velocities[j] * h, v1 = b.velocities[j] * h;
    const double c0 = a.accelerations[j] * h * h, c1 = b.accelerations[j] * h * h;
    out.positions[j] = (1 - 10 * s3 + 15 * s4 - 6 * s5) * p0 + (s - 6 * s3 + 8 * s4 - 3 * s5) * v0 +
                       (0.5 * s2 - 1.5 * s3 + 1.5 * s4 - 0.5 * s5) * c0 + (0.5 * s3 - s4 + 0.5 * s5) * c1 +
                       (-4 * s3 + 7 * s4 - 3 * s5) * v1 + (10 * s3 - 15 * s4 + 6 * s5) * p1;
    const double ds = (-30 * s2 + 60 * s3 - 30 * s4) * p0 + (1 - 18 * s2 + 32 * s3 - 15 * s4) * v0 +
                      (s - 4.5 * s2 + 6 * s3 - 2.5 * s4) * c0 + (1.5 * s2 - 4 * s3 + 2.5 * s4) * c1 +
                      (-12 * s2 + 28 * s3 - 15 * s4) * v1 + (30 * s2 - 60 * s3 + 30 * s4) * p1;
    out.velocities[j] = ds / h;
  }
  return out;
}

}  // namespace kvp::fakes
