// Schedules of a scene plan's actions, arms at once (schedule.h, scheduler.h).

#include <algorithm>
#include <cstdio>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <tuple>

#include "collision/collide.h"
#include "core/error.h"
#include "kvp/geometer.h"
#include "kvp/motions.h"
#include "kvp/scheduler.h"
#include "motion/trajectory.h"

namespace kvp::detail {
namespace {

using collision::CollisionVolume;
constexpr double kForever = std::numeric_limits<double>::infinity();
constexpr std::size_t kMaxApartAnswers = 100000;  // Geometry::apart_in_time, about 10 MB

// A number in a cache key, all its digits.
std::string exact(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.17g", v);
  return text;
}

// A plan's motions as functions of time, and the volumes a schedule compares
// (cached: a plan has few distinct motions and places).
class MotionClock {
 public:
  MotionClock(const ScenePlanResult& r, const Scene& scene, const Geometry& g, const ScheduleOptions& o)
      : r_(r), g_(g), o_(o), geo_(scene, g, nullptr), legs_(r.motions.size()), timed_(r.motions.size(), false) {}

  const ActionMotion& motion(int m) const { return r_.motions.at(static_cast<std::size_t>(m)); }
  int arm(int m) const { return g_.arm_index.at(motion(m).manipulator); }
  // Its moves' time and its gripper commands' (ScheduleOptions::gripper_seconds).
  double seconds(int m) const {
    double grippers = 0;
    for (const MotionSegment& s : motion(m).segments) grippers += s.kind == MotionSegment::Kind::kGripper;
    return std::max(0.0, motion(m).seconds) + grippers * o_.gripper_seconds;
  }
  int from(int m) const { return placeOf(g_, motion(m).from); }
  int to(int m) const { return placeOf(g_, motion(m).to); }

  // When a motion from one place to another passes home, in seconds from
  // its start (it goes back the way it came, then out); -1 for a motion to
  // or from home. From then on it sweeps only the volume out to its end.
  double homeTime(int m) {
    if (from(m) == kHome || to(m) == kHome) return -1;
    const auto& legs = timedLegs(m);
    const std::size_t at_home = visit(arm(m), from(m))->path.size() - 1;
    if (legs.empty() || at_home >= legs.front().second.waypointTimes().size()) return -1;
    return legs.front().first + legs.front().second.waypointTimes()[at_home];
  }

  // Motion m's stretches in time (seconds from its start), each with the
  // place whose visit it sweeps: from one place to another, the way back
  // home from where it starts, then the way out to where it ends; to or from
  // home, one stretch.
  struct Stretch {
    double begin, end;
    int place;
  };
  std::vector<Stretch> stretches(int m) {
    const double d = seconds(m), h = homeTime(m);
    if (h < 0) return {{0, d, from(m) == kHome ? to(m) : from(m)}};
    return {{0, h, from(m)}, {h, d, to(m)}};
  }

  // Does the half of motion m out from home to its end (outward) or back
  // home from its start meet arm a standing at `place`?
  bool halfMeetsParked(int m, bool outward, int a, int place) {
    const int half = outward ? to(m) : from(m);
    if (half == kHome) return false;
    return collision::collides(*visitSwept(arm(m), half), Pose::Identity(), *parkedVolume(a, place), Pose::Identity(),
                               tolerance());
  }

  // Motion m's arm t seconds into it (clamped to its ends).
  Eigen::VectorXd at(int m, double t) {
    const auto& legs = timedLegs(m);
    if (legs.empty()) return parked(arm(m), to(m));
    std::size_t k = 0;
    while (k + 1 < legs.size() && legs[k + 1].first <= t) ++k;
    return legs[k].second.at(t - legs[k].first).position;
  }

  // The arm standing at a place: home, or the retreat pose of a visited location.
  Eigen::VectorXd parked(int a, int place) {
    if (place == kHome) return g_.arms[static_cast<std::size_t>(a)]->home;
    return visit(a, place)->parked;
  }

  // The world poses of the parts of arm `a` at q.
  std::vector<Pose> partPoses(int a, const Eigen::VectorXd& q) const {
    std::vector<Pose> poses, frames;
    g_.arms[static_cast<std::size_t>(a)]->body->partPoses(q, poses, frames);
    return poses;
  }

  // Motion m's arm t seconds into it: its parts' poses (cached to 0.1 ms;
  // the reference holds until apartInTime next starts).
  const std::vector<Pose>& sample(int m, double t) {
    auto key = std::make_pair(m, std::llround(t * 1e4));
    auto it = samples_.find(key);
    if (it == samples_.end()) it = samples_.emplace(key, partPoses(arm(m), at(m, t))).first;
    return it->second;
  }

  // An upper bound (m/s) on how fast any point of motion m's arm moves: the
  // arm's largest reach (at least 1 m, for prismatic joints) times the
  // largest sum of joint speeds along the motion (sampled 200 times a leg,
  // at most every 5 ms, with 25 % for the peaks in between).
  double speedBound(int m) {
    auto it = speed_.find(m);
    if (it != speed_.end()) return it->second;
    double fastest = 0;
    for (const auto& [start, leg] : timedLegs(m)) {
      const double dt = std::clamp(leg.duration() / 200, 1e-4, 0.005);
      for (const motion::TrajectorySample& x : leg.sample(dt)) fastest = std::max(fastest, x.velocity.lpNorm<1>());
    }
    // A revolute joint moves a point at most reach * its speed, a prismatic
    // one at its speed: max(reach, 1) bounds both.
    const double reach = std::max(1.0, g_.arms[static_cast<std::size_t>(arm(m))]->body->maxReach());
    return speed_.emplace(m, 1.25 * fastest * reach).first->second;
  }

  // Arms a and b with their parts at these poses: nothing within `tolerance`?
  bool armsApart(int a, const std::vector<Pose>& pa, int b, const std::vector<Pose>& pb, double tolerance) {
    const auto& va = parts(a);
    const auto& vb = parts(b);
    for (std::size_t i = 0; i < va.size(); ++i) {
      const Vec3 ca = pa[i] * va[i].centre;
      for (std::size_t j = 0; j < vb.size(); ++j) {
        if ((ca - pb[j] * vb[j].centre).norm() > va[i].radius + vb[j].radius + tolerance) continue;
        if (collision::collides(va[i].volume, pa[i], vb[j].volume, pb[j], tolerance)) return false;
      }
    }
    return true;
  }
  // A lower bound on the distance between arms a and b with their parts at
  // these poses, from the parts' bounding spheres (cheap; 0 where they touch).
  double spheresGap(int a, const std::vector<Pose>& pa, int b, const std::vector<Pose>& pb) {
    const auto& va = parts(a);
    const auto& vb = parts(b);
    double gap = kForever;
    for (std::size_t i = 0; i < va.size(); ++i) {
      const Vec3 ca = pa[i] * va[i].centre;
      for (std::size_t j = 0; j < vb.size(); ++j)
        gap = std::min(gap, (ca - pb[j] * vb[j].centre).norm() - va[i].radius - vb[j].radius);
    }
    return std::max(0.0, gap);
  }

  bool armsApart(int a, const Eigen::VectorXd& qa, int b, const Eigen::VectorXd& qb, double tolerance) {
    return armsApart(a, partPoses(a, qa), b, partPoses(b, qb), tolerance);
  }

  // Do two motions' swept volumes come within the clearance and margin?
  // A motion sweeps the visits of the places it leaves and enters.
  bool sweptMeet(int mi, int mj) {
    const auto key = std::minmax(mi, mj);
    auto it = swept_meet_.find(key);
    if (it != swept_meet_.end()) return it->second;
    bool meet = false;
    for (int pi : {from(mi), to(mi)})
      for (int pj : {from(mj), to(mj)})
        if (!meet && pi != kHome && pj != kHome) meet = visitsMeet(arm(mi), pi, arm(mj), pj);
    return swept_meet_.emplace(key, meet).first->second;
  }

  // SV(a, x) against SV(b, y): a fact of the static scene, kept with its geometry.
  bool visitsMeet(int a, int x, int b, int y) {
    if (std::make_pair(a, x) > std::make_pair(b, y)) std::swap(a, b), std::swap(x, y);
    const auto key = std::make_tuple(a, x, b, y, std::lround(o_.margin * 1e6));
    {
      std::lock_guard<std::mutex> lock(g_.mutex);
      auto it = g_.swept_pairs.find(key);
      if (it != g_.swept_pairs.end()) return it->second;
    }
    const bool meet =
        collision::collides(*visitSwept(a, x), Pose::Identity(), *visitSwept(b, y), Pose::Identity(), tolerance());
    std::lock_guard<std::mutex> lock(g_.mutex);
    return g_.swept_pairs.emplace(key, meet).first->second;
  }

  // Does motion m come near arm `a` standing at `place`?
  bool sweptMeetsParked(int m, int a, int place) {
    const auto key = std::make_tuple(m, a, place);
    auto it = parked_meet_.find(key);
    if (it != parked_meet_.end()) return it->second;
    bool meet = false;
    for (int p : {from(m), to(m)})
      if (!meet && p != kHome)
        meet = collision::collides(*visitSwept(arm(m), p), Pose::Identity(), *parkedVolume(a, place), Pose::Identity(),
                                   tolerance());
    if (from(m) == kHome && to(m) == kHome)
      meet = collision::collides(g_.arms[static_cast<std::size_t>(arm(m))]->home_volume, Pose::Identity(),
                                 *parkedVolume(a, place), Pose::Identity(), tolerance());
    return parked_meet_.emplace(key, meet).first->second;
  }

  // Do two arms standing at their places come near each other?
  bool parkedMeet(int a, int pa, int b, int pb) {
    auto key = std::make_tuple(a, pa, b, pb);
    if (a > b) key = std::make_tuple(b, pb, a, pa);
    auto it = parked_parked_.find(key);
    if (it != parked_parked_.end()) return it->second;
    const bool meet = collision::collides(*parkedVolume(a, pa), Pose::Identity(), *parkedVolume(b, pb),
                                          Pose::Identity(), tolerance());
    return parked_parked_.emplace(key, meet).first->second;
  }

  // Motion mi started at si and mj at sj: apart at every moment of their
  // overlap, sampled on a step the arms' speeds allow, and so for start offsets up to
  // o_.slack either way (execution does not keep a schedule to the millisecond)?
  bool apartInTime(int mi, double si, int mj, double sj) {
    const double offset = si - sj;
    // A motion is its arm and its two places: the answer is a fact of the
    // static scene, kept with its geometry for the next plan.
    const std::string key = std::to_string(arm(mi)) + ":" + std::to_string(from(mi)) + ">" + std::to_string(to(mi)) +
                            "|" + std::to_string(arm(mj)) + ":" + std::to_string(from(mj)) + ">" +
                            std::to_string(to(mj)) + "|" + std::to_string(std::llround(offset * 1000)) + "|" +
                            exact(o_.margin) + "," + exact(o_.slack);
    {
      std::lock_guard<std::mutex> lock(g_.mutex);
      auto it = g_.apart_in_time.find(key);
      if (it != g_.apart_in_time.end()) return it->second;
    }
    // Conservative advancement on a common clock. Arms d apart cannot come
    // within the clearance for (d - clearance) / (speed bound of one + of
    // the other) seconds: where their bounding spheres are that far apart,
    // the next look is then; where they are near, the parts are checked
    // against clearance + margin and the next look is margin / speeds later.
    const double speeds = std::max(1e-9, speedBound(mi) + speedBound(mj));
    // The answer stands for offsets within 0.5 ms of this one (the key) and
    // poses are kept per 0.1 ms: what the arms close in that time is added.
    const double clearance = g_.options.clearance + 0.0006 * speeds;
    const double near = tolerance() + 0.0006 * speeds;
    if (samples_.size() > kMaxSamples) samples_.clear();  // not below: sample() hands out references
    bool apart = true;
    for (double shift : {0.0, -o_.slack, o_.slack}) {
      const double s = offset + shift;  // mi's start on mj's clock
      const double t0 = std::max(0.0, s), t1 = std::min(seconds(mj), s + seconds(mi));
      for (double t = t0; apart && t <= t1;) {
        const std::vector<Pose>& pi = sample(mi, t - s);
        const std::vector<Pose>& pj = sample(mj, t);
        const double far = spheresGap(arm(mi), pi, arm(mj), pj);
        double ahead = std::max(1e-4, (near - clearance) / speeds);
        if (far > near)
          ahead = std::max(ahead, (far - clearance) / speeds);
        else
          apart = armsApart(arm(mi), pi, arm(mj), pj, near);
        if (t >= t1) break;
        t = std::min(t1, t + ahead);
      }
      if (!apart) break;
    }
    std::lock_guard<std::mutex> lock(g_.mutex);
    // Offsets vary from plan to plan: the cache is bounded, not kept forever.
    if (g_.apart_in_time.size() >= kMaxApartAnswers) g_.apart_in_time.clear();
    return g_.apart_in_time.emplace(key, apart).first->second;
  }

 private:
  double tolerance() const { return g_.options.clearance + o_.margin; }

  std::shared_ptr<const Visit> visit(int a, int place) {
    auto key = std::make_pair(a, place);
    auto it = visits_.find(key);
    if (it == visits_.end()) it = visits_.emplace(key, geo_.visit(a, place)).first;
    return it->second;
  }

  // An arm's parts, each prepared once in its own frame, with a bounding sphere.
  struct Part {
    CollisionVolume volume;
    Vec3 centre;
    double radius;
  };
  const std::vector<Part>& parts(int a) {
    auto& out = parts_[a];
    if (!out.empty()) return out;
    for (const auto& p : g_.arms[static_cast<std::size_t>(a)]->body->parts()) {
      const geometry::Aabb box = p.volume.aabb();
      if (box.empty()) continue;
      out.push_back({CollisionVolume(p.volume, collision::kAutoId, CollisionVolume::Faces::kLazy),
                     0.5 * (box.min + box.max), 0.5 * (box.max - box.min).norm()});
    }
    return out;
  }

  const CollisionVolume* parkedVolume(int a, int place) {
    std::shared_ptr<const Visit> keep;
    const CollisionVolume* v = geo_.parkedVolume(a, place, keep);
    if (keep) visits_.emplace(std::make_pair(a, place), keep);
    KVP_ASSERT(v, "a plan parks an arm only where it can stand");
    return v;
  }

  // SV(a, place) as a collision volume, prepared once per scene geometry.
  std::shared_ptr<const CollisionVolume> visitSwept(int a, int place) {
    const auto key = std::make_pair(a, place);
    {
      std::lock_guard<std::mutex> lock(g_.mutex);
      auto it = g_.swept_volumes.find(key);
      if (it != g_.swept_volumes.end()) return it->second;
    }
    auto v = std::make_shared<const CollisionVolume>(visit(a, place)->swept, collision::kAutoId,
                                                     CollisionVolume::Faces::kLazy);
    std::lock_guard<std::mutex> lock(g_.mutex);
    return g_.swept_volumes.emplace(key, std::move(v)).first->second;
  }

  const std::vector<std::pair<double, motion::Trajectory>>& timedLegs(int m) {
    auto& legs = legs_[static_cast<std::size_t>(m)];
    if (timed_[static_cast<std::size_t>(m)]) return legs;
    timed_[static_cast<std::size_t>(m)] = true;
    const Arm& a = *g_.arms[static_cast<std::size_t>(arm(m))];
    double start = 0;
    for (const MotionSegment& s : motion(m).segments) {
      if (s.kind == MotionSegment::Kind::kGripper) start += o_.gripper_seconds;  // standing while it grips
      if (s.kind != MotionSegment::Kind::kMove || s.path.empty()) continue;
      motion::JointPath path = s.path;
      if (path.size() == 1) path.push_back(path.front());
      legs.emplace_back(start, motion::quinticTrajectory(a.manipulator->chain, path, g_.options.trajectory));
      start += legs.back().second.duration();
    }
    return legs;
  }

  const ScenePlanResult& r_;
  const Geometry& g_;
  const ScheduleOptions& o_;
  Geometer geo_;
  std::vector<std::vector<std::pair<double, motion::Trajectory>>> legs_;
  std::vector<bool> timed_;
  std::map<std::pair<int, int>, std::shared_ptr<const Visit>> visits_;
  std::map<std::pair<int, int>, bool> swept_meet_;
  std::map<std::tuple<int, int, int>, bool> parked_meet_;
  std::map<std::tuple<int, int, int, int>, bool> parked_parked_;
  static constexpr std::size_t kMaxSamples = 20000;
  std::map<std::pair<int, long long>, std::vector<Pose>> samples_;
  std::map<int, double> speed_;
  std::map<int, std::vector<Part>> parts_;
};

// The scene objects and locations a call or a fact names: what it reads or
// writes (manipulators, sensors and home are left out).
std::set<std::string> touched(const std::vector<std::string>& args, const Scene& scene, const Geometry& g) {
  std::set<std::string> out;
  for (const std::string& a : args)
    if (scene.findObject(a) >= 0 || g.location_index.count(a)) out.insert(a);
  return out;
}

std::vector<std::string> factArgs(const std::string& fact) {
  std::vector<std::string> out;
  const auto open = fact.find('('), close = fact.rfind(')');
  if (open == std::string::npos || close == std::string::npos || close < open) return out;
  std::string cur;
  for (char c : fact.substr(open + 1, close - open - 1)) {
    if (c == ',' || c == ' ') {
      if (!cur.empty()) out.push_back(cur), cur.clear();
    } else {
      cur += c;
    }
  }
  if (!cur.empty()) out.push_back(cur);
  return out;
}

bool overlap(double a0, double a1, double b0, double b1) { return a0 < b1 - 1e-9 && b0 < a1 - 1e-9; }

// One branch: its nodes (actions and branch points, root to leaf), placed in order.
class BranchScheduler {
 public:
  BranchScheduler(const ScenePlanResult& r, const Scene& scene, const Geometry& g, MotionClock& clock, Schedule& totals,
                  double slack)
      : r_(r),
        scene_(scene),
        g_(g),
        clock_(clock),
        totals_(totals),
        by_arm_(g.arms.size()),
        start_place_(startPlaces(g, r.start_at)),
        slack_(slack) {}

  BranchSchedule run(const std::vector<int>& nodes) {
    const knowledge::Plan& plan = r_.result.plan;
    BranchSchedule out;
    double barrier = 0;  // the last sensed answer: what follows waits for it
    for (int node : nodes) {
      const knowledge::PlanNode& n = plan.nodes.at(static_cast<std::size_t>(node));
      if (n.kind == knowledge::PlanNode::Kind::kBranch) {
        barrier = after(touched(factArgs(n.branch), scene_, g_), -1, barrier).first;
        continue;
      }
      ScheduledAction a;
      a.node = node;
      a.call = n.call();
      const std::set<std::string> touches = touched(n.args, scene_, g_);
      auto motion = r_.node_motion.find(node);
      const int m = motion == r_.node_motion.end() ? -1 : motion->second;
      const int arm = m < 0 ? -1 : clock_.arm(m);
      const double duration = m < 0 ? 0.0 : clock_.seconds(m);
      auto [start, waits] = after(touches, arm, barrier);
      if (m >= 0) {
        a.arm = r_.motions[static_cast<std::size_t>(m)].manipulator;
        // Everything before has ended: the sequential plan, checked by the planner.
        double all = barrier;
        int last = -1;
        for (const Placed& p : placed_)
          if (p.end > all) all = p.end, last = p.node;
        bool waited = false;
        while (start < all) {
          const std::optional<Conflict> c = conflict(m, arm, start, duration);
          if (!c) break;
          start = std::min(c->next, all);
          const int in_the_way = start >= all ? last : c->node;
          waits = in_the_way >= 0 ? std::vector<int>{in_the_way} : std::vector<int>{};
          waited = true;
        }
        totals_.volume_waits += waited;
      }
      a.start = start;
      a.end = start + duration;
      // Only what has ended by then: an action let in once the other arm's
      // way back home is clear starts before that motion ends (it is timed
      // with it, ScheduledAction::timed_with).
      for (int w : waits)
        for (const Placed& p : placed_)
          if (p.node == w && p.end <= start + 1e-9) a.after.push_back(w);
      placed_.push_back({node, m, arm, a.start, a.end, touches});
      if (arm >= 0) by_arm_[static_cast<std::size_t>(arm)].push_back(placed_.size() - 1);
      out.sequential += duration;
      out.makespan = std::max(out.makespan, a.end);
      out.actions.push_back(std::move(a));
    }
    count(out);
    return out;
  }

 private:
  struct Placed {
    int node, motion, arm;
    double start, end;
    std::set<std::string> touches;
  };
  struct Conflict {
    double next;  // the earliest time worth trying instead
    int node;     // the action in the way
  };

  // The earliest start after `arm`'s last action, every placed action that
  // touches what `touches` names, and `barrier`; with the nodes it waits for.
  std::pair<double, std::vector<int>> after(const std::set<std::string>& touches, int arm, double barrier) const {
    double t = barrier;
    int node = -1;
    for (const Placed& p : placed_) {
      const bool shares =
          std::any_of(p.touches.begin(), p.touches.end(), [&](const std::string& x) { return touches.count(x) > 0; });
      if ((shares || (arm >= 0 && p.arm == arm)) && p.end >= t) t = p.end, node = p.node;
    }
    return {t, node < 0 ? std::vector<int>{} : std::vector<int>{node}};
  }

  // Motion m of `arm` from s for d seconds against every other arm: moving
  // (swept volumes, then time) or standing (parked volumes), during it and,
  // with `arm` parked where m ends, after it.
  std::optional<Conflict> conflict(int m, int arm, double s, double d) {
    const double e = s + d;
    const int rest = clock_.to(m);
    for (std::size_t q = 0; q < by_arm_.size(); ++q) {
      const int other = static_cast<int>(q);
      if (other == arm) continue;
      int place = start_place_[q];
      double free_from = 0;  // the other arm stands at `place` from here
      auto standing = [&](double until, int leaves_node) -> std::optional<Conflict> {
        if (overlap(free_from, until, s, e) && clock_.sweptMeetsParked(m, other, place))
          return Conflict{until, leaves_node};
        if (std::max(free_from, e) < until && clock_.parkedMeet(arm, rest, other, place))
          return Conflict{until, leaves_node};
        return std::nullopt;
      };
      for (std::size_t k : by_arm_[q]) {
        const Placed& p = placed_[k];
        if (auto c = standing(p.start, p.node)) return c;
        // Within the slack of each other (back to back included): their
        // timing must keep them apart at the planned offset and shifted by
        // the slack either way.
        // An executor that cannot keep the offset runs the two one after
        // the other instead: that must be free too.
        if (overlap(p.start - slack_, p.end + slack_, s, e) && clock_.sweptMeet(m, p.motion) &&
            (!clock_.apartInTime(m, s, p.motion, p.start) || !orderable(m, arm, s, p)))
          return Conflict{clearOf(m, arm, s, p), p.node};
        // `arm` standing where m ends while p still moves: only until p's
        // arm has passed home, where p meets it only on the way back.
        if (p.end > e && clock_.sweptMeetsParked(p.motion, arm, rest)) {
          const double home = clock_.homeTime(p.motion);
          if (home < 0 || clock_.halfMeetsParked(p.motion, true, arm, rest)) return Conflict{p.end, p.node};
          if (p.start + home + slack_ > e) return Conflict{std::min(p.end, p.start + home + slack_), p.node};
        }
        place = clock_.to(p.motion);
        free_from = p.end;
      }
      if (auto c = standing(kForever, -1)) return Conflict{kForever, c->node};
    }
    return std::nullopt;
  }

  // The earliest start after s worth trying for motion m of `arm` that meets
  // the placed action p of another arm: where m's stretches are clear of
  // p's stretches whose visits they meet, the slack either way (so m may
  // enter a place once p's arm has left it and passed home); p's end plus
  // the slack at the latest. Only a time to try: conflict() checks it.
  double clearOf(int m, int arm, double s, const Placed& p) {
    const auto mine = clock_.stretches(m), theirs = clock_.stretches(p.motion);
    const double last = p.end + slack_;
    auto clear = [&](double t) {
      for (const auto& a : mine)
        for (const auto& b : theirs)
          if (overlap(p.start + b.begin - slack_, p.start + b.end + slack_, t + a.begin, t + a.end) &&
              a.place != kHome && b.place != kHome && clock_.visitsMeet(arm, a.place, p.arm, b.place))
            return false;
      return true;
    };
    std::vector<double> tries;
    for (const auto& a : mine)
      for (const auto& b : theirs) tries.push_back(p.start + b.end + slack_ - a.begin);
    std::sort(tries.begin(), tries.end());
    for (double t : tries)
      if (t > s && t < last && clear(t)) return t;
    return last;
  }

  // Motion m of `arm` starting at s and the placed action p of another arm,
  // run one after the other, the earlier-starting one first: the later one's
  // motion free of the other arm standing where the first one ends, and the
  // first one's motion free of the other arm standing where it starts.
  bool orderable(int m, int arm, double s, const Placed& p) {
    const bool m_first = s < p.start;
    const int first = m_first ? m : p.motion, second = m_first ? p.motion : m;
    const int first_arm = m_first ? arm : p.arm, second_arm = m_first ? p.arm : arm;
    return !clock_.sweptMeetsParked(second, first_arm, clock_.to(first)) &&
           !clock_.sweptMeetsParked(first, second_arm, clock_.from(second));
  }

  // Pairs of different arms' actions: overlapping in time, and whose swept
  // volumes meet (then the later-starting one is timed with the other).
  void count(BranchSchedule& out) {
    for (std::size_t i = 0; i < placed_.size(); ++i) {
      for (std::size_t j = i + 1; j < placed_.size(); ++j) {
        const Placed &a = placed_[i], &b = placed_[j];
        if (a.motion < 0 || b.motion < 0 || a.arm == b.arm) continue;
        const bool meet = clock_.sweptMeet(a.motion, b.motion);
        const bool together = overlap(a.start, a.end, b.start, b.end);
        totals_.volumes_met += meet;
        totals_.overlapping_pairs += together;
        totals_.time_separated += meet && together;
        if (meet && together) {
          const bool a_first = a.start < b.start || (a.start == b.start && i < j);
          out.actions[a_first ? j : i].timed_with.push_back(a_first ? a.node : b.node);
        }
      }
    }
  }

  const ScenePlanResult& r_;
  const Scene& scene_;
  const Geometry& g_;
  MotionClock& clock_;
  Schedule& totals_;
  std::vector<Placed> placed_;
  std::vector<std::vector<std::size_t>> by_arm_;  // indices into placed_
  std::vector<int> start_place_;
  double slack_ = 0;
};

// Root-to-leaf paths of a plan: the nodes along each and the outcomes taken.
void forEachBranch(
    const knowledge::Plan& plan, int node, std::vector<int>& nodes,
    std::vector<std::pair<std::string, std::string>>& outcomes,
    const std::function<bool(const std::vector<int>&, const std::vector<std::pair<std::string, std::string>>&)>& f,
    bool& go_on) {
  const std::size_t depth = nodes.size(), chosen = outcomes.size();
  while (go_on && node >= 0) {
    const knowledge::PlanNode& n = plan.nodes.at(static_cast<std::size_t>(node));
    if (n.kind == knowledge::PlanNode::Kind::kDone) break;
    nodes.push_back(node);
    if (n.kind == knowledge::PlanNode::Kind::kBranch) {
      for (const auto& [label, child] : n.on) {
        if (!go_on) break;
        outcomes.emplace_back(n.branch, label);
        forEachBranch(plan, child, nodes, outcomes, f, go_on);
        outcomes.pop_back();
      }
      nodes.resize(depth), outcomes.resize(chosen);
      return;
    }
    node = n.next;
  }
  if (go_on) go_on = f(nodes, outcomes);
  nodes.resize(depth), outcomes.resize(chosen);
}

// Leaves below each node, saturating at 2^62 (a plan of shared subplans may
// have more). Along `next` it walks, it does not recurse.
std::int64_t leaves(const knowledge::Plan& plan, int node, std::map<int, std::int64_t>& memo) {
  constexpr std::int64_t kCap = std::int64_t{1} << 62;
  std::vector<int> path;  // action nodes on the way to a branch or a leaf
  std::int64_t out = 1;
  while (node >= 0) {
    if (auto it = memo.find(node); it != memo.end()) {
      out = it->second;
      break;
    }
    const knowledge::PlanNode& n = plan.nodes.at(static_cast<std::size_t>(node));
    if (n.kind == knowledge::PlanNode::Kind::kAction) {
      path.push_back(node);
      node = n.next;
      continue;
    }
    out = n.kind == knowledge::PlanNode::Kind::kBranch ? 0 : 1;
    for (const auto& [label, child] : n.on) {
      const std::int64_t x = leaves(plan, child, memo);
      out = x >= kCap - out ? kCap : out + x;
    }
    memo[node] = out;
    break;
  }
  for (int a : path) memo[a] = out;
  return out;
}

}  // namespace

void checkScheduleOptions(const ScheduleOptions& o) {
  if (!(o.margin > 0 && o.margin < 1)) throw ValidationError("schedule: margin must be in (0, 1) m");
  if (!(o.step > 0 && o.step <= 1)) throw ValidationError("schedule: step must be in (0, 1] s");
  if (!(o.slack >= 0 && o.slack <= 10)) throw ValidationError("schedule: slack must be in [0, 10] s");
  if (o.max_branches < 1) throw ValidationError("schedule: max_branches must be at least 1");
  if (!(o.gripper_seconds >= 0 && o.gripper_seconds <= 60))
    throw ValidationError("schedule: gripper_seconds must be in [0, 60] s");
}

Schedule schedulePlan(const ScenePlanResult& result, const Scene& scene, const Geometry& g,
                      const ScheduleOptions& options) {
  checkScheduleOptions(options);
  Schedule out;
  out.slack = options.slack;
  out.gripper_seconds = options.gripper_seconds;
  const knowledge::Plan& plan = result.result.plan;
  if (plan.root < 0) return out;
  std::map<int, std::int64_t> memo;
  out.branch_count = leaves(plan, plan.root, memo);
  MotionClock clock(result, scene, g, options);
  std::vector<int> nodes;
  std::vector<std::pair<std::string, std::string>> outcomes;
  bool go_on = true;
  forEachBranch(
      plan, plan.root, nodes, outcomes,
      [&](const std::vector<int>& path, const std::vector<std::pair<std::string, std::string>>& taken) {
        BranchSchedule b = BranchScheduler(result, scene, g, clock, out, options.slack).run(path);
        b.outcomes = taken;
        if (b.makespan >= out.worst_makespan) out.worst_makespan = b.makespan, out.worst_sequential = b.sequential;
        out.branches.push_back(std::move(b));
        return static_cast<int>(out.branches.size()) < options.max_branches;
      },
      go_on);
  return out;
}

std::string recheckSchedule(const BranchSchedule& branch, const ScenePlanResult& result, const Scene& scene,
                            const Geometry& g, const ScheduleOptions& options) {
  checkScheduleOptions(options);
  ScheduleOptions exact = options;
  exact.margin = 0;
  MotionClock clock(result, scene, g, exact);
  struct Run {
    const ScheduledAction* action;
    int motion;
  };
  std::vector<std::vector<Run>> by_arm(g.arms.size());
  std::vector<std::pair<const ScheduledAction*, std::set<std::string>>> touches;
  for (const ScheduledAction& a : branch.actions) {
    const knowledge::PlanNode& n = result.result.plan.nodes.at(static_cast<std::size_t>(a.node));
    touches.emplace_back(&a, touched(n.args, scene, g));
    auto m = result.node_motion.find(a.node);
    if (m == result.node_motion.end()) continue;
    by_arm[static_cast<std::size_t>(clock.arm(m->second))].push_back({&a, m->second});
  }
  // The rules that are not geometry: one action per arm at a time, and
  // actions on the same object or place one after the other.
  for (const auto& runs : by_arm)
    for (std::size_t i = 1; i < runs.size(); ++i)
      if (runs[i].action->start < runs[i - 1].action->end - 1e-9)
        return runs[i].action->call + " starts before " + runs[i - 1].action->call + " of the same arm has ended";
  for (std::size_t i = 0; i < touches.size(); ++i)
    for (std::size_t j = i + 1; j < touches.size(); ++j) {
      const ScheduledAction &a = *touches[i].first, &b = *touches[j].first;
      const bool shares = std::any_of(touches[i].second.begin(), touches[i].second.end(),
                                      [&](const std::string& x) { return touches[j].second.count(x) > 0; });
      if (shares && overlap(a.start, a.end, b.start, b.end))
        return a.call + " and " + b.call + " act on the same object or place at the same time";
    }
  // The arms on the branch's clock.
  const std::vector<int> start = startPlaces(g, result.start_at);
  auto configuration = [&](std::size_t arm, double t) {
    int place = start[arm];
    for (const Run& r : by_arm[arm]) {
      if (t < r.action->start) break;
      if (t <= r.action->end) return std::make_pair(clock.at(r.motion, t - r.action->start), r.action);
      place = clock.to(r.motion);
    }
    return std::make_pair(clock.parked(static_cast<int>(arm), place), static_cast<const ScheduledAction*>(nullptr));
  };
  // Each look at most options.step apart, and close enough that no two
  // arms close in by more than 1 cm between looks.
  double fastest = 1e-9;
  for (const auto& runs : by_arm)
    for (const Run& r : runs) fastest = std::max(fastest, clock.speedBound(r.motion));
  const double step = std::min(options.step, 0.01 / (2 * fastest));
  for (double t = 0; t <= branch.makespan + 1e-9; t += step) {
    for (std::size_t a = 0; a < g.arms.size(); ++a) {
      const auto [qa, doing_a] = configuration(a, t);
      for (std::size_t b = a + 1; b < g.arms.size(); ++b) {
        const auto [qb, doing_b] = configuration(b, t);
        if (!doing_a && !doing_b) continue;  // both standing: as the plan has them
        if (!clock.armsApart(static_cast<int>(a), qa, static_cast<int>(b), qb, g.options.clearance)) {
          auto what = [](const ScheduledAction* x) { return x ? x->call : std::string("standing"); };
          return "at t = " + std::to_string(t) + " s, " + g.arms[a]->name + " (" + what(doing_a) + ") and " +
                 g.arms[b]->name + " (" + what(doing_b) + ") come within the clearance";
        }
      }
    }
  }
  return "";
}

}  // namespace kvp::detail

namespace kvp {

std::string toText(const Schedule& s) {
  if (s.branches.empty()) return "arms at once: nothing to schedule\n";
  const BranchSchedule* worst = &s.branches.front();
  for (const BranchSchedule& b : s.branches)
    if (b.makespan > worst->makespan) worst = &b;
  char line[256];
  std::string out;
  std::snprintf(line, sizeof line,
                "arms at once: %.1f s on the slowest branch, %.1f s one at a time (%.2f); %zu of %lld branches "
                "scheduled; %lld overlapping pairs, %lld whose volumes meet (%lld kept apart by timing), %lld waits "
                "for a volume\n",
                worst->makespan, worst->sequential, worst->sequential > 0 ? worst->makespan / worst->sequential : 1.0,
                s.branches.size(), static_cast<long long>(s.branch_count), static_cast<long long>(s.overlapping_pairs),
                static_cast<long long>(s.volumes_met), static_cast<long long>(s.time_separated),
                static_cast<long long>(s.volume_waits));
  out += line;
  if (s.episode_swaps > 0) {
    std::snprintf(line, sizeof line,
                  "  arranged for the arms at once: %d episode swaps (%.1f s in the plan's own order)\n",
                  s.episode_swaps, s.plan_order_makespan);
    out += line;
  } else if (!s.kept_in_plan_order.empty()) {
    out += "  kept in the plan's own order: " + s.kept_in_plan_order + "\n";
  }
  std::string branch;
  for (const auto& [fact, value] : worst->outcomes) branch += (branch.empty() ? "" : ", ") + fact + " = " + value;
  out += "  the slowest branch" + (branch.empty() ? std::string() : " (" + branch + ")") + ":\n";
  for (const ScheduledAction& a : worst->actions) {
    std::snprintf(line, sizeof line, "  %7.3f - %7.3f s  %-12s %s\n", a.start, a.end,
                  a.arm.empty() ? "-" : a.arm.c_str(), a.call.c_str());
    out += line;
  }
  return out;
}

}  // namespace kvp
