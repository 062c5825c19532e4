#include "collision/world.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "random_hulls.h"

namespace kvp::collision {
namespace {

// The world's answers equal those of collide() against each object in turn.
TEST(CollisionWorld, AgreesWithPairwiseQueries) {
  std::mt19937 rng(21);
  CollisionWorld world;
  std::vector<CollisionVolume> objects;
  for (int i = 0; i < 30; ++i) {
    geometry::ConvexSet set;
    const int bodies = 1 + i % 4;
    for (int k = 0; k < bodies; ++k)
      set.bodies.push_back(testing::randomHull(rng, 10, 0.15).transformed(testing::randomPose(rng, 0.1)));
    objects.emplace_back(set);
    world.add(objects.back(), testing::randomPose(rng, 1.0), "object" + std::to_string(i));
  }
  EXPECT_EQ(world.size(), 30u);
  EXPECT_EQ(world.name(3), "object3");
  int hits = 0;
  for (int q = 0; q < 300; ++q) {
    geometry::ConvexSet set;
    for (int k = 0; k < 5; ++k)
      set.bodies.push_back(testing::randomHull(rng, 10, 0.15).transformed(testing::randomPose(rng, 0.2)));
    const CollisionVolume query(set);
    const Pose pose = testing::randomPose(rng, 1.0);
    std::vector<std::size_t> expected;
    double nearest = std::numeric_limits<double>::infinity();
    for (std::size_t o = 0; o < objects.size(); ++o) {
      if (collides(query, pose, objects[o], world.pose(o))) expected.push_back(o);
      nearest = std::min(nearest, distance(query, pose, objects[o], world.pose(o)));
    }
    WorldResult r;
    world.collide(query, pose, CollisionRequest::allContacts(), r);
    EXPECT_EQ(r.objects, expected);
    EXPECT_EQ(r.collides, !expected.empty());
    world.collide(query, pose, CollisionRequest::firstContact(), r);
    EXPECT_EQ(r.collides, !expected.empty());
    if (r.collides) {
      ASSERT_EQ(r.objects.size(), 1u);
      EXPECT_TRUE(std::find(expected.begin(), expected.end(), r.objects[0]) != expected.end());
    }
    world.collide(query, pose, CollisionRequest::distance(), r);
    EXPECT_NEAR(r.distance, nearest, 1e-12);
    hits += !expected.empty();
  }
  // The scene is dense enough that both outcomes occur often.
  EXPECT_GT(hits, 30);
  EXPECT_LT(hits, 270);
}

TEST(CollisionWorld, RejectsBadInput) {
  CollisionWorld world;
  const CollisionVolume box(geometry::ConvexBody::box(Vec3(1, 1, 1)));
  Pose bad = Pose::Identity();
  bad.translation().x() = NAN;
  EXPECT_THROW(world.add(box, bad), ValidationError);
  world.add(box);
  CollisionResult r;
  EXPECT_THROW(world.collide(box, Pose::Identity(), 5, CollisionRequest{}, r), ValidationError);
  EXPECT_TRUE(world.collide(box, Pose::Identity(), 0, CollisionRequest{}, r));
  WorldResult wr;
  EXPECT_FALSE(CollisionWorld().collide(box, Pose::Identity(), CollisionRequest{}, wr));
}

// A body far out (z = 1e308: its box overflows to infinity) or beyond the
// bound corrupted Bullet's tree (btDbvt::optimizeTopDown: "double free or
// corruption"); it is refused before Bullet sees it, naming the object.
TEST(CollisionWorld, RefusesBodiesBeyondTheCoordinateBound) {
  const CollisionVolume box(geometry::ConvexBody::box(Vec3(1, 1, 1)));
  for (double z : {1e308, -1e308, 2 * geometry::kMaxAbsCoordinate}) {
    SCOPED_TRACE(z);
    CollisionWorld world;
    for (int i = 0; i < 4; ++i) world.add(box, Pose(Eigen::Translation3d(2.0 * i, 0, 0)), "b" + std::to_string(i));
    Pose far = Pose::Identity();
    far.translation().z() = z;
    std::string message = "(nothing thrown)";
    try {
      world.add(box, far, "far_shelf");
    } catch (const ValidationError& e) {
      message = e.message();
    }
    EXPECT_NE(message.find("'far_shelf'"), std::string::npos) << message;
    EXPECT_NE(message.find("beyond"), std::string::npos) << message;
    // The world is as before, and grows (rebalancing its tree) and answers.
    EXPECT_EQ(world.size(), 4u);
    for (int i = 4; i < 9; ++i) world.add(box, Pose(Eigen::Translation3d(2.0 * i, 0, 0)));
    WorldResult r;
    EXPECT_TRUE(world.collide(box, Pose(Eigen::Translation3d(6, 0, 0)), CollisionRequest::allContacts(), r));
  }
  // A volume whose own bodies lie out there is refused when it is made.
  EXPECT_THROW(
      CollisionVolume(geometry::ConvexBody::box(Vec3(1, 1, 1)).transformed(Pose(Eigen::Translation3d(0, 0, 1e308)))),
      ValidationError);
}

}  // namespace
}  // namespace kvp::collision
