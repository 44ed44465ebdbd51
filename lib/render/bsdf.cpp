#include "lib/render/bsdf.h"

#include <algorithm>
#include <cmath>

namespace relume::render {
namespace {

constexpr float kPi = static_cast<float>(M_PI);

float Alpha(const core::Material& m) {
  return std::max(m.roughness * m.roughness, 1e-3f);
}

// Probability of taking the GGX branch: all of it for a metal, some of it for a dielectric.
float SpecularProbability(const core::Material& m) {
  return m.metallic + (1.0f - m.metallic) * 0.5f;
}

Eigen::Vector3f F0(const core::Material& m) {
  return Eigen::Vector3f::Constant(0.04f) * (1.0f - m.metallic) + m.albedo * m.metallic;
}

Eigen::Vector3f Schlick(const Eigen::Vector3f& f0, float cos_theta) {
  const float k = std::pow(std::clamp(1.0f - cos_theta, 0.0f, 1.0f), 5.0f);
  return f0 + (Eigen::Vector3f::Ones() - f0) * k;
}

// Heitz 2018, "Sampling the GGX Distribution of Visible Normals".
Eigen::Vector3f SampleVisibleNormal(const Eigen::Vector3f& wo, float alpha, float u1, float u2) {
  const Eigen::Vector3f vh = Eigen::Vector3f(alpha * wo.x(), alpha * wo.y(), wo.z()).normalized();
  const float lensq = vh.x() * vh.x() + vh.y() * vh.y();
  const Eigen::Vector3f T1 =
      lensq > 0 ? Eigen::Vector3f(-vh.y(), vh.x(), 0) / std::sqrt(lensq) : Eigen::Vector3f(1, 0, 0);
  const Eigen::Vector3f T2 = vh.cross(T1);
  const float r = std::sqrt(u1);
  const float phi = 2.0f * kPi * u2;
  const float t1 = r * std::cos(phi);
  float t2 = r * std::sin(phi);
  const float s = 0.5f * (1.0f + vh.z());
  t2 = (1.0f - s) * std::sqrt(std::max(0.0f, 1.0f - t1 * t1)) + s * t2;
  const Eigen::Vector3f nh =
      t1 * T1 + t2 * T2 + std::sqrt(std::max(0.0f, 1.0f - t1 * t1 - t2 * t2)) * vh;
  return Eigen::Vector3f(alpha * nh.x(), alpha * nh.y(), std::max(1e-6f, nh.z())).normalized();
}

float SpecularPdf(const Eigen::Vector3f& wo, const Eigen::Vector3f& wi, float alpha) {
  const Eigen::Vector3f h = (wo + wi).normalized();
  const float g1 = 1.0f / (1.0f + GgxLambda(wo, alpha));
  const float dv = g1 * std::max(0.0f, wo.dot(h)) * GgxD(h, alpha) / wo.z();
  return dv / (4.0f * std::max(1e-8f, wo.dot(h)));
}

}  // namespace

float GgxD(const Eigen::Vector3f& h, float alpha) {
  if (h.z() <= 0) return 0.0f;
  const float a2 = alpha * alpha;
  const float c2 = h.z() * h.z();
  const float d = c2 * (a2 - 1.0f) + 1.0f;
  return a2 / (kPi * d * d);
}

float GgxLambda(const Eigen::Vector3f& w, float alpha) {
  const float c2 = w.z() * w.z();
  if (c2 <= 0) return 1e30f;
  const float t2 = std::max(0.0f, 1.0f - c2) / c2;
  return 0.5f * (std::sqrt(1.0f + alpha * alpha * t2) - 1.0f);
}

Eigen::Vector3f EvalBsdf(const core::Material& m, const Eigen::Vector3f& wo,
                         const Eigen::Vector3f& wi) {
  if (wo.z() <= 0 || wi.z() <= 0) return Eigen::Vector3f::Zero();
  switch (m.type) {
    case core::MaterialType::kDiffuse:
      return m.albedo / kPi;
    case core::MaterialType::kMirror:
      return Eigen::Vector3f::Zero();
    case core::MaterialType::kGlossy:
      break;
  }
  const float alpha = Alpha(m);
  const Eigen::Vector3f h = (wo + wi).normalized();
  const float G = 1.0f / (1.0f + GgxLambda(wo, alpha) + GgxLambda(wi, alpha));
  const Eigen::Vector3f F = Schlick(F0(m), wi.dot(h));
  const Eigen::Vector3f spec = F * (GgxD(h, alpha) * G / (4.0f * wo.z() * wi.z()));
  // The diffuse base gets what the coat does not reflect at this view: energy stays bounded.
  const Eigen::Vector3f transmitted = Eigen::Vector3f::Ones() - Schlick(F0(m), wo.z());
  return spec + m.albedo.cwiseProduct(transmitted) * ((1.0f - m.metallic) / kPi);
}

float PdfBsdf(const core::Material& m, const Eigen::Vector3f& wo, const Eigen::Vector3f& wi) {
  if (wo.z() <= 0 || wi.z() <= 0) return 0.0f;
  switch (m.type) {
    case core::MaterialType::kDiffuse:
      return wi.z() / kPi;
    case core::MaterialType::kMirror:
      return 0.0f;
    case core::MaterialType::kGlossy:
      break;
  }
  const float ps = SpecularProbability(m);
  return ps * SpecularPdf(wo, wi, Alpha(m)) + (1.0f - ps) * wi.z() / kPi;
}

bool SampleBsdf(const core::Material& m, const Eigen::Vector3f& wo, const Eigen::Vector3f& u,
                BsdfSample* out) {
  if (wo.z() <= 0) return false;
  switch (m.type) {
    case core::MaterialType::kDiffuse: {
      const float r = std::sqrt(u.y());
      const float phi = 2.0f * kPi * u.z();
      out->wi = Eigen::Vector3f(r * std::cos(phi), r * std::sin(phi),
                                std::sqrt(std::max(0.0f, 1.0f - u.y())));
      if (out->wi.z() <= 0) return false;
      out->pdf = out->wi.z() / kPi;
      out->weight = m.albedo;  // (albedo / pi) cos / (cos / pi)
      out->specular = false;
      return true;
    }
    case core::MaterialType::kMirror:
      out->wi = Eigen::Vector3f(-wo.x(), -wo.y(), wo.z());
      out->pdf = 0.0f;
      out->weight = m.albedo;
      out->specular = true;
      return true;
    case core::MaterialType::kGlossy:
      break;
  }
  const float alpha = Alpha(m);
  const float ps = SpecularProbability(m);
  if (u.x() < ps) {
    const Eigen::Vector3f h = SampleVisibleNormal(wo, alpha, u.y(), u.z());
    out->wi = 2.0f * wo.dot(h) * h - wo;
    out->specular = true;
  } else {
    const float r = std::sqrt(u.y());
    const float phi = 2.0f * kPi * u.z();
    out->wi = Eigen::Vector3f(r * std::cos(phi), r * std::sin(phi),
                              std::sqrt(std::max(0.0f, 1.0f - u.y())));
    out->specular = false;
  }
  if (out->wi.z() <= 0) return false;
  out->pdf = PdfBsdf(m, wo, out->wi);
  if (!(out->pdf > 0)) return false;
  out->weight = EvalBsdf(m, wo, out->wi) * (out->wi.z() / out->pdf);
  return out->weight.allFinite();
}

}  // namespace relume::render
