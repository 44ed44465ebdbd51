// ROS message payloads as a bag or a DDS topic delivers them (lib/io/ros_image.h): the first
// byte picks raw colour, raw depth, compressed colour, compressed depth or a camera info; the
// next ones the encoding or format, the size and the step; the rest is the message's data. A
// payload may decode or be refused with RosImageError; anything else is a finding.
#include <cstring>
#include <string>

#include "lib/io/ros_image.h"

namespace {

const char* kEncodings[] = {"rgb8", "bgr8", "rgba8", "bgra8", "mono8", "16UC1",
                            "mono16", "32FC1", "yuv422", ""};
const char* kFormats[] = {"jpeg", "png", "rgb8; jpeg compressed bgr8", "16UC1; compressedDepth",
                          "32FC1; compressedDepth png", "tiff", ""};

template <class F>
void Expect(F&& f) {
  try {
    f();
  } catch (const relume::io::RosImageError&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 8) return 0;
  using namespace relume::io;
  const int kind = data[0] % 5;
  const int pick = data[1];
  // Sides up to 255 pixels, a step up to 4 * 255 + 255 bytes: big enough for every layout,
  // small enough to keep each input fast.
  const uint32_t w = data[2], h = data[3];
  const uint32_t step = uint32_t{data[4]} * 4 + data[5];
  const uint8_t big = data[6] & 1;
  const uint8_t* body = data + 8;
  const size_t n = size - 8;
  const double scale = (data[7] & 1) ? 1000.0 : 5000.0;
  switch (kind) {
    case 0:
      Expect([&] { ColorFromRosImage({h, w, kEncodings[pick % 10], big, step, body, n}); });
      break;
    case 1:
      Expect([&] { DepthFromRosImage({h, w, kEncodings[pick % 10], big, step, body, n}, scale); });
      break;
    case 2:
      Expect([&] { ColorFromCompressed(kFormats[pick % 7], body, n); });
      break;
    case 3:
      Expect([&] { DepthFromCompressed(kFormats[pick % 7], body, n, scale); });
      break;
    case 4: {
      RosCameraInfo info;
      info.width = w;
      info.height = h;
      info.distortion_model = pick & 1 ? "plumb_bob" : "equidistant";
      const size_t doubles = std::min<size_t>(n / 8, 17);
      for (size_t i = 0; i < std::min<size_t>(doubles, 9); ++i)
        std::memcpy(&info.K[i], body + 8 * i, 8);
      for (size_t i = 9; i < doubles; ++i) {
        double d;
        std::memcpy(&d, body + 8 * i, 8);
        info.D.push_back(d);
      }
      Expect([&] { IntrinsicsFromCameraInfo(info); });
      break;
    }
  }
  return 0;
}
