#include "msgs/image_msg.h"

namespace relume::msgs {

const char* ToString(ImageEncoding encoding) {
  switch (encoding) {
    case ImageEncoding::kBgr8:
      return "bgr8";
    case ImageEncoding::kBgrLinear32F:
      return "bgr_linear_32f";
    case ImageEncoding::kMono32F:
      return "mono_32f";
    case ImageEncoding::kMono8:
      return "mono8";
  }
  return "unknown";
}

}  // namespace relume::msgs
