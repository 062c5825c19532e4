#pragma once
// CollisionWorld: the static volumes of a scene (obstacles, furniture, parked
// objects), registered once, in one broadphase tree (btDbvt) over every body
// of every volume in the world frame; dynamic volumes are queried against it.
//
// Build it on one thread (add), then query it from any number of threads:
// queries do not modify the world.

#include <memory>
#include <string>
#include <vector>

#include "collision/collide.h"

namespace kvp::collision {

struct WorldResult {
  bool collides = false;
  // Indices (as returned by add) of the objects in contact, ascending; with
  // kFirstContact, only the first one found.
  std::vector<std::size_t> objects;
  // The pairs in contact (body_a indexes the query volume, body_b the
  // object's volume); object_of_contact[i] is the object of contacts[i].
  std::vector<Contact> contacts;
  std::vector<std::size_t> object_of_contact;
  // kDistance: the smallest distance to any object and which one.
  double distance = std::numeric_limits<double>::infinity();
  std::size_t nearest_object = static_cast<std::size_t>(-1);
  Vec3 nearest_query = Vec3::Zero();
  Vec3 nearest_object_point = Vec3::Zero();
  std::size_t narrow_tests = 0;

  // Resets every field; keeps the vectors' storage for reuse.
  void clear() {
    collides = false;
    objects.clear();
    contacts.clear();
    object_of_contact.clear();
    distance = std::numeric_limits<double>::infinity();
    nearest_object = static_cast<std::size_t>(-1);
    nearest_query = nearest_object_point = Vec3::Zero();
    narrow_tests = 0;
  }
};

class CollisionWorld {
 public:
  CollisionWorld();
  ~CollisionWorld();
  CollisionWorld(CollisionWorld&&) noexcept;
  CollisionWorld& operator=(CollisionWorld&&) noexcept;

  // Registers a static volume at `pose` (world frame); returns its index.
  // Throws kvp::ValidationError on a non-finite pose, or when a body at
  // `pose` reaches beyond |coordinate| <= geometry::kMaxAbsCoordinate (the
  // world is then unchanged).
  std::size_t add(const CollisionVolume& volume, const Pose& pose = Pose::Identity(), std::string name = {});
  std::size_t size() const;
  const std::string& name(std::size_t object) const;
  const CollisionVolume& volume(std::size_t object) const;
  const Pose& pose(std::size_t object) const;
  // Bounding box of everything registered (world frame).
  geometry::Aabb aabb() const;

  // `volume` at `pose` against every object. Returns result.collides.
  bool collide(const CollisionVolume& volume, const Pose& pose, const CollisionRequest& request,
               WorldResult& result) const;
  // Against one object only.
  bool collide(const CollisionVolume& volume, const Pose& pose, std::size_t object, const CollisionRequest& request,
               CollisionResult& result) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace kvp::collision
