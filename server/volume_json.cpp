#include "server/volume_json.h"

#include <cmath>

namespace kvp::server {

nlohmann::ordered_json hullsJson(const geometry::ConvexSet& set) {
  using nlohmann::ordered_json;
  auto coordinate = [](double v) { return std::round(v * 1e4) / 1e4; };
  ordered_json hulls = ordered_json::array();
  for (const geometry::ConvexBody& b : set.bodies) {
    ordered_json vertices = ordered_json::array(), triangles = ordered_json::array();
    for (const geometry::Vec3& p : b.points())
      vertices.push_back({coordinate(p.x()), coordinate(p.y()), coordinate(p.z())});
    for (const geometry::Triangle& t : b.faces()) triangles.push_back({t[0], t[1], t[2]});
    hulls.push_back({{"vertices", std::move(vertices)}, {"triangles", std::move(triangles)}});
  }
  return hulls;
}

}  // namespace kvp::server
