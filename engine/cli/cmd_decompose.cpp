// `kvp decompose MESH`: HACD decomposition of one mesh file into convex hulls,
// with the report (hull and vertex counts, volume of the union against the
// mesh, coverage); optionally through the volume cache and into a file.

#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>

#include "cli/command.h"
#include "core/error.h"
#include "geometry/decompose.h"
#include "geometry/volume_cache.h"

namespace kvp::cli {
namespace {

struct DecomposeOptions {
  std::string mesh;
  std::string out;
  std::string cache;
  geometry::DecomposeParams params;
};

void runDecompose(const DecomposeOptions& o, int& exit_code) {
  const std::string ext = std::filesystem::path(o.out).extension().string();
  if (!o.out.empty() && ext != ".json" && ext != ".obj") {
    throw ValidationError("--out must name a .json or .obj file, got '" + o.out + "'");
  }
  if (!o.out.empty()) {
    // Fail before the work, not after it.
    const auto parent = std::filesystem::absolute(o.out).parent_path();
    if (!std::filesystem::is_directory(parent)) {
      throw IoError("the folder of --out does not exist", Location{o.out, 0, 0, {}});
    }
  }
  geometry::Decomposition d;
  if (o.cache.empty()) {
    d = geometry::decomposeFile(o.mesh, o.params);
  } else {
    geometry::VolumeCache cache(o.cache);
    d = cache.decomposeFile(o.mesh, o.params);
  }
  std::cout << o.mesh << "\n" << d.report.text();
  if (!o.out.empty()) {
    if (ext == ".obj") {
      geometry::writeObj(o.out, d.volume);
    } else {
      std::ofstream f(o.out);
      if (!f) throw IoError("cannot open for writing", Location{o.out, 0, 0, {}});
      f << geometry::toJson(d).dump(2) << "\n";
      if (!f) throw IoError("write failed", Location{o.out, 0, 0, {}});
    }
    std::cout << "written          " << o.out << "\n";
  }
  exit_code = kExitOk;
}

void addDecomposeCommands(CLI::App& app, int& exit_code) {
  auto opts = std::make_shared<DecomposeOptions>();
  CLI::App* cmd = app.add_subcommand("decompose", "decompose a mesh (STL, OBJ, DAE, PLY) into convex hulls (HACD)");
  cmd->add_option("MESH", opts->mesh, "mesh file")->required();
  cmd->add_option("--max-hulls", opts->params.max_hulls, "at most this many hulls")->capture_default_str();
  cmd->add_option("--max-vertices", opts->params.max_vertices, "at most this many vertices a hull (0 = no limit)")
      ->capture_default_str();
  cmd->add_option("--concavity", opts->params.concavity, "allowed concavity, fraction of the bounding-box diagonal")
      ->capture_default_str();
  cmd->add_option("--compacity-weight", opts->params.compacity_weight, "HACD aspect-ratio weight")
      ->capture_default_str();
  cmd->add_option("--small-cluster", opts->params.small_cluster, "merge hulls below this fraction of the total volume")
      ->capture_default_str();
  cmd->add_option("--max-triangles", opts->params.max_triangles, "pre-simplify larger meshes to this many triangles")
      ->capture_default_str();
  cmd->add_option("--cache", opts->cache, "volume cache folder (read and written)");
  cmd->add_option("--out", opts->out, "write the hulls to FILE.json or FILE.obj");
  cmd->callback([opts, &exit_code] { runDecompose(*opts, exit_code); });
}

}  // namespace

static Registrar reg{"decompose", &addDecomposeCommands};

}  // namespace kvp::cli
