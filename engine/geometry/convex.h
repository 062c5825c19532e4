#pragma once
// Convex bodies and sets of them: KVP's volumes (robots, objects, obstacles,
// swept volumes of motions, sensor view cones). Units: metres; poses map a
// body's frame into its parent (usually the world) frame.

#include <Eigen/Geometry>
#include <array>
#include <cstddef>
#include <limits>
#include <vector>

namespace kvp::geometry {

using Vec3 = Eigen::Vector3d;
using Pose = Eigen::Isometry3d;
using Triangle = std::array<int, 3>;  // indices into a point list

// The largest |coordinate| (metres) a volume may have anywhere (mesh files as
// loaded, bodies in the collision module's trees). Far beyond any workcell —
// scenes are bounded at kvp::Scene::kMaxCoordinate = 1e4 m, and a mesh file in
// millimetres or micrometres still fits — yet far from overflow: a coordinate
// of 1e308 turns a box's extent into infinity and corrupts Bullet's tree.
constexpr double kMaxAbsCoordinate = 1e6;

// Axis-aligned bounding box; an empty box has min > max.
struct Aabb {
  Vec3 min = Vec3::Constant(std::numeric_limits<double>::infinity());
  Vec3 max = Vec3::Constant(-std::numeric_limits<double>::infinity());

  bool empty() const { return (min.array() > max.array()).any(); }
  void extend(const Vec3& p) {
    min = min.cwiseMin(p);
    max = max.cwiseMax(p);
  }
  void extend(const Aabb& b) {
    if (b.empty()) return;
    min = min.cwiseMin(b.min);
    max = max.cwiseMax(b.max);
  }
  bool overlaps(const Aabb& b) const {
    return !empty() && !b.empty() && (min.array() <= b.max.array()).all() && (b.min.array() <= max.array()).all();
  }
};

// A convex polyhedron: its vertices and, when computed, its outer triangles
// (counter-clockwise seen from outside). A body may be *support-only* — points
// without faces — which is all GJK needs; faces() computes them on demand.
class ConvexBody {
 public:
  ConvexBody() = default;

  // The convex hull of `points` (robust; duplicate and interior points are
  // dropped). Throws kvp::ValidationError if the points span no volume and
  // `allow_flat` is false.
  static ConvexBody hull(const std::vector<Vec3>& points, bool allow_flat = false);
  // Points taken as the vertices of a convex body without computing faces.
  static ConvexBody supportOnly(std::vector<Vec3> points);
  // A body from stored hull data (the volume cache): `faces` index `points`.
  // Throws kvp::ValidationError on a bad index or a non-finite coordinate;
  // convexity is the caller's promise (the data came from hull()).
  static ConvexBody fromHull(std::vector<Vec3> points, std::vector<Triangle> faces);

  // Primitives centred at the origin (URDF conventions: cylinder axis along z).
  static ConvexBody box(const Vec3& size);
  // A cylinder approximated by a prism with `segments` sides that *contains*
  // the true cylinder (circumscribed polygon).
  static ConvexBody cylinder(double radius, double length, int segments = 16);
  // A sphere approximated by a polyhedron that contains the true sphere.
  static ConvexBody sphere(double radius, int subdivisions = 1);

  const std::vector<Vec3>& points() const { return points_; }
  bool hasFaces() const { return !faces_.empty(); }
  // Outer triangles; computed (and cached) on first call for support-only bodies.
  const std::vector<Triangle>& faces() const;

  const Aabb& aabb() const { return aabb_; }
  double volume() const;
  Vec3 centroid() const;
  // The body with every point mapped by `pose`.
  ConvexBody transformed(const Pose& pose) const;
  // True if `p` lies inside or on the body, within `tolerance` metres.
  bool contains(const Vec3& p, double tolerance = 1e-9) const;
  // Euclidean distance from `p` to the body: 0 inside or on it, metres.
  double distance(const Vec3& p) const;
  // The point of the body farthest along `direction` (any length > 0).
  const Vec3& support(const Vec3& direction) const;
  // A copy with at most `max_vertices` vertices that still contains this body:
  // the smaller of a scaled vertex subset and an intersection of support
  // planes (box or prism along the principal axes, then greedy cuts).
  // max_vertices >= 4; a body that already fits is returned unchanged.
  ConvexBody simplified(int max_vertices) const;

 private:
  ConvexBody simplifiedByPoints(int max_vertices) const;

  std::vector<Vec3> points_;
  mutable std::vector<Triangle> faces_;
  mutable bool flat_ = false;  // spans no volume: faces are both sides of a polygon
  Aabb aabb_;
};

// The point of triangle abc closest to p (by Voronoi regions of the
// triangle; Ericson, Real-Time Collision Detection, 5.1.5).
Vec3 closestOnTriangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c);

// A volume: a list of convex bodies in one frame, with their combined box.
struct ConvexSet {
  std::vector<ConvexBody> bodies;

  Aabb aabb() const {
    Aabb box;
    for (const auto& b : bodies) box.extend(b.aabb());
    return box;
  }
  ConvexSet transformed(const Pose& pose) const {
    ConvexSet out;
    out.bodies.reserve(bodies.size());
    for (const auto& b : bodies) out.bodies.push_back(b.transformed(pose));
    return out;
  }
  // Sum of the body volumes (an upper bound of the volume of their union).
  double volumeSum() const {
    double v = 0;
    for (const auto& b : bodies) v += b.volume();
    return v;
  }
  // True if some body contains `p` within `tolerance` metres.
  bool contains(const Vec3& p, double tolerance = 1e-9) const {
    for (const auto& b : bodies)
      if (b.contains(p, tolerance)) return true;
    return false;
  }
  std::size_t vertexCount() const {
    std::size_t n = 0;
    for (const auto& b : bodies) n += b.points().size();
    return n;
  }
};

}  // namespace kvp::geometry
