#pragma once
// Camera calibration files: OpenCV FileStorage YAML.
//
//   image_width: 640                     # px, > 0
//   image_height: 480                    # px, > 0
//   camera_matrix: !!opencv-matrix       # 3x3 [fx 0 cx; 0 fy cy; 0 0 1], pixel centres at integers
//   distortion_coefficients: !!opencv-matrix   # 0, 4, 5, 8, 12 or 14 coefficients (OpenCV order)
//   depth_scale: 5000.0                  # raw depth units per metre, > 0 (default 5000)
//   color_response: "srgb"               # "srgb", "linear", "gamma 2.2", or 256 numbers
//   exposure: 1.0                        # > 0 (default 1)
//   color_from_depth: !!opencv-matrix    # optional 4x4 rigid transform, metres: depth is not
//                                        # registered to colour; the depth camera's points in
//                                        # the colour camera's frame
//   depth_camera_matrix: !!opencv-matrix # 3x3, required with color_from_depth (the depth
//                                        # images have the colour images' size)
//   depth_distortion_coefficients: ...   # optional, as distortion_coefficients
//   tracked_from_color: !!opencv-matrix  # optional 4x4 rigid transform, metres: the logged poses
//                                        # are another frame's (a depth camera, a body); the
//                                        # colour camera's pose within it (relume calibrate-rig)
//
// Every field is validated; an error names the file and the field.

#include <stdexcept>
#include <string>

#include "lib/core/camera_calibration.h"

namespace relume::io {

class CalibrationError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

core::CameraCalibration LoadCalibration(const std::string& path);
void SaveCalibration(const core::CameraCalibration& calibration, const std::string& path);

// A pinhole guess for an uncalibrated camera: centred principal point, the given horizontal
// field of view, no distortion, sRGB response. Good enough to record; calibrate before learning.
core::CameraCalibration NominalCalibration(int width, int height, double horizontal_fov_deg,
                                           double depth_scale);

// The calibration file if one is named, else the nominal guess; either way it must match the
// stream's size. Throws CalibrationError naming the file.
core::CameraCalibration CalibrationForStream(const std::string& path, int width, int height,
                                             double depth_scale);

}  // namespace relume::io
