#pragma once
// SceneRegistry: kvp-server's scenes by name. "default" is the SceneStore of
// /v1/scene: the scene of the robots on DDS, of executions and of vision.
// The others are named scenes (/v1/scenes/{name}): the other cells of a
// site, planned on ("scene": NAME in a plan request) but not executed (no
// robots of theirs are spoken to). Each named scene is a SceneStore of its
// own, its versions in the Store under its name, loaded on first use (on
// this replica: another may have made it). Thread-safe.

#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "server/scene_store.h"
#include "server/store.h"

namespace kvp::server {

class SceneRegistry {
 public:
  SceneRegistry(SceneStore& default_scene, std::string cache_folder, Store& store)
      : default_(default_scene), cache_folder_(std::move(cache_folder)), store_(store) {}

  // Scene `name`, loaded from the store on its first use here.
  // @throws HttpError 400 (a bad name, where.path `where`), 404 (no such
  //   scene), StoreError.
  SceneStore& get(const std::string& name, const std::string& where = "name");
  // The same, or a new empty one to put a first version into.
  SceneStore& getOrMake(const std::string& name, const std::string& where = "name");
  // Every scene's name (the stored ones, and "default") with its newest
  // stored version (0: none yet), sorted by name. @throws StoreError.
  std::vector<std::pair<std::string, std::int64_t>> versions() const;
  // In a cluster: every named scene loaded here catches up (SceneStore::catchUp).
  void catchUp();

  // 1 to 64 letters, digits, '_', '-' or '.', not starting with '.'.
  // @throws HttpError 400 naming `where`.
  static void checkName(const std::string& name, const std::string& where);

 private:
  SceneStore& default_;
  std::string cache_folder_;
  Store& store_;
  mutable std::mutex mutex_;
  std::map<std::string, std::unique_ptr<SceneStore>> named_;
};

}  // namespace kvp::server
