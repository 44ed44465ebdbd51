#pragma once
// ImageMsg: any rendered or derived image, named so that writers and viewers can tell them apart.

#include <string>

#include <opencv2/core.hpp>

#include "msgs/header.h"

namespace relume::msgs {

enum class ImageEncoding : uint8_t {
  kBgr8,          // CV_8UC3, display-referred (camera response applied)
  kBgrLinear32F,  // CV_32FC3, linear radiance; NaN where there is no estimate
  kMono32F,       // CV_32FC1, e.g. masks or error maps
  kMono8,         // CV_8UC1
};

const char* ToString(ImageEncoding encoding);

struct ImageMsg {
  static constexpr const char* kTypeName = "ImageMsg";
  Header header;
  std::string name;  // e.g. "ar", "feedback", "mask_M"
  ImageEncoding encoding = ImageEncoding::kBgr8;
  cv::Mat image;
};

// Whether no other cv::Mat shares m's pixels: a consumer may have kept a copy of an image
// message's Mat (a viewer's last frame) after letting go of the message.
inline bool PixelsUnshared(const cv::Mat& m) {
  return !m.u || __atomic_load_n(&m.u->refcount, __ATOMIC_ACQUIRE) == 1;
}

}  // namespace relume::msgs
