#include "motion/swept_volume.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "core/error.h"
#include "core/timing.h"

namespace kvp::motion {

namespace {

// A body may span at most this many waypoints of the path (its points are
// the part at both ends and at each spanned waypoint).
constexpr int kMaxCornersPerBody = 2;

}  // namespace

SweptVolume sweptVolume(const ArmBody& arm, const JointPath& path, const SweptVolumeOptions& options,
                        TimingRegistry* timing) {
  if (!(options.tolerance > 0) || !std::isfinite(options.tolerance)) {
    throw ValidationError("swept volume: tolerance must be > 0 m");
  }
  validatePath(arm.chain(), path);
  SweptVolume out;
  const auto& parts = arm.parts();
  if (parts.empty()) return out;
  if (!(options.group_radius >= 0) || !std::isfinite(options.group_radius)) {
    throw ValidationError("swept volume: group radius must be >= 0 m");
  }
  // Groups of consecutive parts near the first one's joint (config-independent reach bound).
  for (std::size_t p = 0; p < parts.size(); ++p) {
    if (!out.groups.empty()) {
      const auto& first = parts[out.groups.back().front()];
      const auto k = static_cast<std::size_t>(first.last_joint);
      const bool near = parts[p].last_joint >= first.last_joint && parts[p].reach[k] <= options.group_radius &&
                        first.reach[k] <= options.group_radius;
      if (near) {
        out.groups.back().push_back(p);
        continue;
      }
    }
    out.groups.push_back({p});
  }
  const std::size_t np = out.groups.size();
  auto chordError = [&](std::size_t g, const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
    double e = 0.0;
    for (std::size_t p : out.groups[g]) e = std::max(e, arm.chordError(p, a, b));
    return e;
  };

  // 1. Samples: each segment cut into as many equal pieces as its most
  //    demanding part needs (the error of a piece falls with its length²).
  auto t0 = std::chrono::steady_clock::now();
  std::vector<Eigen::VectorXd> samples;
  std::vector<bool> corner;  // sample is a waypoint
  samples.push_back(path.front());
  corner.push_back(true);
  for (std::size_t s = 1; s < path.size(); ++s) {
    double worst = 0.0;
    for (std::size_t g = 0; g < np; ++g) worst = std::max(worst, chordError(g, path[s - 1], path[s]));
    const int n = std::max(1, static_cast<int>(std::ceil(std::sqrt(worst / options.tolerance))));
    const Eigen::VectorXd d = path[s] - path[s - 1];
    for (int k = 1; k <= n; ++k) {
      samples.push_back(k == n ? path[s] : Eigen::VectorXd(path[s - 1] + d * (static_cast<double>(k) / n)));
      corner.push_back(k == n);
    }
  }
  const std::size_t m = samples.size();
  std::vector<std::vector<Pose>> poses(m);
  std::vector<Pose> frames;
  for (std::size_t i = 0; i < m; ++i) arm.partPoses(samples[i], poses[i], frames);
  out.stats.samples = static_cast<int>(m);
  auto t1 = std::chrono::steady_clock::now();

  // 2. Merging: per part, extend each body over following samples while every
  //    straight piece inside it keeps its chord error within tolerance.
  struct Span {
    std::size_t part;             // group index
    std::vector<std::size_t> at;  // sample indices whose points the body holds
    double error;
  };
  std::vector<Span> spans;
  for (std::size_t p = 0; p < np; ++p) {
    std::size_t start = 0;
    while (start + 1 < m || (m == 1 && start == 0)) {
      Span span{p, {start}, 0.0};
      if (m == 1) {
        spans.push_back(span);
        break;
      }
      std::size_t piece_start = start;  // start of the current straight piece
      std::size_t end = start + 1;
      double error = chordError(p, samples[piece_start], samples[end]);
      int corners = 0;
      while (end + 1 < m) {
        // Crossing a waypoint closes the piece: its end becomes a point of the body.
        std::size_t next_piece_start = piece_start;
        int next_corners = corners;
        if (corner[end]) {
          if (corners == kMaxCornersPerBody) break;
          next_piece_start = end;
          ++next_corners;
        }
        const double e = chordError(p, samples[next_piece_start], samples[end + 1]);
        if (std::max(error, e) > options.tolerance) break;
        if (next_piece_start != piece_start) span.at.push_back(end);
        piece_start = next_piece_start;
        corners = next_corners;
        error = std::max(error, e);
        ++end;
      }
      span.at.push_back(end);
      span.error = error;
      spans.push_back(std::move(span));
      start = end;
    }
  }
  auto t2 = std::chrono::steady_clock::now();

  // 3. Bodies: the part's points at each held sample, support-only.
  static const Vec3 kCube[8] = {{-1, -1, -1}, {1, -1, -1}, {-1, 1, -1}, {1, 1, -1},
                                {-1, -1, 1},  {1, -1, 1},  {-1, 1, 1},  {1, 1, 1}};
  out.volume.bodies.reserve(spans.size());
  out.group_of.reserve(spans.size());
  for (const auto& span : spans) {
    const auto& group = out.groups[span.part];
    std::size_t count = 0;
    for (std::size_t p : group) count += parts[p].points.size();
    std::vector<Vec3> pts;
    const bool grow = options.inflate && span.error > 0;
    pts.reserve(count * span.at.size() * (grow ? 8 : 1));
    for (std::size_t i : span.at) {
      for (std::size_t p : group) {
        const Pose& pose = poses[i][p];
        for (const auto& x : parts[p].points) {
          const Vec3 w = pose * x;
          if (grow) {
            for (const auto& c : kCube) pts.push_back(w + span.error * c);
          } else {
            pts.push_back(w);
          }
        }
      }
    }
    out.volume.bodies.push_back(geometry::ConvexBody::supportOnly(std::move(pts)));
    out.group_of.push_back(static_cast<int>(span.part));
    if (!options.inflate) out.margin = std::max(out.margin, span.error);
  }
  auto t3 = std::chrono::steady_clock::now();
  out.stats.bodies = static_cast<int>(out.volume.bodies.size());
  auto ms = [](auto a, auto b) { return std::chrono::duration<double, std::milli>(b - a).count(); };
  out.stats.sampling_ms = ms(t0, t1);
  out.stats.merging_ms = ms(t1, t2);
  out.stats.hulls_ms = ms(t2, t3);
  if (timing) {
    timing->add("motion/swept/sampling", t1 - t0);
    timing->add("motion/swept/merging", t2 - t1);
    timing->add("motion/swept/bodies", t3 - t2);
  }
  return out;
}

}  // namespace kvp::motion
