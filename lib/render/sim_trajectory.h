#pragma once
// The sim camera's image and trajectory. The trajectory has two phases: first `learn_frames` frames
// circle the room's centre looking outwards, up and down (walls, ceiling, lamp, floor), then the
// rest circle it looking inwards, at the point where a demo places its virtual objects. The sim
// camera and the simulated datasets' held-out views (relume simulate) both take their image and
// poses from here.

#include <cstdint>

#include <Eigen/Geometry>

namespace relume::render {

// The sim camera's image: a pinhole with its principal point at the centre.
struct SimImage {
  int width = 320, height = 240;
  double focal_px = 260;
};

struct SimTrajectory {
  int64_t frames = 60, learn_frames = 30;
  double orbit_radius_m = 0.9, inner_radius_m = 1.5, height_m = 1.4;
  Eigen::Vector3d target_m = Eigen::Vector3d(0, 0, 0.8);
  // A hand-held camera's pace is uneven: with pace_swing s the camera's speed along each phase
  // swings between 1 - s and 1 + s times its mean, about once every pace_period_frames (a whole
  // number of swings a phase, so that each phase still starts and ends where it does). 0: even.
  double pace_swing = 0;
  double pace_period_frames = 30;

  // world_from_camera of frame i; between frames for a fractional i.
  Eigen::Isometry3d PoseAt(double i) const;
};

}  // namespace relume::render
