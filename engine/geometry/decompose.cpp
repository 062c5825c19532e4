// Decomposition pipeline: (1) vertex-clustering pre-simplification of large
// meshes, (2) HACD's partition of the (simplified) triangles into clusters,
// (3) every original triangle assigned to a cluster and each cluster's hull
// computed from original vertices, (4) greedy merging of adjacent hulls down
// to max_hulls and away from tiny clusters, (5) each hull simplified to at
// most max_vertices while containing its points, (6) the report.

#include "geometry/decompose.h"

#include <HACD/hacdHACD.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <map>
#include <mutex>
#include <queue>
#include <set>
#include <sstream>
#include <unordered_map>

#include "core/error.h"

namespace kvp::geometry {
namespace {

constexpr double kHacdScale = 1000.0;  // HACD normalises the diagonal to 2 * scale
// Part of every cache key: bump it whenever decompose() can give a different
// answer for the same mesh and parameters, so old cache files stop matching.
constexpr const char* kAlgorithmVersion = "kvp-decompose-2";

std::mutex& hacdMutex() {
  static std::mutex m;
  return m;
}

// Vertex clustering on a grid until at most `max_triangles` triangles remain.
// cell_of[v] gives each original vertex's cluster (a vertex of `out`).
TriangleMesh clusterVertices(const TriangleMesh& mesh, int max_triangles, std::vector<int>& cell_of) {
  const Aabb box = mesh.aabb();
  const Vec3 ext = (box.max - box.min).cwiseMax(Vec3::Constant(1e-12));
  int res = 256;
  TriangleMesh out;
  for (int attempt = 0; attempt < 40; ++attempt) {
    const Vec3 cell = ext / res;
    std::unordered_map<std::uint64_t, int> cells;
    cells.reserve(mesh.vertices.size());
    out.vertices.clear();
    out.triangles.clear();
    cell_of.assign(mesh.vertices.size(), -1);
    std::vector<int> count;
    for (std::size_t v = 0; v < mesh.vertices.size(); ++v) {
      const Vec3 q = ((mesh.vertices[v] - box.min).array() / cell.array()).floor();
      const auto ix = static_cast<std::uint64_t>(std::clamp(q.x(), 0.0, static_cast<double>(res)));
      const auto iy = static_cast<std::uint64_t>(std::clamp(q.y(), 0.0, static_cast<double>(res)));
      const auto iz = static_cast<std::uint64_t>(std::clamp(q.z(), 0.0, static_cast<double>(res)));
      const std::uint64_t key = (ix << 42) | (iy << 21) | iz;
      auto [it, inserted] = cells.try_emplace(key, static_cast<int>(out.vertices.size()));
      if (inserted) {
        out.vertices.push_back(Vec3::Zero());
        count.push_back(0);
      }
      out.vertices[static_cast<std::size_t>(it->second)] += mesh.vertices[v];
      ++count[static_cast<std::size_t>(it->second)];
      cell_of[v] = it->second;
    }
    for (std::size_t c = 0; c < out.vertices.size(); ++c) out.vertices[c] /= count[c];
    std::set<std::array<int, 3>> seen;
    for (const auto& t : mesh.triangles) {
      const Triangle w{cell_of[static_cast<std::size_t>(t[0])], cell_of[static_cast<std::size_t>(t[1])],
                       cell_of[static_cast<std::size_t>(t[2])]};
      if (w[0] == w[1] || w[1] == w[2] || w[0] == w[2]) continue;
      std::array<int, 3> key = w;
      std::sort(key.begin(), key.end());
      if (!seen.insert(key).second) continue;
      out.triangles.push_back(w);
    }
    if (static_cast<int>(out.triangles.size()) <= max_triangles || res <= 2) break;
    res = std::max(2,
                   static_cast<int>(res * std::sqrt(static_cast<double>(max_triangles) / out.triangles.size()) * 0.95));
  }
  return out;
}

// HACD's partition of `mesh`'s triangles (cluster ids compacted to 0..k-1).
std::vector<int> hacdPartition(const TriangleMesh& mesh, const DecomposeParams& p, std::size_t& clusters) {
  std::vector<HACD::Vec3<HACD::Real>> pts;
  pts.reserve(mesh.vertices.size());
  for (const auto& v : mesh.vertices) pts.emplace_back(v.x(), v.y(), v.z());
  std::vector<HACD::Vec3<long>> tris;
  tris.reserve(mesh.triangles.size());
  for (const auto& t : mesh.triangles) tris.emplace_back(t[0], t[1], t[2]);

  std::vector<int> part(mesh.triangles.size(), 0);
  std::lock_guard<std::mutex> lock(hacdMutex());
  HACD::HACD hacd;
  // Every parameter explicitly: the constructor leaves some uninitialised.
  hacd.SetPoints(pts.data());  // HACD rescales this copy in place
  hacd.SetNPoints(pts.size());
  hacd.SetTriangles(tris.data());
  hacd.SetNTriangles(tris.size());
  hacd.SetCallBack(nullptr);
  hacd.SetScaleFactor(kHacdScale);
  hacd.SetNClusters(1);  // no lower bound; the maximum is enforced after HACD
  hacd.SetConcavity(p.concavity * 2 * kHacdScale);
  hacd.SetConnectDist(p.connect_distance * 2 * kHacdScale);
  hacd.SetCompacityWeight(p.compacity_weight);
  hacd.SetVolumeWeight(p.volume_weight);
  hacd.SetNVerticesPerCH(100);
  hacd.SetAddExtraDistPoints(p.extra_dist_points);
  hacd.SetAddNeighboursDistPoints(false);
  hacd.SetAddFacesPoints(true);
  if (!hacd.Compute(false, false) || hacd.GetPartition() == nullptr) {
    clusters = 1;
    return part;  // one cluster: the whole mesh
  }
  const long* raw = hacd.GetPartition();
  std::map<long, int> compact;
  for (std::size_t t = 0; t < tris.size(); ++t) {
    auto [it, inserted] = compact.try_emplace(raw[t], static_cast<int>(compact.size()));
    part[t] = it->second;
  }
  clusters = compact.size();
  return part;
}

struct Cluster {
  std::vector<Vec3> points;  // hull vertices (after the first hull)
  ConvexBody hull;
  double volume = 0;
  bool alive = true;
  int version = 0;
};

ConvexBody hullOf(const std::vector<Vec3>& pts) { return ConvexBody::hull(pts, /*allow_flat=*/true); }

}  // namespace

void DecomposeParams::validate() const {
  auto bad = [](const std::string& field, const std::string& want, double got) {
    std::ostringstream msg;
    msg << "decomposition parameter " << field << " must be " << want << ", got " << got;
    throw ValidationError(msg.str());
  };
  if (!(concavity > 0) || !std::isfinite(concavity) || concavity > 1) bad("concavity", "in (0, 1]", concavity);
  if (max_hulls < 1 || max_hulls > 4096) bad("max_hulls", "in [1, 4096]", max_hulls);
  if (max_vertices != 0 && (max_vertices < 4 || max_vertices > 4096))
    bad("max_vertices", "0 or in [4, 4096]", max_vertices);
  if (!(compacity_weight >= 0) || !std::isfinite(compacity_weight)) bad("compacity_weight", ">= 0", compacity_weight);
  if (!(volume_weight >= 0) || !std::isfinite(volume_weight)) bad("volume_weight", ">= 0", volume_weight);
  if (!(small_cluster >= 0) || !(small_cluster < 1)) bad("small_cluster", "in [0, 1)", small_cluster);
  if (!(connect_distance >= 0) || !(connect_distance <= 1)) bad("connect_distance", "in [0, 1]", connect_distance);
  if (max_triangles < 16 || max_triangles > 1000000) bad("max_triangles", "in [16, 1000000]", max_triangles);
  if (report_samples < 0 || report_samples > 512) bad("report_samples", "in [0, 512]", report_samples);
}

std::uint64_t DecomposeParams::hash() const {
  std::ostringstream s;
  s << std::setprecision(17) << kAlgorithmVersion << '|' << concavity << '|' << max_hulls << '|' << max_vertices << '|'
    << compacity_weight << '|' << volume_weight << '|' << small_cluster << '|' << connect_distance << '|'
    << max_triangles << '|' << extra_dist_points << '|' << report_samples;
  const std::string t = s.str();
  return hashBytes(t.data(), t.size());
}

std::string DecompositionReport::text() const {
  std::ostringstream s;
  s << std::setprecision(4);
  s << "hulls            " << hull_count << " (HACD clusters " << hacd_clusters << ")\n";
  s << "vertices         " << vertex_count << "\n";
  s << "triangles        " << input_triangles << " (HACD input " << hacd_triangles << ")\n";
  s << "mesh volume      " << mesh_volume << " m^3\n";
  s << "union of hulls   " << union_volume << " m^3 (ratio " << volumeRatio() << ", sum of hulls " << hull_volume_sum
    << ")\n";
  s << "uncovered        " << max_uncovered << " m (largest mesh-vertex distance to the hulls)\n";
  s << "time             " << seconds << " s" << (from_cache ? " (from cache)" : "") << "\n";
  for (const auto& w : diagnostics.warnings()) s << "warning          " << w << "\n";
  return s.str();
}

double unionVolume(const ConvexSet& set, int samples) {
  const Aabb box = set.aabb();
  if (box.empty() || samples <= 0) return 0.0;
  const Vec3 ext = box.max - box.min;
  const Vec3 cell = ext / samples;
  std::size_t inside = 0;
  // Column-wise: per (x, y) column, only hulls whose boxes cover it.
  std::vector<const ConvexBody*> col;
  for (int i = 0; i < samples; ++i) {
    const double x = box.min.x() + (i + 0.5) * cell.x();
    for (int j = 0; j < samples; ++j) {
      const double y = box.min.y() + (j + 0.5) * cell.y();
      col.clear();
      for (const auto& b : set.bodies) {
        const Aabb& bb = b.aabb();
        if (x >= bb.min.x() && x <= bb.max.x() && y >= bb.min.y() && y <= bb.max.y()) col.push_back(&b);
      }
      if (col.empty()) continue;
      for (int k = 0; k < samples; ++k) {
        const Vec3 p(x, y, box.min.z() + (k + 0.5) * cell.z());
        for (const ConvexBody* b : col) {
          if (p.z() >= b->aabb().min.z() && p.z() <= b->aabb().max.z() && b->contains(p, 0.0)) {
            ++inside;
            break;
          }
        }
      }
    }
  }
  return static_cast<double>(inside) * cell.x() * cell.y() * cell.z();
}

Decomposition decompose(const TriangleMesh& mesh, const DecomposeParams& params, const MeshDiagnostics& diagnostics) {
  params.validate();
  if (mesh.triangles.empty()) throw ValidationError("cannot decompose a mesh without triangles");
  const auto start = std::chrono::steady_clock::now();
  Decomposition out;
  auto& rep = out.report;
  rep.diagnostics = diagnostics;
  rep.input_triangles = mesh.triangles.size();

  // (0) A mesh whose own hull adds little volume is one cluster: HACD would
  // spend its quadratic time merging everything anyway.
  std::vector<int> tri_cluster;  // per original triangle
  const double mesh_vol = std::abs(mesh.volume());
  bool convex_enough = false;
  if (mesh_vol > 0) {
    const ConvexBody whole = ConvexBody::hull(mesh.vertices, true);
    convex_enough = whole.volume() <= mesh_vol * (1 + params.concavity);
  }
  if (convex_enough) {
    tri_cluster.assign(mesh.triangles.size(), 0);
    rep.hacd_triangles = 0;
    rep.hacd_clusters = 1;
  } else if (static_cast<int>(mesh.triangles.size()) > params.max_triangles) {
    std::vector<int> cell_of;
    const TriangleMesh coarse = clusterVertices(mesh, params.max_triangles, cell_of);
    rep.hacd_triangles = coarse.triangles.size();
    std::vector<int> part;
    if (!coarse.triangles.empty()) part = hacdPartition(coarse, params, rep.hacd_clusters);
    // (3) original triangle -> coarse triangle over the same cells, or any
    // coarse triangle at the cell of one of its vertices.
    std::unordered_map<std::uint64_t, int> by_cells;
    std::vector<int> cell_cluster(coarse.vertices.size(), -1);
    for (std::size_t t = 0; t < coarse.triangles.size(); ++t) {
      std::array<int, 3> k = coarse.triangles[t];
      std::sort(k.begin(), k.end());
      by_cells[(static_cast<std::uint64_t>(k[0]) << 42) ^ (static_cast<std::uint64_t>(k[1]) << 21) ^
               static_cast<std::uint64_t>(k[2])] = part[t];
      for (int c : coarse.triangles[t]) cell_cluster[static_cast<std::size_t>(c)] = part[t];
    }
    tri_cluster.resize(mesh.triangles.size(), 0);
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
      std::array<int, 3> k;
      for (int e = 0; e < 3; ++e)
        k[static_cast<std::size_t>(e)] = cell_of[static_cast<std::size_t>(mesh.triangles[t][e])];
      std::sort(k.begin(), k.end());
      auto it = by_cells.find((static_cast<std::uint64_t>(k[0]) << 42) ^ (static_cast<std::uint64_t>(k[1]) << 21) ^
                              static_cast<std::uint64_t>(k[2]));
      int c = it != by_cells.end() ? it->second : -1;
      for (int e = 0; e < 3 && c < 0; ++e) c = cell_cluster[static_cast<std::size_t>(k[static_cast<std::size_t>(e)])];
      tri_cluster[t] = std::max(c, 0);
    }
    if (rep.hacd_clusters == 0) rep.hacd_clusters = 1;
  } else {
    rep.hacd_triangles = mesh.triangles.size();
    tri_cluster = hacdPartition(mesh, params, rep.hacd_clusters);
  }

  // Cluster hulls from original vertices.
  const std::size_t k = rep.hacd_clusters;
  std::vector<std::vector<int>> members(k);
  std::vector<std::set<int>> vertex_clusters(mesh.vertices.size());
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const int c = tri_cluster[t];
    for (int v : mesh.triangles[t]) {
      members[static_cast<std::size_t>(c)].push_back(v);
      vertex_clusters[static_cast<std::size_t>(v)].insert(c);
    }
  }
  std::vector<Cluster> clusters(k);
  for (std::size_t c = 0; c < k; ++c) {
    auto& m = members[c];
    std::sort(m.begin(), m.end());
    m.erase(std::unique(m.begin(), m.end()), m.end());
    if (m.empty()) {
      clusters[c].alive = false;
      continue;
    }
    std::vector<Vec3> pts;
    pts.reserve(m.size());
    for (int v : m) pts.push_back(mesh.vertices[static_cast<std::size_t>(v)]);
    clusters[c].hull = hullOf(pts);
    clusters[c].points = clusters[c].hull.points();
    clusters[c].volume = clusters[c].hull.volume();
  }

  // (4) Merge adjacent clusters, cheapest added volume first.
  std::set<std::pair<int, int>> adjacent;
  for (const auto& cs : vertex_clusters) {
    for (auto a = cs.begin(); a != cs.end(); ++a)
      for (auto b = std::next(a); b != cs.end(); ++b) adjacent.emplace(*a, *b);
  }
  const double diag = (mesh.aabb().max - mesh.aabb().min).norm();
  const double near = params.connect_distance * diag;
  auto boxesNear = [&](const Cluster& a, const Cluster& b) {
    Aabb g = a.hull.aabb();
    g.min.array() -= near;
    g.max.array() += near;
    return g.overlaps(b.hull.aabb());
  };
  for (std::size_t a = 0; a < k; ++a)
    for (std::size_t b = a + 1; b < k; ++b)
      if (clusters[a].alive && clusters[b].alive && boxesNear(clusters[a], clusters[b]))
        adjacent.emplace(static_cast<int>(a), static_cast<int>(b));

  auto aliveCount = [&] {
    std::size_t n = 0;
    for (const auto& c : clusters) n += c.alive;
    return n;
  };
  auto totalVolume = [&] {
    double v = 0;
    for (const auto& c : clusters)
      if (c.alive) v += c.volume;
    return v;
  };
  struct Candidate {
    double cost;
    int a, b, va, vb;
    bool operator>(const Candidate& o) const { return cost > o.cost; }
  };
  std::map<std::pair<int, int>, std::pair<ConvexBody, double>> merged_cache;
  auto mergedHull = [&](int a, int b) -> const std::pair<ConvexBody, double>& {
    const auto key = std::minmax(a, b);
    auto it = merged_cache.find(key);
    if (it != merged_cache.end()) return it->second;
    std::vector<Vec3> pts = clusters[static_cast<std::size_t>(a)].points;
    pts.insert(pts.end(), clusters[static_cast<std::size_t>(b)].points.begin(),
               clusters[static_cast<std::size_t>(b)].points.end());
    ConvexBody h = hullOf(pts);
    const double v = h.volume();
    return merged_cache.emplace(key, std::make_pair(std::move(h), v)).first->second;
  };
  std::priority_queue<Candidate, std::vector<Candidate>, std::greater<>> queue;
  std::vector<std::set<int>> neighbours(k);
  for (const auto& [a, b] : adjacent) {
    neighbours[static_cast<std::size_t>(a)].insert(b);
    neighbours[static_cast<std::size_t>(b)].insert(a);
  }
  auto push = [&](int a, int b) {
    const auto& ca = clusters[static_cast<std::size_t>(a)];
    const auto& cb = clusters[static_cast<std::size_t>(b)];
    const double cost = mergedHull(a, b).second - ca.volume - cb.volume;
    queue.push({cost, a, b, ca.version, cb.version});
  };
  auto needsMerge = [&] {
    if (aliveCount() > static_cast<std::size_t>(params.max_hulls)) return true;
    if (params.small_cluster <= 0 || aliveCount() <= 1) return false;
    const double limit = params.small_cluster * totalVolume();
    for (const auto& c : clusters)
      if (c.alive && c.volume < limit) return true;
    return false;
  };
  if (needsMerge()) {
    for (const auto& [a, b] : adjacent) push(a, b);
    while (needsMerge()) {
      const bool over = aliveCount() > static_cast<std::size_t>(params.max_hulls);
      const double limit = params.small_cluster * totalVolume();
      Candidate best{0, -1, -1, 0, 0};
      std::vector<Candidate> skipped;
      while (!queue.empty()) {
        Candidate c = queue.top();
        queue.pop();
        const auto& ca = clusters[static_cast<std::size_t>(c.a)];
        const auto& cb = clusters[static_cast<std::size_t>(c.b)];
        if (!ca.alive || !cb.alive || ca.version != c.va || cb.version != c.vb) continue;
        // Only over the hull limit is any pair allowed; else one side must be small.
        if (!over && !(ca.volume < limit || cb.volume < limit)) {
          skipped.push_back(c);
          continue;
        }
        best = c;
        break;
      }
      for (const auto& c : skipped) queue.push(c);
      if (best.a < 0) {
        // No adjacent pair left (separate, distant shells): allow any pair.
        bool pushed = false;
        for (std::size_t a = 0; a < k; ++a)
          for (std::size_t b = a + 1; b < k; ++b)
            if (clusters[a].alive && clusters[b].alive && !neighbours[a].count(static_cast<int>(b))) {
              neighbours[a].insert(static_cast<int>(b));
              neighbours[b].insert(static_cast<int>(a));
              push(static_cast<int>(a), static_cast<int>(b));
              pushed = true;
            }
        if (!pushed) break;
        continue;
      }
      auto& A = clusters[static_cast<std::size_t>(best.a)];
      auto& B = clusters[static_cast<std::size_t>(best.b)];
      auto mh = mergedHull(best.a, best.b);
      A.hull = std::move(mh.first);
      A.points = A.hull.points();
      A.volume = mh.second;
      ++A.version;
      B.alive = false;
      ++B.version;
      for (int nb : neighbours[static_cast<std::size_t>(best.b)]) {
        if (nb == best.a) continue;
        neighbours[static_cast<std::size_t>(nb)].erase(best.b);
        neighbours[static_cast<std::size_t>(nb)].insert(best.a);
        neighbours[static_cast<std::size_t>(best.a)].insert(nb);
      }
      neighbours[static_cast<std::size_t>(best.a)].erase(best.b);
      for (auto it = merged_cache.begin(); it != merged_cache.end();) {
        if (it->first.first == best.a || it->first.second == best.a || it->first.first == best.b ||
            it->first.second == best.b) {
          it = merged_cache.erase(it);
        } else {
          ++it;
        }
      }
      for (int nb : neighbours[static_cast<std::size_t>(best.a)])
        if (clusters[static_cast<std::size_t>(nb)].alive) push(best.a, nb);
    }
  }

  // (5) Simplify, keeping every point inside.
  for (auto& c : clusters) {
    if (!c.alive) continue;
    ConvexBody body = std::move(c.hull);
    if (params.max_vertices > 0 && static_cast<int>(body.points().size()) > params.max_vertices && body.volume() > 0) {
      body = body.simplified(params.max_vertices);
    }
    out.volume.bodies.push_back(std::move(body));
  }

  // (6) Report.
  rep.hull_count = out.volume.bodies.size();
  rep.vertex_count = out.volume.vertexCount();
  rep.mesh_volume = std::abs(mesh.volume());
  rep.hull_volume_sum = out.volume.volumeSum();
  rep.union_volume = unionVolume(out.volume, params.report_samples);
  double worst = 0;
  std::vector<char> on_surface(mesh.vertices.size(), 0);
  for (const auto& t : mesh.triangles)
    for (int v : t) on_surface[static_cast<std::size_t>(v)] = 1;
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    if (!on_surface[i]) continue;  // not part of the surface
    const Vec3& v = mesh.vertices[i];
    if (out.volume.contains(v, 1e-9 * std::max(diag, 1e-9))) continue;
    double d = std::numeric_limits<double>::infinity();
    for (const auto& b : out.volume.bodies) d = std::min(d, b.distance(v));
    worst = std::max(worst, d);
  }
  rep.max_uncovered = worst;
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

Decomposition decomposeFile(const std::string& path, const DecomposeParams& params) {
  params.validate();
  LoadedMesh loaded = loadMesh(path);
  return decompose(loaded.mesh, params, loaded.diagnostics);
}

nlohmann::ordered_json toJson(const Decomposition& d) {
  using nlohmann::ordered_json;
  const auto& r = d.report;
  ordered_json report{{"hull_count", r.hull_count},
                      {"vertex_count", r.vertex_count},
                      {"input_triangles", r.input_triangles},
                      {"hacd_triangles", r.hacd_triangles},
                      {"hacd_clusters", r.hacd_clusters},
                      {"mesh_volume", r.mesh_volume},
                      {"hull_volume_sum", r.hull_volume_sum},
                      {"union_volume", r.union_volume},
                      {"volume_ratio", r.volumeRatio()},
                      {"max_uncovered", r.max_uncovered},
                      {"seconds", r.seconds},
                      {"from_cache", r.from_cache},
                      {"warnings", r.diagnostics.warnings()}};
  ordered_json hulls = ordered_json::array();
  for (const auto& b : d.volume.bodies) {
    ordered_json points = ordered_json::array(), faces = ordered_json::array();
    for (const auto& p : b.points()) points.push_back({p.x(), p.y(), p.z()});
    for (const auto& f : b.faces()) faces.push_back({f[0], f[1], f[2]});
    hulls.push_back({{"points", std::move(points)}, {"faces", std::move(faces)}});
  }
  return {{"report", std::move(report)}, {"hulls", std::move(hulls)}};
}

}  // namespace kvp::geometry
