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

#include <atomic>
#include <cstdint>
#include <string>

#include "geometry/decompose.h"

namespace kvp::geometry {

class VolumeCache {
 public:
  // `folder` is created if missing. Throws kvp::IoError if it cannot be.
  explicit VolumeCache(std::string folder);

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
  std::atomic<std::int64_t> hits_{0}, misses_{0}, rejected_{0};
};

// Reading and writing the cache file format directly. readVolumeFile throws
// kvp::ValidationError (naming the file and what is wrong) or kvp::IoError.
void writeVolumeFile(const std::string& path, std::uint64_t key, const Decomposition& d);
Decomposition readVolumeFile(const std::string& path, std::uint64_t expected_key);

}  // namespace kvp::geometry
