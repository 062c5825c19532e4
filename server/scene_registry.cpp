#include "server/scene_registry.h"

#include <algorithm>

#include "server/http.h"

namespace kvp::server {

void SceneRegistry::checkName(const std::string& name, const std::string& where) {
  const bool ok =
      !name.empty() && name.size() <= 64 && name[0] != '.' && std::all_of(name.begin(), name.end(), [](char c) {
        return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.';
      });
  if (!ok) {
    throw HttpError(
        400, "validation",
        "a scene name is 1 to 64 letters, digits, '_', '-' or '.' (not first), got '" + name.substr(0, 64) + "'",
        where);
  }
}

SceneStore& SceneRegistry::get(const std::string& name, const std::string& where) {
  checkName(name, where);
  if (name == kDefaultScene) return default_;
  std::lock_guard lock(mutex_);
  if (auto it = named_.find(name); it != named_.end()) return *it->second;
  // Made here before, or by another replica: in the store.
  auto scene = std::make_unique<SceneStore>(cache_folder_, store_, name);
  if (!scene->loadStored())
    throw HttpError(404, "not_found", "no scene '" + name + "' (PUT /v1/scenes/" + name + ")", where);
  return *named_.emplace(name, std::move(scene)).first->second;
}

SceneStore& SceneRegistry::getOrMake(const std::string& name, const std::string& where) {
  try {
    return get(name, where);
  } catch (const HttpError& e) {
    if (e.status() != 404) throw;
  }
  std::lock_guard lock(mutex_);
  auto& slot = named_[name];
  if (!slot) slot = std::make_unique<SceneStore>(cache_folder_, store_, name);
  return *slot;
}

std::vector<std::pair<std::string, std::int64_t>> SceneRegistry::versions() const {
  std::vector<std::string> names = store_.sceneNames();
  if (std::find(names.begin(), names.end(), kDefaultScene) == names.end()) names.push_back(kDefaultScene);
  std::sort(names.begin(), names.end());
  std::vector<std::pair<std::string, std::int64_t>> out;
  for (const std::string& name : names) {
    const auto latest = store_.latestScene(name);
    out.emplace_back(name, latest ? latest->first : 0);
  }
  return out;
}

void SceneRegistry::catchUp() {
  std::vector<SceneStore*> loaded;
  {
    std::lock_guard lock(mutex_);
    for (auto& [name, scene] : named_) loaded.push_back(scene.get());
  }
  for (SceneStore* scene : loaded) scene->catchUp();
}

}  // namespace kvp::server
