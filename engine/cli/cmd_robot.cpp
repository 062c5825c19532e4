// `kvp robot info|fk|ik`: inspect a URDF robot, forward and inverse
// kinematics from the command line. Output is JSON on stdout; errors go to
// stderr with exit code 2 (bad input); "no IK solution" is exit code 1.

#include <Eigen/Geometry>
#include <charconv>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "cli/command.h"
#include "core/error.h"
#include "kinematics/chain.h"
#include "kinematics/ik.h"
#include "kinematics/link_volume.h"
#include "kinematics/robot_model.h"

namespace kvp::cli {
namespace {

using kinematics::Chain;
using kinematics::RobotModel;

std::string quote(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\t': out += "\\t"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", c);
          out += buf;
        } else {
          out += c;
        }
    }
  }
  return out + "\"";
}

// A number as JSON (non-finite values have no JSON form: null).
std::string num(double v) {
  if (!std::isfinite(v)) return "null";
  std::ostringstream o;
  o << std::setprecision(12) << v;
  return o.str();
}

template <class Vector>
std::string array(const Vector& v) {
  std::string out = "[";
  for (Eigen::Index i = 0; i < static_cast<Eigen::Index>(v.size()); ++i) out += (i ? ", " : "") + num(v[i]);
  return out + "]";
}

// "1,2.5,-3" -> numbers; every item must be a finite number.
std::vector<double> parseList(const std::string& text, const std::string& option) {
  std::vector<double> out;
  if (text.empty()) throw ValidationError(option + ": expected comma-separated numbers, got nothing");
  std::size_t start = 0;
  while (start <= text.size()) {
    const std::size_t end = std::min(text.find(',', start), text.size());
    std::string item = text.substr(start, end - start);
    while (!item.empty() && item.front() == ' ') item.erase(item.begin());
    while (!item.empty() && item.back() == ' ') item.pop_back();
    double v = 0.0;
    const char* first = item.data();
    const char* last = item.data() + item.size();
    if (!item.empty() && *first == '+') ++first;
    const auto [ptr, ec] = std::from_chars(first, last, v);
    if (item.empty() || ec != std::errc() || ptr != last || !std::isfinite(v)) {
      throw ValidationError(option + ": '" + item + "' is not a finite number (item " + std::to_string(out.size() + 1) +
                            " of '" + text + "')");
    }
    out.push_back(v);
    start = end + 1;
  }
  return out;
}

Eigen::VectorXd toVector(const std::vector<double>& v) {
  return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}

struct Common {
  std::string urdf;
  std::vector<std::string> package_paths;
  std::string base, tip;
};

void addCommon(CLI::App* cmd, Common& c, bool chain) {
  cmd->add_option("urdf", c.urdf, "URDF file")->required();
  cmd->add_option("--package-path", c.package_paths, "folder searched for package:// meshes (repeatable)");
  if (chain) {
    cmd->add_option("--tip", c.tip, "tip link of the chain")->required();
    cmd->add_option("--base", c.base, "base link of the chain (default: the URDF root)");
  }
}

RobotModel load(const Common& c, bool volumes) {
  kinematics::UrdfOptions o;
  o.package_paths = c.package_paths;
  if (volumes) {
    kinematics::LinkVolumeOptions vo;
    vo.mesh_loader = kinematics::hullMeshLoader();
    o.volume_builder = kinematics::makeVolumeBuilder(vo);
  }
  return RobotModel::fromUrdfFile(c.urdf, o);
}

Chain chainOf(const RobotModel& model, const Common& c) {
  return Chain(model, c.base.empty() ? model.link(model.rootLink()).name : c.base, c.tip);
}

std::string poseJson(const geometry::Pose& p) {
  std::string out = "{\"position\": " + array(p.translation()) + ", \"rotation\": [";
  for (int r = 0; r < 3; ++r) out += (r ? ", " : "") + array(Eigen::Vector3d(p.linear().row(r).transpose()));
  return out + "]}";
}

const char* shapeName(kinematics::CollisionShape::Kind k) {
  switch (k) {
    case kinematics::CollisionShape::Kind::kBox: return "box";
    case kinematics::CollisionShape::Kind::kCylinder: return "cylinder";
    case kinematics::CollisionShape::Kind::kSphere: return "sphere";
    case kinematics::CollisionShape::Kind::kMesh: return "mesh";
  }
  return "?";
}

void info(const Common& c, bool volumes) {
  const RobotModel model = load(c, volumes);
  std::ostringstream out;
  out << "{\n  \"name\": " << quote(model.name()) << ",\n  \"root\": " << quote(model.link(model.rootLink()).name)
      << ",\n  \"variables\": " << model.variableCount() << ",\n  \"links\": [";
  for (std::size_t i = 0; i < model.links().size(); ++i) {
    const auto& l = model.links()[i];
    out << (i ? "," : "") << "\n    {\"name\": " << quote(l.name) << ", \"collision\": [";
    for (std::size_t s = 0; s < l.collision.size(); ++s) {
      const auto& sh = l.collision[s];
      out << (s ? ", " : "") << "{\"type\": \"" << shapeName(sh.kind) << "\"";
      if (sh.kind == kinematics::CollisionShape::Kind::kMesh) out << ", \"file\": " << quote(sh.mesh_uri);
      out << "}";
    }
    out << "]";
    if (volumes) {
      out << ", \"volume\": {\"bodies\": " << l.volume.bodies.size() << ", \"vertices\": " << l.volume.vertexCount();
      if (!l.volume.bodies.empty()) {
        const auto box = l.volume.aabb();
        out << ", \"aabb\": {\"min\": " << array(box.min) << ", \"max\": " << array(box.max) << "}";
      }
      out << "}";
    }
    out << "}";
  }
  out << "\n  ],\n  \"joints\": [";
  for (std::size_t i = 0; i < model.joints().size(); ++i) {
    const auto& j = model.joints()[i];
    out << (i ? "," : "") << "\n    {\"name\": " << quote(j.name) << ", \"type\": \"" << kinematics::toString(j.type)
        << "\", \"parent\": " << quote(model.link(j.parent_link).name)
        << ", \"child\": " << quote(model.link(j.child_link).name);
    if (j.moves()) {
      out << ", \"axis\": " << array(j.axis) << ", \"lower\": " << num(j.limits.lower)
          << ", \"upper\": " << num(j.limits.upper) << ", \"velocity\": " << num(j.limits.velocity)
          << ", \"effort\": " << num(j.limits.effort);
    }
    if (j.mimic_joint >= 0) {
      out << ", \"mimic\": {\"joint\": " << quote(model.joint(j.mimic_joint).name)
          << ", \"multiplier\": " << num(j.mimic_multiplier) << ", \"offset\": " << num(j.mimic_offset) << "}";
    }
    out << "}";
  }
  out << "\n  ],\n  \"chains\": [";
  const auto arms = kinematics::detectManipulators(model);
  for (std::size_t i = 0; i < arms.size(); ++i) {
    const Chain chain(model, arms[i].base_link, arms[i].tip_link);
    out << (i ? "," : "") << "\n    {\"name\": " << quote(arms[i].name) << ", \"base\": " << quote(arms[i].base_link)
        << ", \"tip\": " << quote(arms[i].tip_link) << ", \"joints\": [";
    for (std::size_t k = 0; k < chain.jointNames().size(); ++k) out << (k ? ", " : "") << quote(chain.jointNames()[k]);
    out << "], \"ik\": \"" << (kinematics::UrAnalyticIk::fits(chain) ? "ur-analytic" : "numerical") << "\"}";
  }
  out << "\n  ]\n}\n";
  std::cout << out.str();
}

void fk(const Common& c, const std::string& q_text) {
  const RobotModel model = load(c, false);
  const Chain chain = chainOf(model, c);
  const auto q = toVector(parseList(q_text, "--q"));
  chain.checkSize(q);
  if (!chain.withinLimits(q)) {
    for (Eigen::Index i = 0; i < q.size(); ++i) {
      if (q[i] < chain.lowerLimits()[i] - 1e-9 || q[i] > chain.upperLimits()[i] + 1e-9) {
        throw ValidationError("--q: joint '" + chain.jointNames()[static_cast<std::size_t>(i)] + "' value " +
                              num(q[i]) + " is outside [" + num(chain.lowerLimits()[i]) + ", " +
                              num(chain.upperLimits()[i]) + "]");
      }
    }
  }
  std::cout << poseJson(chain.fk(q)) << "\n";
}

int ik(const Common& c, const std::string& position_text, const std::string& rotation_text,
       const std::string& seed_text, bool all, std::uint64_t seed) {
  const RobotModel model = load(c, false);
  const Chain chain = chainOf(model, c);
  const auto position = parseList(position_text, "--position");
  if (position.size() != 3)
    throw ValidationError("--position: expected 3 numbers, got " + std::to_string(position.size()));
  geometry::Pose target = geometry::Pose::Identity();
  target.translation() = Eigen::Vector3d(position[0], position[1], position[2]);
  if (!rotation_text.empty()) {
    const auto r = parseList(rotation_text, "--rotation");
    if (r.size() != 9)
      throw ValidationError("--rotation: expected 9 numbers (row-major), got " + std::to_string(r.size()));
    Eigen::Matrix3d m;
    m << r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8];
    const double err = (m.transpose() * m - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
    if (err > 1e-6 || m.determinant() < 0) {
      throw ValidationError("--rotation: not a rotation matrix (|RᵀR - I| = " + num(err) +
                            ", det = " + num(m.determinant()) + ")");
    }
    // Re-orthonormalise the printed digits.
    target.linear() = Eigen::Quaterniond(m).normalized().toRotationMatrix();
  }
  Eigen::VectorXd start =
      Eigen::VectorXd::Zero(chain.dof()).cwiseMax(chain.lowerLimits()).cwiseMin(chain.upperLimits());
  if (!seed_text.empty()) {
    start = toVector(parseList(seed_text, "--seed-q"));
    chain.checkSize(start);
  }
  const auto solver = kinematics::makeIkSolver(chain);
  kinematics::IkOptions options;
  options.seed = seed;
  std::vector<Eigen::VectorXd> solutions;
  if (all) {
    solutions = solver->solveAll(target, start, options);
  } else {
    const auto r = solver->solve(target, start, options);
    if (r.solved()) solutions.push_back(r.q);
  }
  std::ostringstream out;
  out << "{\"solver\": \"" << solver->name() << "\", \"joints\": [";
  for (std::size_t k = 0; k < chain.jointNames().size(); ++k) out << (k ? ", " : "") << quote(chain.jointNames()[k]);
  out << "], \"solutions\": [";
  for (std::size_t i = 0; i < solutions.size(); ++i) out << (i ? ", " : "") << array(solutions[i]);
  out << "]}\n";
  std::cout << out.str();
  return solutions.empty() ? kExitNoResult : kExitOk;
}

void addRobotCommands(CLI::App& app, int& exit_code) {
  auto* robot = app.add_subcommand("robot", "inspect a URDF robot; forward and inverse kinematics");
  robot->require_subcommand(1);

  static Common info_args, fk_args, ik_args;
  static bool volumes = false, all = false;
  static std::string q_text, position_text, rotation_text, seed_text;
  static std::uint64_t ik_seed = 1;

  auto* info_cmd = robot->add_subcommand("info", "links, joints with limits, chains, collision volumes (JSON)");
  addCommon(info_cmd, info_args, false);
  info_cmd->add_flag("--volumes", volumes, "load meshes and report each link's volume (convex hull per mesh)");
  info_cmd->callback([&exit_code] {
    info(info_args, volumes);
    exit_code = kExitOk;
  });

  auto* fk_cmd = robot->add_subcommand("fk", "tip pose in the base frame (JSON: position in m, rotation matrix)");
  addCommon(fk_cmd, fk_args, true);
  fk_cmd->add_option("--q", q_text, "joint values base to tip, comma-separated (rad, m)")->required();
  fk_cmd->callback([&exit_code] {
    fk(fk_args, q_text);
    exit_code = kExitOk;
  });

  auto* ik_cmd = robot->add_subcommand("ik", "joint values reaching a tip pose (JSON); exit 1 if none");
  addCommon(ik_cmd, ik_args, true);
  ik_cmd->add_option("--position", position_text, "x,y,z in the base frame (m)")->required();
  ik_cmd->add_option("--rotation", rotation_text, "r11,r12,...,r33 row-major (default: identity)");
  ik_cmd->add_option("--seed-q", seed_text, "start configuration; solutions nearest to it come first");
  ik_cmd->add_option("--seed", ik_seed, "random seed of the numerical solver's restarts");
  ik_cmd->add_flag("--all", all, "every solution found (closed form: up to eight)");
  ik_cmd->callback([&exit_code] { exit_code = ik(ik_args, position_text, rotation_text, seed_text, all, ik_seed); });
}

}  // namespace

static Registrar reg{"robot", &addRobotCommands};

}  // namespace kvp::cli
