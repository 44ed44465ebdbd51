#pragma once
// A synthetic RGB-D frame: a moving colour gradient in front of a tilted plane. It stands in for
// a camera when none is attached, and gives benchmarks frames of a real camera's size.

#include <cstdint>

#include <opencv2/core.hpp>

namespace relume::io {

struct TestPatternFrame {
  cv::Mat color_bgr8;  // CV_8UC3
  cv::Mat depth_raw;   // CV_16UC1, raw = metres * depth_scale
};

// frame_index moves the pattern; the same index always gives the same image.
TestPatternFrame MakeTestPattern(int width, int height, int64_t frame_index, double depth_scale);

}  // namespace relume::io
