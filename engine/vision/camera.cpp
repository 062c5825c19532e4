#include "vision/camera.h"

#include <cmath>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/json_reader.h"

namespace kvp::vision {

using nlohmann::json;

Camera Camera::fromFov(int width, int height, double fov_x, double fov_y, const Pose& pose, double depth_scale) {
  Camera c;
  c.width = width;
  c.height = height;
  c.fx = 0.5 * width / std::tan(0.5 * fov_x);
  c.fy = 0.5 * height / std::tan(0.5 * fov_y);
  c.cx = 0.5 * (width - 1);
  c.cy = 0.5 * (height - 1);
  c.depth_scale = depth_scale;
  c.pose = pose;
  return c;
}

Camera Camera::fromFile(const std::string& path) { return fromJson(readInputFile(path, "camera"), path); }

Camera Camera::fromJson(const std::string& text, const std::string& file) {
  const json root = parseJson(text, file);
  const JsonReader r(file, "(document)");
  r.object(root, "");
  r.checkFields(root, "", {"$schema", "width", "height", "fx", "fy", "cx", "cy", "depth_scale", "pose"});
  Camera c;
  c.width = static_cast<int>(r.integer(r.require(root, "width", ""), "width", 1, kMaxSide));
  c.height = static_cast<int>(r.integer(r.require(root, "height", ""), "height", 1, kMaxSide));
  c.fx = r.number(r.require(root, "fx", ""), "fx");
  c.fy = r.number(r.require(root, "fy", ""), "fy");
  c.cx = r.number(r.require(root, "cx", ""), "cx");
  c.cy = r.number(r.require(root, "cy", ""), "cy");
  if (const json* s = JsonReader::optional(root, "depth_scale")) c.depth_scale = r.number(*s, "depth_scale");
  const json& pose = r.object(r.require(root, "pose", ""), "pose");
  r.checkFields(pose, "pose", {"position", "orientation"});
  const auto p = r.numbers(r.require(pose, "position", "pose"), 3, "pose.position");
  std::vector<double> q{0, 0, 0, 1};
  if (const json* o = JsonReader::optional(pose, "orientation")) q = r.numbers(*o, 4, "pose.orientation");
  Eigen::Quaterniond quaternion(q[3], q[0], q[1], q[2]);
  if (std::abs(quaternion.norm() - 1.0) > 1e-3)
    r.fail("pose.orientation",
           "expected a unit quaternion [qx, qy, qz, qw], its norm is " + showNumber(quaternion.norm()));
  c.pose = Pose::Identity();
  c.pose.linear() = quaternion.normalized().toRotationMatrix();
  c.pose.translation() = Vec3(p[0], p[1], p[2]);
  c.check(file);
  return c;
}

std::string Camera::toJson() const {
  const Eigen::Quaterniond q(pose.linear());
  const Vec3& t = pose.translation();
  json j = {{"width", width},
            {"height", height},
            {"fx", fx},
            {"fy", fy},
            {"cx", cx},
            {"cy", cy},
            {"depth_scale", depth_scale},
            {"pose", {{"position", {t.x(), t.y(), t.z()}}, {"orientation", {q.x(), q.y(), q.z(), q.w()}}}}};
  return j.dump(2) + "\n";
}

double Camera::fovX() const { return 2.0 * std::atan(0.5 * width / fx); }
double Camera::fovY() const { return 2.0 * std::atan(0.5 * height / fy); }

std::optional<Camera::Projection> Camera::project(const Vec3& world) const {
  const Vec3 p = pose.inverse() * world;
  if (!(p.z() > 1e-3)) return std::nullopt;
  return Projection{cx + fx * p.x() / p.z(), cy + fy * p.y() / p.z(), p.z()};
}

void Camera::check(const std::string& file, const std::string& path) const {
  auto fail = [&](const std::string& field, const std::string& message) {
    throw ValidationError(message, Location{file, 0, 0, path.empty() ? field : path + "." + field});
  };
  if (width < 1 || width > kMaxSide)
    fail("width", "width " + std::to_string(width) + " is outside 1.." + std::to_string(kMaxSide));
  if (height < 1 || height > kMaxSide)
    fail("height", "height " + std::to_string(height) + " is outside 1.." + std::to_string(kMaxSide));
  if (static_cast<long long>(width) * height > kMaxPixels)
    fail("height",
         std::to_string(width) + "x" + std::to_string(height) + " pixels are more than " + std::to_string(kMaxPixels));
  auto focal = [&](const char* field, double f) {
    if (!(f >= kMinFocal && f <= kMaxFocal))
      fail(field, std::string("focal length ") + field + " " + showNumber(f) + " is outside " + showNumber(kMinFocal) +
                      ".." + showNumber(kMaxFocal) + " pixels");
  };
  focal("fx", fx);
  focal("fy", fy);
  if (!(std::abs(cx) <= kMaxPrincipal)) fail("cx", "principal point cx " + showNumber(cx) + " is beyond 1e6 pixels");
  if (!(std::abs(cy) <= kMaxPrincipal)) fail("cy", "principal point cy " + showNumber(cy) + " is beyond 1e6 pixels");
  if (!(depth_scale > 0 && depth_scale <= kMaxDepthScale))
    fail("depth_scale", "depth scale " + showNumber(depth_scale) + " is outside (0, 1] m per unit");
  if (!pose.matrix().allFinite()) fail("pose", "the pose is not finite");
  if (pose.translation().cwiseAbs().maxCoeff() > geometry::kMaxAbsCoordinate)
    fail("pose.position", "the position lies beyond " + showNumber(geometry::kMaxAbsCoordinate) + " m");
}

}  // namespace kvp::vision
