// Quickhull in double precision (geometry/quickhull.h): an initial simplex
// from extreme points, then each face's farthest outside point grows the hull
// over the faces it sees.

#include "geometry/quickhull.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <unordered_map>

namespace kvp::geometry::detail {

RawHull quickhull(const std::vector<Vec3>& points) {
  RawHull raw;
  const int n = static_cast<int>(points.size());
  if (n == 0) return raw;
  double scale = 0;
  for (const auto& p : points) scale = std::max(scale, p.cwiseAbs().maxCoeff());
  const double eps = 1e-12 * std::max(scale, 1e-300) * 3;
  auto P = [&](int i) -> const Vec3& { return points[static_cast<std::size_t>(i)]; };

  // Initial simplex from extreme points.
  int ext[6] = {0, 0, 0, 0, 0, 0};
  for (int i = 1; i < n; ++i)
    for (int a = 0; a < 3; ++a) {
      if (P(i)[a] < P(ext[2 * a])[a]) ext[2 * a] = i;
      if (P(i)[a] > P(ext[2 * a + 1])[a]) ext[2 * a + 1] = i;
    }
  int i0 = ext[0], i1 = ext[1];
  double best = -1;
  for (int a = 0; a < 6; ++a)
    for (int b = a + 1; b < 6; ++b) {
      const double d = (P(ext[a]) - P(ext[b])).squaredNorm();
      if (d > best) {
        best = d;
        i0 = ext[a];
        i1 = ext[b];
      }
    }
  if (!(best > eps * eps)) {
    raw.flat = true;
    raw.vertex_index = {0};
    return raw;
  }
  const Vec3 dir = (P(i1) - P(i0)).normalized();
  int i2 = -1;
  best = eps;
  for (int i = 0; i < n; ++i) {
    const Vec3 q = P(i) - P(i0);
    const double d = (q - dir * dir.dot(q)).norm();
    if (d > best) {
      best = d;
      i2 = i;
    }
  }
  if (i2 < 0) {  // collinear: the two extreme points
    raw.flat = true;
    raw.vertex_index = {i0, i1};
    return raw;
  }
  const Vec3 pn = (P(i1) - P(i0)).cross(P(i2) - P(i0)).normalized();
  int i3 = -1;
  best = eps;
  for (int i = 0; i < n; ++i) {
    const double d = std::abs(pn.dot(P(i) - P(i0)));
    if (d > best) {
      best = d;
      i3 = i;
    }
  }
  if (i3 < 0) {
    // Coplanar: a 2D hull (monotone chain) in the plane, both sides as faces.
    raw.flat = true;
    const Vec3 u = dir, w = pn.cross(u);
    std::vector<int> idx(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) idx[static_cast<std::size_t>(i)] = i;
    auto uv = [&](int i) { return Eigen::Vector2d(u.dot(P(i) - P(i0)), w.dot(P(i) - P(i0))); };
    std::sort(idx.begin(), idx.end(), [&](int a, int b) {
      const auto pa = uv(a), pb = uv(b);
      return pa.x() < pb.x() || (pa.x() == pb.x() && pa.y() < pb.y());
    });
    auto cross2 = [&](int o, int a, int b) {
      const auto po = uv(o), pa = uv(a), pb = uv(b);
      return (pa - po).x() * (pb - po).y() - (pa - po).y() * (pb - po).x();
    };
    std::vector<int> chain(2 * static_cast<std::size_t>(n));
    std::size_t k = 0;
    for (int i : idx) {
      while (k >= 2 && cross2(chain[k - 2], chain[k - 1], i) <= eps * scale) --k;
      chain[k++] = i;
    }
    for (std::size_t t = idx.size() - 1, lower = k + 1; t-- > 0;) {
      const int i = idx[t];
      while (k >= lower && cross2(chain[k - 2], chain[k - 1], i) <= eps * scale) --k;
      chain[k++] = i;
    }
    chain.resize(k > 1 ? k - 1 : k);
    raw.vertex_index = chain;
    if (chain.size() >= 3) {
      raw.polygons.push_back(chain);
      raw.polygons.emplace_back(chain.rbegin(), chain.rend());
    }
    return raw;
  }

  struct Face {
    std::array<int, 3> v;
    Vec3 n;
    double d;
    std::vector<int> outside;
    bool alive = true;
    int visit = 0;
  };
  std::vector<Face> faces;
  std::unordered_map<std::uint64_t, int> edge_face;  // directed edge (a, b) -> face
  auto ekey = [](int a, int b) {
    return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(a)) << 32) | static_cast<std::uint32_t>(b);
  };
  auto addFace = [&](int a, int b, int c) {
    Face f;
    f.v = {a, b, c};
    f.n = (P(b) - P(a)).cross(P(c) - P(a));
    const double len = f.n.norm();
    f.n = len > 0 ? Vec3(f.n / len) : Vec3::Zero();
    f.d = f.n.dot(P(a));
    faces.push_back(std::move(f));
    const int id = static_cast<int>(faces.size()) - 1;
    edge_face[ekey(a, b)] = id;
    edge_face[ekey(b, c)] = id;
    edge_face[ekey(c, a)] = id;
    return id;
  };
  // Orient the tetrahedron outward.
  if (pn.dot(P(i3) - P(i0)) > 0) std::swap(i1, i2);
  addFace(i0, i1, i2);
  addFace(i0, i3, i1);
  addFace(i1, i3, i2);
  addFace(i2, i3, i0);
  auto assign = [&](int p, const std::vector<int>& candidates) {
    double bd = eps;
    int bf = -1;
    for (int f : candidates) {
      const double d = faces[static_cast<std::size_t>(f)].n.dot(P(p)) - faces[static_cast<std::size_t>(f)].d;
      if (d > bd) {
        bd = d;
        bf = f;
      }
    }
    if (bf >= 0) faces[static_cast<std::size_t>(bf)].outside.push_back(p);
  };
  const std::vector<int> first = {0, 1, 2, 3};
  for (int i = 0; i < n; ++i)
    if (i != i0 && i != i1 && i != i2 && i != i3) assign(i, first);

  int visit_mark = 0;
  std::vector<int> stack, visible, fresh;
  std::vector<std::pair<int, int>> horizon;
  for (std::size_t fi = 0; fi < faces.size(); ++fi) {
    if (!faces[fi].alive || faces[fi].outside.empty()) continue;
    // The farthest outside point of this face is the next eye.
    Face& f0 = faces[fi];
    int eye = f0.outside.front();
    double far = -1;
    for (int p : f0.outside) {
      const double d = f0.n.dot(P(p)) - f0.d;
      if (d > far) {
        far = d;
        eye = p;
      }
    }
    // Visible faces: flood from this face across edges.
    ++visit_mark;
    visible.clear();
    horizon.clear();
    stack.assign(1, static_cast<int>(fi));
    faces[fi].visit = visit_mark;
    while (!stack.empty()) {
      const int f = stack.back();
      stack.pop_back();
      visible.push_back(f);
      for (int e = 0; e < 3; ++e) {
        const int a = faces[static_cast<std::size_t>(f)].v[static_cast<std::size_t>(e)];
        const int b = faces[static_cast<std::size_t>(f)].v[static_cast<std::size_t>((e + 1) % 3)];
        const auto it = edge_face.find(ekey(b, a));
        if (it == edge_face.end()) continue;
        Face& g = faces[static_cast<std::size_t>(it->second)];
        if (g.visit == visit_mark) continue;
        if (g.n.dot(P(eye)) - g.d > eps) {
          g.visit = visit_mark;
          stack.push_back(it->second);
        }
      }
    }
    for (int f : visible) {
      for (int e = 0; e < 3; ++e) {
        const int a = faces[static_cast<std::size_t>(f)].v[static_cast<std::size_t>(e)];
        const int b = faces[static_cast<std::size_t>(f)].v[static_cast<std::size_t>((e + 1) % 3)];
        const auto it = edge_face.find(ekey(b, a));
        if (it != edge_face.end() && faces[static_cast<std::size_t>(it->second)].visit != visit_mark)
          horizon.emplace_back(a, b);
      }
    }
    std::vector<int> orphans;
    for (int f : visible) {
      Face& g = faces[static_cast<std::size_t>(f)];
      g.alive = false;
      for (int e = 0; e < 3; ++e) {
        const auto it =
            edge_face.find(ekey(g.v[static_cast<std::size_t>(e)], g.v[static_cast<std::size_t>((e + 1) % 3)]));
        if (it != edge_face.end() && it->second == f) edge_face.erase(it);
      }
      for (int p : g.outside)
        if (p != eye) orphans.push_back(p);
      g.outside.clear();
      g.outside.shrink_to_fit();
    }
    fresh.clear();
    for (const auto& [a, b] : horizon) fresh.push_back(addFace(a, b, eye));
    for (int p : orphans) assign(p, fresh);
  }
  std::vector<char> used(static_cast<std::size_t>(n), 0);
  for (const auto& f : faces) {
    if (!f.alive) continue;
    raw.polygons.push_back({f.v[0], f.v[1], f.v[2]});
    for (int v : f.v) used[static_cast<std::size_t>(v)] = 1;
  }
  for (int i = 0; i < n; ++i)
    if (used[static_cast<std::size_t>(i)]) raw.vertex_index.push_back(i);
  return raw;
}

}  // namespace kvp::geometry::detail
