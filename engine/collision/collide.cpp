// Set-versus-set queries: each body of b, boxed in a's frame, walks a's
// bounding-volume tree; overlapping leaves go to Bullet's GJK
// (btGjkEpaSolver2::Distance, EPA only when depth is asked for). First-contact
// queries stop at the first pair in contact; distance queries prune nodes
// whose box is farther than the best distance so far.

#include <algorithm>
#include <atomic>
#include <cmath>
#include <sstream>
#include <string>

#include "collision/bullet_detail.h"
#include "core/error.h"

namespace kvp::collision {
namespace {

std::atomic<VolumeId> next_auto_id{kFirstAutoId};

std::shared_ptr<const CollisionVolume::Impl> prepare(const geometry::ConvexSet& set, VolumeId id,
                                                     CollisionVolume::Faces faces = CollisionVolume::Faces::kPrepare) {
  auto impl = std::make_shared<CollisionVolume::Impl>();
  impl->id = id == kAutoId ? next_auto_id.fetch_add(1, std::memory_order_relaxed) : id;
  impl->set = set;
  // Faces now (support-only bodies compute them lazily), so that queries on
  // several threads only ever read them.
  if (faces == CollisionVolume::Faces::kPrepare) {
    for (const auto& body : impl->set.bodies) (void)body.faces();
  }
  impl->shapes.reserve(set.bodies.size());
  for (std::size_t i = 0; i < set.bodies.size(); ++i) {
    const auto& pts = set.bodies[i].points();
    if (pts.empty()) throw ValidationError("collision volume: body " + std::to_string(i) + " has no points");
    // Each point, not only the box: Eigen's min/max would pass over a NaN.
    geometry::Aabb points_box;
    for (const auto& p : pts) {
      if (!p.allFinite()) {
        throw ValidationError("collision volume: body " + std::to_string(i) + " has a non-finite point");
      }
      points_box.extend(p);
    }
    detail::checkBox(points_box, "collision volume: body " + std::to_string(i));
    static_assert(sizeof(Vec3) == 3 * sizeof(btScalar), "Bullet must be the double-precision build");
    auto shape = std::make_unique<btConvexHullShape>(pts.front().data(), static_cast<int>(pts.size()),
                                                     static_cast<int>(sizeof(Vec3)));
    shape->setMargin(0);
    impl->shapes.push_back(std::move(shape));
    const geometry::Aabb& box = set.bodies[i].aabb();
    impl->boxes.push_back(box);
    impl->centers.push_back((box.min + box.max) / 2);
    impl->aabb.extend(box);
    const btDbvtVolume vol = btDbvtVolume::FromMM(detail::toBt(box.min), detail::toBt(box.max));
    impl->tree.insert(vol, reinterpret_cast<void*>(static_cast<std::intptr_t>(i)));
  }
  impl->tree.optimizeTopDown();
  return impl;
}

// One pair's outcome into a collide() result.
bool addPair(detail::QueryWalk& query, const detail::PairOutcome& o, int body_a, int body_b, CollisionResult& result) {
  return query.add(
      o, body_a, body_b, result, [] {},
      [&](double d) {
        result.distance = d;
        result.body_a = body_a;
        result.body_b = body_b;
        result.nearest_a = o.point_a;
        result.nearest_b = o.point_b;
      });
}

}  // namespace

void detail::checkBox(const geometry::Aabb& box, const std::string& what) {
  const double bound = geometry::kMaxAbsCoordinate;
  const bool inside = (box.min.array().abs() <= bound).all() && (box.max.array().abs() <= bound).all();
  if (inside) return;
  std::ostringstream msg;
  msg << what << " reaches beyond the coordinate bound (|x|, |y|, |z| <= " << bound << " m): its box is ["
      << box.min.transpose() << "] to [" << box.max.transpose() << "]";
  throw ValidationError(msg.str());
}

void detail::checkRequest(const CollisionRequest& request) {
  if (!(request.tolerance >= 0) || !std::isfinite(request.tolerance)) {
    std::ostringstream msg;
    msg << "collision request: tolerance must be a finite number >= 0, got " << request.tolerance;
    throw ValidationError(msg.str());
  }
}

CollisionVolume::CollisionVolume() : impl_(prepare({}, kAutoId)) {}
CollisionVolume::CollisionVolume(const geometry::ConvexSet& set, VolumeId id, Faces faces)
    : impl_(prepare(set, id, faces)) {}
CollisionVolume::CollisionVolume(const geometry::ConvexBody& body, VolumeId id)
    : impl_(prepare(geometry::ConvexSet{{body}}, id)) {}

VolumeId CollisionVolume::id() const { return impl_->id; }
std::size_t CollisionVolume::size() const { return impl_->shapes.size(); }
const geometry::Aabb& CollisionVolume::aabb() const { return impl_->aabb; }
const geometry::ConvexSet& CollisionVolume::set() const { return impl_->set; }

bool collide(const CollisionVolume& a, const Pose& pose_a, const CollisionVolume& b, const Pose& pose_b,
             const CollisionRequest& request, CollisionResult& result) {
  detail::checkRequest(request);
  result.clear();
  const auto& A = a.impl();
  const auto& B = b.impl();
  if (A.shapes.empty() || B.shapes.empty()) return false;

  // b's boxes in a's frame.
  const Pose b_in_a = pose_a.inverse() * pose_b;
  const double tol = request.tolerance;
  const geometry::Aabb b_all = detail::transformBox(B.aabb, b_in_a);
  const bool distance_mode = request.mode == QueryMode::kDistance;
  if (!distance_mode) {
    geometry::Aabb grown = A.aabb;
    grown.min.array() -= tol;
    grown.max.array() += tol;
    if (!grown.overlaps(b_all)) return false;
  }
  const btTransform ta = detail::toBt(pose_a);
  const btTransform tb = detail::toBt(pose_b);
  const bool want_depth = request.penetration;

  // One body each (the common pair test): no trees, no passes.
  if (A.shapes.size() == 1 && B.shapes.size() == 1) {
    ++result.narrow_tests;
    const detail::PairOutcome o =
        detail::testPair(A.shapes[0].get(), ta, A.set.bodies[0], pose_a, B.shapes[0].get(), tb, B.set.bodies[0], pose_b,
                         detail::toBt(Vec3(pose_b * B.centers[0] - pose_a * A.centers[0])), tol, want_depth);
    detail::QueryWalk query(request);
    addPair(query, o, 0, 0, result);
    return result.collides;
  }

  // Distance without depth: overlap anywhere makes it 0, and a first-contact
  // pass finds that far sooner than the distance walk.
  if (distance_mode && !want_depth) {
    CollisionRequest first = request;
    first.mode = QueryMode::kFirstContact;
    if (collide(a, pose_a, b, pose_b, first, result)) {
      const Contact c = result.contacts.front();
      result.contacts.clear();
      result.distance = 0;
      result.body_a = c.body_a;
      result.body_b = c.body_b;
      result.nearest_a = c.point_a;
      result.nearest_b = c.has_points ? c.point_b : c.point_a;
      return true;
    }
  }
  const std::size_t tests_before = result.narrow_tests;
  result.clear();
  result.narrow_tests = tests_before;

  // Bodies of b nearest a's box first (distance queries tighten sooner).
  // Per-thread scratch: no allocation per query.
  thread_local std::vector<std::pair<double, std::size_t>> order;
  thread_local std::vector<geometry::Aabb> b_boxes;
  order.resize(B.shapes.size());
  b_boxes.resize(B.shapes.size());
  for (std::size_t j = 0; j < B.shapes.size(); ++j) {
    b_boxes[j] = detail::transformBox(B.boxes[j], b_in_a);
    const Vec3 gap = (b_boxes[j].min - A.aabb.max).cwiseMax(A.aabb.min - b_boxes[j].max).cwiseMax(Vec3::Zero());
    order[j] = {distance_mode ? gap.squaredNorm() : 0.0, j};
  }
  if (distance_mode) std::sort(order.begin(), order.end());

  detail::QueryWalk query(request);
  for (std::size_t oj = 0; oj < order.size() && !query.stopped(); ++oj) {
    const std::size_t j = order[oj].second;
    const Vec3 cj_world = pose_b * B.centers[j];
    query.walk(A.tree.m_root, b_boxes[j], [&](int i) {
      ++result.narrow_tests;
      const auto ai = static_cast<std::size_t>(i);
      const Vec3 ci_world = pose_a * A.centers[ai];
      const detail::PairOutcome o =
          detail::testPair(A.shapes[ai].get(), ta, A.set.bodies[ai], pose_a, B.shapes[j].get(), tb, B.set.bodies[j],
                           pose_b, detail::toBt(Vec3(cj_world - ci_world)), tol, want_depth, distance_mode);
      return addPair(query, o, i, static_cast<int>(j), result);
    });
  }
  if (distance_mode && result.body_a < 0) result.distance = std::numeric_limits<double>::infinity();
  return result.collides;
}

bool collides(const CollisionVolume& a, const Pose& pose_a, const CollisionVolume& b, const Pose& pose_b,
              double tolerance) {
  CollisionResult r;
  return collide(a, pose_a, b, pose_b, CollisionRequest::firstContact(tolerance), r);
}

double distance(const CollisionVolume& a, const Pose& pose_a, const CollisionVolume& b, const Pose& pose_b) {
  CollisionResult r;
  collide(a, pose_a, b, pose_b, CollisionRequest::distance(), r);
  return r.distance;
}

bool collides(const geometry::ConvexSet& a, const Pose& pose_a, const geometry::ConvexSet& b, const Pose& pose_b,
              double tolerance) {
  return collides(CollisionVolume(a), pose_a, CollisionVolume(b), pose_b, tolerance);
}

}  // namespace kvp::collision
