#include "lib/geometry/tsdf_fusion.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>

#include <open3d/camera/PinholeCameraIntrinsic.h>
#include <open3d/geometry/Image.h>
#include <open3d/geometry/RGBDImage.h>
#include <open3d/geometry/TriangleMesh.h>
#include <open3d/pipelines/integration/ScalableTSDFVolume.h>
#include <open3d/pipelines/integration/UniformTSDFVolume.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "lib/core/param_error.h"

namespace relume::geometry {
namespace {

namespace o3i = open3d::pipelines::integration;

constexpr int kBlockResolution = 16;  // voxels per block edge (Open3D's default)

bool HasDistortion(const core::CameraIntrinsics& k) {
  for (double d : k.distortion) {
    if (d != 0) return true;
  }
  return false;
}

void CheckImages(const cv::Mat& depth_raw, const core::CameraIntrinsics& k) {
  if (depth_raw.type() != CV_16UC1 || depth_raw.cols != k.width || depth_raw.rows != k.height) {
    std::ostringstream s;
    s << "tsdf fusion: depth must be CV_16UC1 of " << k.width << "x" << k.height << ", got "
      << depth_raw.cols << "x" << depth_raw.rows << " of type " << depth_raw.type();
    throw std::invalid_argument(s.str());
  }
}

// Depth in metres on a pinhole grid (undistorted when the calibration says so); readings beyond
// depth_max_m are 0, as Open3D's depth_trunc makes them.
cv::Mat DepthMetres(const cv::Mat& depth_raw, const core::CameraCalibration& c,
                    double depth_max_m) {
  CheckImages(depth_raw, c.intrinsics);
  cv::Mat raw = depth_raw;
  if (HasDistortion(c.intrinsics)) {
    const auto& k = c.intrinsics;
    const cv::Matx33d K(k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1);
    cv::Mat map1, map2;
    cv::initUndistortRectifyMap(K, k.distortion, cv::Matx33d::eye(), K, depth_raw.size(), CV_32FC1,
                                map1, map2);
    cv::remap(depth_raw, raw, map1, map2, cv::INTER_NEAREST);  // no blending across an edge
  }
  cv::Mat metres;
  raw.convertTo(metres, CV_32F, 1.0 / c.depth_scale);
  metres.setTo(0, metres > depth_max_m);
  return metres;
}

uint64_t PackKey(int64_t x, int64_t y, int64_t z) {
  constexpr int64_t kBias = int64_t{1} << 20;  // 21 bits per axis: +-1M blocks
  auto part = [](int64_t v) { return static_cast<uint64_t>((v + kBias) & ((kBias << 1) - 1)); };
  return part(x) << 42 | part(y) << 21 | part(z);
}

// The blocks ScalableTSDFVolume::Integrate opens for this depth: every block within sdf_trunc
// (per axis) of every stride-th reading.
size_t AddBlocks(const cv::Mat& metres, const core::CameraIntrinsics& k,
                 const Eigen::Isometry3d& world_from_camera, const TsdfFusionParams& p,
                 std::unordered_set<uint64_t>* keys) {
  const double trunc = p.sdf_trunc_voxels * p.voxel_m;
  const double block = p.voxel_m * kBlockResolution;
  const size_t before = keys->size();
  for (int v = 0; v < metres.rows; v += p.depth_stride) {
    const float* row = metres.ptr<float>(v);
    for (int u = 0; u < metres.cols; u += p.depth_stride) {
      const double z = row[u];
      if (!(z > 0)) continue;
      const Eigen::Vector3d pc((u - k.cx) * z / k.fx, (v - k.cy) * z / k.fy, z);
      const Eigen::Vector3d pw = world_from_camera * pc;
      const Eigen::Vector3d lo = ((pw.array() - trunc) / block).floor();
      const Eigen::Vector3d hi = ((pw.array() + trunc) / block).floor();
      for (auto x = static_cast<int64_t>(lo.x()); x <= static_cast<int64_t>(hi.x()); ++x) {
        for (auto y = static_cast<int64_t>(lo.y()); y <= static_cast<int64_t>(hi.y()); ++y) {
          for (auto zz = static_cast<int64_t>(lo.z()); zz <= static_cast<int64_t>(hi.z()); ++zz) {
            keys->insert(PackKey(x, y, zz));
          }
        }
      }
    }
  }
  return keys->size() - before;
}

void CheckPose(const Eigen::Isometry3d& world_from_camera) {
  if (!world_from_camera.matrix().allFinite()) {
    throw std::invalid_argument("tsdf fusion: the pose is not finite");
  }
}

}  // namespace

void Validate(const TsdfFusionParams& p) {
  auto need = [](bool ok, const char* name, const char* what) {
    if (!ok) throw core::ParamError(name, what);
  };
  need(p.voxel_m > 0 && std::isfinite(p.voxel_m), "voxel_m", "must be finite and > 0");
  need(p.sdf_trunc_voxels >= 1 && std::isfinite(p.sdf_trunc_voxels), "sdf_trunc_voxels",
       "must be finite and >= 1");
  need(p.depth_max_m > 0 && std::isfinite(p.depth_max_m), "depth_max_m", "must be finite and > 0");
  need(p.depth_stride >= 1, "depth_stride", "must be >= 1");
  need(p.max_memory_mb >= 0 && std::isfinite(p.max_memory_mb), "max_memory_mb",
       "must be finite and >= 0 (0 = what the machine has available)");
  // The block keys hold 21 bits per axis.
  need(p.depth_max_m / (p.voxel_m * kBlockResolution) < (1 << 19), "voxel_m",
       "is too small for depth_max_m (more than 2^19 blocks along one axis)");
}

double TsdfBlockBytes() {
  // The voxels, the unit's volume object and its hash-map node.
  return static_cast<double>(kBlockResolution * kBlockResolution * kBlockResolution *
                                 sizeof(open3d::geometry::TSDFVoxel) +
                             sizeof(o3i::UniformTSDFVolume) + 64);
}

double AvailableMemoryMb() {
  std::ifstream in("/proc/meminfo");
  std::string key;
  double kb = 0;
  std::string unit;
  while (in >> key >> kb >> unit) {
    if (key == "MemAvailable:") return kb / 1024.0 * 1.048576;
  }
  return 0;
}

BlockSet::BlockSet(const TsdfFusionParams& params) : params_(params) {
  Validate(params_);
}

size_t BlockSet::Add(const cv::Mat& depth_raw, const core::CameraCalibration& calibration,
                     const Eigen::Isometry3d& world_from_camera) {
  CheckPose(world_from_camera);
  const cv::Mat metres = DepthMetres(depth_raw, calibration, params_.depth_max_m);
  return AddBlocks(metres, calibration.intrinsics, world_from_camera, params_, &keys_);
}

struct TsdfFusion::Volume {
  explicit Volume(const TsdfFusionParams& p)
      : tsdf(p.voxel_m, p.sdf_trunc_voxels * p.voxel_m, o3i::TSDFVolumeColorType::RGB8,
             kBlockResolution, p.depth_stride) {}
  o3i::ScalableTSDFVolume tsdf;
};

TsdfFusion::TsdfFusion(const TsdfFusionParams& params) : params_(params), blocks_(params) {
  limit_mb_ = params_.max_memory_mb > 0 ? params_.max_memory_mb : AvailableMemoryMb();
}

TsdfFusion::~TsdfFusion() = default;

bool TsdfFusion::Integrate(const cv::Mat& color_bgr8, const cv::Mat& depth_raw,
                           const core::CameraCalibration& calibration,
                           const Eigen::Isometry3d& world_from_camera) {
  CheckPose(world_from_camera);
  const auto& k = calibration.intrinsics;
  if (color_bgr8.type() != CV_8UC3 || color_bgr8.cols != k.width || color_bgr8.rows != k.height) {
    std::ostringstream s;
    s << "tsdf fusion: colour must be CV_8UC3 of " << k.width << "x" << k.height << ", got "
      << color_bgr8.cols << "x" << color_bgr8.rows << " of type " << color_bgr8.type();
    throw std::invalid_argument(s.str());
  }
  const cv::Mat metres = DepthMetres(depth_raw, calibration, params_.depth_max_m);
  if (cv::countNonZero(metres) == 0) return false;
  std::unordered_set<uint64_t> fresh;
  AddBlocks(metres, k, world_from_camera, params_, &fresh);
  size_t added = 0;
  for (uint64_t key : fresh) added += blocks_.keys_.count(key) == 0;
  const double need_mb = static_cast<double>(blocks_.size() + added) * TsdfBlockBytes() / 1e6;
  if (limit_mb_ > 0 && need_mb > limit_mb_) {
    std::ostringstream s;
    s << "tsdf fusion: voxel_m=" << params_.voxel_m << " needs " << need_mb << " MB for "
      << blocks_.size() + added << " blocks of " << kBlockResolution << "^3 voxels by this frame, "
      << "over the limit of " << limit_mb_ << " MB"
      << (params_.max_memory_mb > 0 ? " (max_memory_mb)" : " (the memory this machine has)")
      << "; use a larger voxel_m";
    throw FusionError(s.str());
  }
  if (!volume_) volume_ = std::make_unique<Volume>(params_);
  response_ = calibration.response;
  cv::Mat rgb;
  cv::Mat color = color_bgr8;
  if (HasDistortion(k)) {
    const cv::Matx33d K(k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1);
    cv::undistort(color_bgr8, color, K, k.distortion, K);
  }
  cv::cvtColor(color, rgb, cv::COLOR_BGR2RGB);
  open3d::geometry::RGBDImage image;
  image.color_.Prepare(k.width, k.height, 3, 1);
  image.depth_.Prepare(k.width, k.height, 1, 4);
  for (int v = 0; v < k.height; ++v) {
    std::memcpy(image.color_.data_.data() + static_cast<size_t>(v) * k.width * 3, rgb.ptr(v),
                static_cast<size_t>(k.width) * 3);
    std::memcpy(image.depth_.data_.data() + static_cast<size_t>(v) * k.width * 4, metres.ptr(v),
                static_cast<size_t>(k.width) * 4);
  }
  const open3d::camera::PinholeCameraIntrinsic intrinsic(k.width, k.height, k.fx, k.fy, k.cx, k.cy);
  volume_->tsdf.Integrate(image, intrinsic, world_from_camera.inverse().matrix());
  blocks_.keys_.insert(fresh.begin(), fresh.end());
  ++frames_;
  return true;
}

size_t TsdfFusion::volume_blocks() const {
  return volume_ ? volume_->tsdf.volume_units_.size() : 0;
}

core::TriangleMesh TsdfFusion::ExtractMesh() const {
  core::TriangleMesh out;
  out.source = "tsdf fusion";
  if (!volume_) return out;
  const auto mesh = volume_->tsdf.ExtractTriangleMesh();
  out.vertices.reserve(mesh->vertices_.size());
  for (const auto& v : mesh->vertices_) out.vertices.push_back(v.cast<float>());
  out.triangles.reserve(mesh->triangles_.size());
  for (const auto& t : mesh->triangles_) out.triangles.push_back(t);
  if (mesh->vertex_colors_.size() == mesh->vertices_.size()) {
    out.vertex_colors.reserve(mesh->vertex_colors_.size());
    for (const auto& c : mesh->vertex_colors_) {
      Eigen::Vector3f lin;
      for (int i = 0; i < 3; ++i) {
        const double code = std::clamp(c[i] * 255.0, 0.0, 255.0);
        lin[i] = response_.ToLinear(static_cast<uint8_t>(std::lround(code)));
      }
      out.vertex_colors.push_back(lin);
    }
  }
  return out;
}

}  // namespace relume::geometry
