#pragma once
// PoseStamped: where the camera was when the frame with the same stamp was taken.

#include <Eigen/Geometry>

#include "msgs/header.h"

namespace relume::msgs {

enum class TrackingStatus : uint8_t {
  kOk = 0,    // pose is usable
  kLost = 1,  // tracker lost this frame; downstream nodes skip it
  kUninitialized = 2,
};

const char* ToString(TrackingStatus status);

struct PoseStamped {
  static constexpr const char* kTypeName = "PoseStamped";
  Header header;  // frame_id: the world frame
  Eigen::Isometry3d world_from_camera = Eigen::Isometry3d::Identity();
  TrackingStatus status = TrackingStatus::kOk;
};

}  // namespace relume::msgs
