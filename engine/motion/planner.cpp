#include "motion/planner.h"

#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/datastructures/NearestNeighborsLinear.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/planners/est/BiEST.h>
#include <ompl/geometric/planners/est/EST.h>
#include <ompl/geometric/planners/kpiece/BKPIECE1.h>
#include <ompl/geometric/planners/kpiece/KPIECE1.h>
#include <ompl/geometric/planners/kpiece/LBKPIECE1.h>
#include <ompl/geometric/planners/prm/LazyPRM.h>
#include <ompl/geometric/planners/prm/PRM.h>
#include <ompl/geometric/planners/rrt/BiTRRT.h>
#include <ompl/geometric/planners/rrt/LazyRRT.h>
#include <ompl/geometric/planners/rrt/RRT.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/geometric/planners/rrt/RRTstar.h>
#include <ompl/geometric/planners/sbl/SBL.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <map>
#include <mutex>
#include <random>

#include "core/error.h"

namespace kvp::motion {

namespace ob = ompl::base;
namespace og = ompl::geometric;

const char* toString(PlanStatus status) {
  switch (status) {
    case PlanStatus::kStraightLine: return "straight_line";
    case PlanStatus::kPlanned: return "planned";
    case PlanStatus::kNoPath: return "no_path";
    case PlanStatus::kStartInvalid: return "start_invalid";
    case PlanStatus::kGoalInvalid: return "goal_invalid";
  }
  return "?";
}

namespace {

// OMPL's process-wide seed must be set before its first RNG exists; every
// RNG we can reach (samplers, planners) is then re-seeded per request, and
// tree planners use linear nearest neighbours (GNAT draws its pivots from a
// global-seeded RNG), so a request alone determines its path.
void initOmpl() {
  static std::once_flag once;
  std::call_once(once, [] {
    ompl::msg::setLogLevel(ompl::msg::LOG_WARN);
    ompl::RNG::setSeed(1);
  });
}

std::uint_fast32_t mixSeed(std::uint64_t seed, std::uint64_t salt) {
  std::uint64_t z = seed + 0x9e3779b97f4a7c15ull * (salt + 1);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return static_cast<std::uint_fast32_t>((z ^ (z >> 31)) & 0xffffffffu);
}

class SeededSampler : public ob::RealVectorStateSampler {
 public:
  SeededSampler(const ob::StateSpace* space, std::uint_fast32_t seed) : ob::RealVectorStateSampler(space) {
    rng_.setLocalSeed(seed);
  }
};

// A planner whose own RNG (when it has one) starts from `seed`.
template <class P>
class Seeded : public P {
 public:
  Seeded(const ob::SpaceInformationPtr& si, std::uint_fast32_t seed) : P(si) {
    if constexpr (requires(Seeded & s) { s.rng_; }) this->rng_.setLocalSeed(seed);
    if constexpr (requires(Seeded & s) { s.template setNearestNeighbors<ompl::NearestNeighborsLinear>(); }) {
      this->template setNearestNeighbors<ompl::NearestNeighborsLinear>();
    }
  }
};

using Factory = std::function<ob::PlannerPtr(const ob::SpaceInformationPtr&, std::uint_fast32_t)>;

template <class P>
Factory factory() {
  return
      [](const ob::SpaceInformationPtr& si, std::uint_fast32_t seed) { return std::make_shared<Seeded<P>>(si, seed); };
}

const std::map<std::string, Factory>& planners() {
  static const std::map<std::string, Factory> table = {
      {"RRTConnect", factory<og::RRTConnect>()},
      {"RRT", factory<og::RRT>()},
      {"RRTstar", factory<og::RRTstar>()},
      {"BiTRRT", factory<og::BiTRRT>()},
      {"LazyRRT", factory<og::LazyRRT>()},
      {"PRM", factory<og::PRM>()},
      {"LazyPRM", factory<og::LazyPRM>()},
      {"KPIECE1", factory<og::KPIECE1>()},
      {"BKPIECE1", factory<og::BKPIECE1>()},
      {"LBKPIECE1", factory<og::LBKPIECE1>()},
      {"EST", factory<og::EST>()},
      {"BiEST", factory<og::BiEST>()},
      {"SBL", factory<og::SBL>()},
  };
  return table;
}

// Number of equal steps so that no arm point moves more than `resolution`.
int stepsFor(const ArmBody& arm, const Eigen::VectorXd& a, const Eigen::VectorXd& b, double resolution) {
  const auto& chain = arm.chain();
  double travel = 0.0;  // bound on point displacement (m)
  for (Eigen::Index i = 0; i < a.size(); ++i) {
    const double d = std::abs(b[i] - a[i]);
    travel += chain.isPrismatic(static_cast<int>(i)) ? d : d * arm.maxReach();
  }
  return std::max(1, static_cast<int>(std::ceil(travel / resolution)));
}

double msSince(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
}

}  // namespace

std::vector<std::string> knownPlanners() {
  std::vector<std::string> names;
  for (const auto& [name, f] : planners()) names.push_back(name);
  return names;
}

namespace {

// The points strictly between a and b at the resolution, checked in
// bisection order (a collision is found sooner on average than walking).
bool interiorValid(const ArmBody& arm, const StateValidity& valid, const Eigen::VectorXd& a, const Eigen::VectorXd& b,
                   double resolution, std::int64_t& checks) {
  const int n = stepsFor(arm, a, b, resolution);
  if (n < 2) return true;
  std::vector<std::pair<int, int>> queue{{0, n}};
  for (std::size_t k = 0; k < queue.size(); ++k) {
    const auto [lo, hi] = queue[k];
    if (hi - lo < 2) continue;
    const int mid = (lo + hi) / 2;
    ++checks;
    if (!valid(a + (b - a) * (static_cast<double>(mid) / n))) return false;
    queue.emplace_back(lo, mid);
    queue.emplace_back(mid, hi);
  }
  return true;
}

// OMPL's local planner, at our resolution (L1 joint step times the arm's
// reach) instead of OMPL's L2 fraction of the space extent.
class ArmMotionValidator : public ob::MotionValidator {
 public:
  ArmMotionValidator(const ob::SpaceInformationPtr& si, const ArmBody& arm, const StateValidity& valid,
                     double resolution, std::int64_t& checks)
      : ob::MotionValidator(si), arm_(arm), valid_fn_(valid), resolution_(resolution), checks_(checks) {}

  bool checkMotion(const ob::State* s1, const ob::State* s2) const override {
    const Eigen::VectorXd a = vec(s1), b = vec(s2);
    ++checks_;
    const bool ok = valid_fn_(b) && interiorValid(arm_, valid_fn_, a, b, resolution_, checks_);
    ok ? ++valid_ : ++invalid_;
    return ok;
  }

  bool checkMotion(const ob::State* s1, const ob::State* s2, std::pair<ob::State*, double>& last) const override {
    const Eigen::VectorXd a = vec(s1), b = vec(s2);
    const int n = stepsFor(arm_, a, b, resolution_);
    for (int k = 1; k <= n; ++k) {
      ++checks_;
      if (!valid_fn_(a + (b - a) * (static_cast<double>(k) / n))) {
        last.second = static_cast<double>(k - 1) / n;
        if (last.first) si_->getStateSpace()->interpolate(s1, s2, last.second, last.first);
        ++invalid_;
        return false;
      }
    }
    ++valid_;
    return true;
  }

 private:
  Eigen::VectorXd vec(const ob::State* s) const {
    const auto* v = s->as<ob::RealVectorStateSpace::StateType>();
    Eigen::VectorXd q(arm_.chain().dof());
    for (Eigen::Index i = 0; i < q.size(); ++i) q[i] = v->values[i];
    return q;
  }
  const ArmBody& arm_;
  const StateValidity& valid_fn_;
  double resolution_;
  std::int64_t& checks_;
};

}  // namespace

bool segmentValid(const ArmBody& arm, const StateValidity& valid, const Eigen::VectorXd& a, const Eigen::VectorXd& b,
                  double resolution, std::int64_t* checks) {
  std::int64_t local = 2;
  const bool ok = valid(a) && valid(b) && interiorValid(arm, valid, a, b, resolution, local);
  if (checks) *checks += local;
  return ok;
}

PlanResult planPath(const ArmBody& arm, const StateValidity& valid, const PlanRequest& request,
                    TimingRegistry* timing) {
  const auto& chain = arm.chain();
  validatePath(chain, {request.start, request.goal});
  if (!(request.resolution > 0) || !std::isfinite(request.resolution)) {
    throw ValidationError("plan: resolution must be > 0 m");
  }
  if (!(request.time_limit > 0) || !std::isfinite(request.time_limit)) {
    throw ValidationError("plan: time limit must be > 0 s");
  }
  if (request.shortcut_iterations < 0) throw ValidationError("plan: shortcut iterations must be >= 0");
  if (!(request.range >= 0) || !std::isfinite(request.range)) throw ValidationError("plan: range must be >= 0");
  const auto it = planners().find(request.planner);
  if (it == planners().end()) {
    std::string names;
    for (const auto& n : knownPlanners()) names += (names.empty() ? "" : ", ") + n;
    throw ValidationError("unknown planner '" + request.planner + "' (known: " + names + ")");
  }
  if (!valid) throw ValidationError("plan: no validity checker");

  PlanResult result;
  auto t0 = std::chrono::steady_clock::now();
  if (!valid(request.start)) {
    result.status = PlanStatus::kStartInvalid;
    return result;
  }
  if (!valid(request.goal)) {
    result.status = PlanStatus::kGoalInvalid;
    return result;
  }
  result.stats.checks = 2;
  if (segmentValid(arm, valid, request.start, request.goal, request.resolution, &result.stats.checks)) {
    result.status = PlanStatus::kStraightLine;
    result.path = {request.start, request.goal};
    result.stats.straight_ms = msSince(t0);
    if (timing) timing->add("motion/plan/straight", std::chrono::steady_clock::now() - t0);
    return result;
  }
  result.stats.straight_ms = msSince(t0);

  // OMPL.
  initOmpl();
  auto t1 = std::chrono::steady_clock::now();
  const unsigned n = static_cast<unsigned>(chain.dof());
  auto space = std::make_shared<ob::RealVectorStateSpace>(n);
  ob::RealVectorBounds bounds(n);
  for (unsigned i = 0; i < n; ++i) {
    const auto k = static_cast<Eigen::Index>(i);
    double lo = chain.lowerLimits()[k], hi = chain.upperLimits()[k];
    if (!std::isfinite(lo)) lo = std::min(-M_PI, std::min(request.start[k], request.goal[k]));
    if (!std::isfinite(hi)) hi = std::max(M_PI, std::max(request.start[k], request.goal[k]));
    if (hi <= lo) hi = lo + 1e-9;  // a joint fixed by its limits
    bounds.setLow(i, lo);
    bounds.setHigh(i, hi);
  }
  space->setBounds(bounds);
  const std::uint_fast32_t sampler_seed = mixSeed(request.seed, 1);
  space->setStateSamplerAllocator(
      [sampler_seed](const ob::StateSpace* s) { return std::make_shared<SeededSampler>(s, sampler_seed); });
  // Motions are checked by ArmMotionValidator; where OMPL still steps by its
  // own L2 fraction (e.g. interpolation), keep it as fine: L1 <= sqrt(n) L2.
  const double step = request.resolution / (arm.maxReach() * std::sqrt(static_cast<double>(n)));
  space->setLongestValidSegmentFraction(std::min(1.0, step / space->getMaximumExtent()));
  auto si = std::make_shared<ob::SpaceInformation>(space);
  std::int64_t ompl_checks = 0;
  Eigen::VectorXd scratch(static_cast<Eigen::Index>(n));
  si->setStateValidityChecker([&](const ob::State* s) {
    const auto* v = s->as<ob::RealVectorStateSpace::StateType>();
    for (unsigned i = 0; i < n; ++i) scratch[static_cast<Eigen::Index>(i)] = v->values[i];
    ++ompl_checks;
    return valid(scratch);
  });
  // Motion checks count their own validity calls (ArmMotionValidator).
  const StateValidity counted = valid;
  si->setMotionValidator(std::make_shared<ArmMotionValidator>(si, arm, counted, request.resolution, ompl_checks));
  si->setup();
  auto pdef = std::make_shared<ob::ProblemDefinition>(si);
  ob::ScopedState<ob::RealVectorStateSpace> start(space), goal(space);
  for (unsigned i = 0; i < n; ++i) {
    start[i] = request.start[static_cast<Eigen::Index>(i)];
    goal[i] = request.goal[static_cast<Eigen::Index>(i)];
  }
  pdef->setStartAndGoalStates(start, goal);
  ob::PlannerPtr planner = it->second(si, mixSeed(request.seed, 2));
  if (request.range > 0 && planner->params().hasParam("range")) {
    planner->params().setParam("range", std::to_string(request.range));
  }
  planner->setProblemDefinition(pdef);
  // (Choosing linear nearest neighbours already ran setup for some planners.)
  if (!planner->isSetup()) planner->setup();
  const ob::PlannerStatus status = planner->solve(ob::timedPlannerTerminationCondition(request.time_limit));
  result.stats.checks += ompl_checks;
  result.stats.ompl_ms = msSince(t1);
  if (timing) timing->add("motion/plan/ompl", std::chrono::steady_clock::now() - t1);
  if (status != ob::PlannerStatus::EXACT_SOLUTION || !pdef->getSolutionPath()) {
    result.status = PlanStatus::kNoPath;
    return result;
  }
  const auto* geometric = pdef->getSolutionPath()->as<og::PathGeometric>();
  JointPath path;
  for (std::size_t k = 0; k < geometric->getStateCount(); ++k) {
    const auto* v = geometric->getState(static_cast<unsigned>(k))->as<ob::RealVectorStateSpace::StateType>();
    Eigen::VectorXd q(static_cast<Eigen::Index>(n));
    for (unsigned i = 0; i < n; ++i) q[static_cast<Eigen::Index>(i)] = v->values[i];
    path.push_back(q);
  }
  result.stats.raw_waypoints = path.size();
  // OMPL checked its segments at its own resolution; ours is the one that counts.
  path.front() = request.start;
  path.back() = request.goal;

  // Shortcutting: join random pairs of waypoints whose straight segment is free.
  auto t2 = std::chrono::steady_clock::now();
  std::mt19937_64 rng(mixSeed(request.seed, 3));
  for (int k = 0; k < request.shortcut_iterations && path.size() > 2; ++k) {
    std::uniform_int_distribution<std::size_t> pick(0, path.size() - 1);
    std::size_t a = pick(rng), b = pick(rng);
    if (a > b) std::swap(a, b);
    if (b - a < 2) continue;
    if (segmentValid(arm, valid, path[a], path[b], request.resolution, &result.stats.checks)) {
      path.erase(path.begin() + static_cast<std::ptrdiff_t>(a) + 1, path.begin() + static_cast<std::ptrdiff_t>(b));
    }
  }
  // Every remaining segment must pass at our resolution (OMPL checks at least
  // as finely, but at other points). A collision found only here makes the
  // answer kNoPath rather than an unchecked path.
  JointPath checked{path.front()};
  for (std::size_t i = 1; i < path.size(); ++i) {
    if (!segmentValid(arm, valid, path[i - 1], path[i], request.resolution, &result.stats.checks)) {
      result.status = PlanStatus::kNoPath;
      result.path.clear();
      result.stats.shortcut_ms = msSince(t2);
      return result;
    }
    checked.push_back(path[i]);
  }
  result.stats.shortcut_ms = msSince(t2);
  if (timing) timing->add("motion/plan/shortcut", std::chrono::steady_clock::now() - t2);
  result.status = PlanStatus::kPlanned;
  result.path = std::move(checked);
  return result;
}

}  // namespace kvp::motion
