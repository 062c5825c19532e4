#include "test_meshes.h"

#include <cmath>
#include <set>

namespace kvp::geometry::testing {

TriangleMesh voxelMesh(const std::vector<std::array<int, 3>>& cells, double cell) {
  std::set<std::array<int, 3>> occ(cells.begin(), cells.end());
  TriangleMesh m;
  auto vertex = [&](int x, int y, int z) {
    m.vertices.emplace_back(x * cell, y * cell, z * cell);
    return static_cast<int>(m.vertices.size()) - 1;
  };
  for (const auto& c : occ) {
    for (int axis = 0; axis < 3; ++axis) {
      for (int side : {-1, 1}) {
        auto nb = c;
        nb[static_cast<std::size_t>(axis)] += side;
        if (occ.count(nb)) continue;
        // The face's four corners, ordered counter-clockwise seen from outside.
        const int u = (axis + 1) % 3, w = (axis + 2) % 3;
        std::array<int, 3> base = c;
        if (side > 0) base[static_cast<std::size_t>(axis)] += 1;
        std::array<std::array<int, 3>, 4> q;
        const int du[4] = {0, 1, 1, 0}, dw[4] = {0, 0, 1, 1};
        for (int k = 0; k < 4; ++k) {
          q[static_cast<std::size_t>(k)] = base;
          q[static_cast<std::size_t>(k)][static_cast<std::size_t>(u)] += du[k];
          q[static_cast<std::size_t>(k)][static_cast<std::size_t>(w)] += dw[k];
        }
        int idx[4];
        for (int k = 0; k < 4; ++k)
          idx[k] = vertex(q[static_cast<std::size_t>(k)][0], q[static_cast<std::size_t>(k)][1],
                          q[static_cast<std::size_t>(k)][2]);
        if (side > 0) {
          m.triangles.push_back({idx[0], idx[1], idx[2]});
          m.triangles.push_back({idx[0], idx[2], idx[3]});
        } else {
          m.triangles.push_back({idx[0], idx[2], idx[1]});
          m.triangles.push_back({idx[0], idx[3], idx[2]});
        }
      }
    }
  }
  return cleanMesh(m).mesh;
}

TriangleMesh uShape(double cell) {
  return voxelMesh({{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {0, 1, 0}, {2, 1, 0}, {0, 2, 0}, {2, 2, 0}}, cell);
}

TriangleMesh torus(double R, double r, int u, int v) {
  TriangleMesh m;
  for (int i = 0; i < u; ++i) {
    const double a = 2 * M_PI * i / u;
    for (int j = 0; j < v; ++j) {
      const double b = 2 * M_PI * j / v;
      m.vertices.emplace_back((R + r * std::cos(b)) * std::cos(a), (R + r * std::cos(b)) * std::sin(a),
                              r * std::sin(b));
    }
  }
  auto id = [&](int i, int j) { return ((i % u) * v) + (j % v); };
  for (int i = 0; i < u; ++i) {
    for (int j = 0; j < v; ++j) {
      m.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      m.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  }
  return m;
}

std::string model(const std::string& relative) { return std::string(KVP_SHARED_DIR) + "/models/" + relative; }

}  // namespace kvp::geometry::testing
