// Kinematics and motion benchmark: prints a table, asserts nothing.

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "collision/collide.h"
#include "collision/world.h"
#include "kinematics/forward.h"
#include "kinematics/ik.h"
#include "kinematics/link_volume.h"
#include "kinematics/robot_model.h"
#include "motion/planner.h"
#include "motion/swept_volume.h"

using namespace kvp;
using Clock = std::chrono::steady_clock;

namespace {

struct Row {
  std::string name;
  std::vector<double> micros;  // one per run
  std::string note;
};

std::vector<Row> rows;

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}
double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0 : s / static_cast<double>(v.size());
}

// Times `f(i)` for i in [0, runs), each run repeated `inner` times (for
// sub-microsecond calls); records µs per call.
void bench(const std::string& name, int runs, int inner, const std::function<void(int)>& f, std::string note = {}) {
  Row r{name, {}, std::move(note)};
  for (int i = 0; i < runs; ++i) {
    const auto t0 = Clock::now();
    for (int k = 0; k < inner; ++k) f(i);
    r.micros.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count() / inner);
  }
  rows.push_back(std::move(r));
}

Eigen::VectorXd randomIn(const kinematics::Chain& chain, std::mt19937_64& rng) {
  Eigen::VectorXd q(chain.dof());
  for (int i = 0; i < chain.dof(); ++i) {
    const double lo = std::max(chain.lowerLimits()[i], -M_PI), hi = std::min(chain.upperLimits()[i], M_PI);
    q[i] = std::uniform_real_distribution<double>(lo, hi)(rng);
  }
  return q;
}

volatile double sink = 0;

}  // namespace

int main() {
  const std::string shared = KVP_SHARED_DIR;
  kinematics::UrdfOptions uo;
  kinematics::LinkVolumeOptions vo;
  vo.mesh_loader = kinematics::hullMeshLoader();
  uo.volume_builder = kinematics::makeVolumeBuilder(vo);
  const auto ur5 = kinematics::RobotModel::fromUrdfFile(shared + "/models/ur5/ur5_robot.urdf", uo);
  const auto yumi = kinematics::RobotModel::fromUrdfFile(shared + "/models/yumi/yumi.urdf");
  const kinematics::Chain chain(ur5, "base", "tool0");
  const kinematics::Chain yumi_arm(yumi, "yumi_body", "gripper_r_base");
  std::mt19937_64 rng(1);

  // Kinematics.
  const int kPoses = 2000;
  std::vector<Eigen::VectorXd> qs, yqs;
  std::vector<geometry::Pose> targets, ytargets;
  for (int i = 0; i < kPoses; ++i) {
    qs.push_back(randomIn(chain, rng));
    targets.push_back(chain.fk(qs.back()));
    yqs.push_back(randomIn(yumi_arm, rng));
    ytargets.push_back(yumi_arm.fk(yqs.back()));
  }
  bench("FK UR5 chain (base->tool0)", kPoses, 50,
        [&](int i) { sink = sink + chain.fk(qs[static_cast<std::size_t>(i)]).translation().x(); });
  kinematics::RobotData data(yumi);
  Eigen::VectorXd full = yumi.neutralConfiguration();
  bench("FK YuMi whole tree (22 links)", kPoses, 50, [&](int) {
    kinematics::forwardKinematics(yumi, full, data);
    sink = sink + data.link_poses.back().translation().x();
  });
  geometry::Pose p;
  kinematics::Jacobian jac;
  bench("FK + Jacobian UR5", kPoses, 50, [&](int i) {
    chain.fkJacobian(qs[static_cast<std::size_t>(i)], p, jac);
    sink = sink + jac(0, 0);
  });
  const kinematics::UrAnalyticIk closed(chain);
  const kinematics::NumericalIk numerical(chain);
  const kinematics::NumericalIk ynumerical(yumi_arm);
  int n8 = 0;
  bench("closed-form IK UR5, all 8 (solveRaw)", kPoses, 5,
        [&](int i) { n8 += static_cast<int>(closed.solveRaw(targets[static_cast<std::size_t>(i)]).size()); });
  bench("closed-form IK UR5, nearest (solve)", kPoses, 5, [&](int i) {
    sink = sink + closed.solve(targets[static_cast<std::size_t>(i)], Eigen::VectorXd::Zero(6)).q.size();
  });
  int ok = 0, yok = 0;
  bench("numerical IK UR5 (seed 0 config)", kPoses, 1, [&](int i) {
    kinematics::IkOptions o;
    o.seed = static_cast<std::uint64_t>(i);
    ok += numerical.solve(targets[static_cast<std::size_t>(i)], Eigen::VectorXd::Zero(6), o).solved();
  });
  bench("numerical IK YuMi arm 7-DoF (seed 0)", kPoses, 1, [&](int i) {
    kinematics::IkOptions o;
    o.seed = static_cast<std::uint64_t>(i);
    yok += ynumerical.solve(ytargets[static_cast<std::size_t>(i)], Eigen::VectorXd::Zero(7), o).solved();
  });
  char note[128];
  std::snprintf(note, sizeof note, "%.2f solutions/pose", static_cast<double>(n8) / (5.0 * kPoses));
  rows[3].note = note;
  std::snprintf(note, sizeof note, "solved %d/%d", ok, kPoses);
  rows[5].note = note;
  std::snprintf(note, sizeof note, "solved %d/%d", yok, kPoses);
  rows[6].note = note;

  // Swept volume of one arm motion (UR5 with a held bottle): random motions.
  const kinematics::Manipulator arm(ur5, {"ur5", "base_link", "wrist_3_link", geometry::Pose::Identity()});
  geometry::ConvexSet bottle;
  bottle.bodies.push_back(
      geometry::ConvexBody::cylinder(0.035, 0.25).transformed(geometry::Pose(Eigen::Translation3d(0, 0.15, 0))));
  const motion::ArmBody body(ur5, arm, Eigen::VectorXd::Zero(6), bottle);
  const int kMotions = 200;
  std::vector<motion::JointPath> motions;
  const kinematics::Chain& arm_chain = body.chain();
  for (int i = 0; i < kMotions; ++i) {
    // A pick-like motion: every joint moves by up to ±1 rad.
    Eigen::VectorXd a = randomIn(arm_chain, rng);
    Eigen::VectorXd b = a;
    for (int k = 0; k < 6; ++k) b[k] += std::uniform_real_distribution<double>(-1.0, 1.0)(rng);
    b = b.cwiseMax(arm_chain.lowerLimits()).cwiseMin(arm_chain.upperLimits());
    motions.push_back({a, b});
  }
  std::vector<double> sampling, merging, hulls, bodies, margins;
  std::vector<motion::SweptVolume> volumes;
  bench(
      "swept volume, one arm motion (total)", kMotions, 1,
      [&](int i) {
        auto sv = motion::sweptVolume(body, motions[static_cast<std::size_t>(i)]);
        sampling.push_back(sv.stats.sampling_ms * 1e3);
        merging.push_back(sv.stats.merging_ms * 1e3);
        hulls.push_back(sv.stats.hulls_ms * 1e3);
        bodies.push_back(sv.stats.bodies);
        margins.push_back(sv.margin * 1e3);
      },
      "tolerance 10 mm, UR5 + held bottle");
  rows.push_back({"  sampling (FK at samples)", sampling, {}});
  rows.push_back({"  merging (intervals per group)", merging, {}});
  rows.push_back({"  bodies (support-only point sets)", hulls, {}});
  std::snprintf(note, sizeof note, "bodies: median %.0f, mean %.1f; margin mean %.2f mm", median(bodies), mean(bodies),
                mean(margins));
  rows.push_back({"  (bodies per swept volume)", {}, note});
  // The same, keeping every volume (as a cache does): fresh memory each time.
  volumes.reserve(motions.size());
  bench("swept volume, kept (fresh memory)", kMotions, 1,
        [&](int i) { volumes.push_back(motion::sweptVolume(body, motions[static_cast<std::size_t>(i)])); });

  // Swept vs swept (prepared volumes), neighbouring motions.
  std::vector<collision::CollisionVolume> prepared;
  prepared.reserve(volumes.size());
  bench(
      "CollisionVolume from a swept volume", kMotions, 1,
      [&](int i) { prepared.emplace_back(volumes[static_cast<std::size_t>(i)].volume); },
      "collision module: prepares Bullet shapes");
  geometry::Pose shifted = geometry::Pose::Identity();
  shifted.translation() = Eigen::Vector3d(0.9, 0.0, 0.0);  // a second arm 0.9 m away
  int hits = 0;
  bench("swept vs swept collides() (prepared)", kMotions - 1, 1, [&](int i) {
    hits += collision::collides(prepared[static_cast<std::size_t>(i)], geometry::Pose::Identity(),
                                prepared[static_cast<std::size_t>(i + 1)], shifted);
  });
  std::snprintf(note, sizeof note, "%d/%d in contact", hits, kMotions - 1);
  rows.back().note = note;

  // OMPL on a bartender-like query: a UR5 on a bar, bottles standing between
  // the pick and the place configurations.
  collision::CollisionWorld world;
  world.add(collision::CollisionVolume(geometry::ConvexBody::box(Eigen::Vector3d(1.6, 1.6, 0.04))),
            geometry::Pose(Eigen::Translation3d(0, 0, -0.03)), "bar");
  Eigen::VectorXd pick(6), place(6);
  pick << -0.9, -1.0, 1.3, -1.9, -1.57, 0.0;
  place << 0.9, -1.0, 1.3, -1.9, -1.57, 0.0;
  std::vector<geometry::Pose> poses, frames;
  const motion::ArmBody bare(ur5, arm, Eigen::VectorXd::Zero(6));
  bare.partPoses(0.5 * (pick + place), poses, frames);
  for (int k = -1; k <= 1; ++k) {
    // Bottles on the bar, tall enough to stand in the tool's straight-line path.
    const Eigen::Vector3d at = poses.back().translation() + Eigen::Vector3d(0.09 * k, 0.0, 0.0);
    const double h = std::max(0.25, at.z() + 0.05);
    world.add(collision::CollisionVolume(geometry::ConvexBody::cylinder(0.035, h)),
              geometry::Pose(Eigen::Translation3d(at.x(), at.y(), h / 2)), "bottle");
  }
  motion::ArmCollisionChecker checker(bare, world), world_only(bare, world, 0.0, false);
  for (const bool self : {true, false}) {
    const motion::ArmCollisionChecker& c = self ? checker : world_only;
    int planned = 0;
    std::vector<double> checks, waypoints;
    bench(self ? "OMPL RRTConnect + shortcut, bartender-like" : "  same, without self-collision", 20, 1, [&](int i) {
      motion::PlanRequest r;
      r.start = pick;
      r.goal = place;
      r.seed = static_cast<std::uint64_t>(i + 1);
      const auto res = motion::planPath(bare, c.validity(), r);
      planned += res.status == motion::PlanStatus::kPlanned;
      checks.push_back(static_cast<double>(res.stats.checks));
      waypoints.push_back(static_cast<double>(res.path.size()));
    });
    std::snprintf(note, sizeof note, "planned %d/20; checks median %.0f; waypoints median %.0f", planned,
                  median(checks), median(waypoints));
    rows.back().note = note;
  }
  std::snprintf(note, sizeof note, "%zu self pairs", checker.selfPairs().size());
  bench(
      "validity check, world + self", 2000, 1,
      [&](int i) { sink = sink + checker.valid(qs[static_cast<std::size_t>(i)]); }, note);
  bench("validity check, world only (7 links, 4 objects)", 2000, 1,
        [&](int i) { sink = sink + world_only.valid(qs[static_cast<std::size_t>(i)]); });

  std::printf("%-44s %12s %12s %6s  %s\n", "benchmark", "median µs", "mean µs", "runs", "note");
  for (const auto& r : rows) {
    if (r.micros.empty()) {
      std::printf("%-44s %12s %12s %6s  %s\n", r.name.c_str(), "", "", "", r.note.c_str());
    } else {
      std::printf("%-44s %12.3f %12.3f %6zu  %s\n", r.name.c_str(), median(r.micros), mean(r.micros), r.micros.size(),
                  r.note.c_str());
    }
  }
  return 0;
}
