#include "geometry/volume_cache.h"

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <thread>

#include "core/error.h"
#include "core/log.h"

#include <spdlog/spdlog.h>

namespace kvp::geometry {
namespace {

constexpr char kMagic[8] = {'K', 'V', 'P', 'V', 'O', 'L', '1', '\n'};
constexpr std::uint32_t kFormatVersion = 1;
constexpr std::size_t kMaxFileBytes = std::size_t{512} << 20;
constexpr std::uint32_t kMaxBodies = 1u << 20;
constexpr std::uint32_t kMaxPerBody = 1u << 22;

class Writer {
 public:
  template <class T>
  void put(const T& v) {
    const auto* p = reinterpret_cast<const char*>(&v);
    buf_.insert(buf_.end(), p, p + sizeof(T));
  }
  void raw(const void* data, std::size_t n) {
    const auto* p = static_cast<const char*>(data);
    buf_.insert(buf_.end(), p, p + n);
  }
  std::vector<char>& bytes() { return buf_; }

 private:
  std::vector<char> buf_;
};

class Reader {
 public:
  Reader(const std::vector<char>& b, std::size_t end, const std::string& path) : b_(b), end_(end), path_(path) {}
  template <class T>
  T get(const char* what) {
    T v;
    need(sizeof(T), what);
    std::memcpy(&v, b_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  void raw(void* out, std::size_t n, const char* what) {
    need(n, what);
    std::memcpy(out, b_.data() + pos_, n);
    pos_ += n;
  }
  std::size_t left() const { return end_ - pos_; }

 private:
  void need(std::size_t n, const char* what) {
    if (n > end_ - pos_)
      throw ValidationError(std::string("volume file truncated in ") + what, Location{path_, 0, 0, {}});
  }
  const std::vector<char>& b_;
  std::size_t end_;
  std::size_t pos_ = 0;
  const std::string& path_;
};

}  // namespace

std::vector<char> volumeBytes(std::uint64_t key, const Decomposition& d) {
  Writer w;
  w.raw(kMagic, sizeof kMagic);
  w.put(kFormatVersion);
  w.put(std::uint32_t{0});
  w.put(key);
  const auto& r = d.report;
  for (std::uint64_t v : {std::uint64_t(r.input_triangles), std::uint64_t(r.hacd_triangles),
                          std::uint64_t(r.hacd_clusters), std::uint64_t(r.hull_count), std::uint64_t(r.vertex_count)})
    w.put(v);
  for (double v : {r.mesh_volume, r.hull_volume_sum, r.union_volume, r.max_uncovered, r.seconds}) w.put(v);
  const auto& g = r.diagnostics;
  for (std::uint64_t v : {std::uint64_t(g.shells), std::uint64_t(g.open_edges), std::uint64_t(g.non_manifold_edges),
                          std::uint64_t(g.degenerate_triangles), std::uint64_t(g.merged_vertices)})
    w.put(v);
  w.put(static_cast<std::uint32_t>(d.volume.bodies.size()));
  for (const auto& b : d.volume.bodies) {
    w.put(static_cast<std::uint32_t>(b.points().size()));
    w.put(static_cast<std::uint32_t>(b.faces().size()));
    w.raw(b.points().data(), b.points().size() * sizeof(Vec3));
    w.raw(b.faces().data(), b.faces().size() * sizeof(Triangle));
  }
  const std::uint64_t sum = hashBytes(w.bytes().data(), w.bytes().size());
  w.put(sum);
  return std::move(w.bytes());
}

namespace {

// `bytes` to `path`: a unique temporary name, then renamed.
void writeBytes(const std::string& path, const std::vector<char>& bytes) {
  // Unique temporary name, then rename: readers never see a partial file.
  std::ostringstream tmp;
  tmp << path << ".tmp." << std::hash<std::thread::id>{}(std::this_thread::get_id()) << "."
      << std::chrono::steady_clock::now().time_since_epoch().count();
  {
    std::ofstream out(tmp.str(), std::ios::binary | std::ios::trunc);
    if (!out) throw IoError("cannot write volume file", Location{tmp.str(), 0, 0, {}});
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    if (!out) throw IoError("write failed", Location{tmp.str(), 0, 0, {}});
  }
  std::error_code ec;
  std::filesystem::rename(tmp.str(), path, ec);
  if (ec) {
    std::filesystem::remove(tmp.str(), ec);
    throw IoError("cannot rename volume file into place", Location{path, 0, 0, {}});
  }
}

}  // namespace

void writeVolumeFile(const std::string& path, std::uint64_t key, const Decomposition& d) {
  writeBytes(path, volumeBytes(key, d));
}

Decomposition readVolumeFile(const std::string& path, std::uint64_t expected_key) {
  const Location where{path, 0, 0, {}};
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw IoError("cannot open volume file", where);
  const auto size = static_cast<std::size_t>(in.tellg());
  if (size > kMaxFileBytes) throw ValidationError("volume file larger than the 512 MiB limit", where);
  std::vector<char> bytes(size);
  in.seekg(0);
  in.read(bytes.data(), static_cast<std::streamsize>(size));
  if (!in) throw IoError("read failed", where);
  return parseVolumeBytes(bytes, expected_key, path);
}

Decomposition parseVolumeBytes(const std::vector<char>& bytes, std::uint64_t expected_key, const std::string& path) {
  const Location where{path, 0, 0, {}};
  const std::size_t size = bytes.size();
  if (size > kMaxFileBytes) throw ValidationError("volume file larger than the 512 MiB limit", where);
  if (size < sizeof kMagic + 8) throw ValidationError("volume file too short to be one", where);
  if (std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0)
    throw ValidationError("not a KVP volume file (bad magic)", where);
  std::uint64_t stored_sum;
  std::memcpy(&stored_sum, bytes.data() + size - 8, 8);
  if (hashBytes(bytes.data(), size - 8) != stored_sum)
    throw ValidationError("volume file checksum mismatch (corrupt)", where);
  Reader r(bytes, size - 8, path);
  char magic[8];
  r.raw(magic, 8, "header");
  const auto version = r.get<std::uint32_t>("header");
  if (version != kFormatVersion) {
    throw ValidationError(
        "volume file format version " + std::to_string(version) + ", expected " + std::to_string(kFormatVersion),
        where);
  }
  r.get<std::uint32_t>("header");
  const auto key = r.get<std::uint64_t>("header");
  if (key != expected_key) throw ValidationError("volume file is for another mesh or other parameters (key)", where);
  Decomposition d;
  auto& rep = d.report;
  rep.input_triangles = r.get<std::uint64_t>("report");
  rep.hacd_triangles = r.get<std::uint64_t>("report");
  rep.hacd_clusters = r.get<std::uint64_t>("report");
  rep.hull_count = r.get<std::uint64_t>("report");
  rep.vertex_count = r.get<std::uint64_t>("report");
  rep.mesh_volume = r.get<double>("report");
  rep.hull_volume_sum = r.get<double>("report");
  rep.union_volume = r.get<double>("report");
  rep.max_uncovered = r.get<double>("report");
  rep.seconds = r.get<double>("report");
  auto& g = rep.diagnostics;
  g.shells = r.get<std::uint64_t>("report");
  g.open_edges = r.get<std::uint64_t>("report");
  g.non_manifold_edges = r.get<std::uint64_t>("report");
  g.degenerate_triangles = r.get<std::uint64_t>("report");
  g.merged_vertices = r.get<std::uint64_t>("report");
  const auto n = r.get<std::uint32_t>("body count");
  if (n > kMaxBodies || n != rep.hull_count) throw ValidationError("volume file: inconsistent body count", where);
  d.volume.bodies.reserve(n);
  std::size_t vertices = 0;
  for (std::uint32_t i = 0; i < n; ++i) {
    const auto np = r.get<std::uint32_t>("body");
    const auto nf = r.get<std::uint32_t>("body");
    if (np > kMaxPerBody || nf > kMaxPerBody)
      throw ValidationError("volume file: body " + std::to_string(i) + " too large", where);
    std::vector<Vec3> pts(np);
    std::vector<Triangle> faces(nf);
    r.raw(pts.data(), np * sizeof(Vec3), "body points");
    r.raw(faces.data(), nf * sizeof(Triangle), "body faces");
    vertices += np;
    try {
      d.volume.bodies.push_back(ConvexBody::fromHull(std::move(pts), std::move(faces)));
    } catch (const ValidationError& e) {
      throw ValidationError("volume file: " + e.message(), where);
    }
  }
  if (r.left() != 0) throw ValidationError("volume file has trailing bytes", where);
  if (vertices != rep.vertex_count) throw ValidationError("volume file: inconsistent vertex count", where);
  rep.from_cache = true;
  return d;
}

VolumeCache::VolumeCache(std::string folder, std::shared_ptr<SharedVolumes> shared)
    : folder_(std::move(folder)), shared_(std::move(shared)) {
  std::error_code ec;
  std::filesystem::create_directories(folder_, ec);
  if (ec || !std::filesystem::is_directory(folder_, ec)) {
    throw IoError("cannot create the volume cache folder", Location{folder_, 0, 0, {}});
  }
}

std::uint64_t VolumeCache::keyFor(std::uint64_t content_hash, const DecomposeParams& params) {
  const std::uint64_t parts[3] = {content_hash, params.hash(), kFormatVersion};
  return hashBytes(parts, sizeof parts);
}

std::string VolumeCache::pathFor(std::uint64_t key) const {
  std::ostringstream s;
  s << std::hex << std::setw(16) << std::setfill('0') << key;
  return (std::filesystem::path(folder_) / (s.str() + ".kvpvol")).string();
}

bool VolumeCache::load(std::uint64_t key, Decomposition& out) {
  const std::string path = pathFor(key);
  std::error_code ec;
  if (std::filesystem::exists(path, ec)) {
    try {
      out = readVolumeFile(path, key);
      return true;
    } catch (const Error& e) {
      rejected_.fetch_add(1);
      log()->warn("volume cache: ignoring {}: {}", path, e.message());
    }
  }
  if (!shared_) return false;
  try {
    std::optional<std::vector<char>> bytes = shared_->get(key);
    if (!bytes) return false;
    out = parseVolumeBytes(*bytes, key, "shared volume " + path);
    shared_hits_.fetch_add(1);
    try {
      writeBytes(path, *bytes);  // next time from the folder
    } catch (const Error& e) {
      log()->warn("volume cache: cannot store {}: {}", path, e.what());
    }
    return true;
  } catch (const Error& e) {
    rejected_.fetch_add(1);
    log()->warn("volume cache: ignoring the shared entry for {}: {}", path, e.message());
  } catch (const std::exception& e) {
    log()->warn("volume cache: the shared level did not answer for {}: {}", path, e.what());
  }
  return false;
}

void VolumeCache::store(std::uint64_t key, const Decomposition& d) {
  const std::vector<char> bytes = volumeBytes(key, d);
  try {
    writeBytes(pathFor(key), bytes);
  } catch (const Error& e) {
    // A read-only or full cache folder costs time, not correctness.
    log()->warn("volume cache: cannot store {}: {}", pathFor(key), e.what());
  }
  if (!shared_) return;
  try {
    shared_->put(key, bytes);
  } catch (const std::exception& e) {
    log()->warn("volume cache: cannot share {}: {}", pathFor(key), e.what());
  }
}

Decomposition VolumeCache::decomposeFile(const std::string& mesh_path, const DecomposeParams& params) {
  params.validate();
  std::error_code ec;
  if (!std::filesystem::exists(mesh_path, ec))
    throw NotFoundError("mesh file does not exist", Location{mesh_path, 0, 0, {}});
  return loadOr(keyFor(hashFile(mesh_path), params), [&] { return geometry::decomposeFile(mesh_path, params); });
}

Decomposition VolumeCache::decompose(const TriangleMesh& mesh, const DecomposeParams& params,
                                     const MeshDiagnostics& diagnostics) {
  params.validate();
  return loadOr(keyFor(hashMesh(mesh), params), [&] { return geometry::decompose(mesh, params, diagnostics); });
}

}  // namespace kvp::geometry
