#pragma once
// Denoising of the differential image (method.md section 4): temporal reprojection of the
// history with depth and normal validity tests (as in SVGF, Schied et al. 2017), then an
// edge-avoiding a-trous wavelet filter (Dammertz et al. 2010): a 5x5 B3-spline kernel with taps
// 2^i apart, weighted by colour, normal and position. Only the image the objects add is filtered,
// never the background, and only where it is non-zero; taps never cross from one object (or the
// room) to another. Mirror pixels are left alone: their noise is only the pixel footprint, and
// filtering would blur what they reflect.

#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "lib/core/camera_calibration.h"
#include "lib/render/differential_renderer.h"

namespace relume::render {

struct ATrousParams {
  int iterations = 5;
  // Colour stop, in standard deviations of each pixel's noise: from the spread of its samples
  // where the variance is given (as SVGF does, the variance is filtered along with the signal,
  // so later passes stop at less), else from the spread over its 5x5 neighbourhood, which also
  // holds real structure and so smooths more.
  float sigma_color = 4.0f;
  float sigma_normal = 0.3f;    // on |n_p - n_q|
  float sigma_position = 4.0f;  // in tap spacings: step pixels at the pixel's depth
  float focal_px = 500.0f;      // the camera's, to turn pixels into metres
};

// skip[k] = true leaves the pixels of object k unfiltered. variance (CV_32FC1, the signal's
// luminance variance per pixel, negative where unknown) may be null. Only the active pixels'
// bounding box is worked on, several neighbouring pixels at once, in the widest vectors the CPU
// has (ATrousWidestLanes).
cv::Mat ATrousFilter(const cv::Mat& signal_bgr, const DifferentialImage& guides,
                     const ATrousParams& params, const std::vector<bool>& skip_object = {},
                     const cv::Mat* variance = nullptr);
// The same in vectors of `lanes` floats: 4 (SSE2, every x86-64) or 8 (AVX2, where
// ATrousWidestLanes() says so); throws std::invalid_argument for others. For tests of each.
cv::Mat ATrousFilterInLanes(int lanes, const cv::Mat& signal_bgr, const DifferentialImage& guides,
                            const ATrousParams& params, const std::vector<bool>& skip_object = {},
                            const cv::Mat* variance = nullptr);
int ATrousWidestLanes();

struct TemporalParams {
  float alpha_min = 0.2f;  // weight of the new frame once the history is long
  float depth_tolerance_rel = 0.05f;
  float normal_cos_min = 0.9f;
  // Glossy objects reuse history while they are seen from within this angle of where the history
  // saw them (what a glossy lobe shows moves with the view); mirrors never reuse it.
  float glossy_max_view_change_deg = 2.0f;
};

// Keeps the accumulated history of one camera stream.
class TemporalAccumulator {
 public:
  explicit TemporalAccumulator(TemporalParams params = {}) : params_(params) {}
  // Blends signal with the history reprojected from the previous frame, where the validity
  // tests pass; returns the blended signal and keeps it as the new history. On object k the
  // history is reused only while the direction it is seen from has turned by at most
  // max_view_change_deg[k] (180: always, as for diffuse objects; 0: never, as for mirrors);
  // objects past the list's end, and the room, are tested for depth and normal alone.
  // The variance of what it returns goes to *variance when given: the blend's, from the new
  // frame's (guides.variance) and the history's.
  cv::Mat Accumulate(const cv::Mat& signal_bgr, const DifferentialImage& guides,
                     const core::CameraIntrinsics& intrinsics,
                     const Eigen::Isometry3d& world_from_camera,
                     const std::vector<float>& max_view_change_deg = {},
                     cv::Mat* variance = nullptr);
  // Drops the history; its buffers stay for the next frames.
  void Reset() { has_history_ = false; }
  // Fraction of filtered pixels that reused history in the last call.
  double last_reuse() const { return last_reuse_; }

 private:
  TemporalParams params_;
  // Kept and written over from frame to frame, as are the reprojection's arrays: allocated
  // anew each frame they were first touched anew whenever another node's thread, sharing the
  // heap's arena, had taken the memory (room_c: 300 to 3,000 page faults a frame, denoising 5 ->
  // 15 ms).
  bool has_history_ = false;
  cv::Mat history_, history_len_, history_var_, depth_, normal_, object_, len_;
  std::vector<cv::Point3f> pts_;
  std::vector<cv::Point> where_;
  std::vector<cv::Point2f> proj_;
  Eigen::Isometry3d camera_from_world_prev_;
  double last_reuse_ = 0;
};

}  // namespace relume::render
