#pragma once
// TumWriter: writes a sequence in the TUM RGB-D layout that io::OpenRgbdDataset reads back:
// rgb/<stamp>.png, depth/<stamp>.png (16-bit), rgb.txt, depth.txt, groundtruth.txt,
// calib/camera.yaml, and exposure.txt for a camera that reports its exposure. PNG is lossless and
// stamps and poses are written exactly, so a replay of the recording reproduces the frames and
// poses bit for bit. Images are written whole before they are listed, and lists take whole lines
// only (lib/io/durable_file.h), so a run that dies or fills its disk leaves a log whose every
// listed frame reads back, and whose rgb.txt and depth.txt list the same frames.

#include <memory>
#include <string>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "lib/core/camera_calibration.h"
#include "lib/io/durable_file.h"

namespace relume::io {

class TumWriter {
 public:
  // Creates root (and its subfolders) if needed. Throws DatasetError naming the path on failure.
  explicit TumWriter(const std::string& root);

  // exposure_s > 0 (a camera that reports it) is listed in exposure.txt, before the frame is.
  // depth_stamp_ns: the depth's own stamp, where it is not the colour's.
  void WriteFrame(int64_t stamp_ns, const cv::Mat& color_bgr8, const cv::Mat& depth_raw,
                  double exposure_s = 0, std::optional<int64_t> depth_stamp_ns = {});
  void WritePose(int64_t stamp_ns, const Eigen::Isometry3d& world_from_camera);
  void WriteCalibration(const core::CameraCalibration& calibration);
  uint64_t frames() const { return frames_; }

 private:
  std::string root_;
  AppendLog rgb_, depth_, groundtruth_;
  std::unique_ptr<AppendLog> exposure_;  // opened at the first frame that reports one
  uint64_t frames_ = 0;
};

}  // namespace relume::io
