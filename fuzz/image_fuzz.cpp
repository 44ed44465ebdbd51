// Frame images as a dataset replay decodes them: the first byte picks a colour PNG, a colour
// JPEG or a 16-bit depth PNG; the frame's other image is a valid 16x12 one.
#include <opencv2/imgcodecs.hpp>

#include "fuzz/fuzz_input.h"
#include "lib/io/image_file.h"
#include "lib/io/rgbd_dataset.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  using relume::fuzz::ExpectLoadOrNamedError;
  static const std::string good_color = [] {
    const std::string p = relume::fuzz::Scratch() + "/good_color.png";
    cv::imwrite(p, cv::Mat(12, 16, CV_8UC3, cv::Scalar(10, 20, 30)));
    return p;
  }();
  static const std::string good_depth = [] {
    const std::string p = relume::fuzz::Scratch() + "/good_depth.png";
    cv::imwrite(p, cv::Mat(12, 16, CV_16UC1, cv::Scalar(1000)));
    return p;
  }();
  const int kind = data[0] % 3;
  const char* names[] = {"color.png", "color.jpg", "depth.png"};
  const std::string p = relume::fuzz::WriteFile(names[kind], data + 1, size - 1);
  relume::io::DatasetFrame frame;
  frame.color_path = kind < 2 ? p : good_color;
  frame.depth_path = kind < 2 ? good_depth : p;
  ExpectLoadOrNamedError(
      p, [&] { relume::io::LoadFrameImages(frame, relume::io::DatasetLayout::kTum, 16, 12); });
  ExpectLoadOrNamedError(p, [&] { relume::io::ReadImage(p); });
  return 0;
}
