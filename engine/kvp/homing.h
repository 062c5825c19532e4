#pragma once
// Internal to engine/kvp (see session.h, Session::homing): the way home of
// arms that stand somewhere else — after a failed or cancelled execution an
// arm may have stopped between places, and every plan starts its arms at
// places.

#include <map>
#include <string>

#include "kvp/session.h"
#include "kvp/session_geometry.h"

namespace kvp::detail {

HomingPlan planHoming(const Geometry& g, const std::map<std::string, std::map<std::string, double>>& at,
                      const HomingOptions& options);

}  // namespace kvp::detail
