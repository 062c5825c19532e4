#include "server/scene_store.h"

#include <spdlog/spdlog.h>

#include <chrono>

#include "core/log.h"
#include "core/timing.h"
#include "geometry/volume_cache.h"
#include "kvp/scene_edit.h"
#include "server/cluster.h"
#include "server/http.h"

namespace kvp::server {

using Clock = std::chrono::steady_clock;

SceneStore::~SceneStore() {
  if (loader_.joinable()) loader_.join();
}

std::shared_ptr<const SceneState> SceneStore::withSession(Scene scene) const {
  auto state = std::make_shared<SceneState>();
  state->scene = std::make_shared<const Scene>(std::move(scene));
  SessionOptions so;
  so.cache_folder = cache_folder_;
  // In a cluster, decompositions are shared through the database (the
  // cluster owns them; the store outlives every session).
  if (Cluster* cluster = store_.cluster())
    so.shared_volumes = std::shared_ptr<geometry::SharedVolumes>(std::shared_ptr<void>(), cluster->sharedVolumes());
  state->session = Session::create(state->scene, so);
  return state;
}

std::shared_ptr<const SceneState> SceneStore::restored(const std::pair<std::int64_t, std::string>& kept) const {
  Scene scene = Scene::fromJson(kept.second, store_.describe(), "");
  return withSession(SceneEditor::withVersion(scene, static_cast<std::uint64_t>(kept.first)));
}

void SceneStore::startLoading(const std::string& file) {
  std::optional<std::pair<std::int64_t, std::string>> kept;
  try {
    kept = store_.latestScene(name_);
  } catch (const std::exception& e) {
    log()->error("cannot read the stored scene: {}", e.what());
  }
  if (!kept && file.empty()) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    loading_ = true;
  }
  loader_ = std::thread([this, file, kept]() mutable {
    auto start = Clock::now();
    std::shared_ptr<const SceneState> state;
    std::string error;
    for (int attempt = 0; attempt < 2 && !state; ++attempt) {
      if (kept) {
        try {
          state = restored(*kept);
          log()->info("scene '{}' version {} restored from {} in {:.1f} ms", state->scene->name(), kept->first,
                      store_.describe(), millisSince(start));
        } catch (const std::exception& e) {
          error = e.what();
          log()->error("cannot restore scene version {} from {}: {}{}", kept->first, store_.describe(), e.what(),
                       file.empty() ? "" : "; loading " + file);
        }
      }
      if (state || file.empty()) break;
      try {
        Scene scene = Scene::fromFile(file);
        // After a stored version that would not restore, the file's scene
        // comes after it (a version at or below the newest is refused).
        if (kept && static_cast<std::int64_t>(scene.version()) <= kept->first)
          scene = SceneEditor::withVersion(scene, static_cast<std::uint64_t>(kept->first + 1));
        state = withSession(std::move(scene));
        store_.putScene(name_, static_cast<std::int64_t>(state->scene->version()), sceneToJson(*state->scene).dump());
        log()->info("scene '{}' loaded from {} in {:.1f} ms", state->scene->name(), file, millisSince(start));
      } catch (const SceneVersionTaken&) {
        // A replica starting at the same time stored it first: take its.
        state = nullptr;
        log()->info("scene file {}: another replica stored the scene first; restoring its", file);
        try {
          kept = store_.latestScene(name_);
        } catch (const std::exception& e) {
          error = e.what();
          break;
        }
      } catch (const std::exception& e) {
        if (!state) error = e.what();
        log()->error("cannot load scene {}: {}", file, e.what());
        break;
      }
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      state_ = state;
      loading_ = false;
      load_error_ = state ? "" : error;
    }
    if (state) changed(*state->scene);
  });
}

bool SceneStore::loadStored() {
  std::lock_guard<std::mutex> edit(edit_mutex_);
  std::optional<std::pair<std::int64_t, std::string>> kept = store_.latestScene(name_);
  if (!kept) return false;
  auto start = Clock::now();
  std::shared_ptr<const SceneState> state = restored(*kept);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    state_ = state;
    load_error_.clear();
  }
  log()->info("scene '{}' version {} restored from {} in {:.1f} ms", name_, kept->first, store_.describe(),
              millisSince(start));
  changed(*state->scene);
  return true;
}

void SceneStore::catchUp() {
  if (!store_.cluster()) return;
  std::lock_guard<std::mutex> edit(edit_mutex_);
  catchUpLocked();
}

void SceneStore::catchUpLocked() {
  Cluster* cluster = store_.cluster();
  if (!cluster) return;
  std::int64_t have = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (loading_) return;
    if (state_) have = static_cast<std::int64_t>(state_->scene->version());
  }
  try {
    if (cluster->latestSceneVersion(name_) <= have) return;
    std::optional<std::pair<std::int64_t, std::string>> kept = store_.latestScene(name_);
    if (!kept || kept->first <= have) return;
    auto start = Clock::now();
    std::shared_ptr<const SceneState> next = restored(*kept);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      state_ = next;
      load_error_.clear();
    }
    log()->info("scene '{}' version {} taken from the cluster in {:.1f} ms", next->scene->name(), kept->first,
                millisSince(start));
    changed(*next->scene);
  } catch (const std::exception& e) {
    log()->error("cannot catch up with the cluster's scene: {}", e.what());
  }
}

void SceneStore::onChange(std::function<void(const Scene&)> handler) {
  std::lock_guard<std::mutex> lock(change_mutex_);
  on_change_ = std::move(handler);
}

void SceneStore::changed(const Scene& scene) const {
  // Held while the handler runs, so that onChange(nullptr) returns only
  // once no call is in progress.
  std::lock_guard<std::mutex> lock(change_mutex_);
  if (!on_change_) return;
  try {
    on_change_(scene);
  } catch (const std::exception& e) {
    log()->error("scene version {}: {}", scene.version(), e.what());
  }
}

std::shared_ptr<const SceneState> SceneStore::current() const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (loading_) throw HttpError(503, "unavailable", "the scene is still loading");
  if (!state_) {
    throw HttpError(404, "not_found",
                    load_error_.empty() ? "no scene is loaded (PUT /v1/scene)" : "no scene: " + load_error_);
  }
  return state_;
}

SceneStore::Status SceneStore::status() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return Status{loading_, load_error_, state_};
}

void SceneStore::publish(std::shared_ptr<const SceneState> next) {
  store_.putScene(name_, static_cast<std::int64_t>(next->scene->version()), sceneToJson(*next->scene).dump());
  {
    std::lock_guard<std::mutex> lock(mutex_);
    state_ = next;
    load_error_.clear();
  }
  changed(*next->scene);
}

std::shared_ptr<const SceneState> SceneStore::replace(const Scene& scene) {
  std::lock_guard<std::mutex> edit(edit_mutex_);
  catchUpLocked();
  std::uint64_t version = 1;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    // The load would overwrite it (and its version would clash with the
    // stored ones): wait for the load first.
    if (loading_)
      throw HttpError(503, "unavailable", "the scene is still loading: put it again once /v1/ready says so");
    if (state_) version = state_->scene->version() + 1;
  }
  auto state = withSession(SceneEditor::withVersion(scene, version));
  publish(state);
  return state;
}

std::shared_ptr<const SceneState> SceneStore::edit(const std::function<std::optional<Scene>(const Scene&)>& change) {
  std::lock_guard<std::mutex> edit(edit_mutex_);
  catchUpLocked();
  auto from = current();
  std::optional<Scene> next = change(*from->scene);
  if (!next) return nullptr;
  auto state = std::make_shared<SceneState>();
  state->scene = std::make_shared<const Scene>(std::move(*next));
  state->session = from->session ? from->session->update(state->scene) : Session::create(state->scene);
  publish(state);
  return state;
}

}  // namespace kvp::server
