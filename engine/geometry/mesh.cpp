#include "geometry/mesh.h"

#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <assimp/Importer.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iomanip>
#include <map>
#include <numeric>
#include <sstream>
#include <unordered_map>

#include "core/error.h"

namespace kvp::geometry {
namespace {

struct Vec3Hash {
  std::size_t operator()(const Vec3& v) const { return hashBytes(v.data(), sizeof(double) * 3); }
};
struct Vec3Eq {
  bool operator()(const Vec3& a, const Vec3& b) const { return a.x() == b.x() && a.y() == b.y() && a.z() == b.z(); }
};

void collect(const aiScene* scene, const aiNode* node, const aiMatrix4x4& parent, TriangleMesh& out,
             std::size_t& non_triangles) {
  const aiMatrix4x4 m = parent * node->mTransformation;
  for (unsigned k = 0; k < node->mNumMeshes; ++k) {
    const aiMesh* mesh = scene->mMeshes[node->mMeshes[k]];
    const int base = static_cast<int>(out.vertices.size());
    for (unsigned v = 0; v < mesh->mNumVertices; ++v) {
      const aiVector3D p = m * mesh->mVertices[v];
      out.vertices.emplace_back(p.x, p.y, p.z);
    }
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
      const aiFace& face = mesh->mFaces[f];
      if (face.mNumIndices != 3) {
        ++non_triangles;  // points and lines (triangulation leaves them)
        continue;
      }
      out.triangles.push_back({base + static_cast<int>(face.mIndices[0]), base + static_cast<int>(face.mIndices[1]),
                               base + static_cast<int>(face.mIndices[2])});
    }
  }
  for (unsigned c = 0; c < node->mNumChildren; ++c) collect(scene, node->mChildren[c], m, out, non_triangles);
}

// For a COLLADA file, the rotation taking its <up_axis> onto +z (unit scale
// is applied by Assimp itself). Identity for every other format.
aiMatrix4x4 colladaUpRotation(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  if (ext != ".dae") return aiMatrix4x4();
  std::ifstream in(path, std::ios::binary);
  std::string head(1 << 16, '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<std::size_t>(in.gcount()));
  const auto at = head.find("<up_axis>");
  if (at == std::string::npos) return aiMatrix4x4();  // COLLADA's default is Y_UP
  const std::string axis = head.substr(at + 9, 4);
  aiMatrix4x4 r;
  if (axis == "Y_UP") aiMatrix4x4::RotationX(static_cast<ai_real>(M_PI / 2), r);
  if (axis == "X_UP") aiMatrix4x4::RotationY(static_cast<ai_real>(-M_PI / 2), r);
  return r;
}

}  // namespace

Aabb TriangleMesh::aabb() const {
  Aabb box;
  for (const auto& v : vertices) box.extend(v);
  return box;
}

double TriangleMesh::volume() const {
  if (triangles.empty()) return 0.0;
  const Vec3 o = aabb().min;
  double v = 0;
  for (const auto& t : triangles) {
    const Vec3 a = vertices[static_cast<std::size_t>(t[0])] - o;
    const Vec3 b = vertices[static_cast<std::size_t>(t[1])] - o;
    const Vec3 c = vertices[static_cast<std::size_t>(t[2])] - o;
    v += a.dot(b.cross(c));
  }
  return v / 6.0;
}

std::vector<std::string> MeshDiagnostics::warnings() const {
  std::vector<std::string> w;
  if (shells > 1) w.push_back(std::to_string(shells) + " separate shells");
  if (open_edges > 0) w.push_back(std::to_string(open_edges) + " open edges (the mesh is not closed)");
  if (non_manifold_edges > 0) w.push_back(std::to_string(non_manifold_edges) + " non-manifold edges");
  if (degenerate_triangles > 0) w.push_back(std::to_string(degenerate_triangles) + " degenerate triangles dropped");
  return w;
}

LoadedMesh cleanMesh(TriangleMesh mesh) {
  LoadedMesh out;
  auto& d = out.diagnostics;
  const int n = static_cast<int>(mesh.vertices.size());
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    if (!mesh.vertices[i].allFinite()) {
      throw ValidationError("mesh vertex " + std::to_string(i) + " has a non-finite coordinate");
    }
    if (mesh.vertices[i].cwiseAbs().maxCoeff() > kMaxAbsCoordinate) {
      std::ostringstream msg;
      msg << "mesh vertex " << i << " (" << mesh.vertices[i].transpose()
          << ") is beyond the coordinate bound (|c| <= " << kMaxAbsCoordinate << ", geometry::kMaxAbsCoordinate)";
      throw ValidationError(msg.str());
    }
  }
  // Weld identical positions.
  std::unordered_map<Vec3, int, Vec3Hash, Vec3Eq> index;
  index.reserve(mesh.vertices.size());
  std::vector<int> remap(mesh.vertices.size());
  auto& V = out.mesh.vertices;
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    auto [it, inserted] = index.try_emplace(mesh.vertices[i], static_cast<int>(V.size()));
    if (inserted) V.push_back(mesh.vertices[i]);
    remap[i] = it->second;
  }
  d.merged_vertices = mesh.vertices.size() - V.size();
  // Drop degenerate triangles (repeated index or zero area).
  for (const auto& t : mesh.triangles) {
    for (int k : t) {
      if (k < 0 || k >= n) {
        throw ValidationError("mesh triangle refers to vertex " + std::to_string(k) + " of " + std::to_string(n));
      }
    }
    const Triangle w{remap[static_cast<std::size_t>(t[0])], remap[static_cast<std::size_t>(t[1])],
                     remap[static_cast<std::size_t>(t[2])]};
    if (w[0] == w[1] || w[1] == w[2] || w[0] == w[2]) {
      ++d.degenerate_triangles;
      continue;
    }
    const Vec3& a = V[static_cast<std::size_t>(w[0])];
    const Vec3 cr = (V[static_cast<std::size_t>(w[1])] - a).cross(V[static_cast<std::size_t>(w[2])] - a);
    if (!(cr.squaredNorm() > 0)) {
      ++d.degenerate_triangles;
      continue;
    }
    out.mesh.triangles.push_back(w);
  }
  // Drop vertices no triangle uses (they are not part of the surface).
  {
    std::vector<int> keep(V.size(), -1);
    std::vector<Vec3> used_vertices;
    for (auto& t : out.mesh.triangles)
      for (int& k : t) {
        if (keep[static_cast<std::size_t>(k)] < 0) {
          keep[static_cast<std::size_t>(k)] = static_cast<int>(used_vertices.size());
          used_vertices.push_back(V[static_cast<std::size_t>(k)]);
        }
        k = keep[static_cast<std::size_t>(k)];
      }
    V = std::move(used_vertices);
  }
  // Edges and shells.
  std::unordered_map<std::uint64_t, int> edge_use;
  edge_use.reserve(out.mesh.triangles.size() * 3);
  std::vector<int> parent(V.size());
  std::iota(parent.begin(), parent.end(), 0);
  std::function<int(int)> find = [&](int x) {
    while (parent[static_cast<std::size_t>(x)] != x) {
      parent[static_cast<std::size_t>(x)] = parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(x)])];
      x = parent[static_cast<std::size_t>(x)];
    }
    return x;
  };
  for (const auto& t : out.mesh.triangles) {
    for (int e = 0; e < 3; ++e) {
      const auto [lo, hi] = std::minmax(t[e], t[(e + 1) % 3]);
      ++edge_use[(static_cast<std::uint64_t>(lo) << 32) | static_cast<std::uint32_t>(hi)];
      const int ra = find(t[e]), rb = find(t[(e + 1) % 3]);
      if (ra != rb) parent[static_cast<std::size_t>(ra)] = rb;
    }
  }
  for (const auto& [edge, uses] : edge_use) {
    if (uses == 1) ++d.open_edges;
    if (uses > 2) ++d.non_manifold_edges;
  }
  std::vector<char> used(V.size(), 0), root(V.size(), 0);
  for (const auto& t : out.mesh.triangles)
    for (int k : t) used[static_cast<std::size_t>(k)] = 1;
  for (std::size_t i = 0; i < V.size(); ++i) {
    if (used[i] && !root[static_cast<std::size_t>(find(static_cast<int>(i)))]) {
      root[static_cast<std::size_t>(find(static_cast<int>(i)))] = 1;
      ++d.shells;
    }
  }
  return out;
}

LoadedMesh loadMesh(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(path, ec)) throw NotFoundError("mesh file does not exist", Location{path, 0, 0, {}});
  if (fs::is_directory(path, ec)) throw IoError("mesh path is a directory, not a file", Location{path, 0, 0, {}});
  // A device or a pipe (/dev/zero, a FIFO) would be read without end.
  if (!fs::is_regular_file(path, ec)) throw IoError("mesh path is not a regular file", Location{path, 0, 0, {}});
  if (const auto bytes = fs::file_size(path, ec); !ec && bytes > kMaxMeshFileBytes) {
    throw ValidationError("mesh file is " + std::to_string(bytes) + " bytes, more than the limit of " +
                              std::to_string(kMaxMeshFileBytes) + " (geometry::kMaxMeshFileBytes)",
                          Location{path, 0, 0, {}});
  }
  {
    std::ifstream probe(path, std::ios::binary);
    if (!probe) throw IoError("mesh file cannot be opened for reading", Location{path, 0, 0, {}});
    if (probe.peek() == std::ifstream::traits_type::eof()) {
      throw ValidationError("mesh file is empty", Location{path, 0, 0, {}});
    }
  }
  Assimp::Importer importer;
  // Positions only: normals, UVs and colours would stop identical positions
  // from being joined and cost time.
  importer.SetPropertyInteger(AI_CONFIG_PP_RVC_FLAGS, aiComponent_NORMALS | aiComponent_TANGENTS_AND_BITANGENTS |
                                                          aiComponent_COLORS | aiComponent_TEXCOORDS |
                                                          aiComponent_BONEWEIGHTS | aiComponent_ANIMATIONS |
                                                          aiComponent_TEXTURES | aiComponent_LIGHTS |
                                                          aiComponent_CAMERAS | aiComponent_MATERIALS);
  // Assimp turns a COLLADA file's up axis into its own Y-up convention; KVP
  // is Z-up, so keep the file's axes and rotate its up axis onto +z below.
  importer.SetPropertyBool(AI_CONFIG_IMPORT_COLLADA_IGNORE_UP_DIRECTION, true);
  const aiScene* scene =
      importer.ReadFile(path, aiProcess_Triangulate | aiProcess_RemoveComponent | aiProcess_JoinIdenticalVertices);
  if (scene == nullptr || scene->mRootNode == nullptr) {
    std::string why = importer.GetErrorString();
    if (why.empty()) why = "unknown format";
    throw ParseError("cannot read mesh: " + why, Location{path, 0, 0, {}});
  }
  TriangleMesh raw;
  std::size_t non_triangles = 0;
  collect(scene, scene->mRootNode, colladaUpRotation(path), raw, non_triangles);
  if (raw.triangles.empty()) {
    throw ValidationError("mesh file contains no triangles", Location{path, 0, 0, {}});
  }
  try {
    LoadedMesh out = cleanMesh(std::move(raw));
    if (out.mesh.triangles.empty()) {
      throw ValidationError("mesh file contains only degenerate triangles", Location{path, 0, 0, {}});
    }
    return out;
  } catch (const ValidationError& e) {
    if (!e.where().file.empty()) throw;
    throw ValidationError(e.message(), Location{path, 0, 0, {}});
  }
}

void writeObj(const std::string& path, const ConvexSet& set) {
  std::ofstream out(path);
  if (!out) throw IoError("cannot open for writing", Location{path, 0, 0, {}});
  out << "# KVP convex decomposition: " << set.bodies.size() << " hulls\n" << std::setprecision(17);
  std::size_t base = 1;
  for (std::size_t i = 0; i < set.bodies.size(); ++i) {
    const auto& b = set.bodies[i];
    out << "o hull_" << i << "\n";
    for (const auto& p : b.points()) out << "v " << p.x() << " " << p.y() << " " << p.z() << "\n";
    for (const auto& f : b.faces()) {
      out << "f " << base + static_cast<std::size_t>(f[0]) << " " << base + static_cast<std::size_t>(f[1]) << " "
          << base + static_cast<std::size_t>(f[2]) << "\n";
    }
    base += b.points().size();
  }
  if (!out) throw IoError("write failed", Location{path, 0, 0, {}});
}

void writeObj(const std::string& path, const TriangleMesh& mesh) {
  std::ofstream out(path);
  if (!out) throw IoError("cannot open for writing", Location{path, 0, 0, {}});
  out << std::setprecision(17);
  for (const auto& p : mesh.vertices) out << "v " << p.x() << " " << p.y() << " " << p.z() << "\n";
  for (const auto& f : mesh.triangles) out << "f " << f[0] + 1 << " " << f[1] + 1 << " " << f[2] + 1 << "\n";
  if (!out) throw IoError("write failed", Location{path, 0, 0, {}});
}

std::uint64_t hashBytes(const void* data, std::size_t size, std::uint64_t seed) {
  const auto* p = static_cast<const unsigned char*>(data);
  std::uint64_t h = seed;
  for (std::size_t i = 0; i < size; ++i) {
    h ^= p[i];
    h *= 0x100000001b3ull;
  }
  return h;
}

std::uint64_t hashFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("cannot open for reading", Location{path, 0, 0, {}});
  std::vector<char> buf(1 << 16);
  std::uint64_t h = 0xcbf29ce484222325ull;
  while (in) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    const auto got = static_cast<std::size_t>(in.gcount());
    if (got == 0) break;
    h = hashBytes(buf.data(), got, h);
  }
  if (in.bad()) throw IoError("read failed", Location{path, 0, 0, {}});
  return h;
}

std::uint64_t hashMesh(const TriangleMesh& mesh) {
  std::uint64_t h = hashBytes(mesh.vertices.data(), mesh.vertices.size() * sizeof(Vec3));
  return hashBytes(mesh.triangles.data(), mesh.triangles.size() * sizeof(Triangle), h);
}

}  // namespace kvp::geometry
