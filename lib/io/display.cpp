#include "lib/io/display.h"

#include <X11/Xlib.h>

#include <cstdlib>

#include <opencv2/imgproc.hpp>

#include "lib/core/camera_response.h"

namespace relume::io {

std::string DisplayUnavailableReason() {
  const char* display = std::getenv("DISPLAY");
  if (!display || !*display) {
    const char* wayland = std::getenv("WAYLAND_DISPLAY");
    if (wayland && *wayland) return "";
    return "no display: DISPLAY is not set (run under X, or leave the viewer out of headless "
           "launch files)";
  }
  Display* d = XOpenDisplay(display);
  if (!d) return std::string("cannot open X display '") + display + "'";
  XCloseDisplay(d);
  return "";
}

cv::Mat ToDisplayBgr8(const cv::Mat& image, bool linear) {
  if (image.empty()) return image;
  if (image.type() == CV_8UC3) return image;
  if (image.type() == CV_8UC1) {
    cv::Mat out;
    cv::cvtColor(image, out, cv::COLOR_GRAY2BGR);
    return out;
  }
  cv::Mat f;
  image.convertTo(f, CV_32F);
  if (f.channels() == 1) {
    cv::Mat finite = (f == f);
    double lo = 0, hi = 1;
    cv::minMaxLoc(f, &lo, &hi, nullptr, nullptr, finite);
    cv::Mat scaled;
    f.convertTo(scaled, CV_8U, hi > lo ? 255.0 / (hi - lo) : 1.0,
                hi > lo ? -lo * 255.0 / (hi - lo) : 0);
    scaled.setTo(0, ~finite);
    cv::cvtColor(scaled, scaled, cv::COLOR_GRAY2BGR);
    return scaled;
  }
  const core::CameraResponse srgb = core::CameraResponse::Srgb();
  cv::Mat out(f.size(), CV_8UC3);
  for (int y = 0; y < f.rows; ++y) {
    const auto* in = f.ptr<cv::Vec3f>(y);
    auto* o = out.ptr<cv::Vec3b>(y);
    for (int x = 0; x < f.cols; ++x) {
      for (int k = 0; k < 3; ++k) {
        o[x][k] = linear ? srgb.ToCode(in[x][k])
                         : static_cast<uint8_t>(std::clamp(in[x][k], 0.0f, 1.0f) * 255.0f + 0.5f);
      }
    }
  }
  return out;
}

}  // namespace relume::io
