#pragma once
// Collision and distance queries between volumes (sets of convex bodies), in
// the shape of coal/FCL: collide(a, pose_a, b, pose_b, request, result).
//
// Units are metres; poses map a volume's frame into the world frame; every
// point and normal in a result is in the world frame.
//
// Touching means touching: the Bullet shapes behind a CollisionVolume have
// zero collision margin, so a shape is exactly its hull, and two bodies are
// in contact when their distance is <= request.tolerance (default 1e-9 m, the
// accuracy of GJK in Bullet's double-precision build). A positive tolerance
// turns the query into "closer than" (a safety margin).
//
// Thread safety: a CollisionVolume is immutable once built; any number of
// threads may query the same volumes at once.

#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

#include "geometry/convex.h"

namespace kvp::collision {

using geometry::Pose;
using geometry::Vec3;

// Identifies a volume for caching. Ids handed out automatically start at
// kFirstAutoId; callers may pick their own (smaller) ids for named volumes.
using VolumeId = std::uint64_t;
inline constexpr VolumeId kAutoId = 0;
inline constexpr VolumeId kFirstAutoId = VolumeId{1} << 62;

inline constexpr double kDefaultTolerance = 1e-9;  // metres

// A convex set prepared for queries: one Bullet hull shape per body and a
// bounding-volume tree (btDbvt) over the bodies. Cheap to copy (the prepared
// data are shared and immutable).
class CollisionVolume {
 public:
  struct Impl;

  // Support-only bodies (geometry::ConvexBody::supportOnly, e.g. swept
  // volumes) get their faces computed at construction by default, so that
  // every later use of set() is read-only and thread-safe. Queries need only
  // points: with kLazy the faces are left for whoever asks (then not from
  // several threads at once), which makes preparing a swept volume cheap.
  enum class Faces { kPrepare, kLazy };

  CollisionVolume();  // an empty volume: collides with nothing
  // Throws kvp::ValidationError if a body has no points, or a non-finite
  // one, or one beyond |coordinate| <= geometry::kMaxAbsCoordinate.
  explicit CollisionVolume(const geometry::ConvexSet& set, VolumeId id = kAutoId, Faces faces = Faces::kPrepare);
  explicit CollisionVolume(const geometry::ConvexBody& body, VolumeId id = kAutoId);

  VolumeId id() const;
  std::size_t size() const;  // number of bodies
  bool empty() const { return size() == 0; }
  // Bounding box in the volume's own frame.
  const geometry::Aabb& aabb() const;
  const geometry::ConvexSet& set() const;

  const Impl& impl() const { return *impl_; }

 private:
  std::shared_ptr<const Impl> impl_;
};

enum class QueryMode {
  kFirstContact,  // stop at the first pair of bodies in contact
  kAllContacts,   // every pair of bodies in contact (up to max_contacts)
  kDistance,      // the smallest distance between the two volumes
};

struct CollisionRequest {
  QueryMode mode = QueryMode::kFirstContact;
  // Bodies closer than this (metres, >= 0) are in contact.
  double tolerance = kDefaultTolerance;
  // kAllContacts: stop after this many contacts.
  std::size_t max_contacts = 256;
  // Compute penetration depth (EPA) for bodies that overlap: fills depth,
  // normal and points of contacts, and makes kDistance return a negative
  // distance (minus the largest depth). Off: overlapping bodies report depth
  // 0 and, in kFirstContact mode, no points.
  bool penetration = false;

  static CollisionRequest firstContact(double tolerance = kDefaultTolerance) {
    return {QueryMode::kFirstContact, tolerance};
  }
  static CollisionRequest allContacts(double tolerance = kDefaultTolerance) {
    return {QueryMode::kAllContacts, tolerance};
  }
  static CollisionRequest distance() { return {QueryMode::kDistance, kDefaultTolerance}; }
};

struct Contact {
  int body_a = -1;  // index into a's bodies
  int body_b = -1;
  Vec3 point_a = Vec3::Zero();  // on a's body (world frame)
  Vec3 point_b = Vec3::Zero();  // on b's body
  Vec3 normal = Vec3::Zero();   // unit, from a towards b; zero when unknown
  double depth = 0;             // penetration depth, metres (0 if touching or not computed)
  bool has_points = false;      // false when only the pair is known
};

struct CollisionResult {
  bool collides = false;
  std::vector<Contact> contacts;  // kFirstContact: at most one
  // kDistance: smallest distance (0 in contact; negative = penetration, only
  // with request.penetration); +inf for an empty volume.
  double distance = std::numeric_limits<double>::infinity();
  int body_a = -1;  // kDistance: the closest pair
  int body_b = -1;
  Vec3 nearest_a = Vec3::Zero();  // kDistance: closest points (world frame)
  Vec3 nearest_b = Vec3::Zero();
  std::size_t narrow_tests = 0;  // body pairs given to GJK (for statistics)

  // Resets every field; keeps the contacts' storage for reuse.
  void clear() {
    collides = false;
    contacts.clear();
    distance = std::numeric_limits<double>::infinity();
    body_a = body_b = -1;
    nearest_a = nearest_b = Vec3::Zero();
    narrow_tests = 0;
  }
};

// The query. Returns result.collides. `result` is cleared first.
// Throws kvp::ValidationError on a negative or non-finite tolerance.
bool collide(const CollisionVolume& a, const Pose& pose_a, const CollisionVolume& b, const Pose& pose_b,
             const CollisionRequest& request, CollisionResult& result);

// Shorthands. Both build temporary volumes when given sets: prepare a
// CollisionVolume once when a set is queried more than once.
bool collides(const CollisionVolume& a, const Pose& pose_a, const CollisionVolume& b, const Pose& pose_b,
              double tolerance = kDefaultTolerance);
double distance(const CollisionVolume& a, const Pose& pose_a, const CollisionVolume& b, const Pose& pose_b);
bool collides(const geometry::ConvexSet& a, const Pose& pose_a, const geometry::ConvexSet& b, const Pose& pose_b,
              double tolerance = kDefaultTolerance);

}  // namespace kvp::collision
