#pragma once
// Internal to engine/kvp (see session_geometry.h): the externs of the
// bartender domain family (isReachable, handsClear, inView; docs/scenes.md)
// as a knowledge::ExternRegistry over a Geometer, counting calls and cache
// hits per extern in the Geometry.

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "core/timing.h"
#include "knowledge/extern.h"
#include "kvp/geometer.h"
#include "kvp/scene.h"
#include "kvp/session_geometry.h"

namespace kvp::detail {

class SceneExterns final : public knowledge::ExternRegistry {
 public:
  // `timing` may be null; `home` is the constant that names the home place.
  SceneExterns(const Scene& scene, std::shared_ptr<const Geometry> g, TimingRegistry* timing,
               std::string home = "home");

  bool provides(const std::string& name, std::size_t arity) const override;
  // @throws kvp::UnsupportedError for an extern it does not provide.
  bool evaluate(const std::string& name, const std::vector<std::string>& args) override;

  Geometer& geometer() { return geometer_; }

 private:
  static constexpr int kUnknown = -2;
  int arm(const std::string& n) const;
  int location(const std::string& n) const;
  int placeOrHome(const std::string& n) const;
  bool cached(int r, int l) const;

  std::shared_ptr<const Geometry> g_;
  Geometer geometer_;
  std::string home_;
};

}  // namespace kvp::detail
