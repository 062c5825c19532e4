// Closed-form IK for UR-type 6R arms, worked out in product-of-exponentials
// form from the chain's zero configuration (so any URDF of that structure
// works, whatever its frame conventions):
//   joint 1 from the lateral offset of the wrist point (axes 5 ∩ 6),
//   joint 5 from the tool axis' component along the parallel axes,
//   joint 6 and the sum ψ = q2 + q3 + q4 from the orientation,
//   joints 2 and 3 from the planar two-link problem, joint 4 = ψ - q2 - q3.
// Two choices each for joints 1, 5 and 3 give the eight solutions.

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <optional>

#include "core/error.h"
#include "kinematics/ik.h"

namespace kvp::kinematics {

struct UrAnalyticIk::Geometry {
  Vec3 u, v, x;                   // joint 1 axis, the parallel axis direction, v × u
  Vec3 o;                         // a point on axis 1
  Vec3 p2, p3, p4;                // points on axes 2, 3, 4
  Vec3 w5, w6;                    // axes 5 and 6 (zero configuration)
  Vec3 wrist;                     // intersection of axes 5 and 6
  Vec3 wrist_tool;                // the same point in the tool frame
  Vec3 w6_tool;                   // axis 6 in the tool frame
  Eigen::Matrix3d tool_rotation;  // M_R
  double s3 = 1, s4 = 1;          // signs of axes 3, 4 relative to v
  double delta = 0;               // v · (wrist - o)
  double a5 = 0, b5 = 0;          // v·w6, v·(w5 × w6)
  Vec3 a_planar, b_planar;        // projected p3 - p2, p4 - p3
  double l2 = 0, l3 = 0, beta0 = 0;
};

namespace {

constexpr double kGeomTol = 1e-7;

// θ with Rot(w, θ) x = y (x, y projected onto the plane normal to w).
double rotationAngle(const Vec3& w, const Vec3& x, const Vec3& y) {
  const Vec3 xp = x - w.dot(x) * w;
  const Vec3 yp = y - w.dot(y) * w;
  return std::atan2(w.dot(xp.cross(yp)), xp.dot(yp));
}

Eigen::Matrix3d rot(const Vec3& axis, double angle) { return Eigen::AngleAxisd(angle, axis).toRotationMatrix(); }

std::optional<UrAnalyticIk::Geometry> extract(const Chain& chain) {
  if (chain.dof() != 6) return std::nullopt;
  for (int i = 0; i < 6; ++i)
    if (chain.isPrismatic(i)) return std::nullopt;
  std::vector<Pose> frames;
  chain.jointFrames(Eigen::VectorXd::Zero(6), frames);
  std::vector<Vec3> w(6), p(6);
  for (std::size_t i = 0; i < 6; ++i) {
    w[i] = frames[i].linear() * chain.jointAxis(static_cast<int>(i));
    p[i] = frames[i].translation();
  }
  UrAnalyticIk::Geometry g;
  g.u = w[0];
  g.v = w[1];
  if (std::abs(g.u.dot(g.v)) > kGeomTol) return std::nullopt;
  if (g.v.cross(w[2]).norm() > kGeomTol || g.v.cross(w[3]).norm() > kGeomTol) return std::nullopt;
  if (std::abs(w[4].dot(g.v)) > kGeomTol || std::abs(w[5].dot(w[4])) > kGeomTol) return std::nullopt;
  g.s3 = g.v.dot(w[2]) > 0 ? 1.0 : -1.0;
  g.s4 = g.v.dot(w[3]) > 0 ? 1.0 : -1.0;
  g.x = g.v.cross(g.u);
  g.o = p[0];
  g.p2 = p[1];
  g.p3 = p[2];
  g.p4 = p[3];
  g.w5 = w[4];
  g.w6 = w[5];
  // Closest points of axes 5 and 6; they must meet.
  const Vec3 d = p[4] - p[5];
  const double c = g.w5.dot(g.w6);
  const double denom = 1.0 - c * c;
  if (denom < 1e-12) return std::nullopt;
  const double t5 = (c * g.w6.dot(d) - g.w5.dot(d)) / denom;
  const double t6 = (g.w6.dot(d) - c * g.w5.dot(d)) / denom;
  const Vec3 on5 = p[4] + t5 * g.w5, on6 = p[5] + t6 * g.w6;
  if ((on5 - on6).norm() > kGeomTol) return std::nullopt;
  g.wrist = 0.5 * (on5 + on6);
  const Pose& tool = frames[6];
  g.wrist_tool = tool.inverse() * g.wrist;
  g.w6_tool = tool.linear().transpose() * g.w6;
  g.tool_rotation = tool.linear();
  g.delta = g.v.dot(g.wrist - g.o);
  g.a5 = g.v.dot(g.w6);
  g.b5 = g.v.dot(g.w5.cross(g.w6));
  auto proj = [&](const Vec3& a) -> Vec3 { return a - g.v.dot(a) * g.v; };
  g.a_planar = proj(g.p3 - g.p2);
  g.b_planar = proj(g.p4 - g.p3);
  g.l2 = g.a_planar.norm();
  g.l3 = g.b_planar.norm();
  if (g.l2 < 1e-6 || g.l3 < 1e-6) return std::nullopt;
  g.beta0 = std::atan2(g.v.dot(g.a_planar.cross(g.b_planar)), g.a_planar.dot(g.b_planar));
  return g;
}

}  // namespace

bool UrAnalyticIk::fits(const Chain& chain) { return extract(chain).has_value(); }

UrAnalyticIk::UrAnalyticIk(Chain chain) : chain_(std::move(chain)) {
  auto g = extract(chain_);
  if (!g) {
    throw UnsupportedError("chain '" + chain_.baseLink() + "' -> '" + chain_.tipLink() +
                           "' is not a UR-type 6R arm (closed-form IK needs joints 2-4 parallel, "
                           "1 perpendicular to 2, and axes 5 and 6 meeting at a right angle)");
  }
  g_ = std::make_shared<const Geometry>(*g);
}

std::vector<Eigen::VectorXd> UrAnalyticIk::solveRaw(const Pose& target) const {
  const Geometry& g = *g_;
  std::vector<Eigen::VectorXd> out;
  const Vec3 wrist_t = target * g.wrist_tool;
  const Vec3 a6 = target.linear() * g.w6_tool;
  const Vec3 dw = wrist_t - g.o;
  const double px = g.x.dot(dw), py = g.v.dot(dw);
  const double r = std::hypot(px, py);
  if (r < std::abs(g.delta) - 1e-12 || r < 1e-12) return out;
  const double phi = std::atan2(py, px);
  const double asn = std::asin(std::clamp(g.delta / r, -1.0, 1.0));
  const Eigen::Matrix3d n_base = target.linear() * g.tool_rotation.transpose();
  for (double q1 : {phi - asn, phi - M_PI + asn}) {
    const Eigen::Matrix3d r1 = rot(g.u, q1);
    const double c = (r1 * g.v).dot(a6);
    if (std::abs(c) > 1.0 + 1e-9) continue;
    const double gamma = std::atan2(g.b5, g.a5);
    const double ac = std::acos(std::clamp(c, -1.0, 1.0));
    for (double q5 : {gamma + ac, gamma - ac}) {
      const Eigen::Matrix3d r5 = rot(g.w5, q5);
      const Eigen::Matrix3d n = r1.transpose() * n_base;
      const Vec3 xv = r5.transpose() * g.v;
      const Vec3 yv = n.transpose() * g.v;
      double q6 = 0.0;
      if ((xv - g.w6.dot(xv) * g.w6).norm() > 1e-9) q6 = -rotationAngle(g.w6, xv, yv);
      const Eigen::Matrix3d k = n * rot(g.w6, q6).transpose() * r5.transpose();
      const double psi = rotationAngle(g.v, g.u, k * g.u);
      // Position of the point p4 on axis 4, with joint 1 undone.
      const Vec3 p4t = wrist_t - r1 * rot(g.v, psi) * (g.wrist - g.p4);
      const Vec3 pp = r1.transpose() * (p4t - g.o) + g.o;
      Vec3 dp = pp - g.p2;
      dp -= g.v.dot(dp) * g.v;
      const double kappa = (dp.squaredNorm() - g.l2 * g.l2 - g.l3 * g.l3) / (2.0 * g.l2 * g.l3);
      if (std::abs(kappa) > 1.0 + 1e-9) continue;
      const double ak = std::acos(std::clamp(kappa, -1.0, 1.0));
      for (double elbow : {ak, -ak}) {
        const double t3 = elbow - g.beta0;  // s3 * q3
        const Vec3 reach = g.a_planar + rot(g.v, t3) * g.b_planar;
        const double q2 = rotationAngle(g.v, reach, dp);
        const double q3 = g.s3 * t3;
        const double q4 = g.s4 * (psi - q2 - t3);
        Eigen::VectorXd q(6);
        q << q1, q2, q3, q4, q5, q6;
        for (Eigen::Index i = 0; i < 6; ++i) q[i] = std::remainder(q[i], 2.0 * M_PI);
        Pose p = chain_.fk(q);
        if (positionError(target, p) > 1e-12 || rotationError(target, p) > 1e-12) {
          // Round-off near singular branches: a few Gauss-Newton steps restore
          // full precision (unclamped: limits are applied after wrapping).
          Eigen::VectorXd qr = q;
          Jacobian jac(6, 6);
          for (int it = 0; it < 10; ++it) {
            chain_.fkJacobian(qr, p, jac);
            Eigen::Matrix<double, 6, 1> e;
            e.head<3>() = target.translation() - p.translation();
            const Eigen::AngleAxisd aa(target.linear() * p.linear().transpose());
            e.tail<3>() = aa.axis() * aa.angle();
            if (e.norm() < 1e-13) break;
            const Eigen::Matrix<double, 6, 6> h =
                jac.transpose() * jac + 1e-12 * Eigen::Matrix<double, 6, 6>::Identity();
            qr += h.ldlt().solve(jac.transpose() * e);
          }
          p = chain_.fk(qr);
          q = qr;
        }
        if (positionError(target, p) > 1e-7 || rotationError(target, p) > 1e-7) continue;
        out.push_back(q);
      }
    }
  }
  return out;
}

std::vector<Eigen::VectorXd> UrAnalyticIk::solveAll(const Pose& target, const Eigen::VectorXd& seed,
                                                    const IkOptions&) const {
  chain_.checkSize(seed);
  if (!target.matrix().allFinite()) throw ValidationError("IK target pose is not finite");
  std::vector<Eigen::VectorXd> out;
  for (auto q : solveRaw(target)) {
    if (!wrapIntoLimits(chain_, q, seed)) continue;
    addDistinct(out, q);
  }
  sortNearest(out, seed);
  return out;
}

IkResult UrAnalyticIk::solve(const Pose& target, const Eigen::VectorXd& seed, const IkOptions& options) const {
  auto all = solveAll(target, seed, options);
  IkResult r;
  r.attempts = 1;
  if (all.empty()) return r;
  r.status = IkStatus::kSolved;
  r.q = all.front();
  const Pose p = chain_.fk(r.q);
  r.position_error = positionError(target, p);
  r.rotation_error = rotationError(target, p);
  return r;
}

}  // namespace kvp::kinematics
