#include "lib/render/direct_light_sim.h"

#include <cmath>

#include "lib/geometry/surface_sampler.h"
#include "lib/io/camera_response.h"

namespace relume::render {

namespace {
Eigen::Vector3f Albedo(const Eigen::Vector3f& x, const Eigen::Vector3f& n) {
  if (std::abs(n.z()) > 0.9f) {
    // 25 cm checker on floors and table tops.
    const int c = static_cast<int>(std::floor(x.x() / 0.25f) + std::floor(x.y() / 0.25f));
    return (c & 1) ? Eigen::Vector3f(0.75f, 0.72f, 0.68f) : Eigen::Vector3f(0.25f, 0.22f, 0.2f);
  }
  // Walls: a soft colour per orientation.
  if (std::abs(n.x()) > 0.9f) return Eigen::Vector3f(0.7f, 0.45f, 0.35f);
  return Eigen::Vector3f(0.4f, 0.55f, 0.7f);
}
}  // namespace

Eigen::Vector3f SimRadiance(const geometry::EmbreeScene& scene, const PointLamp& lamp,
                            const Eigen::Vector3f& x, const Eigen::Vector3f& n) {
  const Eigen::Vector3f rho = Albedo(x, n);
  Eigen::Vector3f L = rho.cwiseProduct(lamp.ambient);
  const Eigen::Vector3f to_lamp = lamp.position_world - x;
  const float d2 = to_lamp.squaredNorm();
  const float cos_theta = n.dot(to_lamp) / std::sqrt(d2);
  if (cos_theta > 0) {
    geometry::Ray shadow{x + 1e-4f * n, to_lamp, 1e-4f, 1.0f - 1e-4f};
    if (!scene.Occluded(shadow))
      L += rho.cwiseProduct(lamp.intensity) * (cos_theta / (static_cast<float>(M_PI) * d2));
  }
  return L;
}

SimFrame RenderSimFrame(const geometry::EmbreeScene& scene, const geometry::PixelRayTable& table,
                        const io::CameraCalibration& calib, const PointLamp& lamp,
                        const Eigen::Isometry3d& T) {
  const int W = table.width(), H = table.height();
  std::vector<uint32_t> pixels(static_cast<size_t>(W) * H);
  for (uint32_t i = 0; i < pixels.size(); ++i) pixels[i] = i;
  std::vector<geometry::Ray> rays;
  std::vector<geometry::Hit> hits;
  geometry::CastPixelRays(scene, table, T, pixels, &rays, &hits);
  SimFrame f;
  f.color_bgr8.create(H, W, CV_8UC3);
  f.depth_raw.create(H, W, CV_16UC1);
  auto* c = f.color_bgr8.ptr<cv::Vec3b>(0);
  auto* d = f.depth_raw.ptr<uint16_t>(0);
  for (size_t i = 0; i < pixels.size(); ++i) {
    if (!hits[i].valid()) {
      c[i] = cv::Vec3b(0, 0, 0);
      d[i] = 0;
      continue;
    }
    Eigen::Vector3f n = hits[i].Ng;
    if (n.dot(rays[i].direction) > 0) n = -n;
    const Eigen::Vector3f x = rays[i].origin + hits[i].t * rays[i].direction;
    const Eigen::Vector3f L = SimRadiance(scene, lamp, x, n) * static_cast<float>(calib.exposure);
    c[i] = cv::Vec3b(calib.response.ToCode(L.z()), calib.response.ToCode(L.y()),
                     calib.response.ToCode(L.x()));
    const double raw = std::round(hits[i].t * calib.depth_scale);
    d[i] = raw > 0 && raw < 65535 ? static_cast<uint16_t>(raw) : 0;
  }
  return f;
}

}  // namespace relume::render
