#pragma once
// Executions: the plan executions of kvp-server over its DdsBridge, for the
// /v1/execute, /v1/executions/{id}, /v1/executions/{id}/cancel, /v1/sense,
// /v1/robots and /v1/knowledge routes (the handlers only translate HTTP).
//
// Each execution runs an execution::Executor on its own thread. The robots
// are shared, so only one execution runs at a time: start() while another
// runs is a conflict. Finished executions stay readable until the object goes
// (or until more than max_kept have finished; the oldest go first).
//
// With a Store, each execution is written when it starts, every second while
// it runs (its state, trace and sensed values so far) and when it ends; GET
// answers from the store once it is no longer kept here. Executions the last
// server left running are recorded "interrupted" at start, and every robot
// they could command is sent a stop (a trajectory of no points) as soon as
// it is heard on DDS (for a few minutes).
//
// Thread-safe. Errors: kvp::ValidationError (bad speed, empty fluent or
// value), kvp::NotFoundError (unknown execution id), kvp::Error with
// ErrorCode::kConflict (an execution already running; sensing or cancelling
// one that has ended).

#include <condition_variable>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <thread>

#include "execution/executor.h"
#include "kvp/session.h"
#include "server/dds_bridge.h"
#include "server/store.h"

namespace kvp::server {

struct ExecutionRequest {
  std::shared_ptr<const Scene> scene;           // the snapshot the plan was made in
  std::shared_ptr<const ScenePlanResult> plan;  // a solved scene plan
  std::string plan_id;
  double speed = 1.0;  // ExecutionOptions::speed, (0, 1000]
  // Replanning on the scene (all three, or no replanning from the scene):
  // the plan's domain and request, and the session of the scene as it is now
  // (with the objects vision has added).
  std::shared_ptr<const knowledge::Domain> domain;
  ScenePlanRequest scene_request;
  std::function<std::shared_ptr<const Session>()> session;
};

// Where an execution stands after walking `plan` from its root to `node`
// along the sensed branch outcomes, read from the motions (a gripper that
// closes at a place takes what stands there; one that opens puts it down):
// each arm's place and what it holds, and where moved objects now stand.
struct Standing {
  std::map<std::string, std::string> arm_at;   // manipulator -> place
  std::map<std::string, std::string> holding;  // manipulator -> object
  std::map<std::string, std::string> placed;   // object -> location
};
Standing standingAt(const ScenePlanResult& plan, const Scene& scene, const std::map<std::string, std::string>& holding,
                    int node, const std::map<std::string, std::string>& sensed);

// Where an execution stands once the action nodes `done` have ended (with
// the arms at once, not always every node before some node); the others
// are not carried out.
Standing standingAfter(const ScenePlanResult& plan, const Scene& scene,
                       const std::map<std::string, std::string>& holding, const std::set<int>& done,
                       const std::map<std::string, std::string>& sensed);

// Where an execution of `plan` that failed or was cancelled left things,
// read from the trace of its last walk: every action that ended ("ended")
// is carried out; of an action that began ("action") and did not end
// (every arm at once is stopped on a fault), a gripper command counts once
// a later move of the node has begun (it succeeded), and its arm stands at
// the motion's goal only if every move of the motion ended ("moved"), else
// at no place (not in arm_at).
Standing standingAfterFault(const ScenePlanResult& plan, const Scene& scene,
                            const std::map<std::string, std::string>& holding,
                            const execution::ExecutionResult& result);

// The scene with the objects moved as `standing` says and the sensed
// attributes ("p(o)" = "true"/"false") known.
// @throws kvp::Error kConflict if that puts two objects on one location
//   that is not a rack (another object stands where the plan put one).
Scene sceneStanding(const Scene& scene, const Standing& standing, const std::map<std::string, std::string>& sensed);

class Executions {
 public:
  // `defaults`: options of every execution (speed comes from each request).
  explicit Executions(DdsBridge& bridge, execution::ExecutionOptions defaults = {}, int max_kept = 100,
                      Store* store = nullptr);
  ~Executions();  // cancels what runs and waits for it
  Executions(const Executions&) = delete;
  Executions& operator=(const Executions&) = delete;

  // Used by every execution started afterwards.
  void setReplanner(execution::Replanner replanner);
  // Called on the execution's thread when an execution on the scene has
  // succeeded, with where it left the arms and the objects and what it
  // sensed (the routes bring the scene up to date with it).
  using Succeeded = std::function<void(const Standing& standing, const std::map<std::string, std::string>& sensed)>;
  void onSucceeded(Succeeded handler);
  // Where the last execution left the arms and what they hold: after one
  // that succeeded, its end; after one that failed or was cancelled,
  // standingAfterFault (an arm that stopped between places is in no place:
  // plans start it at home, and its robot fails the start check until it
  // is brought home, startMoves); nullopt before any.
  std::optional<Standing> lastStanding() const;

  // Moves arms from where they stand: an execution (id "x<N>", plan_id
  // `plan_id`) of one action per motion of `moves` (Session::homing or
  // moveTo, from the live joint states: "home(arm)", "move(arm)"), the
  // arms holding what the last execution left them holding. On success an
  // arm that went home is home for the next plan; one moved elsewhere is
  // at no place.
  // @throws as start().
  std::string startMoves(std::shared_ptr<const Scene> scene, const ArmMoves& moves, const std::string& plan_id,
                         double speed = 1.0);

  // Starts executing; returns the execution id ("x1", "x2", ...).
  // @throws kvp::ValidationError (speed, no plan, no scene, an unsolved
  //   plan, a motion the scene does not fit), kvp::Error kConflict.
  std::string start(const ExecutionRequest& request);
  // {"execution_id", "plan_id", "speed", "state", "reason", "current_node",
  //  "leaf", "replans", "duration", "sensed", "trace"} (execution/README.md).
  // @throws kvp::NotFoundError.
  nlohmann::ordered_json json(const std::string& id) const;
  // What execution `id` warns of (a plan with no motions), set at start;
  // none for one no longer in memory.
  std::vector<std::string> warnings(const std::string& id) const;
  execution::ExecutionState state(const std::string& id) const;
  // Asks execution `id` to stop; false when it had already ended (as a
  // plan's cancel). @throws kvp::NotFoundError.
  bool cancel(const std::string& id);
  // A sensed value posted by a person. Same @throws, plus ValidationError.
  void sense(const std::string& id, const std::string& fluent, const std::string& value);
  // Waits until execution `id` has ended; false on timeout.
  bool wait(const std::string& id, std::chrono::milliseconds timeout) const;
  // The id of the running execution, or "".
  std::string running() const;
  // The running execution's id, else the newest one kept, else "".
  std::string latest() const;

  // The objects the running execution holds, or picks up or puts down in
  // its current action (as standingAt reads them from the plan's motions);
  // empty when none runs. Vision does not move these in the scene.
  std::set<std::string> handledObjects() const;
  // Location -> object for each place the running execution has put an
  // object on, or puts one on in its current action (standingAt's
  // `placed`); empty when none runs. The scene does not know these yet, so
  // vision may not move or add another object there (it would stand where
  // the plan has put one).
  std::map<std::string, std::string> planPlaces() const;
  // Records in the running execution's trace (kind "object moved", text the
  // object, value `how`) that vision saw a known object move to `location`
  // (a scene location, "" for none), and, when that is not where the plan
  // has it (after its current action) and the object is not one it handles,
  // asks for a replan (Executor::replanFor: with replanning on, the
  // execution replans before its next node from where it stands, the object
  // at its new place). True when a replan was asked; nothing when none runs.
  bool noteObjectMoved(const std::string& object, const std::string& how, const std::string& location = {});

  // {"robots": [{"robot", "live", "age", "stamp_ns", "samples", "joints": [{"name", "position", "velocity"}]}]}
  nlohmann::ordered_json robotsJson() const;
  // {"objects": [{"object", "type", "sensor", "age", "confidence", "pose": {"position": [...],
  //   "orientation": [...]}, "attributes": {...}}], "invalid_samples": N, "dropped_samples": N,
  //   "forgotten_entries": N, "reader_renewals": N}
  nlohmann::ordered_json knowledgeJson() const;

 private:
  struct Job;
  // The running job's walk before and after its current action; nullopt
  // when none runs (or it walks no scene plan).
  struct Now {
    std::shared_ptr<Job> job;
    std::shared_ptr<const Scene> scene;  // the snapshot its plan was made in
    std::set<std::string> held_at_start;
    Standing before, after;
  };
  std::optional<Now> now() const;
  std::shared_ptr<Job> find(const std::string& id) const;
  std::shared_ptr<Job> findKept(const std::string& id) const;  // or null
  nlohmann::ordered_json jsonOf(const Job& job) const;
  void record(Job& job);  // the last write (logs a store failure)
  // The keeper thread: checkpoints of the running execution, stops for the
  // robots of interrupted ones.
  void keep();
  std::shared_ptr<Job> runningJob() const;  // or null
  std::string runningLocked() const;        // with mutex_ held

  DdsBridge& bridge_;
  execution::ExecutionOptions defaults_;
  int max_kept_;
  execution::Replanner replanner_;
  mutable std::mutex mutex_;
  std::map<std::string, std::shared_ptr<Job>> jobs_;
  std::vector<std::string> order_;  // ids, oldest first
  std::uint64_t next_ = 1;
  Store* store_;
  Succeeded on_succeeded_;
  std::optional<Standing> last_standing_;
  std::set<std::string> to_stop_;  // robots of interrupted executions not yet stopped
  // Records `records` (running executions nobody runs any more) as
  // interrupted with `reason`, and their robots as to be stopped; with
  // mutex_ held, or in the constructor. @throws StoreError.
  void interrupt(const std::vector<StoredRecord>& records, const std::string& reason);
  bool stopping_ = false;
  std::condition_variable keeper_cv_;
  std::thread keeper_;
};

}  // namespace kvp::server
