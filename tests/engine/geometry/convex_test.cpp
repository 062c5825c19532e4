#include "geometry/convex.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/error.h"
#include "geometry/view_cone.h"

namespace kvp::geometry {
namespace {

std::vector<Vec3> randomPoints(std::mt19937& rng, int n, double scale = 1.0) {
  std::uniform_real_distribution<double> u(-scale, scale);
  std::vector<Vec3> pts;
  for (int i = 0; i < n; ++i) pts.emplace_back(u(rng), u(rng), u(rng));
  return pts;
}

// Every input point inside or on; every face has outward orientation (all
// hull vertices on its inner side); faces form a closed surface.
void expectValidHull(const ConvexBody& h, const std::vector<Vec3>& input, double tol) {
  ASSERT_GE(h.points().size(), 4u);
  for (const auto& p : input) EXPECT_TRUE(h.contains(p, tol)) << p.transpose();
  const Vec3 c = h.centroid();
  std::map<std::pair<int, int>, int> edges;
  for (const auto& f : h.faces()) {
    const Vec3& a = h.points()[f[0]];
    const Vec3 n = (h.points()[f[1]] - a).cross(h.points()[f[2]] - a);
    EXPECT_GT(n.dot(a - c), 0) << "face points inward";
    for (const auto& q : h.points()) EXPECT_LE(n.normalized().dot(q - a), tol);
    for (int e = 0; e < 3; ++e) ++edges[{f[e], f[(e + 1) % 3]}];
  }
  // Closed and consistently oriented: each directed edge once, its reverse once.
  for (const auto& [e, n] : edges) {
    EXPECT_EQ(n, 1);
    EXPECT_EQ(edges.count({e.second, e.first}), 1u);
  }
  // Every hull vertex is one of the input points, exactly.
  for (const auto& q : h.points()) {
    bool found = false;
    for (const auto& p : input) found = found || (p == q);
    EXPECT_TRUE(found);
  }
}

TEST(ConvexBody, HullOfRandomPointsContainsThemAndFacesOutward) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 50; ++trial) {
    const auto pts = randomPoints(rng, 5 + trial * 7, 0.5 + trial * 0.1);
    const ConvexBody h = ConvexBody::hull(pts);
    expectValidHull(h, pts, 1e-9);
  }
}

TEST(ConvexBody, HullOfPointsOnASphereKeepsThemAll) {
  std::mt19937 rng(3);
  std::normal_distribution<double> g;
  std::vector<Vec3> pts;
  for (int i = 0; i < 400; ++i) pts.push_back(Vec3(g(rng), g(rng), g(rng)).normalized());
  const ConvexBody h = ConvexBody::hull(pts);
  EXPECT_EQ(h.points().size(), 400u);
  expectValidHull(h, pts, 1e-9);
  EXPECT_LT(h.volume(), 4.0 / 3.0 * M_PI);
  EXPECT_GT(h.volume(), 3.9);
}

TEST(ConvexBody, HullDropsDuplicatesAndInteriorPoints) {
  std::vector<Vec3> pts;
  const ConvexBody box = ConvexBody::box(Vec3(1, 2, 3));
  for (int k = 0; k < 3; ++k)
    for (const auto& p : box.points()) pts.push_back(p);
  pts.emplace_back(0, 0, 0);
  pts.emplace_back(0.1, 0.2, -0.3);
  pts.emplace_back(0.5, 0, 0);  // on a face
  const ConvexBody h = ConvexBody::hull(pts);
  EXPECT_EQ(h.points().size(), 8u);
  EXPECT_NEAR(h.volume(), 6.0, 1e-12);
  expectValidHull(h, pts, 1e-12);
}

TEST(ConvexBody, FlatInputIsRejectedUnlessAllowed) {
  std::vector<Vec3> pts = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}, {0.5, 0.5, 0}};
  EXPECT_THROW(ConvexBody::hull(pts), ValidationError);
  const ConvexBody flat = ConvexBody::hull(pts, true);
  EXPECT_NEAR(flat.volume(), 0.0, 1e-15);
  EXPECT_TRUE(flat.contains(Vec3(0.5, 0.5, 0), 1e-12));
  EXPECT_FALSE(flat.contains(Vec3(0.5, 0.5, 0.01), 1e-6));
  EXPECT_THROW(ConvexBody::hull({}), ValidationError);
  EXPECT_THROW(ConvexBody::hull({Vec3(0, 0, NAN), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)}), ValidationError);
}

TEST(ConvexBody, BoxVolumeCentroidAndTransform) {
  const ConvexBody b = ConvexBody::box(Vec3(0.2, 0.4, 0.6));
  EXPECT_NEAR(b.volume(), 0.048, 1e-15);
  EXPECT_LT(b.centroid().norm(), 1e-15);
  expectValidHull(b, b.points(), 1e-12);
  Pose pose = Pose::Identity();
  pose.translate(Vec3(1, 2, 3));
  pose.rotate(Eigen::AngleAxisd(0.7, Vec3(1, 1, 0).normalized()));
  const ConvexBody t = b.transformed(pose);
  EXPECT_NEAR(t.volume(), 0.048, 1e-12);
  EXPECT_LT((t.centroid() - Vec3(1, 2, 3)).norm(), 1e-12);
  EXPECT_TRUE(t.contains(Vec3(1, 2, 3)));
  EXPECT_FALSE(b.contains(Vec3(0.11, 0, 0)));
  EXPECT_TRUE(b.contains(Vec3(0.1, 0.2, 0.3)));
  EXPECT_NEAR(b.distance(Vec3(0.3, 0, 0)), 0.2, 1e-12);
  EXPECT_NEAR(b.distance(Vec3(0.4, 0.5, 0.3)), std::hypot(0.3, 0.3), 1e-12);
  EXPECT_EQ(b.distance(Vec3(0.05, 0, 0)), 0.0);
  EXPECT_THROW(ConvexBody::box(Vec3(1, 0, 1)), ValidationError);
}

TEST(ConvexBody, PrimitivesContainTheTrueShapeWithinTheirTolerance) {
  const double r = 0.05, len = 0.2;
  const int n = 16;
  const ConvexBody cyl = ConvexBody::cylinder(r, len, n);
  EXPECT_EQ(cyl.points().size(), 2u * n);
  // Every point of the true cylinder is inside; corners at r / cos(pi / n).
  for (int i = 0; i < 360; ++i) {
    const double a = i * M_PI / 180;
    for (double z : {-len / 2, 0.0, len / 2})
      EXPECT_TRUE(cyl.contains(Vec3(r * std::cos(a), r * std::sin(a), z), 1e-12));
  }
  for (const auto& p : cyl.points()) EXPECT_NEAR(p.head<2>().norm(), r / std::cos(M_PI / n), 1e-12);
  const double true_cyl = M_PI * r * r * len;
  EXPECT_GT(cyl.volume(), true_cyl);
  EXPECT_LT(cyl.volume(), true_cyl * 1.03);

  for (int sub = 0; sub <= 2; ++sub) {
    const ConvexBody s = ConvexBody::sphere(r, sub);
    std::mt19937 rng(sub);
    std::normal_distribution<double> g;
    for (int i = 0; i < 500; ++i) EXPECT_TRUE(s.contains(r * Vec3(g(rng), g(rng), g(rng)).normalized(), 1e-12));
    const double true_sphere = 4.0 / 3.0 * M_PI * r * r * r;
    EXPECT_GT(s.volume(), true_sphere);
    // Overshoot bounds (docs/volumes.md): 0 -> < 70%, 1 -> < 15%, 2 -> < 4%.
    const double bound[] = {1.7, 1.15, 1.04};
    EXPECT_LT(s.volume(), true_sphere * bound[sub]) << sub;
  }
  EXPECT_THROW(ConvexBody::cylinder(-1, 1), ValidationError);
  EXPECT_THROW(ConvexBody::cylinder(1, 1, 2), ValidationError);
  EXPECT_THROW(ConvexBody::sphere(0), ValidationError);
}

TEST(ConvexBody, SupportOnlyBodiesComputeFacesOnDemand) {
  std::mt19937 rng(11);
  const auto pts = randomPoints(rng, 60);
  const ConvexBody s = ConvexBody::supportOnly(pts);
  EXPECT_FALSE(s.hasFaces());
  EXPECT_EQ(s.points().size(), 60u);
  const ConvexBody h = ConvexBody::hull(pts);
  EXPECT_NEAR(s.volume(), h.volume(), 1e-12);
  EXPECT_TRUE(s.hasFaces());
  for (const auto& p : pts) EXPECT_TRUE(s.contains(p));
  const Vec3 d(0.3, -1, 0.2);
  EXPECT_NEAR(s.support(d).dot(d), h.support(d).dot(d), 1e-15);
}

TEST(ConvexBody, SimplifiedHullHasAtMostNVerticesAndContainsTheOriginal) {
  std::mt19937 rng(5);
  std::normal_distribution<double> g;
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<Vec3> pts;
    const Vec3 scale(1 + trial % 3, 0.5 + 0.1 * trial, 0.3);
    for (int i = 0; i < 200; ++i) pts.push_back(Vec3(g(rng), g(rng), g(rng)).normalized().cwiseProduct(scale));
    const ConvexBody h = ConvexBody::hull(pts);
    for (int n : {6, 10, 16}) {
      const ConvexBody s = h.simplified(n);
      EXPECT_LE(static_cast<int>(s.points().size()), n);
      for (const auto& p : pts) ASSERT_TRUE(s.contains(p, 1e-9)) << "trial " << trial << " n " << n;
      EXPECT_GE(s.volume(), h.volume() * (1 - 1e-9));
      // Overshoot of an ellipsoid, the hardest case for few vertices.
      if (n == 10) {
        EXPECT_LT(s.volume(), 2.6 * h.volume()) << trial;
      }
      if (n == 16) {
        EXPECT_LT(s.volume(), 2.2 * h.volume()) << trial;
      }
    }
  }
  const ConvexBody box = ConvexBody::box(Vec3(1, 1, 1));
  EXPECT_EQ(box.simplified(8).points().size(), 8u);
  EXPECT_THROW(box.simplified(3), ValidationError);
}

TEST(ViewCone, FrustumContainsWhatTheCameraSees) {
  Pose pose = Pose::Identity();
  pose.translate(Vec3(0, 0, 1));
  pose.rotate(Eigen::AngleAxisd(M_PI, Vec3::UnitX()));  // looking down -z
  const double fx = 60 * M_PI / 180, fy = 45 * M_PI / 180;
  const ConvexBody cone = viewCone(fx, fy, 0.1, 2.0, pose);
  EXPECT_EQ(cone.points().size(), 8u);
  EXPECT_TRUE(cone.contains(Vec3(0, 0, 0)));      // 1 m in front
  EXPECT_FALSE(cone.contains(Vec3(0, 0, 0.95)));  // nearer than near
  EXPECT_FALSE(cone.contains(Vec3(0, 0, -1.5)));  // beyond far
  const double edge = std::tan(fx / 2) * 1.0;
  EXPECT_TRUE(cone.contains(Vec3(edge * 0.99, 0, 0)));
  EXPECT_FALSE(cone.contains(Vec3(edge * 1.01, 0, 0)));
  const double v = (std::pow(2.0, 3) - std::pow(0.1, 3)) / 3 * 4 * std::tan(fx / 2) * std::tan(fy / 2);
  EXPECT_NEAR(cone.volume(), v, 1e-12);
  EXPECT_EQ(viewCone(fx, fy, 0, 1).points().size(), 5u);
  EXPECT_THROW(viewCone(0, fy, 0.1, 1), ValidationError);
  EXPECT_THROW(viewCone(fx, M_PI, 0.1, 1), ValidationError);
  EXPECT_THROW(viewCone(fx, fy, 1, 1), ValidationError);
  EXPECT_THROW(viewCone(fx, fy, -0.1, 1), ValidationError);
}

}  // namespace
}  // namespace kvp::geometry
