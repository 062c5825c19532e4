// Convex bodies. Hulls come from Bullet's btConvexHullComputer (exact integer
// arithmetic on the quantised input, double-precision build); its output
// vertices are snapped back to the caller's points, so a hull vertex is always
// one of the input points, bit for bit.

#include "geometry/convex.h"

#include <LinearMath/btConvexHullComputer.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <map>
#include <mutex>
#include <sstream>
#include <unordered_map>

#include "core/error.h"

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

// The raw result of a hull computation: indices of the input points that are
// hull vertices, and the hull's faces as polygons over those indices.
struct RawHull {
  std::vector<int> vertex_index;           // hull vertex -> input index
  std::vector<std::vector<int>> polygons;  // faces, over input indices
};

RawHull computeRawHull(const std::vector<Vec3>& points) {
  RawHull raw;
  if (points.empty()) return raw;
  btConvexHullComputer hc;
  // Vec3 is three packed doubles (Eigen::Vector3d is not padded).
  static_assert(sizeof(Vec3) == 3 * sizeof(double));
  hc.compute(points.front().data(), static_cast<int>(sizeof(Vec3)), static_cast<int>(points.size()), 0.0, 0.0);
  const int nv = hc.vertices.size();
  raw.vertex_index.resize(static_cast<std::size_t>(nv), -1);
  // Snap each output vertex to the nearest input point (the computer returns
  // them dequantised, off by ~1e-9 of the extent).
  for (int v = 0; v < nv; ++v) {
    const btVector3& q = hc.vertices[v];
    const Vec3 qv(q.x(), q.y(), q.z());
    double best = std::numeric_limits<double>::infinity();
    int best_i = 0;
    for (std::size_t i = 0; i < points.size(); ++i) {
      const double d = (points[i] - qv).squaredNorm();
      if (d < best) {
        best = d;
        best_i = static_cast<int>(i);
        if (d == 0.0) break;
      }
    }
    raw.vertex_index[static_cast<std::size_t>(v)] = best_i;
  }
  raw.polygons.reserve(static_cast<std::size_t>(hc.faces.size()));
  for (int f = 0; f < hc.faces.size(); ++f) {
    const btConvexHullComputer::Edge* start = &hc.edges[hc.faces[f]];
    const btConvexHullComputer::Edge* e = start;
    std::vector<int> poly;
    int guard = 0;
    do {
      poly.push_back(raw.vertex_index[static_cast<std::size_t>(e->getSourceVertex())]);
      e = e->getNextEdgeOfFace();
    } while (e != start && ++guard < 100000);
    // Two output vertices snapped to one input point: drop the repeat.
    poly.erase(std::unique(poly.begin(), poly.end()), poly.end());
    while (poly.size() > 1 && poly.front() == poly.back()) poly.pop_back();
    if (poly.size() >= 3) raw.polygons.push_back(std::move(poly));
  }
  return raw;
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

// Closest point on triangle abc to p (Ericson, Real-Time Collision Detection 5.1.5).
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

}  // namespace

ConvexBody ConvexBody::hull(const std::vector<Vec3>& points, bool allow_flat) {
  if (points.empty()) throw ValidationError("convex hull of no points");
  requireFinite(points, "convex hull");
  const RawHull raw = computeRawHull(points);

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
  Vec3 center = Vec3::Zero();
  for (const auto& p : body.points_) center += p;
  center /= static_cast<double>(body.points_.size());

  std::vector<Triangle> tris;
  for (auto& poly : polys) {
    // Orient outward: Newell normal against the direction from the centre.
    Vec3 n = Vec3::Zero(), fc = Vec3::Zero();
    for (std::size_t i = 0; i < poly.size(); ++i) {
      const Vec3& a = body.points_[static_cast<std::size_t>(poly[i])];
      const Vec3& b = body.points_[static_cast<std::size_t>(poly[(i + 1) % poly.size()])];
      n += a.cross(b);
      fc += a;
    }
    fc /= static_cast<double>(poly.size());
    if (n.dot(fc - center) < 0) std::reverse(poly.begin(), poly.end());
    for (std::size_t i = 1; i + 1 < poly.size(); ++i) tris.push_back({poly[0], poly[i], poly[i + 1]});
  }
  const double vol = signedVolume(body.points_, tris);
  const bool flat = body.points_.size() < 4 || !(std::abs(vol) > 1e-12 * diag * diag * diag);
  if (flat) {
    if (!allow_flat) {
      std::ostringstream msg;
      msg << "convex hull of " << points.size() << " points spans no volume (all on a plane, a line or a point)";
      throw ValidationError(msg.str());
    }
    // A flat body keeps both sides of its polygon (the computer emits both).
  }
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
    const RawHull raw = computeRawHull(points_);
    Vec3 center = Vec3::Zero();
    for (int vi : raw.vertex_index) center += points_[static_cast<std::size_t>(vi)];
    center /= static_cast<double>(std::max<std::size_t>(1, raw.vertex_index.size()));
    std::vector<Triangle> tris;
    for (auto poly : raw.polygons) {
      Vec3 n = Vec3::Zero(), fc = Vec3::Zero();
      for (std::size_t i = 0; i < poly.size(); ++i) {
        n += points_[static_cast<std::size_t>(poly[i])].cross(
            points_[static_cast<std::size_t>(poly[(i + 1) % poly.size()])]);
        fc += points_[static_cast<std::size_t>(poly[i])];
      }
      fc /= static_cast<double>(poly.size());
      if (n.dot(fc - center) < 0) std::reverse(poly.begin(), poly.end());
      for (std::size_t i = 1; i + 1 < poly.size(); ++i) tris.push_back({poly[0], poly[i], poly[i + 1]});
    }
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
  out.aabb_ = boxOf(out.points_);
  return out;
}

bool ConvexBody::contains(const Vec3& p, double tolerance) const {
  if (points_.empty()) return false;
  const auto& fs = faces();
  if (fs.empty()) return distance(p) <= tolerance;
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
  bool inside = true;
  for (const auto& t : fs) {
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

ConvexBody ConvexBody::simplified(int max_vertices) const {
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

  // 2. Scale the inner polytope about its centroid until it holds every point.
  const Vec3 c = inner.centroid();
  const Planes pl = planesOf(inner.points_, inner.faces(), c);
  double s = 1.0;
  for (const auto& p : all) s = std::max(s, gauge(pl, p, c));
  s *= 1 + 1e-9;
  std::vector<Vec3> outer;
  for (const auto& p : inner.points_) outer.push_back(c + s * (p - c));

  // 3. Pull each vertex back towards the centre as far as containment allows
  //    (bisection on its own scale factor; two sweeps).
  for (int sweep = 0; sweep < 2; ++sweep) {
    for (std::size_t v = 0; v < outer.size(); ++v) {
      const Vec3 full = outer[v];
      double lo = 0.8 / s, hi = 1.0;  // fraction of (full - c) kept; hi is known valid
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

}  // namespace kvp::geometry
