// Camera calibration YAML (OpenCV FileStorage).
#include "fuzz/fuzz_input.h"
#include "lib/io/calibration_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = relume::fuzz::WriteFile("camera.yaml", data, size);
  relume::fuzz::ExpectLoadOrNamedError(path, [&] { relume::io::LoadCalibration(path); });
  return 0;
}
