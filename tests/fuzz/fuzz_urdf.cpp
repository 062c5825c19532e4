// A URDF as a user gives it (a scene's "urdf", `kvp robot`): parsed with
// package paths and a volume builder, as a session loads its robots, then
// used as scenes use it: forward kinematics and limits at the neutral
// configuration, the detected manipulators' chains (FK, Jacobian) and IK
// back to their FK pose.
//
// Relative mesh paths resolve against models/bartender; package://NAME/...
// against models/ and ../shared/models (run.sh writes the shared robots'
// meshes as package://ur5/..., package://yumi/...). Hermetic: a mesh outside
// those two folders, or larger than kMaxMeshBytes, is refused (a
// kvp::NotFoundError) before anything reads it.
#include <exception>
#include <filesystem>
#include <map>
#include <string>
#include <system_error>
#include <vector>

#include "fuzz_target.h"
#include "geometry/mesh.h"
#include "kinematics/chain.h"
#include "kinematics/forward.h"
#include "kinematics/ik.h"
#include "kinematics/link_volume.h"
#include "kinematics/robot_model.h"

namespace {

namespace fs = std::filesystem;
using kvp::geometry::ConvexBody;
using kvp::geometry::ConvexSet;
using kvp::geometry::Vec3;

constexpr std::uintmax_t kMaxMeshBytes = 4u << 20;  // the largest seed mesh is 2 MB

const std::vector<std::string>& modelRoots() {
  static const std::vector<std::string> roots = [] {
    std::vector<std::string> out;
    for (const char* dir : {KVP_SOURCE_DIR "/models", KVP_SHARED_DIR "/models"}) {
      std::error_code ec;
      fs::path canonical = fs::canonical(dir, ec);
      if (!ec) out.push_back(canonical.string());
    }
    return out;
  }();
  return roots;
}

// Refuses a file outside the model folders (after symlinks) or too large.
std::string allowedMesh(const std::string& file) {
  std::error_code ec;
  const fs::path canonical = fs::canonical(file, ec);
  bool inside = false;
  if (!ec) {
    for (const auto& root : modelRoots()) {
      const std::string c = canonical.string();
      if (c.size() > root.size() && c.compare(0, root.size(), root) == 0 && c[root.size()] == '/') inside = true;
    }
  }
  if (!inside || !fs::is_regular_file(canonical, ec) || fs::file_size(canonical, ec) > kMaxMeshBytes) {
    throw kvp::NotFoundError("fuzz_urdf: mesh '" + file + "' is outside the model folders or too large; not read");
  }
  return canonical.string();
}

// kinematics::hullMeshLoader with the file's hull kept per file: the hull of
// the scaled hull vertices is the hull of the scaled mesh vertices (scaling
// is linear), so the volume is the one the library's loader builds, without
// reading and hulling the mesh again for every input (a YuMi link's hull has
// 3000 vertices). A file that fails to load fails the same way every time.
ConvexSet cachedHull(const std::string& file, const Vec3& scale) {
  struct Entry {
    ConvexBody hull;
    std::exception_ptr error;
  };
  static std::map<std::string, Entry> hulls;
  const std::string path = allowedMesh(file);
  auto it = hulls.find(path);
  if (it == hulls.end()) {
    Entry e;
    try {
      const auto loaded = kvp::geometry::loadMesh(path);
      e.hull = ConvexBody::hull(loaded.mesh.vertices, true);
    } catch (...) {
      e.error = std::current_exception();
    }
    it = hulls.emplace(path, std::move(e)).first;
  }
  if (it->second.error) std::rethrow_exception(it->second.error);
  ConvexSet out;
  if (scale == Vec3::Ones()) {
    out.bodies.push_back(it->second.hull);
    return out;
  }
  std::vector<Vec3> pts;
  pts.reserve(it->second.hull.points().size());
  for (const auto& p : it->second.hull.points()) pts.push_back(p.cwiseProduct(scale));
  out.bodies.push_back(ConvexBody::hull(pts, true));
  return out;
}

void useRobot(const kvp::kinematics::RobotModel& model) {
  using namespace kvp::kinematics;
  const Eigen::VectorXd q = model.neutralConfiguration();
  model.validateConfiguration(q);
  RobotData data(model);
  forwardKinematics(model, q, data);
  for (const auto& spec : detectManipulators(model)) {
    Chain chain(model, spec.base_link, spec.tip_link, spec.tool);
    const Eigen::VectorXd cq = chain.fromModel(q);
    chain.checkSize(cq);
    Pose tool;
    Jacobian jacobian;
    chain.fkJacobian(cq, tool, jacobian);
    IkOptions ik;
    ik.restarts = 0;  // the seeded attempt only: it starts at the answer
    ik.max_iterations = 20;
    makeIkSolver(chain)->solve(chain.fk(cq), cq, ik);
  }
}

}  // namespace

// urdfdom (1.0, liburdfdom_model.so.3.0) leaks a URDF whose joints form a
// cycle (a -> b -> a): initTree links the links by shared_ptr child_links,
// initRoot then fails and the cycle is never freed. That is urdfdom's, not
// ours (RobotModel answers with a ParseError); LeakSanitizer is told to
// ignore leaks allocated inside it, and fuzzing goes on.
extern "C" const char* __lsan_default_suppressions() { return "leak:liburdfdom_model.so\n"; }
extern "C" const char* __lsan_default_options() { return "print_suppressions=0"; }

// Every mesh of the model folders hulled before the first input, so that no
// input is slow (or a timeout) for being the first to name a large mesh.
extern "C" int LLVMFuzzerInitialize(int*, char***) {
  for (const auto& root : modelRoots()) {
    for (const auto& entry : fs::recursive_directory_iterator(root)) {
      const std::string ext = entry.path().extension().string();
      if (!entry.is_regular_file() || (ext != ".stl" && ext != ".obj" && ext != ".dae" && ext != ".ply")) continue;
      try {
        cachedHull(entry.path().string(), Vec3::Ones());
      } catch (const kvp::Error&) {
      }
    }
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string xml(kvp::fuzz::asText(data, size));
  return kvp::fuzz::expectErrorsOnly([&] {
    kvp::kinematics::UrdfOptions options;
    options.package_paths = {KVP_SOURCE_DIR "/models", KVP_SHARED_DIR "/models"};
    kvp::kinematics::LinkVolumeOptions volumes;
    volumes.mesh_loader = cachedHull;
    options.volume_builder = kvp::kinematics::makeVolumeBuilder(volumes);
    useRobot(
        kvp::kinematics::RobotModel::fromUrdfString(xml, "robot.urdf", KVP_SOURCE_DIR "/models/bartender", options));
  });
}
