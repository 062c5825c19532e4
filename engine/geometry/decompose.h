#pragma once
// Approximate convex decomposition of a triangle mesh into a ConvexSet with
// HACD (Mamou & Ghorbel, ICIP 2009; the copy in Bullet's extras).
//
// The result always covers the mesh: every mesh triangle lies in one hull
// (hulls are computed from the mesh's own vertices, and simplified only in
// ways that keep their points inside), so the reported uncovered distance is
// 0 up to rounding. What the parameters trade is hull count against volume
// overshoot (union of hulls / mesh volume).

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "geometry/convex.h"
#include "geometry/mesh.h"

namespace kvp::geometry {

struct DecomposeParams {
  // Largest concavity HACD accepts when merging clusters, as a fraction of
  // the mesh's bounding-box diagonal (HACD's own unit is 1/2000 of it).
  double concavity = 0.03;
  // At most this many hulls (adjacent hulls are merged, cheapest first).
  int max_hulls = 16;
  // At most this many vertices a hull (0 = no limit; else >= 4). The KVP
  // paper uses about 10.
  int max_vertices = 10;
  // HACD's weights of the aspect-ratio (compacity) and volume terms in the
  // merge cost.
  double compacity_weight = 0.1;
  double volume_weight = 0.0;
  // Hulls with less than this fraction of the total hull volume are merged
  // into a neighbour (0 = keep them).
  double small_cluster = 0.002;
  // Separate shells closer than this fraction of the diagonal may be joined
  // by HACD into one cluster.
  double connect_distance = 0.03;
  // A mesh whose hull exceeds its volume by less than `concavity` (as a
  // fraction) is taken as one hull without running HACD.
  // Meshes with more triangles are simplified (vertex clustering) before
  // HACD runs; the hulls are still fitted to every vertex of the full mesh.
  int max_triangles = 400;
  // HACD's extra sample points for concavity (slower, quadratic).
  bool extra_dist_points = false;
  // Grid resolution (per axis) of the union-volume estimate in the report.
  int report_samples = 40;

  // Throws kvp::ValidationError naming the bad field.
  void validate() const;
  // Stable 64-bit hash of every field (the volume cache key).
  std::uint64_t hash() const;
};

struct DecompositionReport {
  std::size_t input_triangles = 0;
  std::size_t hacd_triangles = 0;  // after pre-simplification
  std::size_t hacd_clusters = 0;   // what HACD returned, before merging
  std::size_t hull_count = 0;
  std::size_t vertex_count = 0;
  double mesh_volume = 0;  // |divergence volume| (approximate for open meshes)
  double hull_volume_sum = 0;
  double union_volume = 0;   // grid estimate of the volume of the union of hulls
  double max_uncovered = 0;  // largest distance from a vertex of a triangle to the hull set (m)
  double seconds = 0;        // wall time of the decomposition (not of a cache read)
  bool from_cache = false;
  MeshDiagnostics diagnostics;

  // union_volume / mesh_volume (0 if the mesh has no volume).
  double volumeRatio() const { return mesh_volume > 0 ? union_volume / mesh_volume : 0.0; }
  // A few lines of text: the figures above.
  std::string text() const;
};

struct Decomposition {
  ConvexSet volume;
  DecompositionReport report;
};

// Decomposes `mesh` (cleaned: see cleanMesh). Runs HACD under a process-wide
// lock (HACD keeps global state), so concurrent calls serialize. Throws
// kvp::ValidationError for bad parameters or a mesh without triangles.
Decomposition decompose(const TriangleMesh& mesh, const DecomposeParams& params = {},
                        const MeshDiagnostics& diagnostics = {});

// loadMesh(path) then decompose.
Decomposition decomposeFile(const std::string& path, const DecomposeParams& params = {});

// Union-volume estimate on a regular grid of `samples`^3 cell centres over
// the set's bounding box.
double unionVolume(const ConvexSet& set, int samples);

// The decomposition as JSON: {"report": {...}, "hulls": [{"points": [[x,y,z],...],
// "faces": [[i,j,k],...]}, ...]}.
nlohmann::ordered_json toJson(const Decomposition& d);

}  // namespace kvp::geometry
