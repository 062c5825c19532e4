#include "collision/pair_cache.h"

#include <atomic>
#include <bit>
#include <chrono>
#include <mutex>
#include <shared_mutex>
#include <unordered_map>
#include <utility>

namespace kvp::collision {
namespace {

struct Key {
  VolumeId a, b;
  int mode;
  bool penetration;
  double tolerance;
  bool operator==(const Key&) const = default;
};

struct KeyHash {
  std::size_t operator()(const Key& k) const {
    std::uint64_t h = k.a * 0x9E3779B97F4A7C15ull;
    h ^= k.b + 0x7F4A7C159E3779B9ull + (h << 6) + (h >> 2);
    h ^= static_cast<std::uint64_t>(k.mode * 2 + (k.penetration ? 1 : 0)) + (h << 6) + (h >> 2);
    h ^= std::bit_cast<std::uint64_t>(k.tolerance) + (h << 6) + (h >> 2);
    return static_cast<std::size_t>(h);
  }
};

// The answer for (b, a) from the one for (a, b).
CollisionResult swapped(const CollisionResult& r) {
  CollisionResult s = r;
  std::swap(s.body_a, s.body_b);
  std::swap(s.nearest_a, s.nearest_b);
  for (auto& c : s.contacts) {
    std::swap(c.body_a, c.body_b);
    std::swap(c.point_a, c.point_b);
    c.normal = -c.normal;
  }
  return s;
}

}  // namespace

struct PairCache::Impl {
  TimingRegistry::Slot* hit_slot = nullptr;
  TimingRegistry::Slot* miss_slot = nullptr;
  std::size_t capacity;
  mutable std::shared_mutex mutex;
  std::unordered_map<Key, CollisionResult, KeyHash> map;
  std::atomic<std::int64_t> hits{0}, misses{0};
};

PairCache::PairCache(TimingRegistry* timing, std::string prefix, std::size_t capacity)
    : impl_(std::make_unique<Impl>()) {
  impl_->capacity = capacity == 0 ? 1 : capacity;
  if (timing != nullptr) {
    impl_->hit_slot = &timing->slot(prefix + "/hit");
    impl_->miss_slot = &timing->slot(prefix + "/miss");
  }
}

PairCache::~PairCache() = default;

bool PairCache::collide(const CollisionVolume& a, const CollisionVolume& b, const CollisionRequest& request,
                        CollisionResult& result) {
  const bool flip = a.id() > b.id();
  const Key key{flip ? b.id() : a.id(), flip ? a.id() : b.id(), static_cast<int>(request.mode), request.penetration,
                request.tolerance};
  auto& m = *impl_;
  {
    std::shared_lock lock(m.mutex);
    auto it = m.map.find(key);
    if (it != m.map.end()) {
      result = flip ? swapped(it->second) : it->second;
      m.hits.fetch_add(1, std::memory_order_relaxed);
      if (m.hit_slot) m.hit_slot->increment();
      return result.collides;
    }
  }
  const auto start = std::chrono::steady_clock::now();
  CollisionResult fresh;
  if (flip) {
    kvp::collision::collide(b, Pose::Identity(), a, Pose::Identity(), request, fresh);
  } else {
    kvp::collision::collide(a, Pose::Identity(), b, Pose::Identity(), request, fresh);
  }
  m.misses.fetch_add(1, std::memory_order_relaxed);
  if (m.miss_slot) m.miss_slot->add(std::chrono::steady_clock::now() - start);
  {
    std::unique_lock lock(m.mutex);
    if (m.map.size() >= m.capacity) m.map.clear();
    m.map.emplace(key, fresh);
  }
  result = flip ? swapped(fresh) : fresh;
  return result.collides;
}

bool PairCache::collides(const CollisionVolume& a, const CollisionVolume& b, double tolerance) {
  CollisionResult r;
  return collide(a, b, CollisionRequest::firstContact(tolerance), r);
}

std::int64_t PairCache::hits() const { return impl_->hits.load(); }
std::int64_t PairCache::misses() const { return impl_->misses.load(); }
std::size_t PairCache::size() const {
  std::shared_lock lock(impl_->mutex);
  return impl_->map.size();
}
void PairCache::clear() {
  std::unique_lock lock(impl_->mutex);
  impl_->map.clear();
}

}  // namespace kvp::collision
