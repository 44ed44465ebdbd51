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

}  // namespace relume::msgs
