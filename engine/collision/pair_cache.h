#pragma once
// PairCache: answers for pairs of volumes that never move (static obstacles,
// swept volumes of planned motions, each in the world frame), keyed by the
// two volume ids and the request (mode, tolerance, penetration). A repeated
// sweptFree(...) extern call is then one hash lookup.
//
// Hits and misses are counted into a kvp::TimingRegistry when one is given:
// "<prefix>/hit" (count) and "<prefix>/miss" (count and the time spent
// computing). Thread-safe.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "collision/collide.h"
#include "core/timing.h"

namespace kvp::collision {

class PairCache {
 public:
  // `timing` may be null; it must outlive the cache. `capacity` bounds the
  // number of stored answers (when full, the cache is cleared and refilled).
  explicit PairCache(TimingRegistry* timing = nullptr, std::string prefix = "collision/pair_cache",
                     std::size_t capacity = 1 << 20);
  ~PairCache();

  // collide(a, identity, b, identity, request, result), cached. The caller
  // promises that a volume id always names the same geometry.
  bool collide(const CollisionVolume& a, const CollisionVolume& b, const CollisionRequest& request,
               CollisionResult& result);
  bool collides(const CollisionVolume& a, const CollisionVolume& b, double tolerance = kDefaultTolerance);

  std::int64_t hits() const;
  std::int64_t misses() const;
  std::size_t size() const;
  void clear();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace kvp::collision
