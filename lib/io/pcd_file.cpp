#include "lib/io/pcd_file.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#define PCL_NO_PRECOMPILE
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>
#include <pcl/register_point_struct.h>

#include "lib/core/camera_response.h"

namespace relume::io {

// pcl::PointXYZRGBNormal's layout and fields, and relume's after them: a reader that asks for
// PointXYZRGBNormal gets those and skips the rest.
struct EIGEN_ALIGN16 RelumePoint {
  PCL_ADD_POINT4D;
  PCL_ADD_NORMAL4D;
  union {
    struct {
      PCL_ADD_UNION_RGB;
      float curvature;
    };
    float data_c[4];
  };
  float radiance_r, radiance_g, radiance_b, bandwidth_m, samples;
  // Fields a file lacks keep these zeros.
  RelumePoint() { std::memset(static_cast<void*>(this), 0, sizeof(*this)); }
  PCL_MAKE_ALIGNED_OPERATOR_NEW
};

}  // namespace relume::io

POINT_CLOUD_REGISTER_POINT_STRUCT(
    relume::io::RelumePoint,
    (float, x, x)(float, y, y)(float, z, z)(float, normal_x, normal_x)(float, normal_y, normal_y)(
        float, normal_z, normal_z)(float, rgb, rgb)(float, curvature, curvature)(
        float, radiance_r, radiance_r)(float, radiance_g, radiance_g)(
        float, radiance_b, radiance_b)(float, bandwidth_m, bandwidth_m)(float, samples, samples))

namespace relume::io {

Eigen::Matrix<uint8_t, 3, 1> DisplayRgb(const Eigen::Vector3f& radiance_rgb) {
  Eigen::Matrix<uint8_t, 3, 1> c;
  for (int i = 0; i < 3; ++i) {
    const float v = std::isfinite(radiance_rgb[i]) ? std::clamp(radiance_rgb[i], 0.0f, 1.0f) : 0;
    c[i] = static_cast<uint8_t>(std::lround(255.0 * core::SrgbEncode(v)));
  }
  return c;
}

void SavePcd(const std::string& path, const std::vector<CloudPoint>& points) {
  pcl::PointCloud<RelumePoint> cloud;
  cloud.reserve(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    const CloudPoint& p = points[i];
    if (!p.position_m.allFinite() || !p.normal.allFinite()) {
      throw std::invalid_argument("pcd " + path + ": point " + std::to_string(i) +
                                  " has a non-finite position or normal");
    }
    RelumePoint q;
    q.x = p.position_m.x(), q.y = p.position_m.y(), q.z = p.position_m.z();
    q.normal_x = p.normal.x(), q.normal_y = p.normal.y(), q.normal_z = p.normal.z();
    const auto c = DisplayRgb(p.radiance_rgb);
    q.r = c[0], q.g = c[1], q.b = c[2], q.a = 255;
    q.curvature = 0;
    q.radiance_r = p.radiance_rgb.x(), q.radiance_g = p.radiance_rgb.y();
    q.radiance_b = p.radiance_rgb.z();
    q.bandwidth_m = p.bandwidth_m;
    q.samples = p.samples;
    cloud.push_back(q);
  }
  cloud.width = static_cast<uint32_t>(cloud.size());
  cloud.height = 1;
  if (cloud.empty()) {
    // PCL refuses to write an empty cloud; an empty file with a header is still a valid PCD.
    pcl::PCDWriter w;
    const std::string header = w.generateHeader(cloud, 0);
    std::FILE* f = std::fopen(path.c_str(), "w");
    if (!f || std::fputs((header + "DATA ascii\n").c_str(), f) < 0) {
      if (f) std::fclose(f);
      throw std::runtime_error("pcd " + path + ": cannot write the file");
    }
    std::fclose(f);
    return;
  }
  int rc = -1;
  try {
    rc = pcl::io::savePCDFileBinary(path, cloud);
  } catch (const std::exception& e) {  // pcl::IOException, which names no file
    throw std::runtime_error("pcd " + path + ": cannot write the file (" + e.what() + ")");
  }
  if (rc != 0) throw std::runtime_error("pcd " + path + ": cannot write the file");
}

std::vector<CloudPoint> LoadPcd(const std::string& path) {
  pcl::PointCloud<RelumePoint> cloud;
  int rc = -1;
  try {
    rc = pcl::io::loadPCDFile(path, cloud);
  } catch (const std::exception& e) {
    throw std::runtime_error("pcd " + path + ": PCL cannot read it (" + e.what() + ")");
  }
  if (rc != 0) throw std::runtime_error("pcd " + path + ": PCL cannot read it");
  std::vector<CloudPoint> out(cloud.size());
  for (size_t i = 0; i < cloud.size(); ++i) {
    const RelumePoint& q = cloud[i];
    out[i].position_m = {q.x, q.y, q.z};
    out[i].normal = {q.normal_x, q.normal_y, q.normal_z};
    out[i].radiance_rgb = {q.radiance_r, q.radiance_g, q.radiance_b};
    out[i].bandwidth_m = q.bandwidth_m;
    out[i].samples = q.samples;
  }
  return out;
}

}  // namespace relume::io
