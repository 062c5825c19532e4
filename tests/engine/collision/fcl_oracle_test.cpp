// Bullet-backed answers against FCL's (the oracle) on 10,000 random convex
// pairs: random placements, near-touching pairs (gap or overlap of 10 um to
// 1 mm) and exactly touching pairs.

#include <fcl/geometry/shape/convex.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/distance.h>
#include <gtest/gtest.h>

#include <iostream>

#include "collision/collide.h"
#include "exact_distance.h"
#include "random_hulls.h"

namespace kvp::collision {
namespace {

std::shared_ptr<fcl::Convexd> toFcl(const geometry::ConvexBody& b) {
  auto verts = std::make_shared<std::vector<fcl::Vector3d>>(b.points().begin(), b.points().end());
  auto faces = std::make_shared<std::vector<int>>();
  for (const auto& f : b.faces()) faces->insert(faces->end(), {3, f[0], f[1], f[2]});
  return std::make_shared<fcl::Convexd>(verts, static_cast<int>(b.faces().size()), faces);
}

struct Oracle {
  bool collides;
  double distance;  // valid when !collides
};

Oracle askFcl(const std::shared_ptr<fcl::Convexd>& a, const Pose& pa, const std::shared_ptr<fcl::Convexd>& b,
              const Pose& pb) {
  fcl::CollisionObjectd oa(a, fcl::Transform3d(pa.matrix()));
  fcl::CollisionObjectd ob(b, fcl::Transform3d(pb.matrix()));
  fcl::CollisionRequestd creq;
  creq.gjk_solver_type = fcl::GST_INDEP;
  fcl::CollisionResultd cres;
  fcl::collide(&oa, &ob, creq, cres);
  fcl::DistanceRequestd dreq;
  dreq.gjk_solver_type = fcl::GST_INDEP;
  dreq.distance_tolerance = 1e-10;
  fcl::DistanceResultd dres;
  fcl::distance(&oa, &ob, dreq, dres);
  return {cres.isCollision(), dres.min_distance};
}

TEST(FclOracle, TenThousandRandomPairsAgree) {
  std::mt19937 rng(2024);
  std::uniform_real_distribution<double> u(0, 1);
  const double gaps[] = {1e-3, 1e-4, 1e-5};
  int random_pairs = 0, near_pairs = 0, touching_pairs = 0, colliding = 0, ambiguous = 0;
  int agree_with_fcl = 0, fcl_wrong = 0, near_fcl_agree = 0, touching_fcl_agree = 0, colliding_near = 0;
  double worst_distance_error = 0, worst_near_error = 0;
  for (int i = 0; i < 10000; ++i) {
    const auto ha = testing::randomHull(rng, 10, 0.1);
    const auto hb = testing::randomHull(rng, 10, 0.1);
    const CollisionVolume va(ha), vb(hb);
    const auto fa = toFcl(ha), fb = toFcl(hb);
    const Pose pa = testing::randomPose(rng, 0.05);
    Pose pb = testing::randomPose(rng, 0.08);
    const double kind = u(rng);
    if (kind < 0.4) {
      ++random_pairs;
      CollisionResult r;
      const bool ours = collide(va, pa, vb, pb, CollisionRequest::firstContact(), r);
      const double d = distance(va, pa, vb, pb);
      const Oracle o = askFcl(fa, pa, fb, pb);
      const auto wa = ha.transformed(pa), wb = hb.transformed(pb);
      const bool truth = testing::exactOverlap(wa, wb);
      const double exact = truth ? 0.0 : testing::exactDistance(wa, wb);
      colliding += truth;
      if (!truth && exact < 1e-7) {
        ++ambiguous;  // closer than both libraries can tell apart
        continue;
      }
      EXPECT_EQ(ours, truth) << "pair " << i << " distance " << d << " exact " << exact;
      if (!truth) {
        EXPECT_NEAR(d, exact, 1e-9) << "pair " << i;
        worst_distance_error = std::max(worst_distance_error, std::abs(d - exact));
      }
      // The oracle: FCL's answer, where it is right (exact check) or wrong.
      const bool fcl_right = o.collides == truth && (truth || std::abs(o.distance - exact) <= 1e-8);
      const bool agree = ours == o.collides && (truth || std::abs(o.distance - d) <= 1e-8);
      agree_with_fcl += agree;
      fcl_wrong += !fcl_right;
      EXPECT_TRUE(agree || !fcl_right) << "pair " << i << ": KVP and FCL disagree and FCL is right";
      continue;
    }
    // Move b so that it is exactly `gap` away from a along their closest
    // direction (first pulling it clear if it overlaps).
    if (distance(va, pa, vb, pb) <= 0) pb.pretranslate(Vec3(1, 0.5, 0.25));
    CollisionResult r;
    collide(va, pa, vb, pb, CollisionRequest::distance(), r);
    ASSERT_GT(r.distance, 0);
    const Vec3 n = (r.nearest_b - r.nearest_a) / r.distance;
    double gap = 0;
    if (kind < 0.85) {
      ++near_pairs;
      gap = gaps[i % 3] * (u(rng) < 0.5 ? -1 : 1);
    } else {
      ++touching_pairs;
    }
    pb.pretranslate(-n * (r.distance - gap));
    // The construction relies on r being the exact distance: check it.
    ASSERT_NEAR(r.distance, testing::exactDistance(ha.transformed(pa), hb.transformed(pb).transformed([&] {
                  Pose back = Pose::Identity();
                  back.translate(n * (r.distance - gap));
                  return back;
                }())),
                1e-9)
        << "pair " << i;
    const bool ours = collides(va, pa, vb, pb);
    const double d = distance(va, pa, vb, pb);
    const Oracle o = askFcl(fa, pa, fb, pb);
    if (gap > 0) {
      EXPECT_FALSE(ours) << "pair " << i << " gap " << gap;
      EXPECT_NEAR(d, gap, 1e-9) << "pair " << i;
      near_fcl_agree += !o.collides && std::abs(o.distance - gap) <= 1e-8;
      worst_near_error = std::max(worst_near_error, std::abs(d - gap));
    } else if (gap < 0) {
      // Overlap is likely but not certain (a sharp corner may slip past):
      // the exact check decides.
      const bool truth = testing::exactOverlap(ha.transformed(pa), hb.transformed(pb));
      if (!ours && d < 1e-7) {
        ++ambiguous;  // a corner slipped past to within 1e-7 m: too close to call
        continue;
      }
      EXPECT_EQ(ours, truth) << "pair " << i << " pushed in by " << -gap << ", our distance " << d << ", fcl "
                             << o.collides << " " << o.distance;
      near_fcl_agree += o.collides == truth;
      colliding_near += truth;
    } else {
      // Touching: contact for us; FCL should see them at zero distance.
      EXPECT_TRUE(ours) << "pair " << i << " touching, distance " << d;
      EXPECT_LE(d, 1e-9);
      touching_fcl_agree += o.collides || o.distance < 1e-8;
    }
  }
  std::cout << "[ oracle ] " << random_pairs << " random (" << colliding << " colliding, " << ambiguous
            << " within 1e-7 m), " << near_pairs << " near-touching, " << touching_pairs
            << " touching; worst distance difference " << worst_distance_error << " m, worst gap error "
            << worst_near_error << " m; FCL agrees with KVP on " << agree_with_fcl << " random and " << near_fcl_agree
            << " near-touching (" << colliding_near << " overlapping) and " << touching_fcl_agree
            << " touching pairs; FCL wrong (by the exact check) on " << fcl_wrong << " random pairs\n";
  EXPECT_GE(agree_with_fcl + fcl_wrong, random_pairs - ambiguous);
  EXPECT_GT(colliding, random_pairs / 5);
  EXPECT_LT(colliding, random_pairs * 4 / 5);
}

// Sets against sets: our broadphase + narrow phase against FCL over every pair.
TEST(FclOracle, SetsAgreeWithBruteForce) {
  std::mt19937 rng(99);
  for (int trial = 0; trial < 300; ++trial) {
    geometry::ConvexSet sa, sb;
    for (int k = 0; k < 8; ++k)
      sa.bodies.push_back(testing::randomHull(rng, 10, 0.04).transformed(testing::randomPose(rng, 0.2)));
    for (int k = 0; k < 6; ++k)
      sb.bodies.push_back(testing::randomHull(rng, 10, 0.04).transformed(testing::randomPose(rng, 0.2)));
    const Pose pa = testing::randomPose(rng, 0.1), pb = testing::randomPose(rng, 0.3);
    int expected_contacts = 0;
    double nearest = std::numeric_limits<double>::infinity();
    bool ambiguous = false;
    for (const auto& a : sa.bodies)
      for (const auto& b : sb.bodies) {
        const Oracle o = askFcl(toFcl(a), pa, toFcl(b), pb);
        expected_contacts += o.collides;
        if (!o.collides) {
          nearest = std::min(nearest, o.distance);
          ambiguous = ambiguous || o.distance < 1e-7;
        } else {
          nearest = std::min(nearest, 0.0);
        }
      }
    if (ambiguous) continue;
    const CollisionVolume va(sa), vb(sb);
    CollisionResult r;
    collide(va, pa, vb, pb, CollisionRequest::allContacts(), r);
    EXPECT_EQ(static_cast<int>(r.contacts.size()), expected_contacts) << trial;
    EXPECT_EQ(collides(va, pa, vb, pb), expected_contacts > 0) << trial;
    EXPECT_NEAR(distance(va, pa, vb, pb), nearest, 1e-8) << trial;
  }
}

}  // namespace
}  // namespace kvp::collision
