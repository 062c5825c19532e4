#pragma once
// Internal to engine/geometry: the convex hull of a point set (Quickhull in
// double precision), as indices into the caller's points, for ConvexBody.

#include <vector>

#include "geometry/convex.h"

namespace kvp::geometry::detail {

// The raw result of a hull computation: indices of the input points that are
// hull vertices, and the hull's faces as polygons over those indices.
struct RawHull {
  std::vector<int> vertex_index;           // hull vertices, as input indices
  std::vector<std::vector<int>> polygons;  // faces, over input indices
  bool flat = false;                       // the points span no volume
};

// Quickhull in double precision over the caller's own points (so every hull
// vertex is an input point, bit for bit). A point within `eps` of a face
// (1e-12 of the coordinate scale) counts as inside: the hull may miss an
// input point by at most that much.
RawHull quickhull(const std::vector<Vec3>& points);

}  // namespace kvp::geometry::detail
