#pragma once
// Relocalizer: a global search for the camera pose in a known room, for when tracking is lost
// and nothing (no prior, no nearby last pose) says where the camera went, as after a cut.
//
// Candidate poses are a grid over the room's free space (positions at least min_clearance_m
// from every surface, inside the mesh's bounds) times a set of viewing directions about the
// world's up axis. For each candidate, the mesh is ray-cast at a small resolution and compared
// with the measured depth, block-averaged to the same size (truncated mean absolute difference).
// The best `keep` candidates are returned, best first, as starting guesses for ICP.

#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "lib/core/camera_calibration.h"
#include "lib/geometry/embree_scene.h"
#include "lib/geometry/mesh_icp.h"
#include "lib/geometry/pixel_rays.h"

namespace relume::geometry {

struct RelocalizerParams {
  double position_step_m = 0.5;
  double min_clearance_m = 0.25;
  int yaw_steps = 16;
  std::vector<double> pitch_deg = {-70, -40, -15, 15, 40, 70};
  int width = 32, height = 24;  // comparison resolution
  double truncation_m = 0.5;    // per-pixel error cap
  int keep = 8;
  Eigen::Vector3d world_up = Eigen::Vector3d::UnitZ();
};

struct RelocalizationCandidate {
  Eigen::Isometry3d world_from_camera;
  double score;  // mean truncated |depth difference|, metres (lower is better)
};

class Relocalizer {
 public:
  Relocalizer(const EmbreeScene& scene, const core::CameraIntrinsics& intrinsics,
              RelocalizerParams params = {});
  std::vector<RelocalizationCandidate> Search(const cv::Mat& depth_raw, double depth_scale) const;
  size_t poses() const { return positions_.size() * rotations_.size(); }

 private:
  const EmbreeScene& scene_;
  RelocalizerParams params_;
  std::vector<Eigen::Vector3d> positions_;
  std::vector<Eigen::Matrix3d> rotations_;        // world_from_camera
  std::vector<Eigen::Vector3f> dirs_;             // camera-frame ray per comparison pixel, z = 1
  std::vector<cv::Point2i> block_lo_, block_hi_;  // pixel block of each comparison pixel
};

enum class RelocalizationOutcome { kFound, kNoFit, kAmbiguous };

// Search, then ICP from each candidate; the best fit that passes the loss test (and is not
// degenerate) wins, unless a second, distinct pose (0.3 m or 20 degrees away) fits nearly as
// well (inlier ratio within 0.03): in a symmetric room such a view does not say where it is.
RelocalizationOutcome Relocalize(const Relocalizer& relocalizer, const EmbreeScene& scene,
                                 const PixelRayTable& rays, const cv::Mat& depth_raw,
                                 double depth_scale, const IcpParams& icp, IcpResult* result);

}  // namespace relume::geometry
