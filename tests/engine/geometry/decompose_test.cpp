#include "geometry/decompose.h"

#include <gtest/gtest.h>

#include <iostream>
#include <random>

#include "core/error.h"
#include "test_meshes.h"

namespace kvp::geometry {
namespace {

// What every decomposition must satisfy: the hulls cover every mesh vertex
// and every triangle (its centroid and edge midpoints), respect the limits,
// and overshoot the mesh volume by at most `max_ratio`.
void expectGoodDecomposition(const TriangleMesh& mesh, const Decomposition& d, const DecomposeParams& p,
                             double max_ratio, const std::string& what) {
  const auto& r = d.report;
  std::cout << "[ decompose ] " << what << ": " << r.hull_count << " hulls, " << r.vertex_count
            << " vertices, union/mesh " << r.volumeRatio() << ", sum/mesh " << r.hull_volume_sum / r.mesh_volume << ", "
            << r.seconds << " s\n";
  EXPECT_GE(r.hull_count, 1u) << what;
  EXPECT_LE(r.hull_count, static_cast<std::size_t>(p.max_hulls)) << what;
  EXPECT_EQ(r.hull_count, d.volume.bodies.size());
  for (const auto& b : d.volume.bodies) EXPECT_LE(b.points().size(), static_cast<std::size_t>(p.max_vertices)) << what;
  const double diag = (mesh.aabb().max - mesh.aabb().min).norm();
  const double tol = 1e-9 * diag;
  EXPECT_LE(r.max_uncovered, tol) << what;
  // Independent re-check of coverage, including points inside triangles.
  for (const auto& t : mesh.triangles) {
    const Vec3& a = mesh.vertices[t[0]];
    const Vec3& b = mesh.vertices[t[1]];
    const Vec3& c = mesh.vertices[t[2]];
    for (const Vec3& q : {a, b, c, Vec3((a + b + c) / 3), Vec3((a + b) / 2)}) {
      ASSERT_TRUE(d.volume.contains(q, tol)) << what << ": uncovered " << q.transpose();
    }
  }
  EXPECT_GT(r.mesh_volume, 0) << what;
  EXPECT_GE(r.volumeRatio(), 0.9) << what;  // the grid estimate may undercount a little
  EXPECT_LE(r.volumeRatio(), max_ratio) << what;
}

TEST(Decompose, UShapeNeedsSeveralHullsAndCoversTheMesh) {
  const TriangleMesh u = testing::uShape(0.1);
  DecomposeParams p;
  const Decomposition d = decompose(u, p);
  EXPECT_GE(d.report.hull_count, 3u);  // one hull would fill the notch: ratio 9/7
  expectGoodDecomposition(u, d, p, 1.15, "U shape");
  EXPECT_NEAR(d.report.mesh_volume, 7e-3, 1e-12);
}

TEST(Decompose, TorusCoversTheMeshWithBoundedOvershoot) {
  const TriangleMesh t = testing::torus(0.1, 0.03);
  DecomposeParams p;
  const Decomposition d = decompose(t, p);
  EXPECT_GE(d.report.hull_count, 4u);
  expectGoodDecomposition(t, d, p, 1.8, "torus");
}

TEST(Decompose, RealMeshesAreCovered) {
  DecomposeParams p;
  struct Case {
    const char* file;
    double max_ratio;
  };
  // Bounds on union / mesh volume (docs/volumes.md), measured with the
  // default parameters plus a margin: 10 vertices a hull inflate each part;
  // thin-walled dishes (a hull closes over their curved walls) inflate most.
  const Case cases[] = {
      {"ur5/meshes/collision/base.stl", 2.4},
      {"ur5/meshes/collision/shoulder.stl", 2.4},
      {"ur5/meshes/collision/upperarm.stl", 2.4},
      {"ur5/meshes/collision/forearm.stl", 2.4},
      {"ur5/meshes/collision/wrist1.stl", 2.4},
      {"ur5/meshes/collision/wrist2.stl", 2.4},
      {"ur5/meshes/collision/wrist3.stl", 2.4},
      {"yumi/meshes/coarse/body.stl", 2.4},
      {"yumi/meshes/coarse/link_1.stl", 2.4},
      {"yumi/meshes/coarse/link_4.stl", 2.4},
      {"yumi/meshes/coarse/link_7.stl", 2.4},
      {"yumi/meshes/gripper/coarse/finger.stl", 2.4},
      {"objects/ycb_006_mustard_bottle/006_mustard_bottle_textured.obj", 1.9},
      {"objects/tri_evo_bowl/evo_bowl_col.obj", 5.0},
      {"objects/tri_plate_8in/plate_8in_col.obj", 5.0},
  };
  for (const auto& c : cases) {
    const LoadedMesh m = loadMesh(testing::model(c.file));
    const Decomposition d = decompose(m.mesh, p, m.diagnostics);
    expectGoodDecomposition(m.mesh, d, p, c.max_ratio, c.file);
  }
}

TEST(Decompose, ParametersAreValidatedAndLimitsHold) {
  const TriangleMesh t = testing::torus(0.1, 0.03);
  DecomposeParams p;
  p.max_hulls = 3;
  p.max_vertices = 6;
  const Decomposition d = decompose(t, p);
  EXPECT_LE(d.report.hull_count, 3u);
  for (const auto& b : d.volume.bodies) EXPECT_LE(b.points().size(), 6u);
  EXPECT_LE(d.report.max_uncovered, 1e-9);

  auto bad = [&](auto change) {
    DecomposeParams q;
    change(q);
    EXPECT_THROW(decompose(t, q), ValidationError);
  };
  bad([](DecomposeParams& q) { q.concavity = 0; });
  bad([](DecomposeParams& q) { q.max_hulls = 0; });
  bad([](DecomposeParams& q) { q.max_vertices = 3; });
  bad([](DecomposeParams& q) { q.small_cluster = 1; });
  bad([](DecomposeParams& q) { q.compacity_weight = -1; });
  bad([](DecomposeParams& q) { q.max_triangles = 1; });
  EXPECT_THROW(decompose(TriangleMesh{}, DecomposeParams{}), ValidationError);
}

TEST(Decompose, TriangleSoupsAndOpenSurfacesAreCoveredWithoutCrashing) {
  // Non-manifold, self-intersecting, open: HACD must still return, and the
  // hulls must still cover every triangle.
  std::mt19937 rng(13);
  std::uniform_real_distribution<double> u(-0.1, 0.1);
  for (int trial = 0; trial < 5; ++trial) {
    TriangleMesh soup;
    const int n = 20 + 30 * trial;
    for (int i = 0; i < 3 * n; ++i) soup.vertices.emplace_back(u(rng), u(rng), u(rng));
    for (int i = 0; i < n; ++i) soup.triangles.push_back({3 * i, 3 * i + 1, 3 * i + 2});
    // Share some vertices so that HACD's graph has edges.
    for (int i = 1; i < n; i += 2) soup.triangles[i][0] = soup.triangles[i - 1][1];
    const LoadedMesh m = cleanMesh(soup);
    DecomposeParams p;
    const Decomposition d = decompose(m.mesh, p, m.diagnostics);
    EXPECT_GE(d.report.hull_count, 1u);
    EXPECT_LE(d.report.max_uncovered, 1e-9);
    for (const auto& t : m.mesh.triangles) {
      const Vec3 c = (m.mesh.vertices[t[0]] + m.mesh.vertices[t[1]] + m.mesh.vertices[t[2]]) / 3;
      EXPECT_TRUE(d.volume.contains(c, 1e-9)) << trial;
    }
  }
  // A flat open sheet: one flat hull of zero volume, still covering it.
  TriangleMesh sheet;
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 5; ++j) sheet.vertices.emplace_back(0.1 * i, 0.1 * j, 0);
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) {
      sheet.triangles.push_back({i * 5 + j, (i + 1) * 5 + j, (i + 1) * 5 + j + 1});
      sheet.triangles.push_back({i * 5 + j, (i + 1) * 5 + j + 1, i * 5 + j + 1});
    }
  const Decomposition flat = decompose(sheet);
  EXPECT_LE(flat.report.max_uncovered, 1e-9);
  EXPECT_TRUE(flat.volume.contains(Vec3(0.15, 0.15, 0), 1e-9));
  EXPECT_FALSE(flat.volume.contains(Vec3(0.15, 0.15, 0.01), 1e-9));
}

TEST(Decompose, IsDeterministic) {
  const LoadedMesh m = loadMesh(testing::model("ur5/meshes/collision/forearm.stl"));
  const Decomposition a = decompose(m.mesh), b = decompose(m.mesh);
  ASSERT_EQ(a.volume.bodies.size(), b.volume.bodies.size());
  for (std::size_t i = 0; i < a.volume.bodies.size(); ++i)
    EXPECT_EQ(a.volume.bodies[i].points(), b.volume.bodies[i].points());
}

}  // namespace
}  // namespace kvp::geometry
