#include "kinematics/link_volume.h"

#include "core/error.h"
#include "geometry/mesh.h"

namespace kvp::kinematics {

geometry::ConvexSet linkVolumeFromShapes(const Link& link, const LinkVolumeOptions& options) {
  using Kind = CollisionShape::Kind;
  geometry::ConvexSet out;
  for (const auto& s : link.collision) {
    switch (s.kind) {
      case Kind::kBox: out.bodies.push_back(geometry::ConvexBody::box(s.size).transformed(s.origin)); break;
      case Kind::kCylinder:
        out.bodies.push_back(
            geometry::ConvexBody::cylinder(s.radius, s.length, options.cylinder_segments).transformed(s.origin));
        break;
      case Kind::kSphere:
        out.bodies.push_back(geometry::ConvexBody::sphere(s.radius, options.sphere_subdivisions).transformed(s.origin));
        break;
      case Kind::kMesh: {
        if (!options.mesh_loader) {
          throw UnsupportedError("link '" + link.name + "': mesh '" + s.mesh_uri + "' needs a mesh loader",
                                 Location{{}, 0, 0, "link[@name='" + link.name + "']/collision"});
        }
        for (auto& b : options.mesh_loader(s.mesh_file, s.scale).bodies) out.bodies.push_back(b.transformed(s.origin));
        break;
      }
    }
  }
  return out;
}

namespace {

geometry::ConvexBody scaledBody(const geometry::ConvexBody& body, const Vec3& scale) {
  if (scale == Vec3::Ones()) return body;
  std::vector<Vec3> pts;
  pts.reserve(body.points().size());
  for (const auto& p : body.points()) pts.push_back(p.cwiseProduct(scale));
  return geometry::ConvexBody::hull(pts, true);
}

}  // namespace

MeshVolumeLoader hullMeshLoader() {
  return [](const std::string& file, const Vec3& scale) {
    const auto loaded = geometry::loadMesh(file);
    std::vector<Vec3> pts;
    pts.reserve(loaded.mesh.vertices.size());
    for (const auto& p : loaded.mesh.vertices) pts.push_back(p.cwiseProduct(scale));
    geometry::ConvexSet out;
    out.bodies.push_back(geometry::ConvexBody::hull(pts, true));
    return out;
  };
}

MeshVolumeLoader decomposingMeshLoader(const geometry::DecomposeParams& params, geometry::VolumeCache* cache) {
  return [params, cache](const std::string& file, const Vec3& scale) {
    geometry::Decomposition d = cache ? cache->decomposeFile(file, params) : geometry::decomposeFile(file, params);
    geometry::ConvexSet out;
    for (const auto& b : d.volume.bodies) out.bodies.push_back(scaledBody(b, scale));
    return out;
  };
}

VolumeBuilder makeVolumeBuilder(LinkVolumeOptions options) {
  return [options = std::move(options)](const Link& link) { return linkVolumeFromShapes(link, options); };
}

}  // namespace kvp::kinematics
