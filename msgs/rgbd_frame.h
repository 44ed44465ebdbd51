#pragma once
// RgbdFrame: one colour image and its depth map, as the sensor encoded them. The depth is
// registered to colour unless the calibration has a depth_camera; its users then take it through
// geometry::DepthRegistrar.
// The colour stays in camera code values; linear radiance is made in one place only,
// io::ColorLinearizer, from the calibration carried here.

#include <cstdint>
#include <memory>
#include <optional>

#include <opencv2/core.hpp>

#include "lib/core/camera_calibration.h"
#include "msgs/header.h"

namespace relume::msgs {

struct RgbdFrame {
  static constexpr const char* kTypeName = "RgbdFrame";
  Header header;  // frame_id: the camera
  // CV_8UC3, BGR (OpenCV order), camera code values.
  cv::Mat color_bgr8;
  // CV_16UC1 raw depth along the optical axis; metres = raw / calibration->depth_scale.
  // 0 means no reading. May be empty when the source has no depth.
  cv::Mat depth_raw;
  // Shared by every frame of a stream: intrinsics, response, exposure, depth scale.
  std::shared_ptr<const core::CameraCalibration> calibration;
  // The exposure time the sensor reported for this frame (a V4L2 control); 0 = not known.
  double exposure_s = 0;
  // When the depth was taken, where the source knows it apart from the colour's (a log's own
  // depth stamps, a sensor that does not synchronise its streams); empty: with the colour.
  std::optional<int64_t> depth_stamp_ns;
};

}  // namespace relume::msgs
