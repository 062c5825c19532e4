#pragma once
// A link's collision shapes as one geometry::ConvexSet in the link frame.
// Primitives become the geometry module's containing polytopes (box,
// circumscribed cylinder prism, sphere polytope); meshes go through a
// caller-supplied loader (the geometry module's mesh loader / decomposition
// and its volume cache, wired up by the `kvp` layer).

#include <functional>
#include <string>

#include "geometry/decompose.h"
#include "geometry/volume_cache.h"
#include "kinematics/robot_model.h"

namespace kvp::kinematics {

// Convex bodies of one mesh file (scaled), in the mesh's own frame.
using MeshVolumeLoader = std::function<geometry::ConvexSet(const std::string& file, const Vec3& scale)>;

struct LinkVolumeOptions {
  int cylinder_segments = 16;
  int sphere_subdivisions = 1;
  MeshVolumeLoader mesh_loader;  // required if a link has a mesh
};

// The link's shapes, each posed by its <origin>.
// @throws kvp::UnsupportedError naming the link if it has a mesh and no loader.
geometry::ConvexSet linkVolumeFromShapes(const Link& link, const LinkVolumeOptions& options);

// Mesh loaders over the geometry module. Both read the mesh with
// geometry::loadMesh; scale is applied to the resulting points.
// hullMeshLoader: one body, the convex hull of all mesh vertices (cheap; an
// over-approximation of a concave link). decomposingMeshLoader: HACD
// decomposition (geometry::decomposeFile), through `cache` when given (it
// must outlive the loader).
MeshVolumeLoader hullMeshLoader();
MeshVolumeLoader decomposingMeshLoader(const geometry::DecomposeParams& params = {},
                                       geometry::VolumeCache* cache = nullptr);

// A VolumeBuilder for UrdfOptions over linkVolumeFromShapes.
VolumeBuilder makeVolumeBuilder(LinkVolumeOptions options);

}  // namespace kvp::kinematics
