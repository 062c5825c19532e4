#pragma once
// Internal to engine/kvp (the parts of a Session; nothing outside
// engine/kvp/*.cpp may include it): the static part of a scene, prepared
// once (Geometry: robot models, arms, the static collision world, locations,
// sensors), what visiting a location takes for one arm (Visit), and the
// caches of extern answers, shared by the sessions of successive versions of
// a scene whose static part is unchanged.

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "collision/collide.h"
#include "collision/world.h"
#include "core/timing.h"
#include "geometry/convex.h"
#include "geometry/volume_cache.h"
#include "kinematics/chain.h"
#include "kinematics/grasp.h"
#include "kinematics/ik.h"
#include "kinematics/robot_model.h"
#include "kvp/scene.h"
#include "kvp/session.h"
#include "motion/arm_body.h"
#include "motion/arm_checker.h"
#include "motion/path.h"

namespace kvp::detail {

struct ArrangedPlan;  // kvp/arrange.h

inline constexpr int kHome = -1;  // a location index meaning "at home"

// One manipulator, prepared.
struct Arm {
  std::string name, robot;
  int robot_index = -1;
  std::unique_ptr<kinematics::Manipulator> manipulator;
  std::unique_ptr<motion::ArmBody> body;
  std::unique_ptr<kinematics::IkSolver> ik;
  kinematics::GraspOptions grasp;
  Eigen::VectorXd home;
  collision::CollisionVolume home_volume;  // world frame
  // The checker keeps scratch: one computation of this arm at a time.
  std::unique_ptr<motion::ArmCollisionChecker> checker;
  std::mutex checker_mutex;
};

// What visiting a location takes for one arm.
struct Visit {
  bool ok = false;
  std::string reason;
  motion::JointPath path;  // home ... approach, grasp, retreat
  std::size_t grasp_index = 0;
  geometry::ConvexSet swept;  // SV(r, l), world frame
  collision::VolumeId swept_id = 0;
  double margin = 0;
  Eigen::VectorXd parked;                    // the retreat configuration
  collision::CollisionVolume parked_volume;  // the arm there, world frame
};

// The static part of a scene, prepared; shared by the sessions of
// successive versions of a scene whose static part is unchanged.
struct Geometry {
  SessionOptions options;
  std::unique_ptr<geometry::VolumeCache> volume_cache;
  std::vector<std::shared_ptr<const kinematics::RobotModel>> models;  // with link volumes
  std::vector<geometry::ConvexSet> type_volumes;                      // per object type, own frame
  collision::CollisionWorld world;                                    // static obstacles
  std::vector<std::unique_ptr<Arm>> arms;
  std::map<std::string, int> arm_index;
  std::map<std::string, int> location_index;
  std::vector<Pose> location_poses;
  std::vector<std::string> location_names;
  std::vector<collision::CollisionVolume> cones;  // per sensor, world frame
  std::map<std::string, int> sensor_index;
  std::string fingerprint;

  // The caches; guarded by mutex_. Values are computed outside the lock.
  mutable std::mutex mutex;
  mutable std::map<std::pair<int, int>, std::shared_ptr<const Visit>> visits;  // (arm, location)
  mutable std::map<std::tuple<int, int, int, int>, bool> hands;
  mutable std::map<std::string, bool> views;  // "<x>|<sensor>|<pose>"
  // SV(arm, location) prepared for queries against other swept volumes (schedules).
  mutable std::map<std::pair<int, int>, std::shared_ptr<const collision::CollisionVolume>> swept_volumes;
  // Do SV(a, x) and SV(b, y) meet (within the clearance and a schedule's
  // margin)? Keyed (a, x, b, y, margin in micrometres).
  mutable std::map<std::tuple<int, int, int, int, long>, bool> swept_pairs;
  // Are two motions (arm:from>to each) apart on a common clock at a start
  // offset (ms), for the schedule options? (ScheduleOptions)
  mutable std::map<std::string, bool> apart_in_time;
  // The makespan of a run of actions with the arms at once (plan
  // arrangement, kvp/arrange.h), keyed by its actions and their motions
  // (arm:from>to), where the arms start, the schedule options and the
  // problem. Bounded.
  mutable std::map<std::string, double> run_makespans;
  // Whole plans arranged (kvp/arrange.h), keyed by the plan, where the arms
  // start, the schedule options and the problem. Bounded.
  mutable std::map<std::string, std::shared_ptr<const ArrangedPlan>> arranged_plans;
  mutable std::map<std::string, std::pair<std::int64_t, std::int64_t>> calls;

  void count(const std::string& name, bool hit) const {
    std::lock_guard<std::mutex> lock(mutex);
    auto& c = calls[name];
    ++c.first;
    if (hit) ++c.second;
  }
};

// Everything that makes up the static scene, for Session::update.
std::string staticFingerprint(const Scene& s);

// A motion of `arm` (id, action, manipulator, robot, joint names; no
// places, no segments yet).
ActionMotion armMotion(const Arm& arm, int id, const std::string& action);

// The world-frame volume of an arm at chain configuration q.
// `held`: with the envelope of a held object in the gripper (the planner's
// volume); without it, the links alone.
geometry::ConvexSet armVolumeAt(const motion::ArmBody& body, const Eigen::VectorXd& q, bool held = true);

// Prepares the static part of `scene` (loaded with load_robots): meshes
// decomposed (through options.cache_folder), robots with link volumes, the
// obstacles' world, one Arm per manipulator. Times go to `timing` (may be
// null) under the domain-definition rows.
std::shared_ptr<Geometry> prepareGeometry(const Scene& scene, const SessionOptions& options, TimingRegistry* timing);

}  // namespace kvp::detail
