#pragma once
// Camera pixel formats to OpenCV images, independent of how the bytes were captured, so that the
// conversions are tested without hardware. Each throws std::runtime_error on malformed input.

#include <cstddef>
#include <cstdint>
#include <string>

#include <opencv2/core.hpp>

namespace relume::io {

// V4L2 fourcc helpers: "YUYV" <-> v4l2_fourcc('Y','U','Y','V').
uint32_t FourccFromString(const std::string& s);
std::string FourccToString(uint32_t fourcc);

// Packed YUV 4:2:2 (Y0 U Y1 V), BT.601 limited range, to BGR. bytes_per_line >= 2 * width.
cv::Mat DecodeYuyv(const uint8_t* data, size_t bytes, int width, int height, int bytes_per_line);
// Motion JPEG frame to BGR.
cv::Mat DecodeMjpeg(const uint8_t* data, size_t bytes);
// 16-bit little-endian depth (V4L2 Z16) to CV_16UC1. bytes_per_line >= 2 * width.
cv::Mat DecodeZ16(const uint8_t* data, size_t bytes, int width, int height, int bytes_per_line);

}  // namespace relume::io
