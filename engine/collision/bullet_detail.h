#pragma once
// Private to kvp_collision (includes Bullet): the prepared data behind a
// CollisionVolume, the pair test, the tree walk and the way a query folds its
// pair tests into an answer (QueryWalk), shared by collide() and
// CollisionWorld. Nothing outside engine/collision/*.cpp may include it.

#include <BulletCollision/BroadphaseCollision/btDbvt.h>
#include <BulletCollision/CollisionShapes/btConvexHullShape.h>
#include <BulletCollision/NarrowPhaseCollision/btGjkEpa2.h>

#include <cstdint>
#include <limits>
#include <memory>
#include <string>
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

// Throws kvp::ValidationError unless request.tolerance is finite and >= 0.
void checkRequest(const CollisionRequest& request);

// Every box that goes into a btDbvt passes here first: a box with an
// infinite, NaN or absurd coordinate (|c| > geometry::kMaxAbsCoordinate)
// makes btDbvt::optimizeTopDown corrupt the heap. @throws
// kvp::ValidationError "<what> reaches beyond ..." with the box.
void checkBox(const geometry::Aabb& box, const std::string& what);

// One query's walk over bounding-volume trees, the same for collide() and
// CollisionWorld: which nodes to open for a body's box, and how the outcomes
// of the pair tests fold into the answer. kDistance keeps the nearest pair so
// far (an overlap counts as distance 0 without request.penetration, and then
// ends the query: nothing is nearer) and opens only nodes that may hold a
// nearer pair, nearer child first; the contact modes keep every pair in
// contact, up to the first (kFirstContact) or max_contacts, and open the
// nodes within the tolerance.
class QueryWalk {
 public:
  explicit QueryWalk(const CollisionRequest& request)
      : distance_mode_(request.mode == QueryMode::kDistance),
        first_contact_(request.mode == QueryMode::kFirstContact),
        want_depth_(request.penetration),
        tolerance_(request.tolerance),
        max_contacts_(request.max_contacts) {}

  // Walks the tree at `root` for one body boxed by `box` (the tree's frame).
  // `leaf(index)` tests the body against that leaf and returns add(...).
  template <class Leaf>
  void walk(const btDbvtNode* root, const geometry::Aabb& box, Leaf&& leaf) {
    auto enter = [&](const btDbvtVolume& v) {
      if (distance_mode_) return boxDistance(v, box) < best_ || (want_depth_ && overlaps(v, box, 0));
      return overlaps(v, box, tolerance_);
    };
    if (distance_mode_) {
      detail::walk(root, enter, leaf, [&](const btDbvtVolume& v) { return boxDistance(v, box); });
    } else {
      detail::walk(root, enter, leaf);
    }
  }

  // Folds the outcome of bodies (body_a, body_b) into `result` (a
  // CollisionResult or WorldResult: its collides and contacts).
  // `on_contact()` is called for a pair in contact, in either mode (in the
  // contact modes just before its Contact is appended); `on_nearer(d)` for a
  // pair nearer (distance d) than any before it (kDistance). Returns false
  // when the query is to stop.
  template <class Result, class OnContact, class OnNearer>
  bool add(const PairOutcome& o, int body_a, int body_b, Result& result, OnContact&& on_contact, OnNearer&& on_nearer) {
    if (distance_mode_) {
      const double d = o.penetrating && !want_depth_ ? 0.0 : o.distance;
      if (o.contact) {
        result.collides = true;
        on_contact();
      }
      if (d < best_) {
        best_ = d;
        on_nearer(d);
      }
      // Without depth, overlap (distance 0) is the smallest possible answer.
      if (o.penetrating && !want_depth_) return stop();
      return true;
    }
    if (!o.contact) return true;
    result.collides = true;
    on_contact();
    Contact c;
    c.body_a = body_a;
    c.body_b = body_b;
    c.has_points = o.has_points;
    c.point_a = o.point_a;
    c.point_b = o.point_b;
    c.normal = o.normal;
    c.depth = o.distance < 0 ? -o.distance : 0.0;
    result.contacts.push_back(c);
    if (first_contact_ || result.contacts.size() >= max_contacts_) return stop();
    return true;
  }

  bool stopped() const { return stopped_; }

 private:
  bool stop() {
    stopped_ = true;
    return false;
  }

  bool distance_mode_, first_contact_, want_depth_;
  double tolerance_;
  std::size_t max_contacts_;
  double best_ = std::numeric_limits<double>::infinity();  // kDistance: the nearest pair's distance so far
  bool stopped_ = false;
};

}  // namespace detail
}  // namespace kvp::collision
