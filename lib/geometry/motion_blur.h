#pragma once
// Motion blur: a camera that moves while its shutter is open smears each pixel over the path the
// surface point behind it takes across the image, so a fast frame records texture averaged over
// several pixels. Learned at face value, such frames blur what the sharp ones taught; plain
// averaging suffers the same. MotionBlurWeigher estimates, per sample, the blur length
//   blur_px = |pi(camera_from_world_prev x) - pi(camera_from_world x)| * shutter_s / dt_s
// (pi: the pinhole projection; the camera's motion between the last frame and this one, scaled
// to the exposure, a backward difference of its velocity), and scales the sample's learning
// weight by
//   1 / (1 + (blur_px / half_weight_px)^2),
// (at least min_weight), so that where sharp and blurred frames saw one surface the sharp ones
// count most, while a surface only blurred frames saw is still learned (a weight rescales a
// model's samples relative to each other; it removes none).

#include <cstdint>
#include <optional>

#include <Eigen/Geometry>

#include "lib/core/camera_calibration.h"
#include "lib/core/surface_sample_set.h"

namespace relume::geometry {

struct MotionBlurParams {
  // The colour camera's exposure time; a frame that reports its own is weighed by that instead.
  // 0: no weighting. Off by default: a rendered sequence (room_a, room_c, the sim without
  // shutter_s) has no blur, and its weights would only cost time (room_a at 10 ms: the
  // ray-caster 1.6 ms and learning 1.2 ms a frame more, the estimate 35.10 against 35.07 dB).
  double shutter_s = 0;
  double half_weight_px = 2;  // the blur at which a sample counts half
  // The least a sample counts, however blurred (a point behind the last camera too). Chosen by
  // measurement with shutter_s 0.01: without a floor, room_a's fast frames (blur median 45 px,
  // though its renders have none) counted 1/500 of its slow ones and read 34.10 dB against
  // 35.07; 0.05: 35.10 dB, room_c 30.81 against 30.83; the blurred sim sequence (README) 33.02
  // dB against 33.12 without a floor and 32.16 unweighted; 0.1: 35.13 and 32.83 dB.
  double min_weight = 0.05;
  // A frame further than this after the last one: the motion between them says nothing of its
  // own (a gap in the log), and it is not weighed.
  double max_gap_s = 0.2;
};

// Throws core::ParamError naming the first unusable parameter.
void Validate(const MotionBlurParams& p);

// Blur length in pixels of a point seen by a pinhole camera that moved from
// world_from_camera_prev to world_from_camera in dt_s, exposed for shutter_s; +Inf where the
// point lies behind either camera.
double MotionBlurPx(const Eigen::Vector3d& x_world, const Eigen::Isometry3d& world_from_camera_prev,
                    const Eigen::Isometry3d& world_from_camera, const core::CameraIntrinsics& k,
                    double dt_s, double shutter_s);

class MotionBlurWeigher {
 public:
  explicit MotionBlurWeigher(const MotionBlurParams& p = {});

  // Scales set's weights (filling them with 1 first where it has none) by each unrejected
  // sample's blur weight, for the frame at stamp_ns seen from world_from_camera; exposure_s is
  // the frame's reported exposure (0: none, then shutter_s). Off (shutter_s 0), the first
  // frame, one after a gap or a stamp that does not advance, and one whose pose is not finite
  // are left as they are. Returns the frame's median blur over the weighed samples at every
  // 16th index (0 where none was weighed).
  double Weigh(const Eigen::Isometry3d& world_from_camera, int64_t stamp_ns,
               const core::CameraIntrinsics& k, double exposure_s, core::SurfaceSampleSet* set);

  const MotionBlurParams& params() const { return p_; }

 private:
  MotionBlurParams p_;
  std::optional<Eigen::Isometry3d> last_pose_;
  int64_t last_stamp_ns_ = 0;
};

}  // namespace relume::geometry
