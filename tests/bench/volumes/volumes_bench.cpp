// Volumes benchmark: prints a table (see README.md). Wall-clock medians over
// repeated batches; nothing is asserted.

#include <fcl/geometry/shape/convex.h>
#include <fcl/narrowphase/collision.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "collision/collide.h"
#include "collision/pair_cache.h"
#include "collision/world.h"
#include "geometry/decompose.h"
#include "geometry/volume_cache.h"
#include "random_hulls.h"

using namespace kvp;
using collision::CollisionRequest;
using collision::CollisionResult;
using collision::CollisionVolume;
using geometry::Pose;
using geometry::Vec3;
using Clock = std::chrono::steady_clock;

namespace {

double seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

template <class F>
std::vector<double> perQuery(int batches, int per_batch, F&& f) {
  std::vector<double> out;
  for (int b = 0; b < batches; ++b) {
    const auto t0 = Clock::now();
    for (int i = 0; i < per_batch; ++i) f(i);
    out.push_back(seconds(t0, Clock::now()) / per_batch);
  }
  std::sort(out.begin(), out.end());
  return out;
}

double median(const std::vector<double>& v) { return v[v.size() / 2]; }

std::shared_ptr<fcl::Convexd> toFcl(const geometry::ConvexBody& b) {
  auto verts = std::make_shared<std::vector<fcl::Vector3d>>(b.points().begin(), b.points().end());
  auto faces = std::make_shared<std::vector<int>>();
  for (const auto& f : b.faces()) faces->insert(faces->end(), {3, f[0], f[1], f[2]});
  return std::make_shared<fcl::Convexd>(verts, static_cast<int>(b.faces().size()), faces);
}

// A swept-volume-like set: `n` 10-vertex hulls along an arc.
geometry::ConvexSet sweptSet(std::mt19937& rng, int n, const Vec3& centre, double radius, double phase) {
  geometry::ConvexSet s;
  for (int i = 0; i < n; ++i) {
    const double a = phase + 1.5 * i / n;
    Pose p = Pose::Identity();
    p.translate(centre + radius * Vec3(std::cos(a), std::sin(a), 0.2 * i / n));
    s.bodies.push_back(collision::testing::randomHull(rng, 10, 0.05).transformed(p));
  }
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  bool quick = false, collision_only = false;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--quick") {
      quick = true;
    } else if (arg == "--collision-only") {
      collision_only = true;
    } else {
      std::fprintf(stderr, "usage: volumes_bench [--quick] [--collision-only]\n");
      return 2;
    }
  }
  const int batches = quick ? 5 : 21;
  std::mt19937 rng(1);
  std::printf("%-58s %12s %12s\n", "case", "median", "p90");
  auto row = [](const std::string& name, const std::vector<double>& v, double unit, const char* u) {
    std::printf("%-58s %9.3f %s %9.3f %s\n", name.c_str(), median(v) * unit, u, v[v.size() * 9 / 10] * unit, u);
  };

  // 1. Pairwise 10-vertex hulls, about half of them in contact.
  const int kPairs = 2000;
  std::vector<CollisionVolume> va, vb;
  std::vector<std::shared_ptr<fcl::Convexd>> fa, fb;
  std::vector<Pose> pa, pb;
  for (int i = 0; i < kPairs; ++i) {
    const auto a = collision::testing::randomHull(rng, 10, 0.1), b = collision::testing::randomHull(rng, 10, 0.1);
    va.emplace_back(a);
    vb.emplace_back(b);
    fa.push_back(toFcl(a));
    fb.push_back(toFcl(b));
    pa.push_back(collision::testing::randomPose(rng, 0.05));
    pb.push_back(collision::testing::randomPose(rng, 0.12));
  }
  int hits = 0;
  for (int i = 0; i < kPairs; ++i) hits += collision::collides(va[i], pa[i], vb[i], pb[i]);
  std::printf("# pairwise: %d pairs of 10-vertex hulls, %d in contact\n", kPairs, hits);
  CollisionResult res;
  row("pair, KVP collide first-contact (Bullet GJK, certified)",
      perQuery(batches, kPairs,
               [&](int i) { collision::collide(va[i], pa[i], vb[i], pb[i], CollisionRequest::firstContact(), res); }),
      1e9, "ns");
  row("pair, KVP collide distance",
      perQuery(batches, kPairs,
               [&](int i) { collision::collide(va[i], pa[i], vb[i], pb[i], CollisionRequest::distance(), res); }),
      1e9, "ns");
  for (auto solver : {fcl::GST_LIBCCD, fcl::GST_INDEP}) {
    std::vector<fcl::CollisionObjectd> oa, ob;
    for (int i = 0; i < kPairs; ++i) {
      oa.emplace_back(fa[i], fcl::Transform3d(pa[i].matrix()));
      ob.emplace_back(fb[i], fcl::Transform3d(pb[i].matrix()));
    }
    fcl::CollisionRequestd req;
    req.gjk_solver_type = solver;
    row(std::string("pair, FCL collide (") + (solver == fcl::GST_LIBCCD ? "libccd" : "indep") + " GJK)",
        perQuery(batches, kPairs,
                 [&](int i) {
                   fcl::CollisionResultd r;
                   fcl::collide(&oa[i], &ob[i], req, r);
                 }),
        1e9, "ns");
  }

  // 2. Set versus set, 40 x 40 hulls.
  struct SetCase {
    const char* name;
    Vec3 centre;
    double radius, phase;
  };
  for (const SetCase& c :
       {SetCase{"crossing (in contact)", Vec3(0, 0.35, 0), 0.5, -0.9},
        SetCase{"near miss (boxes overlap)", Vec3::Zero(), 0.62, 0.0}, SetCase{"apart", Vec3(1, 1.35, 0), 0.5, -0.9}}) {
    const int n = 40, kSets = 50;
    std::vector<CollisionVolume> sa, sb;
    for (int k = 0; k < kSets; ++k) {
      sa.emplace_back(sweptSet(rng, n, Vec3::Zero(), 0.5, 0.0));
      sb.emplace_back(sweptSet(rng, n, c.centre, c.radius, c.phase));
    }
    int in_contact = 0;
    for (int k = 0; k < kSets; ++k) in_contact += collision::collides(sa[k], Pose::Identity(), sb[k], Pose::Identity());
    const std::string tag = std::string("40x40 sets, ") + c.name + " [" + std::to_string(in_contact) + "/" +
                            std::to_string(kSets) + " hit]";
    row(tag + ", first-contact",
        perQuery(batches, kSets,
                 [&](int k) {
                   collision::collide(sa[k], Pose::Identity(), sb[k], Pose::Identity(),
                                      CollisionRequest::firstContact(), res);
                 }),
        1e6, "us");
    row(tag + ", distance",
        perQuery(batches, kSets,
                 [&](int k) {
                   collision::collide(sa[k], Pose::Identity(), sb[k], Pose::Identity(), CollisionRequest::distance(),
                                      res);
                 }),
        1e6, "us");
    if (c.radius == 0.5 && c.centre.norm() < 1) {
      collision::PairCache cache;
      for (int k = 0; k < kSets; ++k) cache.collides(sa[k], sb[k]);
      row("40x40 sets, pair cache hit", perQuery(batches, kSets, [&](int k) { cache.collides(sa[k], sb[k]); }), 1e6,
          "us");
    }
  }

  // Set versus world: a 40-hull set against 200 static objects of 4 hulls.
  {
    collision::CollisionWorld world;
    for (int o = 0; o < 200; ++o) {
      geometry::ConvexSet s;
      for (int k = 0; k < 4; ++k)
        s.bodies.push_back(
            collision::testing::randomHull(rng, 10, 0.05).transformed(collision::testing::randomPose(rng, 0.1)));
      world.add(CollisionVolume(s), collision::testing::randomPose(rng, 1.0));
    }
    std::vector<CollisionVolume> queries;
    std::vector<Pose> poses;
    for (int k = 0; k < 50; ++k) {
      queries.emplace_back(sweptSet(rng, 40, Vec3::Zero(), 0.3, 0.0));
      poses.push_back(collision::testing::randomPose(rng, 1.0));
    }
    collision::WorldResult wr;
    int hit = 0;
    for (int k = 0; k < 50; ++k) hit += world.collide(queries[k], poses[k], CollisionRequest::firstContact(), wr);
    const std::string tag = "40-hull set vs world of 200 objects [" + std::to_string(hit) + "/50 hit]";
    row(tag + ", first-contact",
        perQuery(batches, 50,
                 [&](int k) { world.collide(queries[k], poses[k], CollisionRequest::firstContact(), wr); }),
        1e6, "us");
    row(tag + ", all contacts",
        perQuery(batches, 50, [&](int k) { world.collide(queries[k], poses[k], CollisionRequest::allContacts(), wr); }),
        1e6, "us");
  }

  if (collision_only) return 0;

  // 3. Decomposition.
  const std::string models = std::string(KVP_SHARED_DIR) + "/models/";
  const std::vector<std::string> ur5 = {"base", "shoulder", "upperarm", "forearm", "wrist1", "wrist2", "wrist3"};
  std::vector<std::string> scene;
  for (const auto& l : ur5) scene.push_back(models + "ur5/meshes/collision/" + l + ".stl");
  const std::size_t ur5_count = scene.size();
  scene.push_back(models + "objects/ycb_006_mustard_bottle/006_mustard_bottle_textured.obj");
  scene.push_back(models + "objects/tri_evo_bowl/evo_bowl_col.obj");
  scene.push_back(models + "objects/tri_plate_8in/plate_8in_col.obj");
  const auto dir = std::filesystem::temp_directory_path() / ("kvp_volumes_bench_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::printf("# decomposition (default parameters: %d hulls max, %d vertices a hull), cold = empty cache folder\n",
              geometry::DecomposeParams{}.max_hulls, geometry::DecomposeParams{}.max_vertices);
  std::printf("%-40s %6s %6s %7s %9s %9s\n", "mesh", "tris", "hulls", "ratio", "cold ms", "warm ms");
  double cold_ur5 = 0, warm_ur5 = 0, cold_all = 0, warm_all = 0;
  {
    geometry::VolumeCache cache(dir.string());
    std::vector<double> cold(scene.size());
    std::vector<geometry::Decomposition> ds(scene.size());
    for (std::size_t i = 0; i < scene.size(); ++i) {
      const auto t0 = Clock::now();
      ds[i] = cache.decomposeFile(scene[i]);
      cold[i] = seconds(t0, Clock::now());
    }
    // Warm: a new cache object over the same folder (as a restarted server).
    geometry::VolumeCache again(dir.string());
    for (std::size_t i = 0; i < scene.size(); ++i) {
      const auto t0 = Clock::now();
      const auto w = again.decomposeFile(scene[i]);
      const double warm = seconds(t0, Clock::now());
      const auto& r = ds[i].report;
      std::printf("%-40s %6zu %6zu %7.2f %9.1f %9.2f\n", std::filesystem::path(scene[i]).filename().c_str(),
                  r.input_triangles, r.hull_count, r.volumeRatio(), cold[i] * 1e3, warm * 1e3);
      (i < ur5_count ? cold_ur5 : cold_all) += cold[i];
      (i < ur5_count ? warm_ur5 : warm_all) += warm;
      if (!w.report.from_cache) std::printf("  (warm lookup missed the cache!)\n");
    }
  }
  std::printf("%-40s %6s %6s %7s %9.1f %9.2f\n", "UR5, all 7 links", "", "", "", cold_ur5 * 1e3, warm_ur5 * 1e3);
  std::printf("%-40s %6s %6s %7s %9.1f %9.2f\n", "scene: UR5 + bottle + bowl + plate", "", "", "",
              (cold_ur5 + cold_all) * 1e3, (warm_ur5 + warm_all) * 1e3);
  std::filesystem::remove_all(dir);
  return 0;
}
