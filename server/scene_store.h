#pragma once
// SceneStore: kvp-server's current scene — an immutable snapshot (kvp::Scene)
// with its planning session (kvp::Session) — loaded in the background at
// start, replaced by PUT /v1/scene, edited by the object routes and by vision
// detections. Readers take the snapshot and keep it as long as they need it
// (a plan holds the scene it started with), so a change never disturbs them.
// Changes are serialised: read, change, publish under one edit lock. Each
// new version is written to the Store before it is published (a write that
// fails refuses the change with 503), and at start the newest stored version
// comes back in place of the scene file.
//
// On a store that replicas share (Store::cluster()), another replica may
// write a newer version: catchUp() takes it (on every cluster heartbeat,
// on a scene event, before a change and before a scene plan), and a change
// made on an older version than the newest is refused (409,
// SceneVersionTaken) rather than lost.
// Thread-safe.

#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "kvp/scene.h"
#include "kvp/session.h"
#include "server/store.h"

namespace kvp::server {

// One snapshot of the scene and its session.
struct SceneState {
  std::shared_ptr<const Scene> scene;
  std::shared_ptr<const Session> session;
};

class SceneStore {
 public:
  // `cache_folder`: SessionOptions::cache_folder of the sessions made for a
  // loaded or replaced scene ("" for none). `name`: the scene's name in the
  // store (kDefaultScene: the one of /v1/scene and of the robots).
  SceneStore(std::string cache_folder, Store& store, std::string name = kDefaultScene)
      : cache_folder_(std::move(cache_folder)), store_(store), name_(std::move(name)) {}
  ~SceneStore();  // waits for a background load
  SceneStore(const SceneStore&) = delete;
  SceneStore& operator=(const SceneStore&) = delete;

  // Called with each new current scene once it is published (loaded,
  // replaced or edited), on the thread that made it, outside the store's
  // locks but with changes serialised. onChange(nullptr) waits for a call
  // in progress.
  void onChange(std::function<void(const Scene&)> handler);

  // Loads the newest scene version in the store, or else scene file `file`
  // ("" for none), and prepares its session, on a background thread; a
  // failure is logged and kept as the load error. Nothing to load: no scene.
  void startLoading(const std::string& file);

  // The current snapshot. @throws HttpError 503 while loading, 404 when
  // there is no scene (none given, or it failed to load).
  std::shared_ptr<const SceneState> current() const;

  // What GET /v1/ready and /metrics say; never throws.
  struct Status {
    bool loading = false;
    std::string load_error;                   // why the scene file did not load ("" if it did)
    std::shared_ptr<const SceneState> state;  // nullptr: no scene
  };
  Status status() const;

  // `scene` as the current scene, with a new session; its version continues
  // the count of the scene it replaces (1 if none). Returns the new state.
  std::shared_ptr<const SceneState> replace(const Scene& scene);

  // Calls `change` with the current scene and makes what it returns the
  // current scene, its session updated from the old one (cached extern
  // answers are kept); nullopt: no change. Returns the new state (nullptr
  // for no change). @throws what current() and `change` throw.
  std::shared_ptr<const SceneState> edit(const std::function<std::optional<Scene>(const Scene&)>& change);

  // Restores the newest stored version on this thread (a named scene's
  // first use); false when the store has none. @throws StoreError, and
  // what Scene::fromJson and Session::create throw.
  bool loadStored();
  const std::string& name() const { return name_; }

  // In a cluster: takes the store's newest version if it is newer than the
  // current one (a new session for it); a failure is logged. No-op on a
  // store of one server, and while loading.
  void catchUp();

 private:
  std::shared_ptr<const SceneState> withSession(Scene scene) const;  // a new session
  // Stores, then publishes. @throws StoreError.
  void publish(std::shared_ptr<const SceneState> next);

  // Tells the onChange handler, if any.
  void changed(const Scene& scene) const;
  // catchUp with edit_mutex_ held.
  void catchUpLocked();
  // The stored version `kept` as a state. @throws what Scene::fromJson and Session::create throw.
  std::shared_ptr<const SceneState> restored(const std::pair<std::int64_t, std::string>& kept) const;

  std::string cache_folder_;
  Store& store_;
  std::string name_;
  mutable std::mutex change_mutex_;  // guards on_change_ and its calls
  std::function<void(const Scene&)> on_change_;
  mutable std::mutex mutex_;  // guards state_, loading_, load_error_
  std::mutex edit_mutex_;     // serialises changes (read, change, publish)
  std::shared_ptr<const SceneState> state_;
  bool loading_ = false;
  std::string load_error_;
  std::thread loader_;
};

}  // namespace kvp::server
