#include "geometry/mesh.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <fstream>

#include "core/error.h"
#include "test_meshes.h"

namespace kvp::geometry {
namespace {

namespace fs = std::filesystem;

class MeshFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(KVP_BINARY_DIR) / "test_tmp" / ("mesh_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string write(const std::string& name, const std::string& text) {
    const auto p = (dir_ / name).string();
    std::ofstream(p, std::ios::binary) << text;
    return p;
  }
  fs::path dir_;
};

TEST_F(MeshFiles, BinaryStlOfTheUr5) {
  const auto m = loadMesh(testing::model("ur5/meshes/collision/base.stl"));
  // Binary STL: (size - 84) / 50 triangles, minus degenerate ones.
  const auto size = fs::file_size(testing::model("ur5/meshes/collision/base.stl"));
  EXPECT_EQ(m.mesh.triangles.size() + m.diagnostics.degenerate_triangles, (size - 84) / 50);
  EXPECT_LT(m.mesh.vertices.size(), m.mesh.triangles.size());  // corners shared, not repeated
  const Aabb box = m.mesh.aabb();
  // The UR5 base is about 0.15 m across (metres, not millimetres).
  EXPECT_GT((box.max - box.min).maxCoeff(), 0.05);
  EXPECT_LT((box.max - box.min).maxCoeff(), 0.5);
  EXPECT_GT(m.mesh.volume(), 0);
}

TEST_F(MeshFiles, AsciiStlAndObjWithPolygonsAndPly) {
  const std::string stl =
      "solid t\n"
      "facet normal 0 0 -1\nouter loop\nvertex 0 0 0\nvertex 0 1 0\nvertex 1 0 0\nendloop\nendfacet\n"
      "facet normal 0 -1 0\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 0 1\nendloop\nendfacet\n"
      "facet normal -1 0 0\nouter loop\nvertex 0 0 0\nvertex 0 0 1\nvertex 0 1 0\nendloop\nendfacet\n"
      "facet normal 1 1 1\nouter loop\nvertex 1 0 0\nvertex 0 1 0\nvertex 0 0 1\nendloop\nendfacet\n"
      "endsolid t\n";
  const auto a = loadMesh(write("tet.stl", stl));
  EXPECT_EQ(a.mesh.vertices.size(), 4u);
  EXPECT_EQ(a.mesh.triangles.size(), 4u);
  EXPECT_EQ(a.diagnostics.open_edges, 0u);
  EXPECT_NEAR(a.mesh.volume(), 1.0 / 6.0, 1e-12);

  // A unit cube with quad faces: split into 12 triangles.
  const std::string obj =
      "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
      "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n";
  const auto b = loadMesh(write("cube.obj", obj));
  EXPECT_EQ(b.mesh.triangles.size(), 12u);
  EXPECT_EQ(b.diagnostics.open_edges, 0u);
  EXPECT_EQ(b.diagnostics.shells, 1u);
  EXPECT_NEAR(b.mesh.volume(), 1.0, 1e-12);

  const std::string ply =
      "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 4\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0\n2 0 0\n0 2 0\n0 0 2\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";
  const auto c = loadMesh(write("tet.ply", ply));
  EXPECT_EQ(c.mesh.triangles.size(), 4u);
  EXPECT_NEAR(c.mesh.volume(), 8.0 / 6.0, 1e-6);
}

TEST_F(MeshFiles, ColladaUnitAndUpAxisAreApplied) {
  // The UR5's visual meshes (COLLADA) and collision meshes (STL) describe the
  // same links: their boxes agree to a few millimetres only if the DAE's
  // unit and up axis are honoured.
  for (const char* link : {"base", "shoulder", "forearm", "wrist3"}) {
    const auto dae = loadMesh(testing::model(std::string("ur5/meshes/visual/") + link + ".dae"));
    const auto stl = loadMesh(testing::model(std::string("ur5/meshes/collision/") + link + ".stl"));
    const Aabb bd = dae.mesh.aabb(), bs = stl.mesh.aabb();
    EXPECT_LT((bd.min - bs.min).cwiseAbs().maxCoeff(), 0.01)
        << link << " dae " << bd.min.transpose() << " stl " << bs.min.transpose();
    EXPECT_LT((bd.max - bs.max).cwiseAbs().maxCoeff(), 0.01)
        << link << " dae " << bd.max.transpose() << " stl " << bs.max.transpose();
  }
  // A hand-written DAE in centimetres with Y up.
  const std::string dae = R"(<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="centimeter" meter="0.01"/><up_axis>Y_UP</up_axis></asset>
  <library_geometries><geometry id="g"><mesh>
    <source id="p"><float_array id="pa" count="9">0 0 0 100 0 0 0 200 0</float_array>
      <technique_common><accessor source="#pa" count="3" stride="3">
        <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
      </accessor></technique_common></source>
    <vertices id="v"><input semantic="POSITION" source="#p"/></vertices>
    <triangles count="1"><input semantic="VERTEX" source="#v" offset="0"/><p>0 1 2</p></triangles>
  </mesh></geometry></library_geometries>
  <library_visual_scenes><visual_scene id="s"><node id="n">
    <instance_geometry url="#g"/></node></visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#s"/></scene>
</COLLADA>)";
  const auto m = loadMesh(write("cm.dae", dae));
  const Aabb b = m.mesh.aabb();
  // 100 cm along x, 200 cm along Y-up = +z in KVP's Z-up world.
  EXPECT_NEAR(b.max.x() - b.min.x(), 1.0, 1e-6);
  EXPECT_NEAR(b.max.z() - b.min.z(), 2.0, 1e-6) << b.min.transpose() << " / " << b.max.transpose();
  EXPECT_NEAR(b.max.y() - b.min.y(), 0.0, 1e-6);
  EXPECT_EQ(m.diagnostics.open_edges, 3u);
}

TEST_F(MeshFiles, ShellsOpenEdgesAndDegenerateTrianglesAreWarningsNotErrors) {
  const std::string obj =
      "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 5 5 5\nv 6 5 5\nv 5 6 5\nv 2 2 2\nv 3 3 3\nv 4 4 4\n"
      "f 1 2 3\nf 4 5 6\nf 7 8 9\n";
  const auto m = loadMesh(write("open.obj", obj));
  EXPECT_EQ(m.mesh.triangles.size(), 2u);
  EXPECT_EQ(m.diagnostics.degenerate_triangles, 1u);  // collinear 7 8 9
  EXPECT_EQ(m.diagnostics.shells, 2u);
  EXPECT_EQ(m.diagnostics.open_edges, 6u);
  EXPECT_EQ(m.diagnostics.warnings().size(), 3u);
}

TEST_F(MeshFiles, BadFilesAreErrorsNamingTheFile) {
  const auto expectError = [](const std::string& path, ErrorCode code) {
    try {
      loadMesh(path);
      ADD_FAILURE() << "no error for " << path;
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), code) << e.what();
      EXPECT_EQ(e.where().file, path);
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos);
    }
  };
  expectError((dir_ / "missing.stl").string(), ErrorCode::kNotFound);
  expectError(write("empty.stl", ""), ErrorCode::kValidation);
  expectError(write("garbage.obj", std::string("\x01\x02\x03 not a mesh at all \xff")), ErrorCode::kValidation);
  expectError(write("garbage.xyz", "hello"), ErrorCode::kParse);
  expectError(write("points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n"), ErrorCode::kValidation);
  // Beyond kMaxAbsCoordinate (Assimp reads floats: 1e308 would be inf).
  expectError(write("far.obj", "v 0 0 0\nv 1 0 0\nv 0 1 2e7\nf 1 2 3\n"), ErrorCode::kValidation);
  expectError(write("trunc.stl", std::string(84, '\0') + "abc"), ErrorCode::kParse);
  expectError(dir_.string(), ErrorCode::kIo);
  // Not read at all: what is not a regular file (it could be read without
  // end), and a file past kMaxMeshFileBytes (sparse here: no disk used).
  expectError("/dev/zero", ErrorCode::kIo);
  const std::string fifo = (dir_ / "pipe.stl").string();
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  expectError(fifo, ErrorCode::kIo);
  const std::string huge = write("huge.stl", "solid x\n");
  std::filesystem::resize_file(huge, kMaxMeshFileBytes + 1);
  expectError(huge, ErrorCode::kValidation);
}

TEST(Mesh, HashesDependOnContent) {
  auto a = testing::uShape();
  auto b = a;
  EXPECT_EQ(hashMesh(a), hashMesh(b));
  b.vertices[3].x() += 1e-12;
  EXPECT_NE(hashMesh(a), hashMesh(b));
  EXPECT_NE(hashFile(testing::model("ur5/meshes/collision/wrist1.stl")),
            hashFile(testing::model("ur5/meshes/collision/wrist2.stl")));
}

}  // namespace
}  // namespace kvp::geometry
