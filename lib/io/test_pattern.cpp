#include "lib/io/test_pattern.h"

#include <cmath>

namespace relume::io {

TestPatternFrame MakeTestPattern(int width, int height, int64_t frame_index, double depth_scale) {
  TestPatternFrame f;
  f.color_bgr8.create(height, width, CV_8UC3);
  f.depth_raw.create(height, width, CV_16UC1);
  const int shift = static_cast<int>(frame_index * 4 % 256);
  for (int y = 0; y < height; ++y) {
    auto* c = f.color_bgr8.ptr<cv::Vec3b>(y);
    auto* d = f.depth_raw.ptr<uint16_t>(y);
    for (int x = 0; x < width; ++x) {
      c[x] = cv::Vec3b(static_cast<uint8_t>((x + shift) & 255), static_cast<uint8_t>(y & 255),
                       static_cast<uint8_t>(((x ^ y) + shift) & 255));
      // A plane 1.5 m ahead, tilted along x: 1.5 m to 2.5 m across the image.
      const double depth_m = 1.5 + static_cast<double>(x) / std::max(1, width - 1);
      d[x] = static_cast<uint16_t>(std::lround(depth_m * depth_scale));
    }
  }
  return f;
}

}  // namespace relume::io
