#include "geometry/view_cone.h"

#include <cmath>
#include <sstream>

#include "core/error.h"

namespace kvp::geometry {

ConvexBody viewCone(double fov_x, double fov_y, double near, double far, const Pose& pose) {
  auto fail = [](const char* what, double got) {
    std::ostringstream msg;
    msg << "view cone: " << what << ", got " << got;
    throw ValidationError(msg.str());
  };
  if (!(fov_x > 0 && fov_x < M_PI)) fail("fov_x must be in (0, pi) radians", fov_x);
  if (!(fov_y > 0 && fov_y < M_PI)) fail("fov_y must be in (0, pi) radians", fov_y);
  if (!(near >= 0) || !std::isfinite(near)) fail("near must be a finite distance >= 0", near);
  if (!(far > near) || !std::isfinite(far)) fail("far must be finite and greater than near", far);
  if (!pose.matrix().allFinite()) throw ValidationError("view cone: pose is not finite");
  const double tx = std::tan(fov_x / 2), ty = std::tan(fov_y / 2);
  std::vector<Vec3> pts;
  for (double z : {near, far}) {
    if (z == 0) {
      pts.emplace_back(0, 0, 0);
      continue;
    }
    for (int sx : {-1, 1})
      for (int sy : {-1, 1}) pts.emplace_back(sx * tx * z, sy * ty * z, z);
  }
  return ConvexBody::hull(pts).transformed(pose);
}

}  // namespace kvp::geometry
