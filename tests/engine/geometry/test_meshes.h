#pragma once
// Meshes generated for the geometry and collision tests.

#include <string>

#include "geometry/mesh.h"

namespace kvp::geometry::testing {

// Closed surface of the union of unit voxels at the given integer cells,
// scaled by `cell` metres (faces between two occupied voxels omitted).
TriangleMesh voxelMesh(const std::vector<std::array<int, 3>>& cells, double cell);
// A U shape: 3 x 3 x 1 voxels with the middle column's top two missing.
TriangleMesh uShape(double cell = 0.1);
// A torus around z: major radius R, minor radius r, u x v segments.
TriangleMesh torus(double R, double r, int u = 32, int v = 16);
// The path of a shared model file (../shared/models/...).
std::string model(const std::string& relative);

}  // namespace kvp::geometry::testing
