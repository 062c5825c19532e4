#pragma once
// Private to kvp_collision (includes Bullet): the prepared data behind a
// CollisionVolume, the pair test and the tree walk shared by collide() and
// CollisionWorld. Nothing outside engine/collision/*.cpp may include it.

#include <BulletCollision/BroadphaseCollision/btDbvt.h>
#include <BulletCollision/CollisionShapes/btConvexHullShape.h>
#include <BulletCollision/NarrowPhaseCollision/btGjkEpa2.h>

#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

#include "collision/collide.h"

namespace kvp::collision {

struct CollisionVolume::Impl {
  VolumeId id = 0;
  geometry::ConvexSet set;
  std::vector<std::unique_ptr<btConvexHullShape>> shapes;  // one per body, zero margin
  std::vector<geometry::Aabb> boxes;                       // per body, volume frame
  std::vector<Vec3> centers;                               // per body AABB centre (GJK's first guess)
  geometry::Aabb aabb;
  btDbvt tree;  // leaves carry the body index

  Impl() = default;
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;
};

namespace detail {

inline btVector3 toBt(const Vec3& v) { return btVector3(v.x(), v.y(), v.z()); }
inline Vec3 toEigen(const btVector3& v) { return Vec3(v.x(), v.y(), v.z()); }
inline btTransform toBt(const Pose& p) {
  const auto& r = p.linear();
  btMatrix3x3 m(r(0, 0), r(0, 1), r(0, 2), r(1, 0), r(1, 1), r(1, 2), r(2, 0), r(2, 1), r(2, 2));
  return btTransform(m, toBt(Vec3(p.translation())));
}

inline int leafIndex(const btDbvtNode* n) { return static_cast<int>(reinterpret_cast<std::intptr_t>(n->data)); }

// The box `b` (in frame F) mapped by `t` (F -> G), as an axis-aligned box in G.
inline geometry::Aabb transformBox(const geometry::Aabb& b, const Pose& t) {
  geometry::Aabb out;
  if (b.empty()) return out;
  const Vec3 c = (b.min + b.max) / 2, e = (b.max - b.min) / 2;
  const Vec3 tc = t * c;
  const Vec3 te = t.linear().cwiseAbs() * e;
  out.min = tc - te;
  out.max = tc + te;
  return out;
}

inline bool overlaps(const btDbvtAabbMm& v, const geometry::Aabb& b, double pad) {
  const btVector3& mn = v.Mins();
  const btVector3& mx = v.Maxs();
  return mn.x() <= b.max.x() + pad && b.min.x() - pad <= mx.x() && mn.y() <= b.max.y() + pad &&
         b.min.y() - pad <= mx.y() && mn.z() <= b.max.z() + pad && b.min.z() - pad <= mx.z();
}

// Lower bound of the distance between a tree node's box and `b`.
inline double boxDistance(const btDbvtAabbMm& v, const geometry::Aabb& b) {
  const Vec3 mn = toEigen(v.Mins()), mx = toEigen(v.Maxs());
  const Vec3 gap = (b.min - mx).cwiseMax(mn - b.max).cwiseMax(Vec3::Zero());
  return gap.norm();
}

// Depth-first walk: `enter(volume)` decides whether to open a node, `leaf(index)`
// returns false to stop the walk. Returns false if stopped.
// `key(volume)` orders the two children of a node: the smaller key is
// visited first (distance queries visit the nearer child first).
template <class Enter, class Leaf, class Key>
bool walk(const btDbvtNode* root, Enter&& enter, Leaf&& leaf, Key&& key) {
  if (root == nullptr) return true;
  const btDbvtNode* stack[128];
  int top = 0;
  std::vector<const btDbvtNode*> overflow;  // deeper than 128 (never for sane trees)
  stack[top++] = root;
  while (top > 0 || !overflow.empty()) {
    const btDbvtNode* n;
    if (!overflow.empty()) {
      n = overflow.back();
      overflow.pop_back();
    } else {
      n = stack[--top];
    }
    if (!enter(n->volume)) continue;
    if (n->isleaf()) {
      if (!leaf(leafIndex(n))) return false;
    } else {
      const btDbvtNode* first = n->childs[0];
      const btDbvtNode* second = n->childs[1];
      if (key(second->volume) < key(first->volume)) std::swap(first, second);
      for (const btDbvtNode* c : {second, first}) {  // popped: first, then second
        if (top < 128) {
          stack[top++] = c;
        } else {
          overflow.push_back(c);
        }
      }
    }
  }
  return true;
}

// One pair of bodies: separated by more than `tolerance`, or in contact.
struct PairOutcome {
  bool contact = false;
  bool penetrating = false;  // GJK found the shapes overlapping
  double distance = 0;       // >= 0 when separated; -depth if penetration computed
  Vec3 point_a = Vec3::Zero(), point_b = Vec3::Zero(), normal = Vec3::Zero();
  bool has_points = false;
};

// Brute-force answer for two bodies in the world frame: overlap (an edge of
// one crossing a face of the other, or one containing the other's vertex) or
// the exact distance and its witness points. O(faces^2): the rare fallback
// when GJK's answer cannot be certified.
PairOutcome exactPair(const geometry::ConvexBody& a, const geometry::ConvexBody& b, double tolerance);

// One pair of bodies. GJK (btGjkEpaSolver2::Distance) first; a separated
// answer is certified by the support gap along its normal (a lower bound of
// the distance); an uncertified one is retried from GJK's last direction and
// then, if still uncertified, answered by exactPair. Without need_distance
// (yes/no queries) a separating plane along `guess` with a gap above the
// tolerance answers at once (distance then holds that gap, a lower bound).
PairOutcome testPair(const btConvexShape* sa, const btTransform& ta, const geometry::ConvexBody& ba, const Pose& pa,
                     const btConvexShape* sb, const btTransform& tb, const geometry::ConvexBody& bb, const Pose& pb,
                     const btVector3& guess, double tolerance, bool want_depth, bool need_distance = true);

template <class Enter, class Leaf>
bool walk(const btDbvtNode* root, Enter&& enter, Leaf&& leaf) {
  return walk(root, enter, leaf, [](const btDbvtVolume&) { return 0.0; });
}

}  // namespace detail
}  // namespace kvp::collision
