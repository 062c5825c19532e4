#pragma once
// The on-disk volume cache: decompositions keyed by the mesh's content hash
// (the file's bytes, or the vertex and triangle arrays of an in-memory mesh),
// the decomposition parameters and the cache format version. A warm lookup
// reads one small binary file and never parses the mesh.
//
// A cache file that is truncated, corrupt (checksum), of another format
// version or for another key is ignored, recomputed and rewritten: the cache
// is never trusted blindly and never a reason to fail. Files are written to a
// temporary name and renamed, so concurrent writers cannot leave half files.
// File format: docs/volumes.md.
//
// Behind the folder there may be a second level that many processes share
// (SharedVolumes: kvp-server replicas keep it in their database), holding
// the same bytes as the files: a miss in the folder looks there before it
// decomposes, and what is decomposed goes to both.

#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "geometry/decompose.h"

namespace kvp::geometry {

// Cache entries shared between processes, by key, as the cache file's bytes.
// Thread-safe. A failure (thrown as any std::exception) costs a lookup or a
// write, never the decomposition.
class SharedVolumes {
 public:
  virtual ~SharedVolumes() = default;
  virtual std::optional<std::vector<char>> get(std::uint64_t key) = 0;
  virtual void put(std::uint64_t key, const std::vector<char>& bytes) = 0;
};

class VolumeCache {
 public:
  // `folder` is created if missing. Throws kvp::IoError if it cannot be.
  // `shared`: the second level (may be null).
  explicit VolumeCache(std::string folder, std::shared_ptr<SharedVolumes> shared = nullptr);

  // The decomposition of the mesh in `mesh_path`, from the cache if present.
  // Errors of the mesh itself (missing, unreadable, no triangles) propagate.
  Decomposition decomposeFile(const std::string& mesh_path, const DecomposeParams& params = {});
  Decomposition decompose(const TriangleMesh& mesh, const DecomposeParams& params = {},
                          const MeshDiagnostics& diagnostics = {});

  const std::string& folder() const { return folder_; }
  // The cache file for a key (for tests and tools).
  std::string pathFor(std::uint64_t key) const;
  static std::uint64_t keyFor(std::uint64_t content_hash, const DecomposeParams& params);

  std::int64_t hits() const { return hits_.load(); }
  std::int64_t misses() const { return misses_.load(); }
  // Files found but rejected (corrupt, foreign or stale).
  std::int64_t rejected() const { return rejected_.load(); }
  // Of the hits, those found in the shared level (then written to the folder).
  std::int64_t sharedHits() const { return shared_hits_.load(); }

 private:
  bool load(std::uint64_t key, Decomposition& out);
  void store(std::uint64_t key, const Decomposition& d);
  // The entry `key`, or compute() stored under it (counting the hit or miss).
  template <class Compute>
  Decomposition loadOr(std::uint64_t key, Compute compute) {
    Decomposition d;
    if (load(key, d)) {
      hits_.fetch_add(1);
      return d;
    }
    misses_.fetch_add(1);
    d = compute();
    store(key, d);
    return d;
  }

  std::string folder_;
  std::shared_ptr<SharedVolumes> shared_;
  std::atomic<std::int64_t> hits_{0}, misses_{0}, rejected_{0}, shared_hits_{0};
};

// Reading and writing the cache file format directly. readVolumeFile and
// parseVolumeBytes throw kvp::ValidationError (naming the file, or `where`,
// and what is wrong) or kvp::IoError.
void writeVolumeFile(const std::string& path, std::uint64_t key, const Decomposition& d);
Decomposition readVolumeFile(const std::string& path, std::uint64_t expected_key);
std::vector<char> volumeBytes(std::uint64_t key, const Decomposition& d);
Decomposition parseVolumeBytes(const std::vector<char>& bytes, std::uint64_t expected_key, const std::string& where);

}  // namespace kvp::geometry
