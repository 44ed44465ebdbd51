#include "lib/render/differential_renderer.h"

#include <atomic>
#include <chrono>

#include <tbb/parallel_for.h>

#include "lib/render/bsdf.h"
#include "lib/render/sampling.h"

namespace relume::render {
namespace {

constexpr float kOffset = 1e-4f;

struct Counters {
  uint64_t rays = 0, shadow_rays = 0, specular = 0, divergent = 0, queries = 0, missing = 0,
           escaped = 0;
};

// Random-number dimensions of a vertex's light sample, apart from the BSDF's so that the numbers
// of a scene without emitters do not change.
inline uint32_t LightDim(int depth, uint32_t k) {
  return 0x10000u + static_cast<uint32_t>(depth) * 3u + k;
}

float PowerHeuristic(float a, float b) {
  const float a2 = a * a, b2 = b * b;
  return a2 + b2 > 0 ? a2 / (a2 + b2) : 0.0f;
}

// A BSDF at a path vertex: a virtual object's material, or a local real surface (Lambertian
// with rho).
struct Shading {
  const core::Material* material = nullptr;  // null: Lambertian with rho
  Eigen::Vector3f rho = Eigen::Vector3f::Zero();
  ShadingFrame frame;
  Eigen::Vector3f wo;  // local

  bool Delta() const { return material && material->type == core::MaterialType::kMirror; }
  Eigen::Vector3f F(const Eigen::Vector3f& wi_local) const {
    if (material) return EvalBsdf(*material, wo, wi_local);
    return wi_local.z() > 0 ? Eigen::Vector3f(rho / static_cast<float>(M_PI))
                            : Eigen::Vector3f::Zero();
  }
  float Pdf(const Eigen::Vector3f& wi_local) const {
    if (material) return PdfBsdf(*material, wo, wi_local);
    return wi_local.z() > 0 ? wi_local.z() / static_cast<float>(M_PI) : 0.0f;
  }
};

class Tracer {
 public:
  Tracer(const ArScene& scene, const DistantRadiance& distant, const RenderParams& p,
         const EmitterSampler* emitters)
      : scene_(scene),
        distant_(distant),
        p_(p),
        emitters_(emitters && !emitters->empty() ? emitters : nullptr) {}

  SurfaceHit Cast(const Eigen::Vector3f& x, const Eigen::Vector3f& n, const Eigen::Vector3f& d,
                  bool with_virtual, Counters* c) const {
    geometry::Ray r;
    r.origin = x + kOffset * n;
    r.direction = d;
    r.t_near = 0;
    ++c->rays;
    return scene_.Trace(r, with_virtual);
  }

  bool Query(const SurfaceHit& h, const Eigen::Vector3f& d, Counters* c, Eigen::Vector3f* L) const {
    ++c->queries;
    if (distant_.Radiance(h.x_world, h.Ng, d, L) && L->allFinite()) {
      *L = L->cwiseMax(0.0f);
      return true;
    }
    ++c->missing;
    return false;
  }

  // Radiance arriving back along d from hit, tracing in one of the two rooms from path vertex
  // `depth` on. pdf_d is the density the previous vertex's BSDF chose d with (0 where no light
  // was sampled there: the camera, a mirror), for multiple importance sampling at an emitter.
  Eigen::Vector3f Radiance(SurfaceHit hit, Eigen::Vector3f d, int depth, bool with_virtual,
                           float pdf_d, const SampleStream& rng, Counters* c) const {
    Eigen::Vector3f throughput = Eigen::Vector3f::Ones();
    Eigen::Vector3f sum = Eigen::Vector3f::Zero();
    bool after_specular = false;
    for (;; ++depth) {
      if (!hit.valid) {
        ++c->escaped;
        return sum;
      }
      Eigen::Vector3f Le;
      if (EmitterHit(hit, d, pdf_d, &Le)) return sum + throughput.cwiseProduct(Le);
      if (!hit.is_virtual() &&
          (!scene_.IsLocal(hit.x_world) || depth >= p_.max_depth || after_specular)) {
        // Distant, or the last vertex: the learned field knows the room's radiance there. So it
        // does for a local surface seen in a mirror or a glossy lobe: tracing on from there would
        // put a diffuse bounce's noise into a sharp reflection, which the denoiser must leave
        // alone. What the objects take from that surface's direct light (their shadow in the
        // reflection) is subtracted by a light sample instead.
        Eigen::Vector3f L;
        if (Query(hit, d, c, &L)) {
          if (with_virtual && scene_.IsLocal(hit.x_world)) {
            L += BlockedDirect(hit, d, depth, rng, c);
            L = L.cwiseMax(0.0f);
          }
          return sum + throughput.cwiseProduct(L);
        }
        // Where it does not (a spot the camera never saw), the surface is taken as Lambertian
        // with the local rho and the path looks further, rather than reading black.
        if (depth >= p_.max_depth) return sum;
      }
      if (depth >= p_.max_depth) return sum;
      const Shading sh = ShadingAt(hit, d);
      if (!sh.Delta()) {
        sum += throughput.cwiseProduct(Direct(hit, sh, depth, with_virtual, rng, c));
      }
      Eigen::Vector3f wi_world, weight;
      if (!Scatter(hit, sh, depth, rng, c, &wi_world, &weight, &after_specular, &pdf_d)) return sum;
      throughput = throughput.cwiseProduct(weight);
      if (throughput.maxCoeff() <= 0) return sum;
      d = wi_world;
      hit = Cast(hit.x_world, hit.Ng, d, with_virtual, c);
    }
  }

  // I_{R+V} - I_R along a path that starts on a local real surface.
  Eigen::Vector3f Delta(SurfaceHit hit, Eigen::Vector3f d, const SampleStream& rng,
                        Counters* c) const {
    Eigen::Vector3f throughput = Eigen::Vector3f::Ones();
    Eigen::Vector3f sum = Eigen::Vector3f::Zero();
    for (int depth = 0; depth < p_.max_depth; ++depth) {
      const Shading sh = ShadingAt(hit, d);
      // The objects' shadow: the light sample both rooms draw, which only the room with the
      // objects may find blocked.
      sum += throughput.cwiseProduct(DirectDifference(hit, sh, depth, rng, c));
      Eigen::Vector3f wi, weight;
      bool specular = false;
      float pdf = 0;
      if (!Scatter(hit, sh, depth, rng, c, &wi, &weight, &specular, &pdf)) return sum;
      throughput = throughput.cwiseProduct(weight);
      if (throughput.maxCoeff() <= 0) return sum;
      const SurfaceHit with = Cast(hit.x_world, hit.Ng, wi, true, c);
      if (!with.valid) return sum;
      if (with.is_virtual()) {
        ++c->divergent;
        const SurfaceHit without = Cast(hit.x_world, hit.Ng, wi, false, c);
        return sum + throughput.cwiseProduct(Radiance(with, wi, depth + 1, true, pdf, rng, c) -
                                             Radiance(without, wi, depth + 1, false, pdf, rng, c));
      }
      if (!scene_.IsLocal(with.x_world)) return sum;
      hit = with;
      d = wi;
    }
    return sum;  // both rooms query the same field at the same point
  }

 private:
  Eigen::Vector3f LocalRho(const SurfaceHit& hit) const {
    return emitters_ ? emitters_->Rho(hit.triangle, p_.rho) : p_.rho;
  }

  Shading ShadingAt(const SurfaceHit& hit, const Eigen::Vector3f& d) const {
    // Interpolated normals can face away from the viewer near silhouettes: there, shade with the
    // geometric normal instead.
    const Eigen::Vector3f& n = hit.Ns.dot(-d) > 1e-4f ? hit.Ns : hit.Ng;
    Shading sh{nullptr, Eigen::Vector3f::Zero(), ShadingFrame(n), Eigen::Vector3f::Zero()};
    sh.wo = sh.frame.ToLocal(-d);
    if (hit.is_virtual()) {
      sh.material = &scene_.material(hit.object);
    } else {
      sh.rho = LocalRho(hit);
    }
    return sh;
  }

  // An emitter met along d: its radiance, weighted against the light sample of the vertex d left
  // (power heuristic), or whole where that vertex sampled no light.
  bool EmitterHit(const SurfaceHit& hit, const Eigen::Vector3f& d, float pdf_d,
                  Eigen::Vector3f* Le) const {
    if (!emitters_ || hit.is_virtual()) return false;
    float pdf_area = 0;
    if (!emitters_->Emits(hit.triangle, d, Le, &pdf_area)) return false;
    if (pdf_d > 0) {
      const float cos_e = std::abs(hit.Ng.dot(d));
      const float pdf_light = pdf_area * hit.t * hit.t / std::max(1e-6f, cos_e);
      *Le *= PowerHeuristic(pdf_d, pdf_light);
    }
    return true;
  }

  struct LightSample {
    bool ok = false;
    geometry::Ray shadow;
    Eigen::Vector3f contribution = Eigen::Vector3f::Zero();  // f L G / pdf, unweighted
    float pdf_solid_angle = 0;
    Eigen::Vector3f wi_local = Eigen::Vector3f::Zero();
  };

  LightSample DrawLight(const SurfaceHit& hit, const Shading& sh, int depth,
                        const SampleStream& rng) const {
    LightSample ls;
    const EmitterSampler::Sample e = emitters_->Draw(
        rng.Get(LightDim(depth, 0)), rng.Get(LightDim(depth, 1)), rng.Get(LightDim(depth, 2)));
    const Eigen::Vector3f to = e.y - hit.x_world;
    const float r2 = to.squaredNorm(), r = std::sqrt(r2);
    if (!(r > 1e-5f)) return ls;
    const Eigen::Vector3f wi = to / r;
    const float cos_e = -e.n.dot(wi);
    if (!(cos_e > 0) || wi.dot(hit.Ng) <= 0) return ls;
    ls.wi_local = sh.frame.ToLocal(wi);
    const Eigen::Vector3f f = sh.F(ls.wi_local);
    const float cos_x = std::abs(ls.wi_local.z());
    if (f.maxCoeff() <= 0 || !(cos_x > 0)) return ls;
    ls.pdf_solid_angle = e.pdf_area * r2 / cos_e;
    ls.contribution = f.cwiseProduct(e.L) * (cos_x / ls.pdf_solid_angle);
    ls.shadow = geometry::Ray{hit.x_world + kOffset * hit.Ng, wi, 0.0f, r * (1 - 1e-3f)};
    ls.ok = true;
    return ls;
  }

  // Next-event estimation at a vertex, weighted against its BSDF sample.
  Eigen::Vector3f Direct(const SurfaceHit& hit, const Shading& sh, int depth, bool with_virtual,
                         const SampleStream& rng, Counters* c) const {
    if (!emitters_) return Eigen::Vector3f::Zero();
    const LightSample ls = DrawLight(hit, sh, depth, rng);
    if (!ls.ok) return Eigen::Vector3f::Zero();
    ++c->shadow_rays;
    if (scene_.Occluded(ls.shadow, with_virtual)) return Eigen::Vector3f::Zero();
    return ls.contribution * PowerHeuristic(ls.pdf_solid_angle, sh.Pdf(ls.wi_local));
  }

  // The same light sample in both rooms: minus what the objects block.
  Eigen::Vector3f DirectDifference(const SurfaceHit& hit, const Shading& sh, int depth,
                                   const SampleStream& rng, Counters* c) const {
    if (!emitters_) return Eigen::Vector3f::Zero();
    const LightSample ls = DrawLight(hit, sh, depth, rng);
    if (!ls.ok) return Eigen::Vector3f::Zero();
    ++c->shadow_rays;
    if (!scene_.Occluded(ls.shadow, true)) return Eigen::Vector3f::Zero();
    ++c->shadow_rays;
    if (scene_.Occluded(ls.shadow, false)) return Eigen::Vector3f::Zero();
    return -ls.contribution * PowerHeuristic(ls.pdf_solid_angle, sh.Pdf(ls.wi_local));
  }

  // What the objects block of a local real surface's direct light, seen from d (a reflection):
  // an unweighted light sample, since the field it corrects holds all of that light.
  Eigen::Vector3f BlockedDirect(const SurfaceHit& hit, const Eigen::Vector3f& d, int depth,
                                const SampleStream& rng, Counters* c) const {
    if (!emitters_) return Eigen::Vector3f::Zero();
    const Shading sh = ShadingAt(hit, d);
    const LightSample ls = DrawLight(hit, sh, depth, rng);
    if (!ls.ok) return Eigen::Vector3f::Zero();
    ++c->shadow_rays;
    if (!scene_.Occluded(ls.shadow, true)) return Eigen::Vector3f::Zero();
    ++c->shadow_rays;
    if (scene_.Occluded(ls.shadow, false)) return Eigen::Vector3f::Zero();
    return -ls.contribution;
  }

  bool Scatter(const SurfaceHit& hit, const Shading& sh, int depth, const SampleStream& rng,
               Counters* c, Eigen::Vector3f* wi_world, Eigen::Vector3f* weight, bool* specular,
               float* pdf) const {
    const Eigen::Vector3f u(rng.Get(BounceDim(depth, 0)), rng.Get(BounceDim(depth, 1)),
                            rng.Get(BounceDim(depth, 2)));
    BsdfSample s;
    if (sh.material) {
      if (!SampleBsdf(*sh.material, sh.wo, u, &s)) return false;
      c->specular += s.specular;
      *specular = s.specular;
      *weight = s.weight;
      // A delta lobe samples no light at its vertex: what it finds counts whole.
      *pdf = sh.Delta() ? 0.0f : PdfBsdf(*sh.material, sh.wo, s.wi);
    } else {
      // Local real surfaces: Lambertian with reflectance rho, cosine-sampled (weight = rho).
      s.wi = SampleCosineHemisphere(u.y(), u.z());
      *weight = sh.rho;
      *specular = false;
      *pdf = s.wi.z() / static_cast<float>(M_PI);
    }
    *wi_world = sh.frame.ToWorld(s.wi);
    // A direction below the true surface (shading and geometric normals disagree) is folded
    // back above it rather than lost, which would darken every tessellated silhouette.
    const float below = wi_world->dot(hit.Ng);
    if (below <= 0) *wi_world -= 2.0f * below * hit.Ng;
    return wi_world->dot(hit.Ng) > 0;
  }

  const ArScene& scene_;
  const DistantRadiance& distant_;
  const RenderParams& p_;
  const EmitterSampler* emitters_;  // null: none, and no light sample is ever drawn
};

}  // namespace

cv::Mat LocalCoverage(const ArScene& scene, const geometry::PixelRayTable& rays,
                      const Eigen::Isometry3d& world_from_camera) {
  const int w = rays.width(), h = rays.height();
  cv::Mat mask(h, w, CV_8UC1, cv::Scalar(0));
  if (!scene.has_virtual()) return mask;
  const Eigen::AlignedBox3f& box = scene.local_box();
  const Eigen::Isometry3f camera_from_world = world_from_camera.inverse().cast<float>();
  if (box.contains(world_from_camera.translation().cast<float>())) {
    mask.setTo(255);
    return mask;
  }
  float x0 = 1e30f, x1 = -1e30f, y0 = 1e30f, y1 = -1e30f;
  bool straddles = false;
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector3f p =
        camera_from_world * box.corner(static_cast<Eigen::AlignedBox3f::CornerType>(k));
    if (p.z() <= 1e-6f) {
      straddles = true;
      continue;
    }
    x0 = std::min(x0, p.x() / p.z());
    x1 = std::max(x1, p.x() / p.z());
    y0 = std::min(y0, p.y() / p.z());
    y1 = std::max(y1, p.y() / p.z());
  }
  if (straddles) {
    // Part of the box lies behind the camera plane: its projection is unbounded. Be exact by
    // testing each pixel's ray against the box instead.
    for (int v = 0; v < h; ++v) {
      for (int u = 0; u < w; ++u) {
        const Eigen::Vector3f d = camera_from_world.linear().transpose() * rays.Direction(u, v);
        const Eigen::Vector3f o = world_from_camera.translation().cast<float>();
        float tmin = 0, tmax = 1e30f;
        for (int a = 0; a < 3; ++a) {
          const float inv = 1.0f / d[a];
          float t0 = (box.min()[a] - o[a]) * inv, t1 = (box.max()[a] - o[a]) * inv;
          if (t0 > t1) std::swap(t0, t1);
          tmin = std::max(tmin, t0);
          tmax = std::min(tmax, t1);
        }
        // Widened by the jitter: test the neighbours' rays too (dilation below).
        if (tmin <= tmax) mask.at<uint8_t>(v, u) = 255;
      }
    }
  } else {
    for (int v = 0; v < h; ++v) {
      for (int u = 0; u < w; ++u) {
        const Eigen::Vector3f& d = rays.Direction(u, v);
        if (d.x() >= x0 && d.x() <= x1 && d.y() >= y0 && d.y() <= y1) mask.at<uint8_t>(v, u) = 255;
      }
    }
  }
  // A jittered ray may leave its pixel centre by half a pixel either way.
  cv::Mat dilated(h, w, CV_8UC1, cv::Scalar(0));
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      if (!mask.at<uint8_t>(v, u)) continue;
      for (int dv = -1; dv <= 1; ++dv) {
        for (int du = -1; du <= 1; ++du) {
          const int uu = u + du, vv = v + dv;
          if (uu >= 0 && vv >= 0 && uu < w && vv < h) dilated.at<uint8_t>(vv, uu) = 255;
        }
      }
    }
  }
  return dilated;
}

DifferentialImage RenderDifferential(const ArScene& scene, const DistantRadiance& distant,
                                     const geometry::PixelRayTable& rays,
                                     const Eigen::Isometry3d& world_from_camera,
                                     const RenderParams& params, const EmitterSampler* emitters) {
  const auto t0 = std::chrono::steady_clock::now();
  const int w = rays.width(), h = rays.height();
  DifferentialImage out;
  out.added = cv::Mat(h, w, CV_32FC3, cv::Scalar::all(0));
  out.M = cv::Mat(h, w, CV_32FC1, cv::Scalar(0));
  out.a = cv::Mat(h, w, CV_32FC1, cv::Scalar(0));
  out.normal_world = cv::Mat(h, w, CV_32FC3, cv::Scalar::all(0));
  out.position_world = cv::Mat(h, w, CV_32FC3, cv::Scalar::all(0));
  out.depth_m = cv::Mat(h, w, CV_32FC1, cv::Scalar(0));
  out.object_id = cv::Mat(h, w, CV_32SC1, cv::Scalar(-2));
  out.variance = cv::Mat(h, w, CV_32FC1, cv::Scalar(-1));
  out.stats.pixels = static_cast<uint64_t>(w) * h;
  if (!scene.has_virtual() || params.spp < 1) {
    out.stats.ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    return out;
  }
  const cv::Mat coverage = LocalCoverage(scene, rays, world_from_camera);
  const Eigen::Matrix3f R = world_from_camera.linear().cast<float>();
  const Eigen::Vector3f o = world_from_camera.translation().cast<float>();
  const Tracer tracer(scene, distant, params, emitters);
  std::atomic<uint64_t> traced{0}, paths{0}, nrays{0}, nshadow{0}, spec{0}, div{0}, q{0}, miss{0},
      esc{0};
  const float inv_spp = 1.0f / static_cast<float>(params.spp);

  tbb::parallel_for(0, h, [&](int v) {
    Counters c;
    uint64_t row_traced = 0;
    for (int u = 0; u < w; ++u) {
      if (!coverage.at<uint8_t>(v, u)) continue;
      ++row_traced;
      const size_t pixel = static_cast<size_t>(v) * w + u;
      const Eigen::Vector3f& dc = rays.Direction(u, v);
      const Eigen::Vector3f du =
          0.5f *
          (rays.Direction(std::min(u + 1, w - 1), v) - rays.Direction(std::max(u - 1, 0), v)) /
          static_cast<float>(std::min(u + 1, w - 1) - std::max(u - 1, 0));
      const Eigen::Vector3f dv =
          0.5f *
          (rays.Direction(u, std::min(v + 1, h - 1)) - rays.Direction(u, std::max(v - 1, 0))) /
          static_cast<float>(std::min(v + 1, h - 1) - std::max(v - 1, 0));
      {  // guides
        geometry::Ray r{o, R * dc, 0.0f, 1e30f};
        ++c.rays;
        const SurfaceHit g = scene.Trace(r, true);
        if (g.valid) {
          out.normal_world.at<cv::Vec3f>(v, u) = {g.Ns.x(), g.Ns.y(), g.Ns.z()};
          out.position_world.at<cv::Vec3f>(v, u) = {g.x_world.x(), g.x_world.y(), g.x_world.z()};
          out.depth_m.at<float>(v, u) = g.t;
          out.object_id.at<int32_t>(v, u) = g.object;
        }
      }
      Eigen::Vector3f sum = Eigen::Vector3f::Zero();
      double lum_sum = 0, lum_sq = 0;
      int n_virtual = 0, n_local = 0;
      for (int s = 0; s < params.spp; ++s) {
        const SampleStream rng(params.seed, params.frame, pixel, static_cast<uint64_t>(s));
        Eigen::Vector3f d = dc;
        if (params.jitter) {
          d += (2.0f * rng.Get(0) - 1.0f) * du + (2.0f * rng.Get(1) - 1.0f) * dv;
        }
        const Eigen::Vector3f d_world = (R * d).normalized();
        geometry::Ray r{o, d_world, 0.0f, 1e30f};
        ++c.rays;
        const SurfaceHit hit = scene.Trace(r, true);
        if (!hit.valid) continue;
        Eigen::Vector3f one = Eigen::Vector3f::Zero();
        if (hit.is_virtual()) {
          ++n_virtual;
          one = tracer.Radiance(hit, d_world, 0, true, 0.0f, rng, &c);
        } else if (scene.IsLocal(hit.x_world)) {
          ++n_local;
          one = tracer.Delta(hit, d_world, rng, &c);
        }
        sum += one;
        const double l = Luminance(one);
        lum_sum += l;
        lum_sq += l * l;
      }
      if (n_virtual + n_local == 0) continue;
      out.added.at<cv::Vec3f>(v, u) = {sum.z() * inv_spp, sum.y() * inv_spp, sum.x() * inv_spp};
      if (params.spp > 1) {
        const double n = params.spp, mean = lum_sum / n;
        out.variance.at<float>(v, u) =
            static_cast<float>(std::max(0.0, (lum_sq - n * mean * mean) / (n - 1)) / n);
      }
      out.M.at<float>(v, u) = n_virtual * inv_spp;
      out.a.at<float>(v, u) = (n_virtual + n_local) * inv_spp;
    }
    traced += row_traced;
    paths += row_traced * static_cast<uint64_t>(params.spp);
    nrays += c.rays;
    nshadow += c.shadow_rays;
    spec += c.specular;
    div += c.divergent;
    q += c.queries;
    miss += c.missing;
    esc += c.escaped;
  });
  out.stats.pixels_traced = traced;
  out.stats.paths = paths;
  out.stats.rays = nrays + nshadow;
  out.stats.shadow_rays = nshadow;
  out.stats.specular_events = spec;
  out.stats.divergent_paths = div;
  out.stats.distant_queries = q;
  out.stats.missing_queries = miss;
  out.stats.escaped = esc;
  out.stats.ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace relume::render
