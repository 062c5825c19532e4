// The scene's externs (scene_externs.h).

#include "kvp/scene_externs.h"

#include <mutex>

#include "core/error.h"

namespace kvp::detail {

SceneExterns::SceneExterns(const Scene& scene, std::shared_ptr<const Geometry> g, TimingRegistry* timing,
                           std::string home)
    : g_(std::move(g)), geometer_(scene, *g_, timing), home_(std::move(home)) {}

bool SceneExterns::provides(const std::string& name, std::size_t arity) const {
  return (name == "isReachable" && arity == 2) || (name == "handsClear" && arity == 4) ||
         (name == "inView" && arity == 2);
}

bool SceneExterns::evaluate(const std::string& name, const std::vector<std::string>& args) {
  if (name == "isReachable") {
    int l = location(args[0]), r = arm(args[1]);
    bool hit = l >= 0 && r >= 0 && cached(r, l);
    g_->count(name, hit);
    return l >= 0 && r >= 0 && geometer_.visit(r, l)->ok;
  }
  if (name == "handsClear") {
    int r = arm(args[0]), x = placeOrHome(args[1]), s = arm(args[2]), y = placeOrHome(args[3]);
    if (r < 0 || s < 0 || x == kUnknown || y == kUnknown) return false;
    std::int64_t before = geometer_.hits();
    bool clear = geometer_.handsClear(r, x, s, y);
    g_->count(name, geometer_.hits() > before);
    return clear;
  }
  if (name == "inView") {
    auto c = g_->sensor_index.find(args[1]);
    g_->count(name, false);
    return c != g_->sensor_index.end() && geometer_.inView(args[0], c->second);
  }
  throw UnsupportedError("the scene answers no extern '" + name + "'");
}

int SceneExterns::arm(const std::string& n) const {
  auto it = g_->arm_index.find(n);
  return it == g_->arm_index.end() ? -1 : it->second;
}

int SceneExterns::location(const std::string& n) const {
  auto it = g_->location_index.find(n);
  return it == g_->location_index.end() ? -1 : it->second;
}

int SceneExterns::placeOrHome(const std::string& n) const {
  if (n == home_) return kHome;
  int l = location(n);
  return l < 0 ? kUnknown : l;
}

bool SceneExterns::cached(int r, int l) const {
  std::lock_guard<std::mutex> lock(g_->mutex);
  return g_->visits.count({r, l}) > 0;
}

}  // namespace kvp::detail
