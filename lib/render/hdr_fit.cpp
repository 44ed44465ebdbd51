#include "lib/render/hdr_fit.h"

#include <chrono>
#include <stdexcept>

#include <ceres/ceres.h>
#include <tbb/parallel_for.h>

#include "lib/render/sampling.h"

namespace relume::render {
namespace {

struct Residual {
  Residual(const HdrObservation& o) : o_(o) {}
  template <class T>
  bool operator()(const T* rho, const T* alpha, T* r) const {
    for (int c = 0; c < 3; ++c) {
      r[c] = T(o_.I_B[c]) - rho[c] * (T(o_.A[c]) + alpha[0] * T(o_.B[c]));
    }
    return true;
  }
  HdrObservation o_;
};

}  // namespace

std::vector<HdrObservation> GatherHdrObservations(
    const ArScene& scene, const core::RadianceField& field, const geometry::PixelRayTable& rays,
    const Eigen::Isometry3d& world_from_camera, const cv::Mat& background,
    const cv::Mat& saturated_mask, const HdrFitParams& params) {
  CV_Assert(background.type() == CV_32FC3 && saturated_mask.type() == CV_8UC1);
  const Eigen::Matrix3f R = world_from_camera.linear().cast<float>();
  const Eigen::Vector3f o = world_from_camera.translation().cast<float>();
  struct Candidate {
    size_t pixel;
    SurfaceHit hit;
  };
  std::vector<Candidate> local;
  for (int v = 0; v < rays.height(); ++v) {
    for (int u = 0; u < rays.width(); ++u) {
      if (saturated_mask.at<uint8_t>(v, u)) continue;
      geometry::Ray r{o, R * rays.Direction(u, v), 0.0f, 1e30f};
      const SurfaceHit h = scene.Trace(r, false);
      if (h.valid && scene.IsLocal(h.x_world)) {
        local.push_back({static_cast<size_t>(v) * rays.width() + u, h});
      }
    }
  }
  // Evenly spread, deterministic subset.
  std::vector<Candidate> used;
  const size_t n =
      std::min<size_t>(local.size(), static_cast<size_t>(std::max(1, params.max_pixels)));
  for (size_t i = 0; i < n; ++i) used.push_back(local[i * local.size() / n]);
  std::vector<HdrObservation> obs(used.size());
  std::vector<char> ok(used.size(), 0);
  tbb::parallel_for(size_t{0}, used.size(), [&](size_t i) {
    const SurfaceHit& h = used[i].hit;
    const ShadingFrame frame(h.Ng);
    Eigen::Vector3f A = Eigen::Vector3f::Zero(), B = Eigen::Vector3f::Zero();
    int valid = 0;
    for (int k = 0; k < params.n_t; ++k) {
      const SampleStream rng(params.seed, 0, used[i].pixel, static_cast<uint64_t>(k));
      const Eigen::Vector3f d = frame.ToWorld(SampleCosineHemisphere(rng.Get(0), rng.Get(1)));
      geometry::Ray r{h.x_world + 1e-4f * h.Ng, d, 0.0f, 1e30f};
      const SurfaceHit g = scene.Trace(r, false);
      if (!g.valid) continue;
      Eigen::Vector3f a, b;
      if (!field.QueryAffine(g.x_world, g.Ng, params.tau_max, &a, &b)) continue;
      A += a;
      B += b;
      ++valid;
    }
    if (valid < params.n_t / 2) return;  // too little of the hemisphere is known
    const size_t p = used[i].pixel;
    const cv::Vec3f& c = background.at<cv::Vec3f>(static_cast<int>(p / rays.width()),
                                                  static_cast<int>(p % rays.width()));
    obs[i] = {Eigen::Vector3f(c[2], c[1], c[0]), A / valid, B / valid};
    ok[i] = 1;
  });
  std::vector<HdrObservation> out;
  for (size_t i = 0; i < obs.size(); ++i) {
    if (ok[i]) out.push_back(obs[i]);
  }
  return out;
}

HdrFitResult FitRhoAlpha(const std::vector<HdrObservation>& observations,
                         const HdrFitParams& params, bool fit_alpha) {
  if (observations.empty()) throw std::invalid_argument("HDR fit: no local pixels to fit on");
  const auto t0 = std::chrono::steady_clock::now();
  HdrFitResult res;
  res.observations = observations.size();
  double b_sum = 0;
  for (const auto& o : observations) b_sum += o.B.sum();
  res.alpha_identified = fit_alpha && b_sum > 0;
  double rho[3] = {0.5, 0.5, 0.5};
  double alpha[1] = {1.0 - params.tau_max};
  ceres::Problem problem;
  for (const auto& o : observations) {
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<Residual, 3, 3, 1>(new Residual(o)),
                             new ceres::SoftLOneLoss(params.l1_scale), rho, alpha);
  }
  for (int c = 0; c < 3; ++c) {
    problem.SetParameterLowerBound(rho, c, 0.0);
    problem.SetParameterUpperBound(rho, c, 1.0);
  }
  if (res.alpha_identified) {
    alpha[0] = 1.0 - params.tau_max + 0.5;
    problem.SetParameterLowerBound(alpha, 0, 1.0 - params.tau_max);
    problem.SetParameterUpperBound(alpha, 0, params.alpha_max);
  } else {
    problem.SetParameterBlockConstant(alpha);
  }
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = 100;
  options.num_threads = 1;  // the same answer on any machine
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  res.rho = Eigen::Vector3f(static_cast<float>(rho[0]), static_cast<float>(rho[1]),
                            static_cast<float>(rho[2]));
  res.alpha_loss = static_cast<float>(alpha[0]);
  res.initial_cost = summary.initial_cost;
  res.final_cost = summary.final_cost;
  res.summary = summary.BriefReport();
  res.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

}  // namespace relume::render
