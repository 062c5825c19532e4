#include "collision/collide.h"

#include <gtest/gtest.h>

#include <atomic>
#include <thread>

#include "collision/pair_cache.h"
#include "core/error.h"
#include "random_hulls.h"

namespace kvp::collision {
namespace {

using geometry::ConvexBody;
using geometry::ConvexSet;

Pose at(double x, double y = 0, double z = 0) {
  Pose p = Pose::Identity();
  p.translate(Vec3(x, y, z));
  return p;
}

TEST(Collide, BoxesSeparatedTouchingAndOverlapping) {
  const CollisionVolume a(ConvexBody::box(Vec3(1, 1, 1)));
  const CollisionVolume b(ConvexBody::box(Vec3(1, 1, 1)));
  CollisionResult r;
  // 1 mm apart.
  EXPECT_FALSE(collide(a, at(0), b, at(1.001), CollisionRequest::firstContact(), r));
  collide(a, at(0), b, at(1.001), CollisionRequest::distance(), r);
  EXPECT_NEAR(r.distance, 0.001, 1e-12);
  EXPECT_NEAR(r.nearest_a.x(), 0.5, 1e-12);
  EXPECT_NEAR(r.nearest_b.x(), 0.501, 1e-12);
  // Face to face, exactly touching: contact (touching means touching).
  EXPECT_TRUE(collides(a, at(0), b, at(1.0), kDefaultTolerance));
  // Corner to corner.
  EXPECT_TRUE(collides(a, at(0), b, at(1, 1, 1)));
  EXPECT_FALSE(collides(a, at(0), b, at(1, 1, 1.0000001)));
  // A safety margin turns "closer than" into contact.
  EXPECT_TRUE(collides(a, at(0), b, at(1.001), 0.002));
  // Overlap by 1 cm along x: depth and normal with penetration on.
  CollisionRequest req = CollisionRequest::allContacts();
  req.penetration = true;
  ASSERT_TRUE(collide(a, at(0), b, at(0.99, 0.1, 0), req, r));
  ASSERT_EQ(r.contacts.size(), 1u);
  EXPECT_NEAR(r.contacts[0].depth, 0.01, 1e-9);
  EXPECT_NEAR(r.contacts[0].normal.x(), 1.0, 1e-9);
  EXPECT_TRUE(r.contacts[0].has_points);
  req = CollisionRequest::distance();
  req.penetration = true;
  collide(a, at(0), b, at(0.99, 0.1, 0), req, r);
  EXPECT_NEAR(r.distance, -0.01, 1e-9);
  req.penetration = false;
  collide(a, at(0), b, at(0.99, 0.1, 0), req, r);
  EXPECT_EQ(r.distance, 0.0);
  EXPECT_TRUE(r.collides);
}

TEST(Collide, RotatedPosesAreHonoured) {
  const CollisionVolume a(ConvexBody::box(Vec3(2, 0.1, 0.1)));
  const CollisionVolume b(ConvexBody::box(Vec3(0.1, 0.1, 0.1)));
  Pose rot = Pose::Identity();
  rot.rotate(Eigen::AngleAxisd(M_PI / 2, Vec3::UnitZ()));
  // The long box turned along y reaches b at (0, 0.9, 0) but not at (0.9, 0, 0).
  EXPECT_TRUE(collides(a, rot, b, at(0, 0.9)));
  EXPECT_FALSE(collides(a, rot, b, at(0.9, 0)));
  EXPECT_NEAR(distance(a, rot, b, at(0, 1.2)), 0.15, 1e-12);
}

TEST(Collide, SetsUseEveryBody) {
  // An L of two boxes against a small cube in the L's notch: no contact,
  // though the sets' bounding boxes overlap.
  ConvexSet l;
  l.bodies.push_back(ConvexBody::box(Vec3(1, 0.2, 0.2)).transformed(at(0.5, 0.1, 0)));
  l.bodies.push_back(ConvexBody::box(Vec3(0.2, 1, 0.2)).transformed(at(0.1, 0.5, 0)));
  const CollisionVolume L(l);
  const CollisionVolume c(ConvexBody::box(Vec3(0.2, 0.2, 0.2)));
  EXPECT_FALSE(collides(L, Pose::Identity(), c, at(0.6, 0.6)));
  EXPECT_NEAR(distance(L, Pose::Identity(), c, at(0.6, 0.6)), 0.3, 1e-12);
  CollisionResult r;
  CollisionRequest all = CollisionRequest::allContacts();
  EXPECT_TRUE(collide(L, Pose::Identity(), c, at(0.15, 0.15), all, r));
  EXPECT_EQ(r.contacts.size(), 2u);  // both boxes of the L
  EXPECT_TRUE(collide(L, Pose::Identity(), c, at(0.15, 0.15), CollisionRequest::firstContact(), r));
  EXPECT_EQ(r.contacts.size(), 1u);
  all.max_contacts = 1;
  collide(L, Pose::Identity(), c, at(0.15, 0.15), all, r);
  EXPECT_EQ(r.contacts.size(), 1u);
}

TEST(Collide, EmptyVolumesAndBadRequests) {
  const CollisionVolume empty;
  const CollisionVolume a(ConvexBody::box(Vec3(1, 1, 1)));
  EXPECT_FALSE(collides(empty, Pose::Identity(), a, Pose::Identity()));
  EXPECT_EQ(distance(empty, Pose::Identity(), a, Pose::Identity()), std::numeric_limits<double>::infinity());
  CollisionResult r;
  CollisionRequest bad;
  bad.tolerance = -1;
  EXPECT_THROW(collide(a, Pose::Identity(), a, Pose::Identity(), bad, r), ValidationError);
  bad.tolerance = NAN;
  EXPECT_THROW(collide(a, Pose::Identity(), a, Pose::Identity(), bad, r), ValidationError);
  EXPECT_THROW(CollisionVolume(ConvexSet{{ConvexBody()}}), ValidationError);
}

TEST(Collide, IdsAreUniqueUnlessGiven) {
  const CollisionVolume a(ConvexBody::box(Vec3(1, 1, 1)));
  const CollisionVolume b(ConvexBody::box(Vec3(1, 1, 1)));
  EXPECT_NE(a.id(), b.id());
  EXPECT_GE(a.id(), kFirstAutoId);
  EXPECT_EQ(CollisionVolume(ConvexBody::box(Vec3(1, 1, 1)), 42).id(), 42u);
  const CollisionVolume c = a;  // shares the prepared data
  EXPECT_EQ(c.id(), a.id());
}

TEST(PairCache, CountsHitsAndMissesAndAnswersSymmetrically) {
  TimingRegistry timing;
  PairCache cache(&timing);
  const CollisionVolume a(ConvexBody::box(Vec3(1, 1, 1)).transformed(at(0)));
  const CollisionVolume b(ConvexBody::box(Vec3(1, 1, 1)).transformed(at(0.9)));
  const CollisionVolume c(ConvexBody::box(Vec3(1, 1, 1)).transformed(at(3)));
  EXPECT_TRUE(cache.collides(a, b));
  EXPECT_FALSE(cache.collides(a, c));
  EXPECT_EQ(cache.misses(), 2);
  EXPECT_TRUE(cache.collides(b, a));  // same unordered pair: a hit
  EXPECT_FALSE(cache.collides(a, c));
  EXPECT_EQ(cache.hits(), 2);
  EXPECT_EQ(timing.get("collision/pair_cache/hit").count, 2);
  EXPECT_EQ(timing.get("collision/pair_cache/miss").count, 2);
  // Distance answers come back with the sides swapped as asked.
  CollisionResult ac, ca;
  cache.collide(a, c, CollisionRequest::distance(), ac);
  cache.collide(c, a, CollisionRequest::distance(), ca);
  EXPECT_NEAR(ac.distance, 2.0, 1e-12);
  EXPECT_EQ(ac.distance, ca.distance);
  EXPECT_EQ(ac.nearest_a, ca.nearest_b);
  EXPECT_NEAR(ca.nearest_a.x(), 2.5, 1e-12);
  EXPECT_EQ(cache.size(), 3u);
  cache.clear();
  EXPECT_EQ(cache.size(), 0u);
}

TEST(Collide, SupportOnlyBodiesWork) {
  std::mt19937 rng(4);
  const auto hull = testing::randomHull(rng, 12, 0.1);
  // The same body given as points only (interior points included).
  std::vector<Vec3> pts = hull.points();
  pts.push_back(hull.centroid());
  const CollisionVolume a(ConvexBody::supportOnly(pts)), b(hull);
  const CollisionVolume box(ConvexBody::box(Vec3(0.1, 0.1, 0.1)));
  for (double x : {0.0, 0.05, 0.1, 0.2, 0.4}) {
    EXPECT_EQ(collides(a, Pose::Identity(), box, at(x)), collides(b, Pose::Identity(), box, at(x))) << x;
    EXPECT_NEAR(distance(a, Pose::Identity(), box, at(x)), distance(b, Pose::Identity(), box, at(x)), 1e-12) << x;
  }
}

TEST(Collide, ConcurrentQueriesAndCacheAgreeWithSerialOnes) {
  std::mt19937 rng(8);
  std::vector<CollisionVolume> vols;
  for (int i = 0; i < 40; ++i) {
    ConvexSet s;
    for (int k = 0; k < 5; ++k)
      s.bodies.push_back(testing::randomHull(rng, 10, 0.05).transformed(testing::randomPose(rng, 0.3)));
    vols.emplace_back(s);
  }
  std::vector<char> serial(vols.size() * vols.size());
  for (std::size_t i = 0; i < vols.size(); ++i)
    for (std::size_t j = 0; j < vols.size(); ++j)
      serial[i * vols.size() + j] = collides(vols[i], Pose::Identity(), vols[j], Pose::Identity());
  TimingRegistry timing;
  PairCache cache(&timing);
  std::vector<std::thread> threads;
  std::atomic<int> mismatches{0};
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      for (int round = 0; round < 2; ++round)
        for (std::size_t i = 0; i < vols.size(); ++i)
          for (std::size_t j = 0; j < vols.size(); ++j) {
            const bool direct = collides(vols[i], Pose::Identity(), vols[j], Pose::Identity());
            const bool cached = cache.collides(vols[(i + t) % vols.size()], vols[j]);
            if (direct != serial[i * vols.size() + j]) ++mismatches;
            if (cached != serial[((i + t) % vols.size()) * vols.size() + j]) ++mismatches;
          }
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(mismatches.load(), 0);
  EXPECT_EQ(cache.hits() + cache.misses(), 4 * 2 * 40 * 40);
  EXPECT_EQ(timing.get("collision/pair_cache/hit").count, cache.hits());
  EXPECT_GE(cache.misses(), 40 * 41 / 2);  // each unordered pair computed at least once
}

}  // namespace
}  // namespace kvp::collision
