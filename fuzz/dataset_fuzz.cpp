// Dataset indexes: the first byte picks the file, the rest is its text.
//   0: a TUM rgb.txt / depth.txt list;  1: a TUM groundtruth.txt;  2: a 7-Scenes pose file;
//   3: a whole TUM folder, rgb.txt up to a line "---depth---", then depth.txt;
//   4: a TUM folder's exposure.txt.
#include <filesystem>

#include "fuzz/fuzz_input.h"
#include "lib/io/rgbd_dataset.h"

namespace io = relume::io;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const int kind = data[0] % 5;
  const std::string text(reinterpret_cast<const char*>(data + 1), size - 1);
  using relume::fuzz::ExpectLoadOrNamedError;
  using relume::fuzz::WriteFile;
  if (kind == 0) {
    const std::string p = WriteFile("rgb.txt", text);
    ExpectLoadOrNamedError(p, [&] { io::ReadTumList(p); });
  } else if (kind == 1) {
    const std::string p = WriteFile("groundtruth.txt", text);
    ExpectLoadOrNamedError(p, [&] { io::ReadTumTrajectory(p); });
  } else if (kind == 2) {
    const std::string p = WriteFile("frame-000000.pose.txt", text);
    ExpectLoadOrNamedError(p, [&] { io::ReadSevenScenesPose(p); });
  } else if (kind == 4) {
    const std::string p = WriteFile("exposure.txt", text);
    ExpectLoadOrNamedError(p, [&] { io::ReadExposureList(p); });
  } else {
    const std::string dir = relume::fuzz::Scratch() + "/tum";
    std::filesystem::create_directories(dir);
    const size_t at = text.find("\n---depth---\n");
    WriteFile("tum/rgb.txt", text.substr(0, at));
    WriteFile("tum/depth.txt", at == std::string::npos ? "" : text.substr(at + 13));
    ExpectLoadOrNamedError(dir, [&] { io::OpenRgbdDataset(dir); });
  }
  return 0;
}
