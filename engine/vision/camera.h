#pragma once
// A pinhole RGB-D camera: intrinsics in pixels, the depth image's scale, and
// the pose of its optical frame in the world (z forward, x right, y down:
// the OpenCV / ROS optical-frame convention). Pixel (u, v) is column u, row v;
// its centre is at (u, v), so the principal point of a W x H image taken
// dead centre is ((W - 1) / 2, (H - 1) / 2). Depth images hold the distance
// along the optical axis (z in the optical frame), not along the ray.
//
// The camera file (docs/vision.md, api/schemas/camera.schema.json):
//   {"width": 640, "height": 480, "fx": 310.8, "fy": 350.8, "cx": 319.5,
//    "cy": 239.5, "depth_scale": 0.001,
//    "pose": {"position": [x, y, z], "orientation": [qx, qy, qz, qw]}}
#include <optional>
#include <string>

#include "geometry/convex.h"

namespace kvp::vision {

using geometry::Pose;
using geometry::Vec3;

struct Camera {
  // Largest width and height (pixels) a camera may have, and largest number
  // of pixels (16 Mpixel: 4096 x 4096): every RGB-D sensor sold fits, and
  // detecting or rendering a frame stays under about 600 MB.
  static constexpr int kMaxSide = 16384;
  static constexpr long long kMaxPixels = 16LL * 1024 * 1024;
  // Bounds that keep every back-projected point finite: focal lengths in
  // pixels, the principal point within 1e6 pixels, at most 1 m per depth
  // unit (65 km of range; sensors use 0.001 or less).
  static constexpr double kMinFocal = 0.01, kMaxFocal = 1e7;
  static constexpr double kMaxPrincipal = 1e6;
  static constexpr double kMaxDepthScale = 1.0;

  int width = 0, height = 0;     // pixels
  double fx = 0, fy = 0;         // focal lengths, pixels
  double cx = 0, cy = 0;         // principal point, pixels
  double depth_scale = 0.001;    // metres per unit of the 16-bit depth image
  Pose pose = Pose::Identity();  // optical frame -> world

  // A camera of `width` x `height` pixels whose full opening angles are
  // fov_x, fov_y (rad), principal point in the centre: what a scene sensor
  // without intrinsics becomes.
  static Camera fromFov(int width, int height, double fov_x, double fov_y, const Pose& pose,
                        double depth_scale = 0.001);
  // Reads a camera file. @throws kvp::NotFoundError (no such file),
  // kvp::ParseError (not JSON), kvp::ValidationError naming the field.
  static Camera fromFile(const std::string& path);
  static Camera fromJson(const std::string& text, const std::string& file);
  std::string toJson() const;

  // The full opening angles (rad) the intrinsics give.
  double fovX() const;
  double fovY() const;

  // The world point seen at pixel (u, v) at depth z (m, along the optical axis).
  Vec3 worldPoint(double u, double v, double z) const { return pose * Vec3((u - cx) / fx * z, (v - cy) / fy * z, z); }
  // The world direction through pixel (u, v), scaled so that a step of 1
  // along it is 1 m along the optical axis (so a ray parameter is a depth).
  Vec3 rayDirection(double u, double v) const { return pose.linear() * Vec3((u - cx) / fx, (v - cy) / fy, 1.0); }
  Vec3 origin() const { return pose.translation(); }
  // Where a world point lands in the image (u, v) and its depth; nullopt
  // behind the camera (depth <= 1 mm).
  struct Projection {
    double u = 0, v = 0, depth = 0;
  };
  std::optional<Projection> project(const Vec3& world) const;

  // Throws kvp::ValidationError (at `path` in `file`) unless the camera is
  // usable: sizes in 1..kMaxSide, focal lengths, principal point and depth
  // scale within the bounds above, a finite pose.
  void check(const std::string& file = {}, const std::string& path = {}) const;
};

}  // namespace kvp::vision
