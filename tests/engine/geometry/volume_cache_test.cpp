#include "geometry/volume_cache.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <thread>

#include "core/error.h"
#include "test_meshes.h"

namespace kvp::geometry {
namespace {

namespace fs = std::filesystem;

class Cache : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(KVP_BINARY_DIR) / "test_tmp" / ("cache_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

void expectSameVolume(const Decomposition& a, const Decomposition& b) {
  ASSERT_EQ(a.volume.bodies.size(), b.volume.bodies.size());
  for (std::size_t i = 0; i < a.volume.bodies.size(); ++i) {
    EXPECT_EQ(a.volume.bodies[i].points(), b.volume.bodies[i].points());
    EXPECT_EQ(a.volume.bodies[i].faces(), b.volume.bodies[i].faces());
  }
  EXPECT_EQ(a.report.hull_count, b.report.hull_count);
  EXPECT_EQ(a.report.union_volume, b.report.union_volume);
}

TEST_F(Cache, SecondLookupIsAHitAndEqual) {
  VolumeCache cache(dir_.string());
  const std::string mesh = testing::model("ur5/meshes/collision/wrist1.stl");
  const Decomposition cold = cache.decomposeFile(mesh);
  EXPECT_FALSE(cold.report.from_cache);
  EXPECT_EQ(cache.misses(), 1);
  const Decomposition warm = cache.decomposeFile(mesh);
  EXPECT_TRUE(warm.report.from_cache);
  EXPECT_EQ(cache.hits(), 1);
  expectSameVolume(cold, warm);
  // Other parameters: another key.
  DecomposeParams p;
  p.max_vertices = 12;
  EXPECT_FALSE(cache.decomposeFile(mesh, p).report.from_cache);
  EXPECT_EQ(cache.misses(), 2);
  // In-memory meshes are keyed by content.
  const auto u = testing::uShape();
  EXPECT_FALSE(cache.decompose(u).report.from_cache);
  EXPECT_TRUE(cache.decompose(u).report.from_cache);
  auto u2 = u;
  u2.vertices[0].x() -= 0.001;
  EXPECT_FALSE(cache.decompose(u2).report.from_cache);
}

// A second level in memory, as kvp-server replicas share one in their database.
class MemoryShared : public SharedVolumes {
 public:
  std::optional<std::vector<char>> get(std::uint64_t key) override {
    ++gets;
    if (fail) throw std::runtime_error("the database is away");
    auto it = entries.find(key);
    if (it == entries.end()) return std::nullopt;
    return it->second;
  }
  void put(std::uint64_t key, const std::vector<char>& bytes) override {
    if (fail) throw std::runtime_error("the database is away");
    entries[key] = bytes;
  }
  std::map<std::uint64_t, std::vector<char>> entries;
  int gets = 0;
  bool fail = false;
};

TEST_F(Cache, AnotherFolderFindsWhatTheSharedLevelHolds) {
  auto shared = std::make_shared<MemoryShared>();
  const std::string mesh = testing::model("ur5/meshes/collision/wrist1.stl");
  VolumeCache first((dir_ / "a").string(), shared);
  const Decomposition cold = first.decomposeFile(mesh);
  EXPECT_EQ(first.misses(), 1);
  ASSERT_EQ(shared->entries.size(), 1u);
  // A second process: an empty folder of its own, the same shared level.
  VolumeCache second((dir_ / "b").string(), shared);
  const Decomposition found = second.decomposeFile(mesh);
  EXPECT_EQ(second.misses(), 0);
  EXPECT_EQ(second.sharedHits(), 1);
  EXPECT_TRUE(found.report.from_cache);
  expectSameVolume(cold, found);
  // ... and it is in its folder now: the shared level is not asked again.
  const int gets = shared->gets;
  EXPECT_TRUE(fs::exists(second.pathFor(VolumeCache::keyFor(hashFile(mesh), {}))));
  second.decomposeFile(mesh);
  EXPECT_EQ(shared->gets, gets);
  EXPECT_EQ(second.hits(), 2);
  // A corrupt shared entry is ignored and decomposed again; a shared level
  // that fails costs nothing but the lookup.
  for (auto& [key, bytes] : shared->entries) bytes[bytes.size() / 2] ^= 0x5a;
  VolumeCache third((dir_ / "c").string(), shared);
  EXPECT_FALSE(third.decomposeFile(mesh).report.from_cache);
  EXPECT_EQ(third.rejected(), 1);
  shared->fail = true;
  VolumeCache fourth((dir_ / "d").string(), shared);
  expectSameVolume(cold, fourth.decomposeFile(mesh));
  EXPECT_EQ(fourth.misses(), 1);
}

TEST_F(Cache, CorruptTruncatedAndForeignFilesAreRecomputed) {
  VolumeCache cache(dir_.string());
  const std::string mesh = testing::model("ur5/meshes/collision/wrist3.stl");
  const Decomposition good = cache.decomposeFile(mesh);
  const std::uint64_t key = VolumeCache::keyFor(hashFile(mesh), DecomposeParams{});
  const std::string file = cache.pathFor(key);
  ASSERT_TRUE(fs::exists(file));
  std::string bytes;
  {
    std::ifstream in(file, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  const auto damage = [&](const std::string& content) {
    std::ofstream(file, std::ios::binary | std::ios::trunc) << content;
    const auto rejected = cache.rejected();
    const Decomposition d = cache.decomposeFile(mesh);
    EXPECT_FALSE(d.report.from_cache);
    EXPECT_EQ(cache.rejected(), rejected + 1);
    expectSameVolume(good, d);
    // ... and the file was rewritten: the next lookup is a hit again.
    EXPECT_TRUE(cache.decomposeFile(mesh).report.from_cache);
  };
  std::string flipped = bytes;
  flipped[bytes.size() / 2] ^= 0x10;
  damage(flipped);                            // checksum
  damage(bytes.substr(0, bytes.size() / 3));  // truncated
  damage("");                                 // empty
  damage(std::string(4096, 'x'));             // foreign
  // A valid file for another key, copied under this name.
  const auto u = testing::uShape();
  cache.decompose(u);
  const std::string other = cache.pathFor(VolumeCache::keyFor(hashMesh(u), DecomposeParams{}));
  std::string other_bytes;
  {
    std::ifstream in(other, std::ios::binary);
    other_bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  damage(other_bytes);
  // Direct reads name the file and the problem.
  std::ofstream(file, std::ios::binary | std::ios::trunc) << "KVPVOL1\nrubbish, rubbish, rubbish, rubbish, rubbish";
  try {
    readVolumeFile(file, key);
    ADD_FAILURE();
  } catch (const ValidationError& e) {
    EXPECT_EQ(e.where().file, file);
    EXPECT_NE(e.message().find("checksum"), std::string::npos) << e.message();
  }
}

TEST_F(Cache, ConcurrentDecompositionsAreSerializedAndEqual) {
  // HACD keeps global state: concurrent callers must still get the serial answer.
  const auto u = testing::uShape();
  const auto t = testing::torus(0.1, 0.03, 24, 12);
  const Decomposition du = decompose(u), dt = decompose(t);
  std::vector<Decomposition> out(4);
  std::vector<std::thread> threads;
  for (int i = 0; i < 4; ++i) threads.emplace_back([&, i] { out[i] = decompose(i % 2 ? t : u); });
  for (auto& th : threads) th.join();
  for (int i = 0; i < 4; ++i) expectSameVolume(out[i], i % 2 ? dt : du);
  // And through one cache from several threads.
  VolumeCache cache(dir_.string());
  threads.clear();
  for (int i = 0; i < 4; ++i) threads.emplace_back([&, i] { out[i] = cache.decompose(i % 2 ? t : u); });
  for (auto& th : threads) th.join();
  for (int i = 0; i < 4; ++i) expectSameVolume(out[i], i % 2 ? dt : du);
}

TEST_F(Cache, MissingMeshIsAnErrorNotACacheMiss) {
  VolumeCache cache(dir_.string());
  EXPECT_THROW(cache.decomposeFile((dir_ / "nope.stl").string()), NotFoundError);
  EXPECT_THROW(VolumeCache("/proc/kvp_cannot_create_here"), IoError);
}

}  // namespace
}  // namespace kvp::geometry
