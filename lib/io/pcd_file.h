#pragma once
// PCD files (PCL's point-cloud format) of relume's points: learned models, mesh vertices and
// ray-cast samples, as pcl::PointXYZRGBNormal plus relume's own fields, written and read through
// PCL's own I/O, so that pcl_viewer and PCL-based tools open them.
//
// Fields: x y z (m, world), normal_x normal_y normal_z, rgb (8-bit sRGB of the clamped linear
// radiance, for viewers), curvature (0), and the exact values: radiance_r radiance_g radiance_b
// (linear, the field's units), bandwidth_m (0 where it has no meaning) and samples (how many
// observations the point carries; 0 where it has no meaning).

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace relume::io {

struct CloudPoint {
  Eigen::Vector3f position_m = Eigen::Vector3f::Zero();
  Eigen::Vector3f normal = Eigen::Vector3f::Zero();
  Eigen::Vector3f radiance_rgb = Eigen::Vector3f::Zero();  // linear
  float bandwidth_m = 0;
  float samples = 0;
};

// 8-bit sRGB code of a linear value clamped to [0, 1]: the colour a viewer shows.
Eigen::Matrix<uint8_t, 3, 1> DisplayRgb(const Eigen::Vector3f& radiance_rgb);

// Binary PCD. Throws std::runtime_error naming the file when it cannot be written, and
// std::invalid_argument naming the point when a position or normal is not finite.
void SavePcd(const std::string& path, const std::vector<CloudPoint>& points);

// Reads a PCD written by SavePcd (or any PCD with at least x y z). Fields it lacks read as 0.
// Throws std::runtime_error naming the file when PCL cannot read it.
std::vector<CloudPoint> LoadPcd(const std::string& path);

}  // namespace relume::io
