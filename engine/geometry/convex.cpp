// Convex bodies. Hulls come from a double-precision Quickhull over the
// caller's points (Bullet's btConvexHullComputer quantises its input to about
// 1e-4 of the extent, too coarse for "every input point inside"), so a hull
// vertex is always one of the input points, bit for bit.

#include "geometry/convex.h"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <map>
#include <mutex>
#include <sstream>
#include <unordered_map>

#include "core/error.h"
#include "geometry/quickhull.h"

namespace kvp::geometry {
namespace {

Aabb boxOf(const std::vector<Vec3>& points) {
  Aabb box;
  for (const auto& p : points) box.extend(p);
  return box;
}

void requireFinite(const std::vector<Vec3>& points, const char* what) {
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite()) {
      std::ostringstream msg;
      msg << what << ": point " << i << " has a non-finite coordinate";
      throw ValidationError(msg.str());
    }
  }
}

// Striped locks so that faces() of a support-only body may be called from
// several threads at once without making ConvexBody non-copyable.
std::mutex& faceLock(const void* body) {
  static std::array<std::mutex, 64> locks;
  return locks[(reinterpret_cast<std::uintptr_t>(body) >> 4) % locks.size()];
}

double signedVolume(const std::vector<Vec3>& pts, const std::vector<Triangle>& faces) {
  if (faces.empty()) return 0.0;
  const Vec3& o = pts[static_cast<std::size_t>(faces.front()[0])];
  double v = 0;
  for (const auto& t : faces) {
    const Vec3 a = pts[static_cast<std::size_t>(t[0])] - o;
    const Vec3 b = pts[static_cast<std::size_t>(t[1])] - o;
    const Vec3 c = pts[static_cast<std::size_t>(t[2])] - o;
    v += a.dot(b.cross(c));
  }
  return v / 6.0;
}

}  // namespace

Vec3 closestOnTriangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Vec3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + ab * (d1 / (d1 - d3));
  const Vec3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + ac * (d2 / (d2 - d6));
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
  const double denom = 1.0 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

ConvexBody ConvexBody::hull(const std::vector<Vec3>& points, bool allow_flat) {
  if (points.empty()) throw ValidationError("convex hull of no points");
  requireFinite(points, "convex hull");
  const detail::RawHull raw = detail::quickhull(points);

  // Keep the used input points, in first-use order, and re-index the faces.
  ConvexBody body;
  std::unordered_map<int, int> remap;
  auto index = [&](int input) {
    auto [it, inserted] = remap.try_emplace(input, static_cast<int>(body.points_.size()));
    if (inserted) body.points_.push_back(points[static_cast<std::size_t>(input)]);
    return it->second;
  };
  for (int vi : raw.vertex_index) index(vi);
  body.aabb_ = boxOf(body.points_);
  const double diag = body.aabb_.empty() ? 0.0 : (body.aabb_.max - body.aabb_.min).norm();

  std::vector<std::vector<int>> polys;
  polys.reserve(raw.polygons.size());
  for (const auto& poly : raw.polygons) {
    std::vector<int> local;
    local.reserve(poly.size());
    for (int vi : poly) local.push_back(index(vi));
    polys.push_back(std::move(local));
  }
  // Quickhull faces are outward already; flat bodies carry both sides.
  std::vector<Triangle> tris;
  for (const auto& poly : polys)
    for (std::size_t i = 1; i + 1 < poly.size(); ++i) tris.push_back({poly[0], poly[i], poly[i + 1]});
  if (raw.flat) {
    if (!allow_flat) {
      std::ostringstream msg;
      msg << "convex hull of " << points.size() << " points spans no volume (all on a plane, a line or a point)";
      throw ValidationError(msg.str());
    }
    body.flat_ = true;
  }
  (void)diag;
  body.faces_ = std::move(tris);
  return body;
}

ConvexBody ConvexBody::supportOnly(std::vector<Vec3> points) {
  requireFinite(points, "convex body");
  ConvexBody body;
  body.points_ = std::move(points);
  body.aabb_ = boxOf(body.points_);
  return body;
}

ConvexBody ConvexBody::fromHull(std::vector<Vec3> points, std::vector<Triangle> faces) {
  requireFinite(points, "stored convex body");
  const int n = static_cast<int>(points.size());
  for (std::size_t f = 0; f < faces.size(); ++f) {
    for (int i : faces[f]) {
      if (i < 0 || i >= n) {
        std::ostringstream msg;
        msg << "stored convex body: face " << f << " refers to point " << i << " of " << n;
        throw ValidationError(msg.str());
      }
    }
  }
  ConvexBody body;
  body.points_ = std::move(points);
  body.faces_ = std::move(faces);
  body.aabb_ = boxOf(body.points_);
  return body;
}

ConvexBody ConvexBody::box(const Vec3& size) {
  if (!size.allFinite() || (size.array() <= 0).any()) {
    std::ostringstream msg;
    msg << "box size must be three positive numbers, got " << size.transpose();
    throw ValidationError(msg.str());
  }
  const Vec3 h = size / 2;
  ConvexBody body;
  for (int i = 0; i < 8; ++i)
    body.points_.emplace_back(i & 1 ? h.x() : -h.x(), i & 2 ? h.y() : -h.y(), i & 4 ? h.z() : -h.z());
  // Outward counter-clockwise triangles of the 6 faces (vertex bit i = axis i).
  body.faces_ = {{0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6}, {0, 1, 5}, {0, 5, 4},
                 {2, 6, 7}, {2, 7, 3}, {0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}};
  body.aabb_ = boxOf(body.points_);
  return body;
}

ConvexBody ConvexBody::cylinder(double radius, double length, int segments) {
  if (!(radius > 0) || !(length > 0) || !std::isfinite(radius) || !std::isfinite(length)) {
    std::ostringstream msg;
    msg << "cylinder needs a positive radius and length, got radius " << radius << ", length " << length;
    throw ValidationError(msg.str());
  }
  if (segments < 3 || segments > 4096) {
    throw ValidationError("cylinder segments must be in [3, 4096], got " + std::to_string(segments));
  }
  // Circumscribed polygon: its edges touch the circle, its corners lie at
  // radius / cos(pi / segments).
  const double r = radius / std::cos(M_PI / segments);
  std::vector<Vec3> pts;
  for (int i = 0; i < segments; ++i) {
    const double a = 2 * M_PI * (i + 0.5) / segments;
    for (double z : {-length / 2, length / 2}) pts.emplace_back(r * std::cos(a), r * std::sin(a), z);
  }
  return hull(pts);
}

ConvexBody ConvexBody::sphere(double radius, int subdivisions) {
  if (!(radius > 0) || !std::isfinite(radius)) {
    throw ValidationError("sphere needs a positive radius, got " + std::to_string(radius));
  }
  if (subdivisions < 0 || subdivisions > 5) {
    throw ValidationError("sphere subdivisions must be in [0, 5], got " + std::to_string(subdivisions));
  }
  // Subdivided icosahedron on the unit sphere, then scaled so that its
  // nearest face plane is at `radius`: the polyhedron contains the sphere.
  const double t = (1 + std::sqrt(5.0)) / 2;
  std::vector<Vec3> pts = {{-1, t, 0},  {1, t, 0},  {-1, -t, 0}, {1, -t, 0}, {0, -1, t},  {0, 1, t},
                           {0, -1, -t}, {0, 1, -t}, {t, 0, -1},  {t, 0, 1},  {-t, 0, -1}, {-t, 0, 1}};
  std::vector<Triangle> tris = {{0, 11, 5},  {0, 5, 1},  {0, 1, 7},  {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
                                {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
                                {3, 8, 9},   {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  for (auto& p : pts) p.normalize();
  for (int s = 0; s < subdivisions; ++s) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      pts.push_back((pts[static_cast<std::size_t>(a)] + pts[static_cast<std::size_t>(b)]).normalized());
      const int idx = static_cast<int>(pts.size()) - 1;
      mid.emplace(key, idx);
      return idx;
    };
    std::vector<Triangle> next;
    for (const auto& tri : tris) {
      const int ab = midpoint(tri[0], tri[1]), bc = midpoint(tri[1], tri[2]), ca = midpoint(tri[2], tri[0]);
      next.push_back({tri[0], ab, ca});
      next.push_back({tri[1], bc, ab});
      next.push_back({tri[2], ca, bc});
      next.push_back({ab, bc, ca});
    }
    tris = std::move(next);
  }
  ConvexBody unit = hull(pts);
  double min_plane = 1.0;
  for (const auto& f : unit.faces()) {
    const Vec3& a = unit.points_[static_cast<std::size_t>(f[0])];
    const Vec3 n = (unit.points_[static_cast<std::size_t>(f[1])] - a)
                       .cross(unit.points_[static_cast<std::size_t>(f[2])] - a)
                       .normalized();
    min_plane = std::min(min_plane, n.dot(a));
  }
  const double scale = radius / min_plane;
  for (auto& p : unit.points_) p *= scale;
  unit.aabb_ = boxOf(unit.points_);
  return unit;
}

const std::vector<Triangle>& ConvexBody::faces() const {
  if (points_.size() < 3) return faces_;
  std::lock_guard<std::mutex> lock(faceLock(this));
  if (faces_.empty()) {
    // Faces over the body's own point indices (interior points stay unused).
    const detail::RawHull raw = detail::quickhull(points_);
    std::vector<Triangle> tris;
    for (const auto& poly : raw.polygons)
      for (std::size_t i = 1; i + 1 < poly.size(); ++i) tris.push_back({poly[0], poly[i], poly[i + 1]});
    flat_ = raw.flat;
    faces_ = std::move(tris);
  }
  return faces_;
}

double ConvexBody::volume() const { return std::abs(signedVolume(points_, faces())); }

Vec3 ConvexBody::centroid() const {
  const auto& fs = faces();
  if (fs.empty() || points_.empty()) {
    Vec3 c = Vec3::Zero();
    for (const auto& p : points_) c += p;
    return points_.empty() ? c : Vec3(c / static_cast<double>(points_.size()));
  }
  const Vec3& o = points_[static_cast<std::size_t>(fs.front()[0])];
  double vol = 0;
  Vec3 acc = Vec3::Zero();
  for (const auto& t : fs) {
    const Vec3 a = points_[static_cast<std::size_t>(t[0])] - o;
    const Vec3 b = points_[static_cast<std::size_t>(t[1])] - o;
    const Vec3 c = points_[static_cast<std::size_t>(t[2])] - o;
    const double v = a.dot(b.cross(c));
    vol += v;
    acc += v * (a + b + c) / 4.0;
  }
  if (std::abs(vol) < 1e-300) {
    Vec3 c = Vec3::Zero();
    for (const auto& p : points_) c += p;
    return c / static_cast<double>(points_.size());
  }
  return o + acc / vol;
}

ConvexBody ConvexBody::transformed(const Pose& pose) const {
  ConvexBody out;
  out.points_.reserve(points_.size());
  for (const auto& p : points_) out.points_.push_back(pose * p);
  out.faces_ = faces_;
  out.flat_ = flat_;
  out.aabb_ = boxOf(out.points_);
  return out;
}

bool ConvexBody::contains(const Vec3& p, double tolerance) const {
  if (points_.empty()) return false;
  const auto& fs = faces();
  if (fs.empty() || flat_) return distance(p) <= tolerance;
  for (const auto& t : fs) {
    const Vec3& a = points_[static_cast<std::size_t>(t[0])];
    const Vec3 n = (points_[static_cast<std::size_t>(t[1])] - a).cross(points_[static_cast<std::size_t>(t[2])] - a);
    const double len = n.norm();
    if (len == 0) continue;
    if (n.dot(p - a) > tolerance * len) return false;
  }
  return true;
}

double ConvexBody::distance(const Vec3& p) const {
  if (points_.empty()) return std::numeric_limits<double>::infinity();
  const auto& fs = faces();
  if (fs.empty()) {
    // A point or a segment.
    double best = (p - points_.front()).norm();
    for (std::size_t i = 1; i < points_.size(); ++i) {
      const Vec3 a = points_[0], ab = points_[i] - a;
      const double len2 = ab.squaredNorm();
      const double t = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
      best = std::min(best, (p - (a + t * ab)).norm());
    }
    return best;
  }
  bool inside = !flat_;
  for (std::size_t k = 0; inside && k < fs.size(); ++k) {
    const auto& t = fs[k];
    const Vec3& a = points_[static_cast<std::size_t>(t[0])];
    const Vec3 n = (points_[static_cast<std::size_t>(t[1])] - a).cross(points_[static_cast<std::size_t>(t[2])] - a);
    if (n.dot(p - a) > 0) {
      inside = false;
      break;
    }
  }
  if (inside) return 0.0;
  double best = std::numeric_limits<double>::infinity();
  for (const auto& t : fs) {
    const Vec3 q = closestOnTriangle(p, points_[static_cast<std::size_t>(t[0])],
                                     points_[static_cast<std::size_t>(t[1])], points_[static_cast<std::size_t>(t[2])]);
    best = std::min(best, (p - q).squaredNorm());
  }
  return std::sqrt(best);
}

const Vec3& ConvexBody::support(const Vec3& direction) const {
  KVP_ASSERT(!points_.empty(), "support of an empty convex body");
  std::size_t best = 0;
  double best_dot = points_[0].dot(direction);
  for (std::size_t i = 1; i < points_.size(); ++i) {
    const double d = points_[i].dot(direction);
    if (d > best_dot) {
      best_dot = d;
      best = i;
    }
  }
  return points_[best];
}

namespace {

// Outward unit normals and offsets of a body's faces, relative to `c`:
// n . (x - c) <= h for x in the body; h > 0 when c is interior.
struct Planes {
  std::vector<Vec3> n;
  std::vector<double> h;
};

Planes planesOf(const std::vector<Vec3>& pts, const std::vector<Triangle>& faces, const Vec3& c) {
  Planes pl;
  for (const auto& t : faces) {
    const Vec3& a = pts[static_cast<std::size_t>(t[0])];
    Vec3 n = (pts[static_cast<std::size_t>(t[1])] - a).cross(pts[static_cast<std::size_t>(t[2])] - a);
    const double len = n.norm();
    if (!(len > 0)) continue;
    n /= len;
    pl.n.push_back(n);
    pl.h.push_back(n.dot(a - c));
  }
  return pl;
}

// Largest ratio n.(p - c) / h over the planes: <= 1 means inside.
double gauge(const Planes& pl, const Vec3& p, const Vec3& c) {
  double g = 0;
  for (std::size_t i = 0; i < pl.n.size(); ++i) {
    if (pl.h[i] <= 0) return std::numeric_limits<double>::infinity();
    g = std::max(g, pl.n[i].dot(p - c) / pl.h[i]);
  }
  return g;
}

// True if hull(cand) contains every point of `must`, within `tol`.
bool containsAll(const std::vector<Vec3>& cand, const std::vector<Vec3>& must, double tol) {
  ConvexBody body;
  try {
    body = ConvexBody::hull(cand);
  } catch (const ValidationError&) {
    return false;
  }
  for (const auto& p : must)
    if (!body.contains(p, tol)) return false;
  return true;
}

}  // namespace

ConvexBody ConvexBody::simplifiedByPoints(int max_vertices) const {
  if (max_vertices < 4)
    throw ValidationError("a simplified hull needs at least 4 vertices, got " + std::to_string(max_vertices));
  if (static_cast<int>(points_.size()) <= max_vertices || faces().empty()) return *this;
  const std::vector<Vec3>& all = points_;
  const double diag = (aabb_.max - aabb_.min).norm();
  const double tol = 1e-12 * diag;

  // 1. Greedy inner polytope: start from an extreme tetrahedron, then keep
  //    adding the point farthest outside the current hull.
  std::vector<int> chosen;
  auto farthestFrom = [&](auto score) {
    int best = 0;
    double bs = -1;
    for (std::size_t i = 0; i < all.size(); ++i) {
      const double s = score(all[i]);
      if (s > bs) {
        bs = s;
        best = static_cast<int>(i);
      }
    }
    return best;
  };
  const Vec3 mean = centroid();
  chosen.push_back(farthestFrom([&](const Vec3& p) { return (p - mean).squaredNorm(); }));
  const Vec3 a = all[static_cast<std::size_t>(chosen[0])];
  chosen.push_back(farthestFrom([&](const Vec3& p) { return (p - a).squaredNorm(); }));
  const Vec3 b = all[static_cast<std::size_t>(chosen[1])];
  const Vec3 ab = (b - a).normalized();
  chosen.push_back(farthestFrom([&](const Vec3& p) { return ((p - a) - ab * ab.dot(p - a)).squaredNorm(); }));
  const Vec3 n = ab.cross(all[static_cast<std::size_t>(chosen[2])] - a).normalized();
  chosen.push_back(farthestFrom([&](const Vec3& p) { return std::abs(n.dot(p - a)); }));
  std::vector<Vec3> cand;
  for (int i : chosen) cand.push_back(all[static_cast<std::size_t>(i)]);
  ConvexBody inner = hull(cand);
  while (static_cast<int>(cand.size()) < max_vertices) {
    const Vec3 c = inner.centroid();
    const Planes pl = planesOf(inner.points_, inner.faces(), c);
    double worst = 0;
    int worst_i = -1;
    for (std::size_t i = 0; i < all.size(); ++i) {
      double d = -std::numeric_limits<double>::infinity();
      for (std::size_t k = 0; k < pl.n.size(); ++k) d = std::max(d, pl.n[k].dot(all[i] - c) - pl.h[k]);
      if (d > worst) {
        worst = d;
        worst_i = static_cast<int>(i);
      }
    }
    if (worst_i < 0 || worst <= tol) return *this;  // cannot happen: this body has more vertices
    cand.push_back(all[static_cast<std::size_t>(worst_i)]);
    inner = hull(cand);
  }

  // 2. Scale the inner polytope about its centroid, separately along its
  //    principal axes, until it holds every point: M = E diag(k) E^T, and p
  //    is held when c + M^-1 (p - c) lies in the inner polytope.
  const Vec3 c = inner.centroid();
  const Planes pl = planesOf(inner.points_, inner.faces(), c);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : all) cov += (p - c) * (p - c).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  const Eigen::Matrix3d E = eig.eigenvectors();
  std::vector<Vec3> local;  // points in the principal frame, about c
  local.reserve(all.size());
  for (const auto& p : all) local.push_back(E.transpose() * (p - c));
  auto fits = [&](const Vec3& k) {
    for (const auto& q : local) {
      const Vec3 x = c + E * q.cwiseQuotient(k);
      if (gauge(pl, x, c) > 1.0) return false;
    }
    return true;
  };
  double s0 = 1.0;
  for (const auto& p : all) s0 = std::max(s0, gauge(pl, p, c));
  Vec3 k = Vec3::Constant(s0 * (1 + 1e-9));
  for (int round = 0; round < 4; ++round) {
    for (int axis = 0; axis < 3; ++axis) {
      double hi = k[axis], lo = 0.5 * hi;
      for (int it = 0; it < 20; ++it) {
        Vec3 t = k;
        t[axis] = (lo + hi) / 2;
        if (fits(t)) {
          hi = t[axis];
        } else {
          lo = t[axis];
        }
      }
      // Early rounds take half the slack so that no axis grabs all of it.
      k[axis] = round < 3 ? (k[axis] + hi) / 2 : hi;
    }
  }
  k *= 1 + 1e-9;
  const Eigen::Matrix3d M = E * k.asDiagonal() * E.transpose();
  std::vector<Vec3> outer;
  for (const auto& p : inner.points_) outer.push_back(c + M * (p - c));

  // 3. Pull each vertex back towards the centre as far as containment allows
  //    (bisection on its own scale factor; two sweeps).
  for (int sweep = 0; sweep < 2; ++sweep) {
    for (std::size_t v = 0; v < outer.size(); ++v) {
      const Vec3 full = outer[v];
      double lo = 0.8 / k.maxCoeff(), hi = 1.0;  // fraction of (full - c) kept; hi is known valid
      for (int it = 0; it < 6; ++it) {
        const double mid = (lo + hi) / 2;
        outer[v] = c + mid * (full - c);
        if (containsAll(outer, all, tol)) {
          hi = mid;
        } else {
          lo = mid;
        }
      }
      outer[v] = c + hi * (full - c);
    }
  }
  ConvexBody result = hull(outer);
  return result;
}

namespace {

struct Plane {
  Vec3 n;
  double d;  // n . x <= d
};

// Vertices of the bounded intersection of half-spaces (all triples of
// planes; a few planes only), deduplicated. Empty if some vertex is missing.
std::vector<Vec3> planeVertices(const std::vector<Plane>& planes, double eps) {
  std::vector<Vec3> out;
  const std::size_t m = planes.size();
  for (std::size_t i = 0; i < m; ++i)
    for (std::size_t j = i + 1; j < m; ++j)
      for (std::size_t k = j + 1; k < m; ++k) {
        Eigen::Matrix3d A;
        A.row(0) = planes[i].n.transpose();
        A.row(1) = planes[j].n.transpose();
        A.row(2) = planes[k].n.transpose();
        const double det = A.determinant();
        if (std::abs(det) < 1e-9) continue;
        const Vec3 x = A.inverse() * Vec3(planes[i].d, planes[j].d, planes[k].d);
        bool ok = x.allFinite();
        for (std::size_t q = 0; ok && q < m; ++q) ok = planes[q].n.dot(x) <= planes[q].d + eps;
        if (!ok) continue;
        bool dup = false;
        for (const auto& y : out) dup = dup || (x - y).squaredNorm() <= eps * eps;
        if (!dup) out.push_back(x);
      }
  return out;
}

}  // namespace

ConvexBody ConvexBody::simplified(int max_vertices) const {
  if (max_vertices < 4) {
    throw ValidationError("a simplified hull needs at least 4 vertices, got " + std::to_string(max_vertices));
  }
  if (static_cast<int>(points_.size()) <= max_vertices || faces().empty() || flat_) return *this;
  // Two constructions, the smaller volume wins:
  //  (a) a subset of the vertices, scaled until it holds all of them;
  //  (b) an intersection of support planes (each holds all points), grown
  //      greedily from a box or a prism along the principal axes.
  ConvexBody best = simplifiedByPoints(max_vertices);
  double best_volume = best.volume();
  const double diag = (aabb_.max - aabb_.min).norm();
  const double eps = 1e-12 * std::max(diag, 1e-300) + 1e-12 * aabb_.max.cwiseAbs().maxCoeff();
  auto support = [&](const Vec3& n) {
    double d = -std::numeric_limits<double>::infinity();
    for (const auto& p : points_) d = std::max(d, n.dot(p));
    return Plane{n, d + eps};
  };
  const Vec3 c = centroid();
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : points_) cov += (p - c) * (p - c).transpose();
  const Eigen::Matrix3d E = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvectors();
  // Candidate normals: the hull's own faces, largest first, at most 40.
  std::vector<std::pair<double, Vec3>> by_area;
  for (const auto& t : faces_) {
    const Vec3 n = (points_[static_cast<std::size_t>(t[1])] - points_[static_cast<std::size_t>(t[0])])
                       .cross(points_[static_cast<std::size_t>(t[2])] - points_[static_cast<std::size_t>(t[0])]);
    const double area = n.norm();
    if (area > 0) by_area.emplace_back(area, n / area);
  }
  std::sort(by_area.begin(), by_area.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  std::vector<Vec3> normals;
  for (const auto& [area, n] : by_area) {
    bool dup = false;
    for (const auto& m : normals) dup = dup || m.dot(n) > 1 - 1e-6;
    if (!dup) normals.push_back(n);
    if (normals.size() >= 40) break;
  }
  auto volumeOf = [&](const std::vector<Vec3>& v) {
    try {
      return hull(v).volume();
    } catch (const ValidationError&) {
      return std::numeric_limits<double>::infinity();
    }
  };
  auto grow = [&](std::vector<Plane> planes) {
    std::vector<Vec3> verts = planeVertices(planes, eps);
    if (static_cast<int>(verts.size()) > max_vertices || verts.size() < 4) return;
    double vol = volumeOf(verts);
    for (;;) {
      double best_cut = vol;
      std::vector<Vec3> best_verts;
      Plane best_plane{};
      for (const auto& n : normals) {
        const Plane pl = support(n);
        // Skip planes that cut nothing.
        bool cuts = false;
        for (const auto& v : verts) cuts = cuts || n.dot(v) > pl.d + eps;
        if (!cuts) continue;
        planes.push_back(pl);
        std::vector<Vec3> nv = planeVertices(planes, eps);
        planes.pop_back();
        if (static_cast<int>(nv.size()) > max_vertices || nv.size() < 4) continue;
        const double v = volumeOf(nv);
        if (v < best_cut) {
          best_cut = v;
          best_verts = std::move(nv);
          best_plane = pl;
        }
      }
      if (best_verts.empty()) break;
      planes.push_back(best_plane);
      verts = std::move(best_verts);
      vol = best_cut;
    }
    if (vol < best_volume) {
      ConvexBody candidate = hull(verts);
      for (const auto& p : points_)
        if (!candidate.contains(p, 1e-9 * std::max(diag, 1e-9))) return;  // cannot happen; belt and braces
      best = std::move(candidate);
      best_volume = vol;
    }
  };
  // (b1) principal box.
  std::vector<Plane> box;
  for (int a = 0; a < 3; ++a)
    for (double sg : {1.0, -1.0}) box.push_back(support(sg * Vec3(E.col(a))));
  grow(box);
  // (b2) prisms with k sides around each principal axis.
  const int k = std::min(max_vertices / 2, 8);
  if (k >= 3) {
    for (int axis = 0; axis < 3; ++axis) {
      const Vec3 z = E.col(axis), x = E.col((axis + 1) % 3), y = E.col((axis + 2) % 3);
      for (int rot = 0; rot < 2; ++rot) {
        std::vector<Plane> prism = {support(z), support(-z)};
        for (int j = 0; j < k; ++j) {
          const double a = 2 * M_PI * (j + rot / 2.0) / k;
          prism.push_back(support(std::cos(a) * x + std::sin(a) * y));
        }
        grow(prism);
      }
    }
  }
  return best;
}

}  // namespace kvp::geometry
