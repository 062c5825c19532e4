// RobotModel from URDF through urdfdom. urdfdom reports problems through
// console_bridge and returns null; we capture those messages so that the
// exception says what was wrong, and validate what urdfdom lets through.

#include "kinematics/robot_model.h"

#include <console_bridge/console.h>
#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <mutex>
#include <sstream>

#include "core/error.h"
#include "core/file_roots.h"

namespace kvp::kinematics {

namespace fs = std::filesystem;

const char* toString(JointType type) {
  switch (type) {
    case JointType::kFixed: return "fixed";
    case JointType::kRevolute: return "revolute";
    case JointType::kContinuous: return "continuous";
    case JointType::kPrismatic: return "prismatic";
  }
  return "?";
}

namespace {

// Collects console_bridge output while urdfdom parses; console_bridge's
// handler is process-global, so parses are serialised.
class CapturingHandler : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR) {
      if (!errors_.empty()) errors_ += "; ";
      errors_ += text;
    }
  }
  const std::string& errors() const { return errors_; }

 private:
  std::string errors_;
};

std::mutex& parseMutex() {
  static std::mutex m;
  return m;
}

Location where(const std::string& source, const std::string& path) { return Location{source, 0, 0, path}; }

std::string elementPath(const char* kind, const std::string& name) {
  return std::string(kind) + "[@name='" + name + "']";
}

Pose toPose(const urdf::Pose& p) {
  Pose out = Pose::Identity();
  out.translation() = Vec3(p.position.x, p.position.y, p.position.z);
  Eigen::Quaterniond quat(p.rotation.w, p.rotation.x, p.rotation.y, p.rotation.z);
  if (quat.norm() < 1e-12) quat = Eigen::Quaterniond::Identity();
  out.linear() = quat.normalized().toRotationMatrix();
  return out;
}

bool finite(const Vec3& v) { return v.allFinite(); }

std::string nearestNames(std::string_view wanted, const std::vector<std::string>& names) {
  // The names sharing the longest common prefix, at most three: enough to spot a typo.
  std::vector<std::pair<std::size_t, std::string>> scored;
  for (const auto& n : names) {
    std::size_t k = 0;
    while (k < n.size() && k < wanted.size() && n[k] == wanted[k]) ++k;
    scored.emplace_back(k, n);
  }
  std::stable_sort(scored.begin(), scored.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  std::string out;
  for (std::size_t i = 0; i < scored.size() && i < 3; ++i) out += (i ? ", " : "") + scored[i].second;
  return out;
}

}  // namespace

// Builds a RobotModel from urdfdom's tree (friend of RobotModel).
class UrdfLoader {
 public:
  UrdfLoader(const std::string& source, const std::string& base_dir, const UrdfOptions& options)
      : source_(source), base_dir_(base_dir), options_(options) {}

  RobotModel load(const std::string& xml) {
    urdf::ModelInterfaceSharedPtr parsed;
    std::string errors;
    {
      std::lock_guard lock(parseMutex());
      CapturingHandler handler;
      console_bridge::useOutputHandler(&handler);
      try {
        parsed = urdf::parseURDF(xml);
      } catch (const std::exception& e) {
        // urdfdom throws on some malformed numbers (e.g. "abc" as a length).
        errors = e.what();
      }
      console_bridge::restorePreviousOutputHandler();
      if (errors.empty()) errors = handler.errors();
    }
    if (!parsed) {
      throw ParseError("invalid URDF: " + (errors.empty() ? std::string("urdfdom could not parse it") : errors),
                       where(source_, "robot"));
    }
    model_.name_ = parsed->getName();
    model_.source_ = source_;
    auto root = parsed->getRoot();
    if (!root) throw ValidationError("URDF has no root link", where(source_, "robot"));
    addLink(*parsed, root, -1);
    if (model_.links_.size() != parsed->links_.size()) {
      throw ValidationError(
          "URDF links are not one tree: " + std::to_string(parsed->links_.size() - model_.links_.size()) +
              " link(s) unreachable from root '" + root->name + "'",
          where(source_, "robot"));
    }
    resolveMimics(*parsed);
    finish();
    if (options_.volume_builder) {
      for (auto& link : model_.links_) link.volume = options_.volume_builder(link);
    }
    return std::move(model_);
  }

 private:
  // Depth-first preorder, children by joint name: deterministic. Iterative,
  // so that a very deep tree cannot exhaust the stack.
  void addLink(const urdf::ModelInterface& parsed, const urdf::LinkConstSharedPtr& root, int) {
    struct Item {
      urdf::LinkConstSharedPtr link;
      urdf::JointConstSharedPtr joint;  // null for the root
      int parent_link;
    };
    std::vector<Item> stack{{root, nullptr, -1}};
    while (!stack.empty()) {
      Item item = std::move(stack.back());
      stack.pop_back();
      int parent_joint = -1;
      if (item.joint) {
        parent_joint = static_cast<int>(model_.joints_.size());
        model_.joints_.push_back(joint(*item.joint, item.parent_link));
        model_.joints_.back().child_link = static_cast<int>(model_.links_.size());
        model_.links_[static_cast<std::size_t>(item.parent_link)].child_joints.push_back(parent_joint);
      }
      const int index = static_cast<int>(model_.links_.size());
      Link link;
      link.name = item.link->name;
      link.parent_joint = parent_joint;
      for (std::size_t c = 0; c < item.link->collision_array.size(); ++c) {
        const auto& col = item.link->collision_array[c];
        if (!col || !col->geometry) continue;
        link.collision.push_back(shape(*col, link.name, c));
      }
      model_.links_.push_back(std::move(link));
      std::vector<urdf::JointSharedPtr> children = item.link->child_joints;
      std::sort(children.begin(), children.end(), [](const auto& a, const auto& b) { return a->name > b->name; });
      for (const auto& ujoint : children) {  // reverse order onto the stack: popped by name
        auto child = parsed.getLink(ujoint->child_link_name);
        if (!child) {
          throw ValidationError(
              "joint '" + ujoint->name + "' names child link '" + ujoint->child_link_name + "', which does not exist",
              where(source_, elementPath("joint", ujoint->name) + "/child"));
        }
        stack.push_back({child, ujoint, index});
      }
    }
  }

  CollisionShape shape(const urdf::Collision& col, const std::string& link_name, std::size_t n) {
    const std::string path = elementPath("link", link_name) + "/collision[" + std::to_string(n + 1) + "]/geometry";
    CollisionShape s;
    s.origin = toPose(col.origin);
    if (!s.origin.matrix().allFinite()) throw ValidationError("collision origin is not finite", where(source_, path));
    const auto& g = *col.geometry;
    switch (g.type) {
      case urdf::Geometry::BOX: {
        const auto& b = static_cast<const urdf::Box&>(g);
        s.kind = CollisionShape::Kind::kBox;
        s.size = Vec3(b.dim.x, b.dim.y, b.dim.z);
        if (!finite(s.size) || (s.size.array() <= 0).any()) {
          throw ValidationError("box size must be three positive numbers", where(source_, path + "/box"));
        }
        break;
      }
      case urdf::Geometry::CYLINDER: {
        const auto& c = static_cast<const urdf::Cylinder&>(g);
        s.kind = CollisionShape::Kind::kCylinder;
        s.radius = c.radius;
        s.length = c.length;
        if (!(s.radius > 0) || !(s.length > 0) || !std::isfinite(s.radius) || !std::isfinite(s.length)) {
          throw ValidationError("cylinder radius and length must be positive", where(source_, path + "/cylinder"));
        }
        break;
      }
      case urdf::Geometry::SPHERE: {
        const auto& sp = static_cast<const urdf::Sphere&>(g);
        s.kind = CollisionShape::Kind::kSphere;
        s.radius = sp.radius;
        if (!(s.radius > 0) || !std::isfinite(s.radius)) {
          throw ValidationError("sphere radius must be positive", where(source_, path + "/sphere"));
        }
        break;
      }
      case urdf::Geometry::MESH: {
        const auto& m = static_cast<const urdf::Mesh&>(g);
        s.kind = CollisionShape::Kind::kMesh;
        s.mesh_uri = m.filename;
        s.scale = Vec3(m.scale.x, m.scale.y, m.scale.z);
        if (!finite(s.scale) || (s.scale.array() == 0).any()) {
          throw ValidationError("mesh scale must be three non-zero numbers", where(source_, path + "/mesh"));
        }
        s.mesh_file = resolveMesh(m.filename, path + "/mesh");
        break;
      }
    }
    return s;
  }

  // The canonical path of mesh `uri`, which must lie inside options_.file_roots.
  std::string resolveMesh(const std::string& uri, const std::string& path) {
    const std::string file = findMesh(uri, path);
    if (options_.file_roots.empty()) return file;
    std::error_code ec;
    const fs::path canonical = fs::canonical(file, ec);
    if (ec || !insideRoots(canonical, options_.file_roots)) {
      throw ValidationError("mesh '" + uri + "' (" + (ec ? file : canonical.string()) +
                                ") is outside the folders models may be read from",
                            where(source_, path));
    }
    return canonical.string();
  }

  // Where mesh `uri` is (absolute, normalised), by package://, file:// or path.
  std::string findMesh(const std::string& uri, const std::string& path) {
    if (uri.empty()) throw ValidationError("mesh has no filename", where(source_, path));
    fs::path candidate;
    std::string tried;
    constexpr std::string_view kPackage = "package://";
    constexpr std::string_view kFile = "file://";
    if (uri.rfind(kPackage, 0) == 0) {
      const std::string rest = uri.substr(kPackage.size());
      const auto slash = rest.find('/');
      const std::string package = rest.substr(0, slash);
      const std::string inner = slash == std::string::npos ? std::string() : rest.substr(slash + 1);
      for (const auto& dir : options_.package_paths) {
        for (const fs::path& p : {fs::path(dir) / package / inner, fs::path(dir) / inner}) {
          if (p == fs::path(dir) / inner && fs::path(dir).filename() != package) continue;
          tried += (tried.empty() ? "" : ", ") + p.string();
          std::error_code ec;
          if (fs::is_regular_file(p, ec)) return fs::absolute(p).lexically_normal().string();
        }
      }
      throw NotFoundError("mesh '" + uri + "' not found in the package search path" +
                              (tried.empty() ? std::string(" (empty)") : " (tried " + tried + ")"),
                          where(source_, path));
    }
    if (uri.rfind(kFile, 0) == 0) {
      candidate = uri.substr(kFile.size());
    } else {
      candidate = fs::path(uri).is_absolute() ? fs::path(uri) : fs::path(base_dir_) / uri;
    }
    std::error_code ec;
    if (!fs::is_regular_file(candidate, ec)) {
      throw NotFoundError("mesh '" + uri + "' not found (looked for " + candidate.string() + ")", where(source_, path));
    }
    return fs::absolute(candidate).lexically_normal().string();
  }

  Joint joint(const urdf::Joint& uj, int parent_link) {
    const std::string path = elementPath("joint", uj.name);
    Joint j;
    j.name = uj.name;
    j.parent_link = parent_link;
    j.origin = toPose(uj.parent_to_joint_origin_transform);
    if (!j.origin.matrix().allFinite())
      throw ValidationError("joint origin is not finite", where(source_, path + "/origin"));
    switch (uj.type) {
      case urdf::Joint::FIXED: j.type = JointType::kFixed; break;
      case urdf::Joint::REVOLUTE: j.type = JointType::kRevolute; break;
      case urdf::Joint::CONTINUOUS: j.type = JointType::kContinuous; break;
      case urdf::Joint::PRISMATIC: j.type = JointType::kPrismatic; break;
      case urdf::Joint::FLOATING: throw UnsupportedError("floating joints are not supported", where(source_, path));
      case urdf::Joint::PLANAR: throw UnsupportedError("planar joints are not supported", where(source_, path));
      default: throw UnsupportedError("joint of unknown type", where(source_, path));
    }
    if (j.type == JointType::kFixed) return j;
    Vec3 axis(uj.axis.x, uj.axis.y, uj.axis.z);
    if (!finite(axis) || axis.norm() < 1e-9) {
      throw ValidationError("joint axis must be a non-zero vector", where(source_, path + "/axis"));
    }
    j.axis = axis.normalized();
    if (j.type == JointType::kContinuous) {
      j.limits.lower = -std::numeric_limits<double>::infinity();
      j.limits.upper = std::numeric_limits<double>::infinity();
      if (uj.limits) {
        j.limits.velocity = uj.limits->velocity;
        j.limits.effort = uj.limits->effort;
      }
    } else {
      if (!uj.limits) {
        throw ValidationError(std::string(toString(j.type)) + " joint has no <limit>", where(source_, path + "/limit"));
      }
      j.limits = {uj.limits->lower, uj.limits->upper, uj.limits->velocity, uj.limits->effort};
      if (!std::isfinite(j.limits.lower) || !std::isfinite(j.limits.upper) || j.limits.lower > j.limits.upper) {
        std::ostringstream msg;
        msg << "joint limits must satisfy lower <= upper, got lower=" << j.limits.lower << " upper=" << j.limits.upper;
        throw ValidationError(msg.str(), where(source_, path + "/limit"));
      }
    }
    if (!std::isfinite(j.limits.velocity) || j.limits.velocity < 0) {
      throw ValidationError("velocity limit must be >= 0, got " + std::to_string(j.limits.velocity),
                            where(source_, path + "/limit"));
    }
    if (uj.mimic) {
      mimic_names_.emplace_back(static_cast<int>(model_.joints_.size()), uj.mimic->joint_name);
      j.mimic_multiplier = uj.mimic->multiplier;
      j.mimic_offset = uj.mimic->offset;
    }
    return j;
  }

  void resolveMimics(const urdf::ModelInterface&) {
    for (const auto& [index, source_name] : mimic_names_) {
      auto& j = model_.joints_[static_cast<std::size_t>(index)];
      const std::string path = elementPath("joint", j.name) + "/mimic";
      const int src = model_.jointIndex(source_name);
      if (src < 0) throw ValidationError("mimic names unknown joint '" + source_name + "'", where(source_, path));
      if (!model_.joints_[static_cast<std::size_t>(src)].moves()) {
        throw ValidationError("mimic names fixed joint '" + source_name + "'", where(source_, path));
      }
      j.mimic_joint = src;
      if (!std::isfinite(j.mimic_multiplier) || !std::isfinite(j.mimic_offset)) {
        throw ValidationError("mimic multiplier and offset must be finite", where(source_, path));
      }
    }
    // A mimic of a mimic is allowed only if it does not loop.
    for (const auto& [index, name] : mimic_names_) {
      int hops = 0;
      for (int k = index; model_.joints_[static_cast<std::size_t>(k)].mimic_joint >= 0;
           k = model_.joints_[static_cast<std::size_t>(k)].mimic_joint) {
        if (++hops > static_cast<int>(model_.joints_.size())) {
          throw ValidationError(
              "mimic joints form a cycle",
              where(source_, elementPath("joint", model_.joints_[static_cast<std::size_t>(index)].name) + "/mimic"));
        }
      }
      (void)name;
    }
  }

  void finish() {
    std::vector<double> lo, hi, vel;
    for (std::size_t i = 0; i < model_.joints_.size(); ++i) {
      auto& j = model_.joints_[i];
      if (!j.moves() || j.mimic_joint >= 0) continue;
      j.variable = static_cast<int>(model_.variable_joints_.size());
      model_.variable_joints_.push_back(static_cast<int>(i));
      lo.push_back(j.limits.lower);
      hi.push_back(j.limits.upper);
      vel.push_back(j.limits.velocity);
    }
    model_.lower_ = Eigen::Map<Eigen::VectorXd>(lo.data(), static_cast<Eigen::Index>(lo.size()));
    model_.upper_ = Eigen::Map<Eigen::VectorXd>(hi.data(), static_cast<Eigen::Index>(hi.size()));
    model_.velocity_ = Eigen::Map<Eigen::VectorXd>(vel.data(), static_cast<Eigen::Index>(vel.size()));
  }

  std::string source_;
  std::string base_dir_;
  const UrdfOptions& options_;
  RobotModel model_;
  std::vector<std::pair<int, std::string>> mimic_names_;
};

RobotModel RobotModel::fromUrdfFile(const std::string& path, const UrdfOptions& options) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw NotFoundError("URDF file not found", Location{path, 0, 0, {}});
  if (fs::is_directory(path, ec)) throw IoError("URDF path is a directory", Location{path, 0, 0, {}});
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("cannot read URDF file", Location{path, 0, 0, {}});
  std::ostringstream text;
  text << in.rdbuf();
  const auto dir = fs::absolute(fs::path(path)).parent_path().string();
  return fromUrdfString(text.str(), path, dir, options);
}

RobotModel RobotModel::fromUrdfString(const std::string& xml, const std::string& source, const std::string& base_dir,
                                      const UrdfOptions& options) {
  UrdfLoader loader(source, base_dir, options);
  return loader.load(xml);
}

int RobotModel::linkIndex(std::string_view name) const {
  for (std::size_t i = 0; i < links_.size(); ++i)
    if (links_[i].name == name) return static_cast<int>(i);
  return -1;
}

int RobotModel::jointIndex(std::string_view name) const {
  for (std::size_t i = 0; i < joints_.size(); ++i)
    if (joints_[i].name == name) return static_cast<int>(i);
  return -1;
}

int RobotModel::findLink(std::string_view name) const {
  const int i = linkIndex(name);
  if (i >= 0) return i;
  std::vector<std::string> names;
  for (const auto& l : links_) names.push_back(l.name);
  throw NotFoundError(
      "robot '" + name_ + "' has no link '" + std::string(name) + "' (closest: " + nearestNames(name, names) + ")",
      Location{source_, 0, 0, {}});
}

int RobotModel::findJoint(std::string_view name) const {
  const int i = jointIndex(name);
  if (i >= 0) return i;
  std::vector<std::string> names;
  for (const auto& j : joints_) names.push_back(j.name);
  throw NotFoundError(
      "robot '" + name_ + "' has no joint '" + std::string(name) + "' (closest: " + nearestNames(name, names) + ")",
      Location{source_, 0, 0, {}});
}

Eigen::VectorXd RobotModel::neutralConfiguration() const {
  return Eigen::VectorXd::Zero(variableCount()).cwiseMax(lower_).cwiseMin(upper_);
}

void RobotModel::validateConfiguration(const Eigen::VectorXd& q, double tolerance) const {
  if (q.size() != variableCount()) {
    throw ValidationError("robot '" + name_ + "' has " + std::to_string(variableCount()) + " joint variables, got " +
                          std::to_string(q.size()) + " values");
  }
  for (int i = 0; i < q.size(); ++i) {
    const auto& j = joint(variableJoint(i));
    if (!std::isfinite(q[i])) throw ValidationError("joint '" + j.name + "': value is not finite");
    if (q[i] < j.limits.lower - tolerance || q[i] > j.limits.upper + tolerance) {
      std::ostringstream msg;
      msg << "joint '" << j.name << "': " << q[i] << " is outside its limits [" << j.limits.lower << ", "
          << j.limits.upper << "]";
      throw ValidationError(msg.str());
    }
  }
}

bool RobotModel::isAncestor(int ancestor, int descendant) const {
  for (int l = descendant; l >= 0;) {
    if (l == ancestor) return true;
    const int pj = link(l).parent_joint;
    l = pj < 0 ? -1 : joint(pj).parent_link;
  }
  return false;
}

}  // namespace kvp::kinematics
