#pragma once
// A small camera simulator for the embedded default scene: renders what an RGB-D camera would
// record of a triangle mesh lit by one point lamp, with hard shadows traced through Embree, a
// procedural checker albedo on horizontal surfaces and a constant ambient term. Direct light only:
// it stands in for a camera, not for the path tracer of the AR renderer. Colour leaves it as a
// camera would write it: linear radiance times exposure, sRGB-encoded, clipped at 255 (the lamp's
// hot spots saturate); depth as 16-bit raw at the calibration's scale.

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "lib/geometry/embree_scene.h"
#include "lib/geometry/pixel_rays.h"
#include "lib/io/camera_calibration.h"

namespace relume::render {

struct PointLamp {
  Eigen::Vector3f position_world = Eigen::Vector3f(0.3f, -0.4f, 2.4f);
  Eigen::Vector3f intensity =
      Eigen::Vector3f(3.0f, 2.8f, 2.5f);  // W/sr-like units: L = rho/pi I cos / d^2
  Eigen::Vector3f ambient = Eigen::Vector3f(0.04f, 0.045f, 0.05f);
};

struct SimFrame {
  cv::Mat color_bgr8;
  cv::Mat depth_raw;
};

// Linear outgoing radiance at a surface point under the lamp (before exposure): the closed form
// the learner should recover.
Eigen::Vector3f SimRadiance(const geometry::EmbreeScene& scene, const PointLamp& lamp,
                            const Eigen::Vector3f& x, const Eigen::Vector3f& n);

SimFrame RenderSimFrame(const geometry::EmbreeScene& scene, const geometry::PixelRayTable& rays,
                        const io::CameraCalibration& calibration, const PointLamp& lamp,
                        const Eigen::Isometry3d& world_from_camera);

}  // namespace relume::render
