#pragma once
// Random convex bodies for the collision tests and benchmarks.

#include <random>

#include "geometry/convex.h"

namespace kvp::collision::testing {

// The hull of `n` points drawn in an ellipsoid with semi-axes up to `size`
// metres (so bodies are of varied aspect).
inline geometry::ConvexBody randomHull(std::mt19937& rng, int n, double size) {
  std::uniform_real_distribution<double> u(-1, 1), s(0.3, 1.0);
  const geometry::Vec3 axes(size * s(rng), size * s(rng), size * s(rng));
  for (;;) {
    std::vector<geometry::Vec3> pts;
    while (static_cast<int>(pts.size()) < n) {
      const geometry::Vec3 p(u(rng), u(rng), u(rng));
      if (p.squaredNorm() <= 1) pts.push_back(p.cwiseProduct(axes));
    }
    try {
      return geometry::ConvexBody::hull(pts);
    } catch (...) {
    }
  }
}

inline geometry::Pose randomPose(std::mt19937& rng, double spread) {
  std::uniform_real_distribution<double> u(-1, 1);
  geometry::Pose p = geometry::Pose::Identity();
  p.translate(geometry::Vec3(u(rng), u(rng), u(rng)) * spread);
  Eigen::Quaterniond q(u(rng), u(rng), u(rng), u(rng));
  if (q.norm() < 1e-3) q = Eigen::Quaterniond::Identity();
  p.rotate(q.normalized());
  return p;
}

}  // namespace kvp::collision::testing
