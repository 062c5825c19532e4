// CollisionWorld: one btDbvt over every body of every static object, in the
// world frame; a query boxes each body of the dynamic volume in the world
// frame and walks the tree, testing overlapping leaves with GJK.

#include "collision/world.h"

#include "collision/bullet_detail.h"
#include "core/error.h"

namespace kvp::collision {

struct CollisionWorld::Impl {
  struct Object {
    CollisionVolume volume;
    Pose pose;
    btTransform transform;
    std::string name;
  };
  struct Leaf {
    std::size_t object;
    int body;
  };
  std::vector<Object> objects;
  std::vector<Leaf> leaves;
  btDbvt tree;
  geometry::Aabb aabb;
  std::size_t optimized_at = 0;  // leaf count at the last rebuild
};

CollisionWorld::CollisionWorld() : impl_(std::make_unique<Impl>()) {}
CollisionWorld::~CollisionWorld() = default;
CollisionWorld::CollisionWorld(CollisionWorld&&) noexcept = default;
CollisionWorld& CollisionWorld::operator=(CollisionWorld&&) noexcept = default;

std::size_t CollisionWorld::add(const CollisionVolume& volume, const Pose& pose, std::string name) {
  if (!pose.matrix().allFinite()) {
    throw ValidationError("collision world: object '" + name + "' has a non-finite pose");
  }
  // Exact world box of each body (its transformed points), tighter than a
  // transformed local box; all checked before the world changes.
  const auto& set = volume.set();
  std::vector<geometry::Aabb> boxes(set.bodies.size());
  for (std::size_t b = 0; b < set.bodies.size(); ++b) {
    for (const auto& p : set.bodies[b].points()) boxes[b].extend(pose * p);
    detail::checkBox(boxes[b], "collision world: object '" + name + "' (body " + std::to_string(b) + ")");
  }
  auto& w = *impl_;
  const std::size_t index = w.objects.size();
  w.objects.push_back({volume, pose, detail::toBt(pose), std::move(name)});
  for (std::size_t b = 0; b < boxes.size(); ++b) {
    const geometry::Aabb& box = boxes[b];
    w.aabb.extend(box);
    const std::size_t leaf = w.leaves.size();
    w.leaves.push_back({index, static_cast<int>(b)});
    w.tree.insert(btDbvtVolume::FromMM(detail::toBt(box.min), detail::toBt(box.max)),
                  reinterpret_cast<void*>(static_cast<std::intptr_t>(leaf)));
  }
  // Rebalance whenever the tree has doubled since the last rebuild: balanced
  // queries at amortised O(n log n) set-up cost.
  if (w.leaves.size() >= 2 * w.optimized_at) {
    w.tree.optimizeTopDown();
    w.optimized_at = w.leaves.size();
  }
  return index;
}

std::size_t CollisionWorld::size() const { return impl_->objects.size(); }
const std::string& CollisionWorld::name(std::size_t object) const { return impl_->objects.at(object).name; }
const CollisionVolume& CollisionWorld::volume(std::size_t object) const { return impl_->objects.at(object).volume; }
const Pose& CollisionWorld::pose(std::size_t object) const { return impl_->objects.at(object).pose; }
geometry::Aabb CollisionWorld::aabb() const { return impl_->aabb; }

bool CollisionWorld::collide(const CollisionVolume& volume, const Pose& pose, const CollisionRequest& request,
                             WorldResult& result) const {
  detail::checkRequest(request);
  result.clear();
  const auto& w = *impl_;
  const auto& Q = volume.impl();
  if (Q.shapes.empty() || w.leaves.empty()) return false;
  const double tol = request.tolerance;
  const bool distance_mode = request.mode == QueryMode::kDistance;
  const bool want_depth = request.penetration;
  const btTransform tq = detail::toBt(pose);
  std::vector<char> hit(w.objects.size(), 0);
  detail::QueryWalk query(request);

  for (std::size_t j = 0; j < Q.shapes.size() && !query.stopped(); ++j) {
    const Vec3 cq = pose * Q.centers[j];
    query.walk(w.tree.m_root, detail::transformBox(Q.boxes[j], pose), [&](int li) {
      const Impl::Leaf& L = w.leaves[static_cast<std::size_t>(li)];
      const Impl::Object& obj = w.objects[L.object];
      const auto& O = obj.volume.impl();
      const std::size_t b = static_cast<std::size_t>(L.body);
      ++result.narrow_tests;
      const Vec3 co = obj.pose * O.centers[b];
      const detail::PairOutcome o =
          detail::testPair(Q.shapes[j].get(), tq, Q.set.bodies[j], pose, O.shapes[b].get(), obj.transform,
                           O.set.bodies[b], obj.pose, detail::toBt(Vec3(co - cq)), tol, want_depth, distance_mode);
      return query.add(
          o, static_cast<int>(j), L.body, result,
          [&] {
            hit[L.object] = 1;
            // Contacts are kept in the contact modes only; object_of_contact parallels them.
            if (!distance_mode) result.object_of_contact.push_back(L.object);
          },
          [&](double d) {
            result.distance = d;
            result.nearest_object = L.object;
            result.nearest_query = o.point_a;
            result.nearest_object_point = o.point_b;
          });
    });
  }
  for (std::size_t i = 0; i < hit.size(); ++i)
    if (hit[i]) result.objects.push_back(i);
  return result.collides;
}

bool CollisionWorld::collide(const CollisionVolume& volume, const Pose& pose, std::size_t object,
                             const CollisionRequest& request, CollisionResult& result) const {
  if (object >= impl_->objects.size()) {
    throw ValidationError("collision world: no object " + std::to_string(object) + " (world has " +
                          std::to_string(impl_->objects.size()) + ")");
  }
  const auto& obj = impl_->objects[object];
  return kvp::collision::collide(volume, pose, obj.volume, obj.pose, request, result);
}

}  // namespace kvp::collision
