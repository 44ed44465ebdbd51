#include "lib/render/sim_path_tracer.h"

#include <algorithm>
#include <cmath>

#include <tbb/parallel_for.h>

#include "lib/render/sampling.h"

namespace relume::render {

namespace {
// Keeps the stream of a sample's instant in the shutter apart from its path's.
constexpr uint64_t kShutterSeed = 0x9e3779b97f4a7c15ull;
}  // namespace

SimPathTracer::SimPathTracer(std::shared_ptr<const SimScene> scene)
    : scene_(std::move(scene)), device_(std::make_shared<geometry::EmbreeDevice>()) {
  embree_ = std::make_unique<geometry::EmbreeScene>(device_);
  embree_->AddMesh(scene_->mesh);
  embree_->Commit();
  const auto& m = scene_->mesh;
  for (uint32_t t = 0; t < m.triangles.size(); ++t) {
    const SimSurface& s = scene_->parts[scene_->triangle_part[t]];
    if (!s.emissive()) continue;
    const auto& tri = m.triangles[t];
    const float area = 0.5f * (m.vertices[tri[1]] - m.vertices[tri[0]])
                                  .cross(m.vertices[tri[2]] - m.vertices[tri[0]])
                                  .norm();
    emitter_total_ += area * Luminance(s.emission);
    emitters_.push_back(t);
    emitter_cdf_.push_back(emitter_total_);
  }
}

Eigen::Vector3f SimPathTracer::Radiance(const geometry::Ray& primary, const SimRenderParams& p,
                                        uint64_t frame, uint64_t pixel, int sample) const {
  const SampleStream rng(p.seed, frame, pixel, static_cast<uint64_t>(sample));
  const auto& mesh = scene_->mesh;
  geometry::Ray ray = primary;
  Eigen::Vector3f L = Eigen::Vector3f::Zero(), throughput = Eigen::Vector3f::Ones();
  const int last = p.russian_roulette ? std::max(p.max_bounces, p.max_path) : p.max_bounces;
  for (int depth = 0; depth <= last; ++depth) {
    const geometry::Hit hit = embree_->Intersect(ray);
    if (!hit.valid()) break;
    const SimSurface& surf = scene_->parts[scene_->triangle_part[hit.prim_id]];
    const Eigen::Vector3f d = ray.direction.normalized();
    const Eigen::Vector3f x = ray.origin + hit.t * ray.direction;
    const Eigen::Vector3f n = hit.Ng.dot(d) > 0 ? Eigen::Vector3f(-hit.Ng) : hit.Ng;
    if (depth == 0 && surf.emissive()) {  // later hits are counted by NEE
      const auto& tri = mesh.triangles[hit.prim_id];
      const Eigen::Vector3f face = (mesh.vertices[tri[1]] - mesh.vertices[tri[0]])
                                       .cross(mesh.vertices[tri[2]] - mesh.vertices[tri[0]]);
      if (face.dot(d) < 0) L += surf.emission;  // emitters light the side their normal faces
    }
    if (depth == last) break;
    const Eigen::Vector3f rho = surf.Albedo(x);
    const uint32_t dim = 2 + 5 * static_cast<uint32_t>(depth);
    // Next-event estimation: one point on one emitter triangle.
    if (emitter_total_ > 0) {
      const float pick = rng.Get(dim) * emitter_total_;
      const size_t e = std::min<size_t>(
          emitters_.size() - 1,
          std::upper_bound(emitter_cdf_.begin(), emitter_cdf_.end(), pick) - emitter_cdf_.begin());
      const auto& tri = mesh.triangles[emitters_[e]];
      const Eigen::Vector3f &a = mesh.vertices[tri[0]], &b = mesh.vertices[tri[1]],
                            &c = mesh.vertices[tri[2]];
      float s1 = rng.Get(dim + 1), s2 = rng.Get(dim + 2);
      if (s1 + s2 > 1) {
        s1 = 1 - s1;
        s2 = 1 - s2;
      }
      const Eigen::Vector3f y = a + s1 * (b - a) + s2 * (c - a);
      Eigen::Vector3f ny = (b - a).cross(c - a);
      const float area = 0.5f * ny.norm();
      ny.normalize();
      Eigen::Vector3f to = y - x;
      const float dist2 = to.squaredNorm();
      to /= std::sqrt(dist2);
      const float cos_x = n.dot(to), cos_y = -ny.dot(to);
      if (cos_x > 0 && cos_y > 0) {
        const float dist = std::sqrt(dist2);
        geometry::Ray shadow{x + 1e-4f * n, to, 0.0f, dist * (1.0f - 1e-4f) - 1e-4f};
        if (!embree_->Occluded(shadow)) {
          const SimSurface& es = scene_->parts[scene_->triangle_part[emitters_[e]]];
          const float pdf_area = area * Luminance(es.emission) / emitter_total_ / area;
          L += throughput.cwiseProduct(rho).cwiseProduct(es.emission) *
               (cos_x * cos_y / (static_cast<float>(M_PI) * dist2 * pdf_area));
        }
      }
    }
    // Indirect: cosine-weighted, weight = rho.
    const ShadingFrame frame_n(n);
    const Eigen::Vector3f wi =
        frame_n.ToWorld(SampleCosineHemisphere(rng.Get(dim + 3), rng.Get(dim + 4)));
    throughput = throughput.cwiseProduct(rho);
    if (throughput.maxCoeff() <= 0) break;
    if (depth >= p.max_bounces) {
      const float survive = std::clamp(throughput.maxCoeff(), 0.05f, 0.95f);
      if (rng.Get(0x20000u + static_cast<uint32_t>(depth)) >= survive) break;
      throughput /= survive;
    }
    ray = geometry::Ray{x + 1e-4f * n, wi, 0.0f, 1e30f};
  }
  return L;
}

SimFrame SimPathTracer::Render(const geometry::PixelRayTable& rays,
                               const core::CameraCalibration& calib, const Eigen::Isometry3d& T,
                               const SimRenderParams& p, uint64_t frame,
                               const std::vector<Eigen::Isometry3d>& shutter) const {
  const int W = rays.width(), H = rays.height();
  SimFrame f;
  f.color_bgr8.create(H, W, CV_8UC3);
  f.depth_raw.create(H, W, CV_16UC1);
  f.radiance_bgr.create(H, W, CV_32FC3);
  const Eigen::Matrix3f R = T.linear().cast<float>();
  const Eigen::Vector3f o = T.translation().cast<float>();
  std::vector<Eigen::Matrix3f> open_R;
  std::vector<Eigen::Vector3f> open_o;
  for (const Eigen::Isometry3d& S : shutter) {
    open_R.push_back(S.linear().cast<float>());
    open_o.push_back(S.translation().cast<float>());
  }
  const int instants = static_cast<int>(shutter.size());
  tbb::parallel_for(0, H, [&](int v) {
    for (int u = 0; u < W; ++u) {
      const size_t pixel = static_cast<size_t>(v) * W + u;
      const Eigen::Vector3f dc = R * rays.Direction(u, v);
      const geometry::Hit centre = embree_->Intersect(geometry::Ray{o, dc, 0.0f, 1e30f});
      const double raw = centre.valid() ? std::round(centre.t * calib.depth_scale) : 0.0;
      f.depth_raw.at<uint16_t>(v, u) = raw > 0 && raw < 65535 ? static_cast<uint16_t>(raw) : 0;
      Eigen::Vector3f L = Eigen::Vector3f::Zero();
      const Eigen::Vector3f du =
          R * (rays.Direction(std::min(u + 1, W - 1), v) - rays.Direction(std::max(u - 1, 0), v)) /
          static_cast<float>(std::min(u + 1, W - 1) - std::max(u - 1, 0));
      const Eigen::Vector3f dv =
          R * (rays.Direction(u, std::min(v + 1, H - 1)) - rays.Direction(u, std::max(v - 1, 0))) /
          static_cast<float>(std::min(v + 1, H - 1) - std::max(v - 1, 0));
      for (int s = 0; s < p.spp; ++s) {
        const SampleStream rng(p.seed, frame, pixel, static_cast<uint64_t>(s));
        const Eigen::Vector3f d = dc + (rng.Get(0) - 0.5f) * du + (rng.Get(1) - 0.5f) * dv;
        if (instants == 0) {
          L += Radiance(geometry::Ray{o, d, 0.0f, 1e30f}, p, frame, pixel, s);
          continue;
        }
        // The sample's instant: stratum s of spp, jittered, from a stream of its own (the path's
        // dimensions stay those of a still camera). The ray keeps its direction in the camera.
        const SampleStream when(p.seed ^ kShutterSeed, frame, pixel, static_cast<uint64_t>(s));
        const int k =
            std::min(instants - 1,
                     static_cast<int>((static_cast<float>(s) + when.Get(0)) /
                                      static_cast<float>(p.spp) * static_cast<float>(instants)));
        const Eigen::Vector3f dk = open_R[k] * (R.transpose() * d);
        L += Radiance(geometry::Ray{open_o[k], dk, 0.0f, 1e30f}, p, frame, pixel, s);
      }
      L /= static_cast<float>(std::max(1, p.spp));
      f.radiance_bgr.at<cv::Vec3f>(v, u) = {L.z(), L.y(), L.x()};
      const Eigen::Vector3f e = L * static_cast<float>(calib.exposure);
      f.color_bgr8.at<cv::Vec3b>(v, u) = {
          calib.response.ToCode(e.z()), calib.response.ToCode(e.y()), calib.response.ToCode(e.x())};
    }
  });
  return f;
}

}  // namespace relume::render
