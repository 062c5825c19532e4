#pragma once
// A sensor's view cone — the volume of perception — as a convex body: the
// frustum of a pinhole camera between a near and a far distance.

#include "geometry/convex.h"

namespace kvp::geometry {

// Camera frame: the sensor looks along +z, x to the right, y down (the
// optical-frame convention). fov_x and fov_y are full opening angles in
// radians, in (0, pi); 0 <= near < far, metres; `pose` maps the sensor frame
// to the world. With near == 0 the body is a pyramid with its apex at the
// sensor. Throws kvp::ValidationError naming the bad value.
ConvexBody viewCone(double fov_x, double fov_y, double near, double far, const Pose& pose = Pose::Identity());

}  // namespace kvp::geometry
