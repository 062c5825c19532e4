#pragma once
// Triangle meshes: loading (Assimp: STL binary/ASCII, OBJ, COLLADA/DAE, PLY),
// welding, and the checks that decomposition relies on. Units: metres (a
// COLLADA file's <unit meter> and <up_axis> are applied; STL, OBJ and PLY
// carry no unit and are taken as metres).

#include <cstdint>
#include <string>
#include <vector>

#include "geometry/convex.h"

namespace kvp::geometry {

struct TriangleMesh {
  std::vector<Vec3> vertices;
  std::vector<Triangle> triangles;  // indices into vertices

  Aabb aabb() const;
  // Signed volume by the divergence theorem (positive for outward-facing
  // triangles). Meaningful for closed meshes only.
  double volume() const;
};

// What a mesh looks like, as counts. None of these is an error: several
// shells, open edges or degenerate triangles are common in real models and
// only make the volume figures approximate.
struct MeshDiagnostics {
  std::size_t shells = 0;                // connected components (by shared vertices)
  std::size_t open_edges = 0;            // edges used by exactly one triangle
  std::size_t non_manifold_edges = 0;    // edges used by more than two triangles
  std::size_t degenerate_triangles = 0;  // dropped: repeated vertex or zero area
  std::size_t merged_vertices = 0;       // duplicates welded away

  // One line per condition worth a warning, e.g. "12 open edges".
  std::vector<std::string> warnings() const;
};

struct LoadedMesh {
  TriangleMesh mesh;
  MeshDiagnostics diagnostics;
};

// The largest mesh file loadMesh reads (real robot meshes are a few MiB).
constexpr std::uintmax_t kMaxMeshFileBytes = std::uintmax_t{256} << 20;

// Loads every mesh of a file (all nodes, with their transforms) into one
// triangle mesh, welds identical positions and drops degenerate triangles.
// Throws kvp::NotFoundError (no such file), kvp::IoError (unreadable, not a
// regular file), kvp::ParseError (the importer rejects it) or
// kvp::ValidationError (larger than kMaxMeshFileBytes, no triangles, a
// non-finite coordinate, one beyond kMaxAbsCoordinate); every message names
// the file.
LoadedMesh loadMesh(const std::string& path);

// Welds vertices with identical coordinates, drops degenerate triangles and
// vertices no triangle uses, and computes the diagnostics (used by loadMesh; useful for generated meshes).
LoadedMesh cleanMesh(TriangleMesh mesh);

// Writes bodies as Wavefront OBJ, one object ("o hull_<i>") per body.
// Throws kvp::IoError if the file cannot be written.
void writeObj(const std::string& path, const ConvexSet& set);
void writeObj(const std::string& path, const TriangleMesh& mesh);

// 64-bit FNV-1a of a byte range, and of a file's content (IoError if
// unreadable). Used to key the volume cache.
std::uint64_t hashBytes(const void* data, std::size_t size, std::uint64_t seed = 0xcbf29ce484222325ull);
std::uint64_t hashFile(const std::string& path);
std::uint64_t hashMesh(const TriangleMesh& mesh);

}  // namespace kvp::geometry
