// The pair test behind every query (see bullet_detail.h).

#include <algorithm>
#include <cmath>

#include "collision/bullet_detail.h"

namespace kvp::collision::detail {
namespace {

// Certified when GJK's distance exceeds the separating-plane lower bound by
// less than this (metres, plus a relative part).
constexpr double kCertifyAbs = 1e-10;
constexpr double kCertifyRel = 1e-9;

using geometry::closestOnTriangle;

// Closest points of segments p1q1 and p2q2.
void closestSegments(const Vec3& p1, const Vec3& q1, const Vec3& p2, const Vec3& q2, Vec3& c1, Vec3& c2) {
  const Vec3 d1 = q1 - p1, d2 = q2 - p2, r = p1 - p2;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  const double c = d1.dot(r), b = d1.dot(d2), denom = a * e - b * b;
  double s = denom > 1e-300 ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
  double t = e > 0 ? (b * s + f) / e : 0.0;
  if (t < 0) {
    t = 0;
    s = a > 0 ? std::clamp(-c / a, 0.0, 1.0) : 0.0;
  } else if (t > 1) {
    t = 1;
    s = a > 0 ? std::clamp((b - c) / a, 0.0, 1.0) : 0.0;
  }
  c1 = p1 + d1 * s;
  c2 = p2 + d2 * t;
}

bool segmentHitsTriangle(const Vec3& p, const Vec3& q, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 n = (b - a).cross(c - a);
  const double dp = n.dot(p - a), dq = n.dot(q - a);
  if ((dp > 0 && dq > 0) || (dp < 0 && dq < 0) || dp == dq) return false;
  const Vec3 x = p + (q - p) * (dp / (dp - dq));
  const double s1 = n.dot((b - a).cross(x - a)), s2 = n.dot((c - b).cross(x - b)), s3 = n.dot((a - c).cross(x - c));
  return (s1 >= 0 && s2 >= 0 && s3 >= 0) || (s1 <= 0 && s2 <= 0 && s3 <= 0);
}

}  // namespace

PairOutcome exactPair(const geometry::ConvexBody& a, const geometry::ConvexBody& b, double tolerance) {
  PairOutcome out;
  const auto& pa = a.points();
  const auto& pb = b.points();
  const auto& fa = a.faces();
  const auto& fb = b.faces();
  auto overlap = [&] {
    if (b.contains(pa.front(), 0.0) || a.contains(pb.front(), 0.0)) return true;
    // An edge of either body through a face of the other.
    for (int side = 0; side < 2; ++side) {
      const auto& px = side ? pb : pa;
      const auto& py = side ? pa : pb;
      for (const auto& f : side ? fb : fa)
        for (int i = 0; i < 3; ++i)
          for (const auto& g : side ? fa : fb)
            if (segmentHitsTriangle(px[static_cast<std::size_t>(f[i])], px[static_cast<std::size_t>(f[(i + 1) % 3])],
                                    py[static_cast<std::size_t>(g[0])], py[static_cast<std::size_t>(g[1])],
                                    py[static_cast<std::size_t>(g[2])]))
              return true;
    }
    return false;
  };
  if (overlap()) {
    out.contact = out.penetrating = true;
    return out;
  }
  double best = std::numeric_limits<double>::infinity();
  auto consider = [&](const Vec3& x, const Vec3& y) {
    const double d = (x - y).squaredNorm();
    if (d < best) {
      best = d;
      out.point_a = x;
      out.point_b = y;
    }
  };
  for (const auto& p : pa)
    for (const auto& g : fb)
      consider(p, closestOnTriangle(p, pb[static_cast<std::size_t>(g[0])], pb[static_cast<std::size_t>(g[1])],
                                    pb[static_cast<std::size_t>(g[2])]));
  for (const auto& p : pb)
    for (const auto& g : fa)
      consider(closestOnTriangle(p, pa[static_cast<std::size_t>(g[0])], pa[static_cast<std::size_t>(g[1])],
                                 pa[static_cast<std::size_t>(g[2])]),
               p);
  for (const auto& f : fa)
    for (int i = 0; i < 3; ++i)
      for (const auto& g : fb)
        for (int j = 0; j < 3; ++j) {
          Vec3 x, y;
          closestSegments(pa[static_cast<std::size_t>(f[i])], pa[static_cast<std::size_t>(f[(i + 1) % 3])],
                          pb[static_cast<std::size_t>(g[j])], pb[static_cast<std::size_t>(g[(j + 1) % 3])], x, y);
          consider(x, y);
        }
  out.distance = std::sqrt(best);
  const Vec3 d = out.point_b - out.point_a;
  out.normal = out.distance > 0 ? Vec3(d / out.distance) : Vec3::Zero();
  out.has_points = true;
  out.contact = out.distance <= tolerance;
  return out;
}

PairOutcome testPair(const btConvexShape* sa, const btTransform& ta, const geometry::ConvexBody& ba, const Pose& pa,
                     const btConvexShape* sb, const btTransform& tb, const geometry::ConvexBody& bb, const Pose& pb,
                     const btVector3& guess, double tolerance, bool want_depth, bool need_distance) {
  PairOutcome out;
  if (!need_distance && guess.length2() > 0) {
    const btVector3 n = guess.normalized();
    const btVector3 sa_w = ta(sa->localGetSupportVertexWithoutMarginNonVirtual(n * ta.getBasis()));
    const btVector3 sb_w = tb(sb->localGetSupportVertexWithoutMarginNonVirtual(-n * tb.getBasis()));
    const double gap = n.dot(sb_w) - n.dot(sa_w);
    if (gap > tolerance) {
      out.distance = gap;
      return out;
    }
  }
  auto penetrating = [&](const btVector3& dir) {
    out = PairOutcome{};
    out.contact = out.penetrating = true;
    if (want_depth) {
      btGjkEpaSolver2::sResults p;
      if (btGjkEpaSolver2::Penetration(sa, ta, sb, tb, dir, p, false)) {
        out.distance = p.distance;  // negative: minus the depth
        out.point_a = toEigen(p.witnesses[0]);
        out.point_b = toEigen(p.witnesses[1]);
        // Bullet's normal points from b into a; ours from a towards b.
        out.normal = -toEigen(p.normal).normalized();
        out.has_points = true;
      }
    }
    return out;
  };
  // Separated answers are certified by the support gap along GJK's normal
  // (a lower bound of the distance). GJK's "inside" can be wrong on a nearly
  // flat simplex, so it is believed only after runs from three directions.
  const btVector3 g = guess.length2() > 0 ? guess : btVector3(1, 0, 0);
  const btVector3 dirs[3] = {g, -g, g.cross(btVector3(0.3, 0.5, 0.8)) + g * 0.1};
  int inside_votes = 0;
  double best_d = std::numeric_limits<double>::infinity();
  btVector3 best_w0(0, 0, 0), best_w1(0, 0, 0);
  btVector3 dir = dirs[0];
  for (int attempt = 0; attempt < 4; ++attempt) {
    btGjkEpaSolver2::sResults r;
    r.witnesses[0] = r.witnesses[1] = r.normal = btVector3(0, 0, 0);
    r.distance = 0;
    const bool separated = btGjkEpaSolver2::Distance(sa, ta, sb, tb, dir, r);
    if (!separated) {
      if (r.status != btGjkEpaSolver2::sResults::Penetrating) break;  // GJK failed: decide exactly
      // A point of both bodies certifies overlap: try each centroid in the other.
      if (inside_votes == 0 && (bb.contains(pb.inverse() * (pa * ba.centroid()), 0.0) ||
                                ba.contains(pa.inverse() * (pb * bb.centroid()), 0.0)))
        return penetrating(guess);
      if (++inside_votes >= 3) return penetrating(guess);
      dir = dirs[inside_votes];
      continue;
    }
    if (r.distance < best_d) {
      best_d = r.distance;
      best_w0 = r.witnesses[0];
      best_w1 = r.witnesses[1];
    }
    const btVector3 n = (best_w1 - best_w0).normalized();
    const btVector3 sa_w = ta(sa->localGetSupportVertexWithoutMarginNonVirtual(n * ta.getBasis()));
    const btVector3 sb_w = tb(sb->localGetSupportVertexWithoutMarginNonVirtual(-n * tb.getBasis()));
    const double lower = n.dot(sb_w) - n.dot(sa_w);
    if (best_d - lower <= kCertifyAbs + kCertifyRel * best_d) {
      out.distance = best_d;
      out.point_a = toEigen(best_w0);
      out.point_b = toEigen(best_w1);
      out.normal = toEigen(n);
      out.has_points = true;
      out.contact = best_d <= tolerance;
      return out;
    }
    dir = best_w0 - best_w1;  // restart from the best direction so far
  }
  out = exactPair(ba.transformed(pa), bb.transformed(pb), tolerance);
  if (out.penetrating) return penetrating(guess);
  return out;
}

}  // namespace kvp::collision::detail
