#pragma once
// TsdfFusion: a triangle mesh of the room from RGB-D frames with poses, for a user who has no
// prior mesh. Each frame is integrated into Open3D's ScalableTSDFVolume (a truncated signed
// distance per voxel, in 16^3-voxel blocks allocated where depth readings fall; Curless and
// Levoy 1996), and marching cubes extracts the zero crossing.
//
// Memory is checked before Open3D allocates anything: each frame's blocks are found the way the
// volume finds them (every depth_stride-th reading, every block within sdf_trunc of it), and a
// frame that would take the volume past max_memory_mb is refused with a FusionError, leaving
// what was already integrated intact. EstimateBlocks does the same for a whole scan up front.
//
// Distorted images are undistorted first (depth by nearest neighbour, so that no reading is
// blended across an edge); Open3D's projection is a plain pinhole.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <unordered_set>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "lib/core/camera_calibration.h"
#include "lib/core/triangle_mesh.h"

namespace relume::geometry {

struct TsdfFusionParams {
  double voxel_m = 0.01;          // voxel edge
  double sdf_trunc_voxels = 4.0;  // truncation distance, in voxels
  double depth_max_m = 4.0;       // readings beyond are left out (noise grows with z^2)
  int depth_stride = 4;           // readings used to find the blocks a frame touches (Open3D's)
  // The volume's limit; 0 = the memory this machine has available when fusion starts.
  double max_memory_mb = 0;
};

// Throws core::ParamError naming the first parameter it cannot work with.
void Validate(const TsdfFusionParams& params);

// A scan that cannot be fused: no depth, no pose, or more memory than allowed.
class FusionError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Bytes one block of the volume holds (16^3 voxels of Open3D's TSDFVoxel, plus its map entry).
double TsdfBlockBytes();
// The memory this machine has available now (MemAvailable), in MB; 0 if unknown.
double AvailableMemoryMb();

// The block keys a frame's depth touches, as ScalableTSDFVolume::Integrate computes them.
class BlockSet {
 public:
  explicit BlockSet(const TsdfFusionParams& params);
  // Adds the frame's blocks; returns how many were new. A frame with no usable reading adds none.
  size_t Add(const cv::Mat& depth_raw, const core::CameraCalibration& calibration,
             const Eigen::Isometry3d& world_from_camera);
  size_t size() const { return keys_.size(); }
  double MemoryMb() const { return static_cast<double>(size()) * TsdfBlockBytes() / 1e6; }

 private:
  friend class TsdfFusion;
  TsdfFusionParams params_;
  std::unordered_set<uint64_t> keys_;
};

class TsdfFusion {
 public:
  // Throws core::ParamError for parameters it cannot work with.
  explicit TsdfFusion(const TsdfFusionParams& params);
  ~TsdfFusion();
  TsdfFusion(const TsdfFusion&) = delete;
  TsdfFusion& operator=(const TsdfFusion&) = delete;

  // Integrates one frame. Returns false, changing nothing, when the frame has no depth reading
  // within depth_max_m. Throws FusionError, changing nothing, when the frame would take the
  // volume past the memory limit; std::invalid_argument for images that do not match the
  // calibration or a non-finite pose.
  bool Integrate(const cv::Mat& color_bgr8, const cv::Mat& depth_raw,
                 const core::CameraCalibration& calibration,
                 const Eigen::Isometry3d& world_from_camera);

  // Marching cubes over the volume; vertex colours are linear RGB (through the calibration's
  // response). Empty before the first integrated frame.
  core::TriangleMesh ExtractMesh() const;

  size_t frames() const { return frames_; }
  size_t blocks() const { return blocks_.size(); }
  // The blocks Open3D's volume holds (what blocks() accounts for).
  size_t volume_blocks() const;
  double MemoryMb() const { return blocks_.MemoryMb(); }
  double limit_mb() const { return limit_mb_; }
  const TsdfFusionParams& params() const { return params_; }

 private:
  struct Volume;
  TsdfFusionParams params_;
  double limit_mb_ = 0;
  BlockSet blocks_;
  std::unique_ptr<Volume> volume_;
  core::CameraResponse response_ = core::CameraResponse::Srgb();
  size_t frames_ = 0;
};

}  // namespace relume::geometry
