#pragma once
// Display checks and display encoding for live viewers. OpenCV's HighGUI on Debian is built on
// Qt, which aborts the whole process when it cannot reach a display; DisplayReachable() lets a
// viewer fail with a clear error instead.

#include <string>

#include <opencv2/core.hpp>

namespace relume::io {

// "" when an X display named by $DISPLAY (or a Wayland socket) can be opened; otherwise the
// reason it cannot.
std::string DisplayUnavailableReason();

// Any relume image to 8-bit BGR for display: bgr8 as is, linear float through sRGB encoding
// (NaN shown black), one-channel images scaled to their range.
cv::Mat ToDisplayBgr8(const cv::Mat& image, bool linear);

}  // namespace relume::io
