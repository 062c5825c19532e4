#include "server/dds_executions.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <nlohmann/json.hpp>
#include <set>

#include "core/error.h"
#include "core/log.h"
#include "kvp/scene_edit.h"
#include "server/cluster.h"

namespace kvp::server {

namespace {

// The scene plan an execution walks (replaced by each replan), the snapshot
// it was made in, and what the arms held when it started. Written by the
// replanner on the execution's thread, read by handledObjects().
struct Walk {
  mutable std::mutex mutex;
  std::shared_ptr<const ScenePlanResult> plan;
  std::shared_ptr<const Scene> scene;
  std::map<std::string, std::string> holding;
};

bool hasReturned(execution::ExecutionState state) {
  using S = execution::ExecutionState;
  return state == S::kSucceeded || state == S::kFailed || state == S::kCancelled;
}

// What a job that has not ended reports: once its executor returns, the
// scene and the record are brought up to date before anyone is told it
// ended (the next plan must start from the edited scene).
execution::ExecutionState stillRunning(execution::ExecutionState state) {
  return hasReturned(state) ? execution::ExecutionState::kRunning : state;
}

}  // namespace

struct Executions::Job {
  std::string id, plan_id;
  std::vector<std::string> robots;  // the scene's: those it may command
  std::vector<std::string> warnings;
  std::mutex record_mutex;  // orders the store writes: a checkpoint never follows the last one
  bool recorded_end = false;
  double speed = 1.0;
  std::shared_ptr<const Scene> scene;
  execution::ExecutablePlan plan;
  std::unique_ptr<execution::Executor> executor;
  std::shared_ptr<Walk> walk;
  std::thread thread;
  mutable std::mutex mutex;
  std::condition_variable ended_cv;
  bool ended = false;
  execution::ExecutionResult result;  // when ended
};

Executions::Executions(DdsBridge& bridge, execution::ExecutionOptions defaults, int max_kept, Store* store)
    : bridge_(bridge), defaults_(std::move(defaults)), max_kept_(max_kept), store_(store) {
  defaults_.validate();
  if (max_kept_ < 1) throw ValidationError("executions: max_kept must be >= 1");
  if (store_) {
    // In a cluster, only this replica's own (from before it restarted) and
    // those of replicas no longer heard from; alone, every running one.
    Cluster* cluster = store_->cluster();
    interrupt(cluster ? cluster->adoptOrphanExecutions("") : store_->executionsIn("running"),
              "kvp-server stopped during this execution; its robots are sent a stop when they are heard");
  }
  keeper_ = std::thread([this] { keep(); });
}

void Executions::interrupt(const std::vector<StoredRecord>& records, const std::string& reason) {
  for (const StoredRecord& r : records) {
    auto body = nlohmann::ordered_json::parse(r.body, nullptr, false);
    if (!body.is_object()) body = nlohmann::ordered_json{{"execution_id", r.id}};
    body["state"] = "interrupted";
    body["reason"] = reason;
    body["current_node"] = -1;
    if (const auto it = body.find("robots"); it != body.end() && it->is_array()) {
      for (const auto& robot : *it) {
        if (robot.is_string()) to_stop_.insert(robot.get<std::string>());
      }
    }
    store_->putExecution({r.id, "interrupted", body.dump()});
    log()->warn("execution {} recorded as interrupted: {}", r.id, reason);
  }
}

void Executions::keep() {
  using Clock = std::chrono::steady_clock;
  auto stop_until = Clock::now() + std::chrono::minutes(5);
  Cluster* cluster = store_ ? store_->cluster() : nullptr;
  std::map<std::string, std::size_t> written;  // execution -> trace entries at its last checkpoint
  auto next_adoption = Clock::now();
  std::unique_lock lock(mutex_);
  while (!stopping_) {
    // Every second while there is something to do; asleep otherwise, until
    // an execution starts.
    // In a cluster, each lease at least: another replica's executions may
    // be orphaned.
    if ((to_stop_.empty() || Clock::now() >= stop_until) && runningLocked().empty() && !cluster) {
      keeper_cv_.wait(lock, [this] { return stopping_ || !runningLocked().empty(); });
    } else {
      keeper_cv_.wait_for(lock, std::chrono::seconds(1), [this] { return stopping_; });
    }
    if (stopping_) break;
    if (cluster && Clock::now() >= next_adoption) {
      next_adoption = Clock::now() + std::chrono::milliseconds(cluster->leaseMs());
      const std::string here = runningLocked();
      lock.unlock();
      std::vector<StoredRecord> orphans;
      try {
        orphans = cluster->adoptOrphanExecutions(here);
      } catch (const std::exception& e) {
        log()->warn("cluster: cannot look for orphaned executions: {}", e.what());
      }
      lock.lock();
      // Not this process's own executions: one may have started, or ended
      // but not yet been recorded, since `here` was read.
      orphans.erase(std::remove_if(orphans.begin(), orphans.end(),
                                   [this](const StoredRecord& r) { return jobs_.count(r.id) > 0; }),
                    orphans.end());
      if (!orphans.empty()) {
        try {
          interrupt(orphans, "the replica running this execution stopped; replica " + cluster->replica() +
                                 " took its robots over and sent them a stop");
        } catch (const std::exception& e) {
          log()->error("cluster: adopting executions: {}", e.what());
        }
        stop_until = Clock::now() + std::chrono::minutes(5);
      }
    }
    // Stops for the robots of interrupted executions, once each is heard.
    if (!to_stop_.empty() && Clock::now() < stop_until) {
      for (const std::string& robot : bridge_.robots()) {
        if (!to_stop_.erase(robot)) continue;
        execution::TrajectoryCommand stop;
        stop.robot = robot;
        stop.command_id = "stop-after-restart";
        bridge_.sendTrajectory(stop);
        log()->warn("robot {} sent a stop: the execution commanding it was interrupted", robot);
      }
    }
    // A checkpoint of the running execution when its trace has grown.
    const std::string id = runningLocked();
    if (id.empty() || !store_) continue;
    std::shared_ptr<Job> job = jobs_.at(id);
    lock.unlock();
    nlohmann::ordered_json body = jsonOf(*job);
    std::size_t entries = body.contains("trace") ? body["trace"].size() : 0;
    // Cut off from the database for a lease and a half: another replica may
    // adopt this execution after two, so it stops here first.
    if (cluster && cluster->heartbeatAgeMs() > cluster->leaseMs() * 3 / 2) {
      std::lock_guard job_lock(job->mutex);
      if (!job->ended && !hasReturned(job->executor->snapshot().result.state)) {
        log()->error("execution {}: no heartbeat reached the database for {} ms: stopping it here", id,
                     cluster->heartbeatAgeMs());
        job->executor->cancel();
      }
    }
    // In a cluster every second (the write fails once another replica has
    // adopted it); alone when the trace has grown.
    if (cluster || !written.count(id) || written[id] != entries) {
      written[id] = entries;
      bool adopted = false;
      {
        std::lock_guard record_lock(job->record_mutex);
        try {
          if (!job->recorded_end) store_->putExecution({id, "running", body.dump()});
        } catch (const ExecutionAdopted& e) {
          adopted = true;
          log()->error("{}: stopping it here", e.what());
        } catch (const std::exception& e) {
          log()->error("execution {}: {}", id, e.what());
        }
      }
      // Another replica has its robots now: never two commanding them.
      if (adopted) {
        std::lock_guard job_lock(job->mutex);
        if (!job->ended) job->executor->cancel();
      }
    }
    lock.lock();
  }
}

void Executions::record(Job& job) {
  if (!store_) return;
  nlohmann::ordered_json body = jsonOf(job);
  std::string state = body.value("state", "failed");
  std::lock_guard record_lock(job.record_mutex);
  job.recorded_end = true;
  try {
    store_->putExecution({job.id, state, body.dump()});
  } catch (const std::exception& e) {
    log()->error("execution {}: {}", job.id, e.what());
  }
}

Executions::~Executions() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  keeper_cv_.notify_all();
  if (keeper_.joinable()) keeper_.join();
  std::vector<std::shared_ptr<Job>> jobs;
  {
    std::lock_guard lock(mutex_);
    for (auto& [id, job] : jobs_) jobs.push_back(job);
  }
  for (auto& job : jobs) {
    job->executor->cancel();
    if (job->thread.joinable()) job->thread.join();
  }
}

namespace {

// What a walk carried out of an action node: its gripper commands (what it
// took or put down) and whether its arm arrived at the motion's goal.
struct Carried {
  bool objects = true, arrived = true;
};
using CarriedOut = std::function<std::optional<Carried>(int node)>;  // nullopt: not carried out

// The walk of `plan` from its root along the sensed outcomes, up to `stop`
// (a leaf, or a branch not sensed yet), each action node applied as
// `carried` says.
Standing walkStanding(const ScenePlanResult& plan, const Scene& scene,
                      const std::map<std::string, std::string>& holding, int stop,
                      const std::map<std::string, std::string>& sensed, const CarriedOut& carried) {
  Standing st;
  st.arm_at = plan.start_at;
  st.holding = holding;
  std::map<std::string, std::string> at_place;  // location -> object standing there
  std::set<std::string> held;
  for (const auto& [arm, object] : holding) held.insert(object);
  for (const auto& o : scene.objects()) {
    if (o.location >= 0 && !held.count(o.name)) {
      at_place[scene.locations()[static_cast<std::size_t>(o.location)].name] = o.name;
    }
  }
  const knowledge::Plan& p = plan.result.plan;
  int n = p.root;
  for (std::size_t steps = 0; n >= 0 && n != stop && steps <= p.nodes.size(); ++steps) {
    const knowledge::PlanNode& pn = p.nodes.at(static_cast<std::size_t>(n));
    if (pn.kind == knowledge::PlanNode::Kind::kDone) break;
    if (pn.kind == knowledge::PlanNode::Kind::kBranch) {
      auto v = sensed.find(pn.branch);
      if (v == sensed.end()) break;  // not sensed yet: the walk stands here
      int next = -1;
      for (const auto& [label, child] : pn.on) {
        if (label == v->second) next = child;
      }
      n = next;
      continue;
    }
    const std::optional<Carried> c = carried(n);
    auto m = plan.node_motion.find(n);
    if (c && m != plan.node_motion.end()) {
      const ActionMotion& motion = plan.motions.at(static_cast<std::size_t>(m->second));
      for (const auto& seg : motion.segments) {
        if (seg.kind != MotionSegment::Kind::kGripper || !c->objects) continue;
        if (seg.close) {
          auto there = at_place.find(motion.to);
          if (there != at_place.end()) {
            st.holding[motion.manipulator] = there->second;
            st.placed.erase(there->second);
            at_place.erase(there);
          }
        } else if (auto h = st.holding.find(motion.manipulator); h != st.holding.end()) {
          at_place[motion.to] = h->second;
          st.placed[h->second] = motion.to;
          st.holding.erase(h);
        }
      }
      if (motion.to.empty() || !c->arrived) {
        st.arm_at.erase(motion.manipulator);  // moved to no place (a move request), or stopped on its way
      } else {
        st.arm_at[motion.manipulator] = motion.to;
      }
    }
    n = pn.next;
  }
  return st;
}

}  // namespace

Standing standingAt(const ScenePlanResult& plan, const Scene& scene, const std::map<std::string, std::string>& holding,
                    int node, const std::map<std::string, std::string>& sensed) {
  return walkStanding(plan, scene, holding, node, sensed, [](int) { return Carried{}; });
}

Standing standingAfter(const ScenePlanResult& plan, const Scene& scene,
                       const std::map<std::string, std::string>& holding, const std::set<int>& done,
                       const std::map<std::string, std::string>& sensed) {
  return walkStanding(plan, scene, holding, -1, sensed,
                      [&](int node) { return done.count(node) ? std::optional<Carried>(Carried{}) : std::nullopt; });
}

Standing standingAfterFault(const ScenePlanResult& plan, const Scene& scene,
                            const std::map<std::string, std::string>& holding,
                            const execution::ExecutionResult& result) {
  // The trace of the last walk: a replan that switched plans began a new
  // one (one that found no plan did not).
  std::size_t from = 0;
  for (std::size_t i = result.trace.size(); i-- > 0;) {
    const execution::TraceEntry& e = result.trace[i];
    if (e.kind == "replan" && e.value.rfind("new plan", 0) == 0) {
      from = i + 1;
      break;
    }
  }
  // Per action node: ended, or how far it got (a gripper command counts
  // once a later move of the node has begun: it succeeded).
  struct Progress {
    bool ended = false, gripping = false, gripped = false;
    int moved = 0;
  };
  std::map<int, Progress> started;
  for (std::size_t i = from; i < result.trace.size(); ++i) {
    const execution::TraceEntry& e = result.trace[i];
    if (e.node < 0) continue;
    if (e.kind == "action") started[e.node] = Progress{};
    auto it = started.find(e.node);
    if (it == started.end()) continue;
    Progress& p = it->second;
    if (e.kind == "ended") p.ended = true;
    if (e.kind == "gripper") p.gripping = true;
    if (e.kind == "move" && p.gripping) p.gripped = true;
    if (e.kind == "moved") ++p.moved;
  }
  return walkStanding(plan, scene, holding, -1, result.sensed, [&](int node) -> std::optional<Carried> {
    auto it = started.find(node);
    if (it == started.end()) return std::nullopt;
    if (it->second.ended) return Carried{};
    auto m = plan.node_motion.find(node);
    if (m == plan.node_motion.end()) return std::nullopt;
    int moves = 0;
    for (const MotionSegment& seg : plan.motions.at(static_cast<std::size_t>(m->second)).segments)
      moves += seg.kind == MotionSegment::Kind::kMove;
    return Carried{it->second.gripped, it->second.moved >= moves};
  });
}

Scene sceneStanding(const Scene& scene, const Standing& standing, const std::map<std::string, std::string>& sensed) {
  std::vector<SceneObject> objects = scene.objects();
  std::set<std::string> held;
  for (const auto& [arm, object] : standing.holding) held.insert(object);
  for (auto& o : objects) {
    if (auto p = standing.placed.find(o.name); p != standing.placed.end()) {
      int l = scene.findLocation(p->second);
      if (l >= 0) {
        o.location = l;
        o.pose = scene.locations()[static_cast<std::size_t>(l)].pose;
      }
    }
    if (held.count(o.name)) o.location = -1;
    for (const auto& [fluent, value] : sensed) {
      // "p(o)": a unary attribute of this object.
      auto open = fluent.find('(');
      if (open == std::string::npos || fluent.back() != ')') continue;
      if (fluent.substr(open + 1, fluent.size() - open - 2) != o.name) continue;
      if (value == "true" || value == "false") o.attributes[fluent.substr(0, open)] = value == "true";
    }
  }
  // The scene may have another object where the plan has put one (vision
  // moved or added it there before the detection rules knew the plan's
  // places): refuse such a scene rather than plan on two objects in one
  // place.
  std::map<int, const SceneObject*> taken;
  for (const SceneObject& o : objects) {
    if (o.location < 0 || scene.locations()[static_cast<std::size_t>(o.location)].rack) continue;
    auto [it, first] = taken.emplace(o.location, &o);
    if (first) continue;
    std::string a = it->second->name, b = o.name;
    if (standing.placed.count(a)) std::swap(a, b);  // b: the one the plan put there, if any
    throw Error(ErrorCode::kConflict, "location '" + scene.locations()[static_cast<std::size_t>(o.location)].name +
                                          "' would hold both '" + a + "' and '" + b + "'" +
                                          (standing.placed.count(b) ? " (put there by the running plan)" : ""));
  }
  return SceneEditor::withObjects(scene, std::move(objects));
}

void Executions::onSucceeded(Succeeded handler) {
  std::lock_guard lock(mutex_);
  on_succeeded_ = std::move(handler);
}

std::optional<Standing> Executions::lastStanding() const {
  std::lock_guard lock(mutex_);
  return last_standing_;
}

void Executions::setReplanner(execution::Replanner replanner) {
  std::lock_guard lock(mutex_);
  replanner_ = std::move(replanner);
}

std::string Executions::start(const ExecutionRequest& request) {
  if (!request.scene) throw ValidationError("execute: no scene");
  if (!request.plan) throw ValidationError("execute: no plan");
  if (request.plan->result.status != knowledge::PlanStatus::kSolved)
    throw ValidationError("execute: plan " + request.plan_id + " is " +
                          knowledge::toString(request.plan->result.status) + ", not solved");
  if (!std::isfinite(request.speed) || request.speed <= 0.0 || request.speed > 1000.0)
    throw ValidationError("execute: speed must be in (0, 1000]", Location{"", 0, 0, "speed"});
  auto job = std::make_shared<Job>();
  job->plan_id = request.plan_id;
  job->speed = request.speed;
  job->scene = request.scene;
  job->plan = execution::ExecutablePlan::fromScenePlan(*request.plan);
  execution::ExecutionOptions options = defaults_;
  options.speed = request.speed;
  job->executor = std::make_unique<execution::Executor>(job->scene, bridge_, &bridge_, options);
  std::lock_guard lock(mutex_);
  if (const std::string r = runningLocked(); !r.empty())
    throw Error(ErrorCode::kConflict, "execute: execution " + r + " is still running (the robots are shared)");
  if (replanner_) job->executor->setReplanner(replanner_);
  job->walk = std::make_shared<Walk>();
  job->walk->plan = request.plan;
  job->walk->scene = request.scene;
  job->walk->holding = request.scene_request.problem.holding;
  if (request.domain && request.session) {
    // Replan on the scene as it is now, from where the execution stands.
    std::shared_ptr<Walk> current = job->walk;
    auto domain = request.domain;
    auto session = request.session;
    ScenePlanRequest base = request.scene_request;
    base.limits.cancel = nullptr;
    job->executor->setReplanner([current, domain, session,
                                 base](const execution::ReplanRequest& r) -> std::optional<execution::ExecutablePlan> {
      std::shared_ptr<const ScenePlanResult> walked;
      std::shared_ptr<const Scene> walked_scene;
      std::map<std::string, std::string> walked_holding;
      {
        std::lock_guard lock(current->mutex);
        walked = current->plan;
        walked_scene = current->scene;
        walked_holding = current->holding;
      }
      Standing st = standingAfter(*walked, *walked_scene, walked_holding, r.done, r.sensed);
      // Vision saw these since the plan last put them down: the scene has
      // them where they now are.
      for (const std::string& o : r.moved_objects) st.placed.erase(o);
      // The objects vision reported reach the scene through the
      // detection thread: give it a moment.
      std::shared_ptr<const Session> now = session();
      for (int wait = 0; now && wait < 40; ++wait) {
        bool all = true;
        for (const auto& o : r.new_objects) all = all && now->scene().findObject(o) >= 0;
        if (all) break;
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        now = session();
      }
      if (!now) return std::nullopt;
      auto scene = std::make_shared<const Scene>(sceneStanding(now->scene(), st, r.sensed));
      auto next = now->update(scene);
      ScenePlanRequest spr = base;
      spr.problem.arm_at = st.arm_at;
      spr.problem.holding = st.holding;
      auto result = std::make_shared<const ScenePlanResult>(next->plan(*domain, spr));
      if (result->result.status != knowledge::PlanStatus::kSolved) return std::nullopt;
      {
        std::lock_guard lock(current->mutex);
        current->plan = result;
        current->scene = scene;
        current->holding = st.holding;
      }
      return execution::ExecutablePlan::fromScenePlan(*result);
    });
  }
  job->id = "x" + std::to_string(store_ ? store_->next("execution") : next_++);
  for (const auto& r : request.scene->robots()) job->robots.push_back(r.name);
  if (request.plan->motions.empty() && !request.plan->result.plan.empty()) {
    // A domain without geometry on the scene: it "succeeds" with the robots
    // standing still.
    job->warnings.push_back("the plan has no motions: no robot is commanded (is the domain one without geometry?)");
  }
  if (store_) {
    // Written before the answer gives the id; a store that cannot write
    // refuses the execution (503) before a robot moves.
    // In a cluster, only while no other replica runs one.
    nlohmann::ordered_json body = jsonOf(*job);
    body["state"] = "running";
    if (Cluster* cluster = store_->cluster()) {
      cluster->startExecution({job->id, "running", body.dump()});
    } else {
      store_->putExecution({job->id, "running", body.dump()});
    }
  }
  jobs_.emplace(job->id, job);
  order_.push_back(job->id);
  keeper_cv_.notify_all();  // checkpoints from now on
  // Forget the oldest finished executions beyond max_kept.
  while (static_cast<int>(order_.size()) > max_kept_) {
    auto old = jobs_.find(order_.front());
    bool ended;
    {
      std::lock_guard job_lock(old->second->mutex);
      ended = old->second->ended;
    }
    if (!ended) break;
    if (old->second->thread.joinable()) old->second->thread.join();
    jobs_.erase(old);
    order_.erase(order_.begin());
  }
  job->thread = std::thread([this, job] {
    execution::ExecutionResult result;
    try {
      result = job->executor->run(job->plan, job->id);
    } catch (const std::exception& e) {
      result.state = execution::ExecutionState::kFailed;
      result.reason = e.what();
    }
    // Where it left the arms and the objects: the next plan starts there.
    std::optional<Standing> standing;
    const bool succeeded = result.state == execution::ExecutionState::kSucceeded;
    if (job->walk) {
      try {
        std::lock_guard walk_lock(job->walk->mutex);
        standing = succeeded
                       ? standingAt(*job->walk->plan, *job->walk->scene, job->walk->holding, result.leaf, result.sensed)
                       : standingAfterFault(*job->walk->plan, *job->walk->scene, job->walk->holding, result);
      } catch (const std::exception& e) {
        log()->error("execution {}: where it ended is not known: {}", job->id, e.what());
      }
    }
    Succeeded on_succeeded;
    {
      std::lock_guard lock(mutex_);
      last_standing_ = standing;
      on_succeeded = on_succeeded_;
    }
    if (succeeded && standing && on_succeeded) {
      try {
        on_succeeded(*standing, result.sensed);
      } catch (const std::exception& e) {
        log()->error("execution {}: the scene could not be brought up to date: {}", job->id, e.what());
      }
    }
    {
      std::lock_guard lock(job->mutex);
      job->result = std::move(result);
      job->ended = true;
    }
    record(*job);  // before anyone is told it ended
    std::lock_guard lock(job->mutex);
    job->ended_cv.notify_all();
  });
  return job->id;
}

std::string Executions::startMoves(std::shared_ptr<const Scene> scene, const ArmMoves& moves,
                                   const std::string& plan_id, double speed) {
  auto plan = std::make_shared<ScenePlanResult>();
  plan->result.status = knowledge::PlanStatus::kSolved;
  knowledge::Plan& p = plan->result.plan;
  int next = p.addDone();
  for (auto m = moves.motions.rbegin(); m != moves.motions.rend(); ++m) {
    next = p.addAction(m->action, {m->manipulator}, next);
    plan->node_motion[next] = static_cast<int>(plan->motions.size());
    ActionMotion motion = *m;
    motion.id = static_cast<int>(plan->motions.size());
    plan->motions.push_back(std::move(motion));
  }
  p.root = next;
  std::optional<Standing> last = lastStanding();
  if (last) plan->start_at = last->arm_at;
  ExecutionRequest request;
  request.scene = std::move(scene);
  request.plan = plan;
  request.plan_id = plan_id;
  request.speed = speed;
  if (last) request.scene_request.problem.holding = last->holding;
  return start(request);
}

std::shared_ptr<Executions::Job> Executions::findKept(const std::string& id) const {
  std::lock_guard lock(mutex_);
  auto it = jobs_.find(id);
  return it == jobs_.end() ? nullptr : it->second;
}

std::shared_ptr<Executions::Job> Executions::find(const std::string& id) const {
  if (auto job = findKept(id)) return job;
  if (store_ && store_->execution(id)) {
    throw Error(ErrorCode::kConflict, "execution " + id + " has already ended (before kvp-server restarted)");
  }
  throw NotFoundError("no execution '" + id + "'");
}

std::shared_ptr<Executions::Job> Executions::runningJob() const {
  std::lock_guard lock(mutex_);
  const std::string id = runningLocked();
  return id.empty() ? nullptr : jobs_.at(id);
}

std::optional<Executions::Now> Executions::now() const {
  std::shared_ptr<Job> job = runningJob();
  if (!job || !job->walk) return std::nullopt;
  const execution::Executor::Snapshot snap = job->executor->snapshot();
  std::shared_ptr<const ScenePlanResult> plan;
  Now out;
  out.job = job;
  std::map<std::string, std::string> holding;
  {
    std::lock_guard lock(job->walk->mutex);
    plan = job->walk->plan;
    out.scene = job->walk->scene;
    holding = job->walk->holding;
  }
  for (const auto& [arm, object] : holding) out.held_at_start.insert(object);
  const int node = snap.current_node;
  const auto& nodes = plan->result.plan.nodes;
  if (node < 0 || node >= static_cast<int>(nodes.size())) {
    out.before.holding = out.after.holding = holding;
    return out;
  }
  out.before = standingAt(*plan, *out.scene, holding, node, snap.result.sensed);
  const knowledge::PlanNode& current = nodes[static_cast<std::size_t>(node)];
  out.after = current.kind == knowledge::PlanNode::Kind::kAction && current.next >= 0
                  ? standingAt(*plan, *out.scene, holding, current.next, snap.result.sensed)
                  : out.before;
  return out;
}

std::set<std::string> Executions::handledObjects() const {
  const std::optional<Now> n = now();
  if (!n) return {};
  // Held before the current action, and after it: together what it holds,
  // picks up or puts down.
  std::set<std::string> out = n->held_at_start;
  for (const auto& [arm, object] : n->before.holding) out.insert(object);
  for (const auto& [arm, object] : n->after.holding) out.insert(object);
  return out;
}

std::map<std::string, std::string> Executions::planPlaces() const {
  const std::optional<Now> n = now();
  if (!n) return {};
  std::map<std::string, std::string> out;
  for (const auto& [object, location] : n->before.placed) out[location] = object;
  for (const auto& [object, location] : n->after.placed) out[location] = object;
  return out;
}

bool Executions::noteObjectMoved(const std::string& object, const std::string& how, const std::string& location) {
  const std::optional<Now> n = now();
  std::shared_ptr<Job> job = n ? n->job : runningJob();
  if (!job) return false;
  execution::TraceEntry e;
  e.kind = "object moved";
  e.text = object;
  e.value = how;
  job->executor->note(std::move(e));
  if (!n) return false;
  for (const auto& [arm, held] : n->after.holding)
    if (held == object) return false;  // the plan's hand has it
  // Where the plan has it after its current action: where it put it, else
  // where it stood in the scene the plan was made in.
  std::string expected;
  if (auto p = n->after.placed.find(object); p != n->after.placed.end()) {
    expected = p->second;
  } else if (int i = n->scene->findObject(object); i >= 0) {
    const int l = n->scene->objects()[static_cast<std::size_t>(i)].location;
    if (l >= 0) expected = n->scene->locations()[static_cast<std::size_t>(l)].name;
  }
  if (!location.empty() && location == expected) return false;  // where the plan has it: nothing to replan
  return job->executor->replanFor(object);
}

std::string Executions::running() const {
  std::lock_guard lock(mutex_);
  return runningLocked();
}

std::string Executions::latest() const {
  std::lock_guard lock(mutex_);
  std::string id = runningLocked();
  if (id.empty() && !order_.empty()) id = order_.back();
  return id;
}

std::string Executions::runningLocked() const {
  for (const auto& [id, job] : jobs_) {
    std::lock_guard lock(job->mutex);
    if (!job->ended) return id;
  }
  return "";
}

nlohmann::ordered_json Executions::json(const std::string& id) const {
  if (std::shared_ptr<Job> job = findKept(id)) return jsonOf(*job);
  if (store_) {
    if (std::optional<StoredRecord> kept = store_->execution(id)) {
      auto body = nlohmann::ordered_json::parse(kept->body, nullptr, false);
      if (body.is_object()) return body;
    }
  }
  throw NotFoundError("no execution '" + id + "'");
}

std::vector<std::string> Executions::warnings(const std::string& id) const {
  if (std::shared_ptr<Job> job = findKept(id)) return job->warnings;  // written before start() returns
  return {};
}

nlohmann::ordered_json Executions::jsonOf(const Job& job_ref) const {
  const Job* job = &job_ref;
  execution::ExecutionResult result;
  int node;
  {
    std::lock_guard lock(job->mutex);
    if (job->ended) {
      result = job->result;
      node = -1;
    } else {
      execution::Executor::Snapshot s = job->executor->snapshot();
      result = std::move(s.result);
      node = s.current_node;
      // The executor has returned but the scene and the record are being
      // brought up to date: not ended yet for anyone who asks.
      result.state = stillRunning(result.state);
    }
  }
  nlohmann::ordered_json j;
  j["execution_id"] = job->id;
  j["plan_id"] = job->plan_id;
  j["speed"] = job->speed;
  nlohmann::ordered_json body = execution::toJson(result, node);
  for (auto& [k, v] : body.items()) j[k] = std::move(v);
  j["robots"] = job->robots;
  if (!job->warnings.empty()) j["warnings"] = job->warnings;
  return j;
}

execution::ExecutionState Executions::state(const std::string& id) const {
  std::shared_ptr<Job> job = find(id);
  std::lock_guard lock(job->mutex);
  return job->ended ? job->result.state : stillRunning(job->executor->snapshot().result.state);
}

bool Executions::cancel(const std::string& id) {
  std::shared_ptr<Job> job = findKept(id);
  if (!job) {
    if (store_ && store_->execution(id)) return false;  // ended before the restart
    throw NotFoundError("no execution '" + id + "'");
  }
  std::lock_guard lock(job->mutex);
  // Ended, or its last step is done and only the bookkeeping is left.
  if (job->ended || hasReturned(job->executor->snapshot().result.state)) return false;
  job->executor->cancel();
  return true;
}

void Executions::sense(const std::string& id, const std::string& fluent, const std::string& value) {
  std::shared_ptr<Job> job = find(id);
  std::lock_guard lock(job->mutex);
  if (job->ended) throw Error(ErrorCode::kConflict, "execution " + id + " has already ended");
  job->executor->injectSense(fluent, value);
}

bool Executions::wait(const std::string& id, std::chrono::milliseconds timeout) const {
  std::shared_ptr<Job> job = find(id);
  std::unique_lock lock(job->mutex);
  return job->ended_cv.wait_for(lock, timeout, [&] { return job->ended; });
}

nlohmann::ordered_json Executions::robotsJson() const {
  nlohmann::ordered_json robots = nlohmann::ordered_json::array();
  for (const RobotInfo& r : bridge_.robotInfo()) {
    nlohmann::ordered_json joints = nlohmann::ordered_json::array();
    for (std::size_t i = 0; i < r.names.size(); ++i) {
      nlohmann::ordered_json j{{"name", r.names[i]}, {"position", r.positions[i]}};
      if (i < r.velocities.size()) j["velocity"] = r.velocities[i];
      joints.push_back(std::move(j));
    }
    robots.push_back({{"robot", r.robot},
                      {"live", r.live},
                      {"age", r.age},
                      {"stamp_ns", r.stamp_ns},
                      {"samples", r.samples},
                      {"joints", std::move(joints)}});
  }
  return nlohmann::ordered_json{{"robots", std::move(robots)}};
}

nlohmann::ordered_json Executions::knowledgeJson() const {
  nlohmann::ordered_json objects = nlohmann::ordered_json::array();
  for (const ObjectInfo& o : bridge_.objectInfo()) {
    objects.push_back({{"object", o.object},
                       {"type", o.type},
                       {"sensor", o.sensor},
                       {"age", o.age},
                       {"confidence", o.confidence},
                       {"pose",
                        {{"position", {o.pose.x, o.pose.y, o.pose.z}},
                         {"orientation", {o.pose.qx, o.pose.qy, o.pose.qz, o.pose.qw}}}},
                       {"attributes", o.attributes}});
  }
  return nlohmann::ordered_json{{"objects", std::move(objects)},
                                {"invalid_samples", bridge_.invalidSamples()},
                                {"dropped_samples", bridge_.droppedSamples()},
                                {"forgotten_entries", bridge_.forgottenEntries()},
                                {"reader_renewals", bridge_.readerRenewals()}};
}

}  // namespace kvp::server
