#include "vision/detect.h"

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace kvp::vision {

namespace {

using Clock = std::chrono::steady_clock;

// The value below which a fraction q of `values` lies (values reordered).
double quantile(std::vector<double>& values, double q) {
  if (values.empty()) return 0;
  const auto k = static_cast<std::size_t>(std::clamp(q, 0.0, 1.0) * static_cast<double>(values.size() - 1));
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(k), values.end());
  return values[k];
}

// The support surface z = a x + b y + c.
struct Plane {
  double a = 0, b = 0, c = 0;
  double at(double x, double y) const { return a * x + b * y + c; }
};

// Least squares over the points with |z - plane| <= band; false with fewer than `min_points`.
bool refit(const std::vector<Vec3>& world, const std::vector<int>& points, double band, std::size_t min_points,
           Plane& plane) {
  Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
  Eigen::Vector3d atz = Eigen::Vector3d::Zero();
  std::size_t n = 0;
  for (int i : points) {
    const Vec3& p = world[static_cast<std::size_t>(i)];
    if (std::abs(p.z() - plane.at(p.x(), p.y())) > band) continue;
    const Eigen::Vector3d row(p.x(), p.y(), 1.0);
    ata += row * row.transpose();
    atz += row * p.z();
    ++n;
  }
  if (n < min_points) return false;
  const Eigen::Vector3d s = ata.ldlt().solve(atz);
  // A counter tilted by more than about 10 degrees is a fit gone wrong
  // (a wall, a robot): keep it level.
  if (!s.allFinite() || std::abs(s.x()) > 0.18 || std::abs(s.y()) > 0.18) return true;
  plane = {s.x(), s.y(), s.z()};
  return true;
}

// The highest horizontal patch that holds at least half as many points as
// the largest one: a counter above the floor, not a bottle's cap.
Plane fitSurface(const std::vector<Vec3>& world, const std::vector<int>& points, const VisionConfig& config) {
  if (config.surface_z) return {0, 0, *config.surface_z};
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (int i : points)
    lo = std::min(lo, world[static_cast<std::size_t>(i)].z()),
    hi = std::max(hi, world[static_cast<std::size_t>(i)].z());
  const double bin = std::max(0.005, (hi - lo) / 20000.0);
  std::vector<int> counts(static_cast<std::size_t>((hi - lo) / bin) + 1, 0);
  for (int i : points) ++counts[static_cast<std::size_t>((world[static_cast<std::size_t>(i)].z() - lo) / bin)];
  const int most = *std::max_element(counts.begin(), counts.end());
  std::size_t top = 0;
  for (std::size_t i = 0; i < counts.size(); ++i)
    if (2 * counts[i] >= most) top = i;
  Plane plane{0, 0, lo + (static_cast<double>(top) + 0.5) * bin};
  const std::size_t min_points = std::max<std::size_t>(50, points.size() / 200);
  if (!refit(world, points, 2 * bin, min_points, plane) ||
      !refit(world, points, config.surface_tolerance, min_points, plane))
    throw ValidationError("no support surface in the depth image: fewer than " + std::to_string(min_points) +
                          " points lie on any horizontal plane");
  return plane;
}

struct Cluster {
  std::vector<int> pixels;  // indices into the image (v * width + u)
};

double msSince(Clock::time_point& t) {
  const auto now = Clock::now();
  const double ms = std::chrono::duration<double, std::milli>(now - t).count();
  t = now;
  return ms;
}

}  // namespace

DetectResult detect(const Frame& frame, const Camera& camera, const VisionConfig& config) {
  checkFrame(frame, camera);
  DetectResult out;
  auto t = Clock::now();
  const int w = camera.width, h = camera.height;

  // 1. Depth to world points; a 3x3 median first takes out single-pixel
  //    noise and fills single-pixel holes.
  cv::Mat depth;
  cv::medianBlur(frame.depth, depth, 3);
  // The ray through (u, v) is along[u] + down[v] (Camera::rayDirection, split by column and row).
  const Eigen::Matrix3d& rot = camera.pose.linear();
  std::vector<Vec3> along(static_cast<std::size_t>(w)), down(static_cast<std::size_t>(h));
  for (int u = 0; u < w; ++u) along[static_cast<std::size_t>(u)] = rot.col(0) * ((u - camera.cx) / camera.fx);
  for (int v = 0; v < h; ++v)
    down[static_cast<std::size_t>(v)] = rot.col(1) * ((v - camera.cy) / camera.fy) + rot.col(2);
  const Vec3 eye3 = camera.origin();
  std::vector<Vec3> world(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));  // set where measured
  std::vector<int> measured;  // indices of the pixels with depth
  measured.reserve(world.size());
  for (int v = 0; v < h; ++v) {
    const auto* row = depth.ptr<std::uint16_t>(v);
    const Vec3& dv = down[static_cast<std::size_t>(v)];
    for (int u = 0; u < w; ++u) {
      if (row[u] == 0) continue;
      const int i = v * w + u;
      world[static_cast<std::size_t>(i)] =
          eye3 + (row[u] * camera.depth_scale) * (along[static_cast<std::size_t>(u)] + dv);
      measured.push_back(i);
    }
  }
  const std::size_t measured_count = measured.size();
  out.depth_pixels = static_cast<int>(measured_count);
  if (measured.empty()) throw ValidationError("the depth image holds no reading (every pixel is 0)");
  out.stages.emplace_back("back-projection", msSince(t));

  // 2. The surface.
  const Plane plane = fitSurface(world, measured, config);
  out.surface_z = plane.at(camera.origin().x(), camera.origin().y());
  out.stages.emplace_back("surface", msSince(t));

  // 3. Above it, in a top view.
  out.above_mask = cv::Mat::zeros(h, w, CV_8UC1);
  std::vector<int> above;
  double x0 = std::numeric_limits<double>::infinity(), y0 = x0, x1 = -x0, y1 = -x0;
  for (int i : measured) {
    const Vec3& p = world[static_cast<std::size_t>(i)];
    const double over = p.z() - plane.at(p.x(), p.y());
    if (over < config.min_above || over > config.max_height + 0.1) continue;
    above.push_back(i);
    out.above_mask.data[i] = 255;
    x0 = std::min(x0, p.x()), x1 = std::max(x1, p.x()), y0 = std::min(y0, p.y()), y1 = std::max(y1, p.y());
  }
  out.bottle_mask = cv::Mat::zeros(h, w, CV_8UC1);
  out.liquid_mask = cv::Mat::zeros(h, w, CV_8UC1);
  out.stages.emplace_back("segmentation", msSince(t));
  if (above.empty()) return out;

  // Cells: config.cell, coarser if the view would make more than 2048 a side.
  double cell = config.cell;
  while ((x1 - x0) / cell > 2048 || (y1 - y0) / cell > 2048) cell *= 2;
  const int gw = static_cast<int>((x1 - x0) / cell) + 3, gh = static_cast<int>((y1 - y0) / cell) + 3;
  auto cellOf = [&](const Vec3& p) {
    return std::pair<int, int>{static_cast<int>((p.x() - x0) / cell) + 1, static_cast<int>((p.y() - y0) / cell) + 1};
  };
  cv::Mat counts = cv::Mat::zeros(gh, gw, CV_32SC1);
  for (int i : above) {
    auto [cx, cy] = cellOf(world[static_cast<std::size_t>(i)]);
    ++counts.at<int>(cy, cx);
  }
  // A cell with one point is noise; touching cells are one object.
  cv::Mat grid = counts >= 2;
  cv::morphologyEx(grid, grid, cv::MORPH_CLOSE, cv::getStructuringElement(cv::MORPH_RECT, {3, 3}));
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(grid, labels, stats, centroids, 8, CV_32S);
  std::vector<Cluster> clusters(static_cast<std::size_t>(n));
  for (int i : above) {
    auto [cx, cy] = cellOf(world[static_cast<std::size_t>(i)]);
    const int label = labels.at<int>(cy, cx);
    if (label > 0) clusters[static_cast<std::size_t>(label)].pixels.push_back(i);
  }
  out.stages.emplace_back("clustering", msSince(t));

  // 4.-5. Shape and axis of each cluster.
  const Eigen::Vector2d eye = camera.origin().head<2>();
  std::vector<std::pair<std::size_t, Detection>> bottles;  // (cluster, detection)
  for (std::size_t k = 1; k < clusters.size(); ++k) {
    const std::vector<int>& px = clusters[k].pixels;
    if (static_cast<int>(px.size()) < config.min_pixels) continue;
    std::vector<double> over;
    over.reserve(px.size());
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    bool border = false;
    for (int i : px) {
      const Vec3& p = world[static_cast<std::size_t>(i)];
      over.push_back(p.z() - plane.at(p.x(), p.y()));
      mean += p.head<2>();
      const int u = i % w, v = i / w;
      border |= u == 0 || v == 0 || u == w - 1 || v == h - 1;
    }
    mean /= static_cast<double>(px.size());
    std::vector<double> sorted_over = over;
    const double height = quantile(sorted_over, 0.99);

    // Directions: `along` from the camera to the object, `across` it.
    Eigen::Vector2d along = mean - eye;
    const bool overhead = along.norm() < 0.05;
    along = overhead ? Eigen::Vector2d(1, 0) : along.normalized();
    const Eigen::Vector2d across(-along.y(), along.x());
    std::vector<double> a, b, b_top;
    Eigen::Vector2d cap = Eigen::Vector2d::Zero();
    int cap_points = 0;
    for (std::size_t j = 0; j < px.size(); ++j) {
      const Eigen::Vector2d q = world[static_cast<std::size_t>(px[j])].head<2>();
      a.push_back(q.dot(along));
      b.push_back(q.dot(across));
      if (over[j] >= height - config.neck_band) b_top.push_back(q.dot(across));
      if (over[j] >= height - 0.012) cap += q, ++cap_points;
    }
    const double b_lo = quantile(b, 0.01), b_hi = quantile(b, 0.99);
    const double radius = 0.5 * (b_hi - b_lo);
    const double top_radius = b_top.size() < 4 ? radius : 0.5 * (quantile(b_top, 0.99) - quantile(b_top, 0.01));
    const double a_lo = quantile(a, 0.01), a_hi = quantile(a, 0.99);
    // The widest part, measured from the near side (the far side hides
    // behind the object's top); from straight above, its middle.
    const double a_mid = overhead ? 0.5 * (a_lo + a_hi) : a_lo + radius;
    const Eigen::Vector2d body = along * a_mid + across * (0.5 * (b_lo + b_hi));
    Eigen::Vector2d axis = body;
    bool partial = border;
    if (cap_points >= 6) {
      cap /= cap_points;
      // A top far from the body's middle lost part of itself to something in front.
      if ((cap - body).norm() <= radius)
        axis = cap;
      else
        partial = true;
    }

    const Vec3 position(axis.x(), axis.y(), plane.at(axis.x(), axis.y()));
    auto reject = [&](const std::string& why) {
      out.clutter.push_back({position, height, radius, static_cast<int>(px.size()), why});
    };
    auto m = [](double v) { return std::to_string(static_cast<int>(std::lround(v * 1000))) + " mm"; };
    if (height < config.min_height) {
      reject("too short (" + m(height) + ")");
      continue;
    }
    if (height > config.max_height) {
      reject("too tall (" + m(height) + ")");
      continue;
    }
    if (radius < config.min_radius) {
      reject("too thin (radius " + m(radius) + ")");
      continue;
    }
    if (radius > config.max_radius) {
      reject("too wide (radius " + m(radius) + ")");
      continue;
    }
    if (top_radius > config.max_neck_ratio * radius) {
      reject("no neck (top radius " + m(top_radius) + ", body " + m(radius) + ")");
      continue;
    }
    Detection d;
    d.position = position;
    d.height = height;
    d.radius = radius;
    d.pixels = static_cast<int>(px.size());
    d.partial = partial;
    bottles.emplace_back(k, d);
  }
  out.stages.emplace_back("classification", msSince(t));

  // 6. Content: the share of each bottle's pixels in the liquid's colours.
  if (!bottles.empty()) {
    cv::Mat hsv;
    cv::cvtColor(frame.rgb, hsv, cv::COLOR_BGR2HSV);
    const auto& lo = config.liquid_hsv_min;
    const auto& hi = config.liquid_hsv_max;
    cv::inRange(hsv, cv::Scalar(lo[0], lo[1], lo[2]), cv::Scalar(hi[0], hi[1], hi[2]), out.liquid_mask);
    const double t_full = config.full_fraction;
    for (auto& [k, d] : bottles) {
      int liquid = 0;
      for (int i : clusters[k].pixels) {
        out.bottle_mask.data[i] = 255;
        liquid += out.liquid_mask.data[i] != 0;
      }
      d.liquid_fraction = static_cast<double>(liquid) / static_cast<double>(clusters[k].pixels.size());
      d.full = d.liquid_fraction >= t_full;
      const double span = d.full ? 1.0 - t_full : t_full;
      d.confidence = 0.5 + 0.5 * std::min(1.0, std::abs(d.liquid_fraction - t_full) / std::max(span, 1e-9));
      out.detections.push_back(d);
    }
  }
  out.stages.emplace_back("colour", msSince(t));
  return out;
}

void associate(std::vector<Detection>& detections, const std::vector<KnownObject>& objects,
               const VisionConfig& config) {
  struct Pair {
    double distance;
    std::size_t detection, object;
  };
  std::vector<Pair> pairs;
  for (std::size_t i = 0; i < detections.size(); ++i) {
    detections[i].object.clear();
    for (std::size_t j = 0; j < objects.size(); ++j) {
      const double d = (detections[i].position.head<2>() - objects[j].position.head<2>()).norm();
      if (d <= config.match_tolerance) pairs.push_back({d, i, j});
    }
  }
  std::sort(pairs.begin(), pairs.end(), [](const Pair& x, const Pair& y) { return x.distance < y.distance; });
  std::vector<bool> taken(objects.size(), false);
  for (const Pair& p : pairs) {
    if (!detections[p.detection].object.empty() || taken[p.object]) continue;
    detections[p.detection].object = objects[p.object].name;
    taken[p.object] = true;
  }
}

}  // namespace kvp::vision
