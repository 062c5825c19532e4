#pragma once
// Brute-force distance between two separated convex polytopes (world frame):
// the minimum over all triangle pairs of vertex-triangle and edge-edge
// distances. Slow and simple: a third opinion for the tests.

#include <algorithm>
#include <cmath>
#include <limits>

#include "geometry/convex.h"

namespace kvp::collision::testing {

using geometry::closestOnTriangle;

inline double segmentDistance(const geometry::Vec3& p1, const geometry::Vec3& q1, const geometry::Vec3& p2,
                              const geometry::Vec3& q2) {
  using geometry::Vec3;
  const Vec3 d1 = q1 - p1, d2 = q2 - p2, r = p1 - p2;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  double s, t;
  const double c = d1.dot(r), b = d1.dot(d2), denom = a * e - b * b;
  s = denom > 1e-300 ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
  t = (b * s + f) / e;
  if (t < 0) {
    t = 0;
    s = std::clamp(-c / a, 0.0, 1.0);
  } else if (t > 1) {
    t = 1;
    s = std::clamp((b - c) / a, 0.0, 1.0);
  }
  return ((p1 + d1 * s) - (p2 + d2 * t)).norm();
}

inline double exactDistance(const geometry::ConvexBody& a, const geometry::ConvexBody& b) {
  double best = std::numeric_limits<double>::infinity();
  const auto& pa = a.points();
  const auto& pb = b.points();
  for (const auto& p : pa)
    for (const auto& f : b.faces())
      best = std::min(best, (p - closestOnTriangle(p, pb[f[0]], pb[f[1]], pb[f[2]])).norm());
  for (const auto& p : pb)
    for (const auto& f : a.faces())
      best = std::min(best, (p - closestOnTriangle(p, pa[f[0]], pa[f[1]], pa[f[2]])).norm());
  for (const auto& fa : a.faces())
    for (int i = 0; i < 3; ++i)
      for (const auto& fb : b.faces())
        for (int j = 0; j < 3; ++j)
          best = std::min(best, segmentDistance(pa[fa[i]], pa[fa[(i + 1) % 3]], pb[fb[j]], pb[fb[(j + 1) % 3]]));
  return best;
}

// True if the two polytopes (world frame) share a point: their surfaces meet
// or one holds a vertex of the other.
inline bool segmentCrossesTriangle(const geometry::Vec3& p, const geometry::Vec3& q, const geometry::Vec3& a,
                                   const geometry::Vec3& b, const geometry::Vec3& c) {
  const geometry::Vec3 n = (b - a).cross(c - a);
  const double dp = n.dot(p - a), dq = n.dot(q - a);
  if ((dp > 0 && dq > 0) || (dp < 0 && dq < 0) || dp == dq) return false;
  const geometry::Vec3 x = p + (q - p) * (dp / (dp - dq));
  const double s1 = n.dot((b - a).cross(x - a)), s2 = n.dot((c - b).cross(x - b)), s3 = n.dot((a - c).cross(x - c));
  return (s1 >= 0 && s2 >= 0 && s3 >= 0) || (s1 <= 0 && s2 <= 0 && s3 <= 0);
}

inline bool exactOverlap(const geometry::ConvexBody& a, const geometry::ConvexBody& b) {
  if (a.contains(b.points().front(), 0.0) || b.contains(a.points().front(), 0.0)) return true;
  for (int side = 0; side < 2; ++side) {
    const auto& x = side ? b : a;
    const auto& y = side ? a : b;
    for (const auto& f : x.faces())
      for (int i = 0; i < 3; ++i)
        for (const auto& g : y.faces())
          if (segmentCrossesTriangle(x.points()[f[i]], x.points()[f[(i + 1) % 3]], y.points()[g[0]], y.points()[g[1]],
                                     y.points()[g[2]]))
            return true;
  }
  return false;
}

}  // namespace kvp::collision::testing
