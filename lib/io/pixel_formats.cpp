#include "lib/io/pixel_formats.h"

#include <cstring>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace relume::io {

uint32_t FourccFromString(const std::string& s) {
  if (s.size() != 4) throw std::runtime_error("pixel format '" + s + "' is not a fourcc");
  return static_cast<uint32_t>(s[0]) | (static_cast<uint32_t>(s[1]) << 8) |
         (static_cast<uint32_t>(s[2]) << 16) | (static_cast<uint32_t>(s[3]) << 24);
}

std::string FourccToString(uint32_t f) {
  std::string s(4, ' ');
  for (int i = 0; i < 4; ++i) {
    char c = static_cast<char>((f >> (8 * i)) & 0xff);
    s[i] = (c >= 32 && c < 127) ? c : '?';
  }
  return s;
}

namespace {
void CheckPacked(size_t bytes, int width, int height, int bpl, const char* what) {
  if (width <= 0 || height <= 0) throw std::runtime_error(std::string(what) + ": empty frame size");
  if (bpl < 2 * width) throw std::runtime_error(std::string(what) + ": bytes per line too small");
  if (bytes < static_cast<size_t>(bpl) * (height - 1) + 2 * static_cast<size_t>(width)) {
    throw std::runtime_error(std::string(what) + ": frame is truncated (" + std::to_string(bytes) +
                             " bytes for " + std::to_string(width) + "x" + std::to_string(height) +
                             ")");
  }
}
}  // namespace

cv::Mat DecodeYuyv(const uint8_t* data, size_t bytes, int width, int height, int bpl) {
  CheckPacked(bytes, width, height, bpl, "YUYV");
  if (width % 2) throw std::runtime_error("YUYV: width must be even");
  // The Mat header points into the capture buffer; cvtColor writes a new image.
  cv::Mat packed(height, width, CV_8UC2, const_cast<uint8_t*>(data), static_cast<size_t>(bpl));
  cv::Mat bgr;
  cv::cvtColor(packed, bgr, cv::COLOR_YUV2BGR_YUYV);
  return bgr;
}

cv::Mat DecodeMjpeg(const uint8_t* data, size_t bytes) {
  if (bytes < 4 || data[0] != 0xFF || data[1] != 0xD8) {
    throw std::runtime_error("MJPEG: frame does not start with a JPEG marker");
  }
  cv::Mat buf(1, static_cast<int>(bytes), CV_8UC1, const_cast<uint8_t*>(data));
  cv::Mat bgr;
  try {
    bgr = cv::imdecode(buf, cv::IMREAD_COLOR);
  } catch (const cv::Exception& e) {
    throw std::runtime_error(std::string("MJPEG: cannot decode frame: ") + e.err);
  }
  if (bgr.empty()) throw std::runtime_error("MJPEG: cannot decode frame");
  return bgr;
}

cv::Mat DecodeZ16(const uint8_t* data, size_t bytes, int width, int height, int bpl) {
  CheckPacked(bytes, width, height, bpl, "Z16");
  cv::Mat depth(height, width, CV_16UC1);
  for (int y = 0; y < height; ++y) {
    std::memcpy(depth.ptr(y), data + static_cast<size_t>(y) * bpl, 2 * static_cast<size_t>(width));
  }
  return depth;
}

}  // namespace relume::io
