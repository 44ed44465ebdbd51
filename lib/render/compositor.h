#pragma once
// Differential compositing (method.md section 4, Debevec 1998):
//   I_F = M * I_{R+V} + (1 - M) * (I_B + a * (I_{R+V} - I_R)) = added + (1 - M) * I_B,
// in linear space, clamped at 0, then through the camera response again.

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "lib/io/color_linearizer.h"
#include "lib/render/differential_renderer.h"

namespace relume::render {

// Linear BGR (CV_32FC3) in, linear BGR out.
cv::Mat CompositeLinear(const cv::Mat& background_linear_bgr, const cv::Mat& added,
                        const cv::Mat& M);

// The camera frame I_B (CV_8UC3 codes) with the objects composited in, encoded as the camera
// would. Pixels the objects do not touch (M = 0 and a = 0) keep their codes bit for bit. `added`
// is in the field's units and the frame at gain_rgb (RGB) times them: a camera under auto
// exposure records each frame at its own gain, which the added light must share.
cv::Mat CompositeBgr8(const cv::Mat& background_bgr8, const cv::Mat& added, const cv::Mat& M,
                      const cv::Mat& a, const io::ColorLinearizer& linearizer,
                      const Eigen::Vector3f& gain_rgb = Eigen::Vector3f::Ones());

}  // namespace relume::render
