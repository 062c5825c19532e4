#pragma once
// Convex volumes as JSON for viewers (GET /v1/scene/volumes, the motions of
// GET /v1/plans/{id}/motions/{motion}): each hull's vertices (metres, to a
// tenth of a millimetre: what a viewer can show, a third of the digits) and
// its triangles (indices into them, counter-clockwise seen from outside).

#include <nlohmann/json.hpp>

#include "geometry/convex.h"

namespace kvp::server {

// [{"vertices": [[x, y, z], ...], "triangles": [[i, j, k], ...]}, ...]
nlohmann::ordered_json hullsJson(const geometry::ConvexSet& set);

}  // namespace kvp::server
