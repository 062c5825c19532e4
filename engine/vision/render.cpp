#include "vision/render.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "core/error.h"

namespace kvp::vision {

namespace {

// A convex body as the planes of its faces: n . x <= d inside.
struct Planes {
  std::vector<Vec3> normals;
  std::vector<double> offsets;
  geometry::Aabb box;
};

Planes planesOf(const geometry::ConvexBody& body) {
  Planes out;
  out.box = body.aabb();
  const auto& pts = body.points();
  for (const geometry::Triangle& f : body.faces()) {
    const Vec3& p0 = pts[static_cast<std::size_t>(f[0])];
    Vec3 n = (pts[static_cast<std::size_t>(f[1])] - p0).cross(pts[static_cast<std::size_t>(f[2])] - p0);
    const double len = n.norm();
    if (!(len > 1e-15)) continue;
    n /= len;
    out.normals.push_back(n);
    out.offsets.push_back(n.dot(p0));
  }
  return out;
}

// The ray o + t dir inside the box: [t0, t1], empty if t0 > t1.
bool throughBox(const geometry::Aabb& box, const Vec3& o, const Vec3& dir, double& t0, double& t1) {
  for (int k = 0; k < 3; ++k) {
    if (std::abs(dir[k]) < 1e-15) {
      if (o[k] < box.min[k] || o[k] > box.max[k]) return false;
      continue;
    }
    double a = (box.min[k] - o[k]) / dir[k], b = (box.max[k] - o[k]) / dir[k];
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
  }
  return t0 <= t1;
}

// The ray inside the body: [t_in, t_out] and the normal where it enters.
bool throughBody(const Planes& body, const Vec3& o, const Vec3& dir, double& t_in, double& t_out, Vec3& normal) {
  double t0 = t_in, t1 = t_out;
  if (!throughBox(body.box, o, dir, t0, t1)) return false;
  t0 = t_in, t1 = t_out;
  Vec3 entering = Vec3::Zero();
  for (std::size_t i = 0; i < body.normals.size(); ++i) {
    const double along = body.normals[i].dot(dir);
    const double gap = body.offsets[i] - body.normals[i].dot(o);
    if (std::abs(along) < 1e-15) {
      if (gap < 0) return false;
      continue;
    }
    const double t = gap / along;
    if (along < 0) {
      if (t > t0) t0 = t, entering = body.normals[i];
    } else if (t < t1) {
      t1 = t;
    }
    if (t0 > t1) return false;
  }
  t_in = t0, t_out = t1, normal = entering;
  return true;
}

std::uint8_t channel(double v) { return static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L)); }

}  // namespace

Frame render(const Camera& camera, const std::vector<RenderBody>& bodies, const RenderOptions& options) {
  camera.check();
  const int w = camera.width, h = camera.height;
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  std::vector<double> depth(n, std::numeric_limits<double>::infinity());
  std::vector<int> hit(n, -1);
  std::vector<Vec3> normal(n, Vec3::UnitZ());
  std::vector<unsigned char> liquid(n, 0);
  const Vec3 o = camera.origin();

  for (std::size_t k = 0; k < bodies.size(); ++k) {
    const RenderBody& object = bodies[k];
    std::vector<Planes> parts;
    for (const auto& b : object.volume.bodies) {
      Planes planes = planesOf(b);
      // A body without faces (flat, or fewer than four points) has no inside.
      if (planes.normals.size() >= 4) parts.push_back(std::move(planes));
    }
    // The pixels its box covers (all of them if the box reaches behind the camera).
    const geometry::Aabb box = object.volume.aabb();
    if (box.empty()) continue;
    int u0 = 0, u1 = w - 1, v0 = 0, v1 = h - 1;
    bool behind = false;
    double pu0 = 1e18, pu1 = -1e18, pv0 = 1e18, pv1 = -1e18;
    for (int c = 0; c < 8; ++c) {
      const Vec3 corner((c & 1) ? box.max.x() : box.min.x(), (c & 2) ? box.max.y() : box.min.y(),
                        (c & 4) ? box.max.z() : box.min.z());
      const auto p = camera.project(corner);
      if (!p) {
        behind = true;
        break;
      }
      pu0 = std::min(pu0, p->u), pu1 = std::max(pu1, p->u), pv0 = std::min(pv0, p->v), pv1 = std::max(pv1, p->v);
    }
    if (!behind) {
      if (pu1 < 0 || pv1 < 0 || pu0 > w - 1 || pv0 > h - 1) continue;
      // Clamped as doubles: a corner near the camera's plane projects far out.
      auto pixel = [](double x, int last) { return static_cast<int>(std::clamp(x, 0.0, static_cast<double>(last))); };
      u0 = pixel(std::floor(pu0), w - 1), u1 = pixel(std::ceil(pu1), w - 1);
      v0 = pixel(std::floor(pv0), h - 1), v1 = pixel(std::ceil(pv1), h - 1);
    }
    for (int v = v0; v <= v1; ++v) {
      for (int u = u0; u <= u1; ++u) {
        const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(w) + static_cast<std::size_t>(u);
        const Vec3 dir = camera.rayDirection(u, v);
        double nearest = std::numeric_limits<double>::infinity();
        Vec3 at_nearest = Vec3::UnitZ();
        bool wet = false;
        for (const Planes& part : parts) {
          double t_in = options.near, t_out = depth[i];
          Vec3 nrm;
          if (!throughBody(part, o, dir, t_in, t_out, nrm)) continue;
          if (t_in < nearest) nearest = t_in, at_nearest = nrm;
          if (object.liquid_top) {
            // Lowest point of the ray inside this part: one of its ends.
            const double z = std::min(o.z() + t_in * dir.z(), o.z() + t_out * dir.z());
            wet |= z < *object.liquid_top;
          }
        }
        if (nearest < depth[i]) {
          depth[i] = nearest;
          hit[i] = static_cast<int>(k);
          normal[i] = at_nearest;
          liquid[i] = wet ? 1 : 0;
        }
      }
    }
  }

  Frame frame;
  frame.rgb = cv::Mat(h, w, CV_8UC3);
  frame.depth = cv::Mat::zeros(h, w, CV_16UC1);
  std::mt19937_64 rng(options.seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  const Vec3 light = Vec3(0.3, -0.2, 1.0).normalized();
  for (int v = 0; v < h; ++v) {
    auto* rgb = frame.rgb.ptr<cv::Vec3b>(v);
    auto* dep = frame.depth.ptr<std::uint16_t>(v);
    for (int u = 0; u < w; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(w) + static_cast<std::size_t>(u);
      const double bright = 1.0 - options.gradient * (0.7 * u / std::max(1, w - 1) + 0.3 * v / std::max(1, h - 1));
      double r = 40, g = 40, b = 45;  // nothing: far floor
      if (hit[i] >= 0) {
        const RenderBody& object = bodies[static_cast<std::size_t>(hit[i])];
        Rgb c = object.colour;
        if (liquid[i]) {
          const double k = options.glass_tint;
          c = {channel(object.liquid.r * (1 - k) + c.r * k), channel(object.liquid.g * (1 - k) + c.g * k),
               channel(object.liquid.b * (1 - k) + c.b * k)};
        }
        const double shade = 0.45 + 0.55 * std::abs(normal[i].dot(light));
        r = c.r * shade, g = c.g * shade, b = c.b * shade;
      }
      const double s = options.colour_noise;
      rgb[u] = cv::Vec3b(channel(b * bright + s * gauss(rng)), channel(g * bright + s * gauss(rng)),
                         channel(r * bright + s * gauss(rng)));
      if (hit[i] < 0) continue;
      const double z = depth[i] + options.depth_noise * gauss(rng);
      if (z < options.near || z > options.far || uniform(rng) < options.hole_fraction) continue;
      const double units = std::round(z / camera.depth_scale);
      if (units >= 1 && units <= 65535) dep[u] = static_cast<std::uint16_t>(units);
    }
  }
  // Depth edges: a sensor loses many of the pixels where depth jumps.
  if (options.edge_dropout > 0) {
    cv::Mat edges = cv::Mat::zeros(h, w, CV_8UC1);
    auto jump = [&](std::size_t i, std::size_t j) {
      const bool a = hit[i] >= 0, b = hit[j] >= 0;
      return a != b || (a && std::abs(depth[i] - depth[j]) > 0.03);
    };
    for (int v = 0; v < h; ++v)
      for (int u = 0; u < w; ++u) {
        const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(w) + static_cast<std::size_t>(u);
        if ((u + 1 < w && jump(i, i + 1)) || (v + 1 < h && jump(i, i + static_cast<std::size_t>(w)))) edges.data[i] = 1;
      }
    auto* dep = reinterpret_cast<std::uint16_t*>(frame.depth.data);  // a new Mat: continuous
    for (std::size_t i = 0; i < n; ++i)
      if (edges.data[i] && uniform(rng) < options.edge_dropout) dep[i] = 0;
  }
  return frame;
}

}  // namespace kvp::vision
