#include "lib/io/tum_writer.h"

#include <cmath>
#include <cstdio>
#include <filesystem>

#include <opencv2/imgcodecs.hpp>

#include "lib/io/calibration_io.h"
#include "lib/io/rgbd_dataset.h"

namespace relume::io {
namespace fs = std::filesystem;

namespace {
AppendLog OpenList(const fs::path& path, const char* header_line1, const char* header_line2) {
  AppendLog out(path.string());
  out.Append(header_line1);
  out.Append(header_line2);
  return out;
}

void WritePng(const std::string& path, const cv::Mat& image) {
  std::vector<uint8_t> png;
  if (!cv::imencode(".png", image, png)) throw DatasetError(path + ": cannot encode PNG");
  WriteFileAtomically(path, png);
}
}  // namespace

TumWriter::TumWriter(const std::string& root) : root_(root) {
  std::error_code ec;
  for (const char* sub : {"rgb", "depth", "calib"}) {
    fs::create_directories(fs::path(root) / sub, ec);
    if (ec)
      throw DatasetError((fs::path(root) / sub).string() + ": cannot create: " + ec.message());
  }
  rgb_ = OpenList(fs::path(root) / "rgb.txt", "# color images",
                  "# recorded by relume; timestamp filename");
  depth_ = OpenList(fs::path(root) / "depth.txt", "# depth maps",
                    "# recorded by relume; timestamp filename");
  groundtruth_ = OpenList(fs::path(root) / "groundtruth.txt", "# camera-to-world, optical axes",
                          "# timestamp tx ty tz qx qy qz qw");
}

void TumWriter::WriteFrame(int64_t stamp_ns, const cv::Mat& color, const cv::Mat& depth,
                           double exposure_s, std::optional<int64_t> depth_stamp_ns) {
  const std::string stamp = FormatStamp(stamp_ns);
  const std::string depth_stamp = FormatStamp(depth_stamp_ns.value_or(stamp_ns));
  if (!std::isfinite(exposure_s) || exposure_s < 0) {
    throw DatasetError("recorder: exposure_s " + std::to_string(exposure_s) + " at " + stamp +
                       " (0 = not reported)");
  }
  const std::string rgb_rel = "rgb/" + stamp + ".png";
  const std::string depth_rel = "depth/" + depth_stamp + ".png";
  if (color.type() != CV_8UC3) throw DatasetError("recorder: colour must be CV_8UC3");
  if (!depth.empty() && depth.type() != CV_16UC1)
    throw DatasetError("recorder: depth must be CV_16UC1");
  // Both images whole on disk before either list names them.
  WritePng((fs::path(root_) / rgb_rel).string(), color);
  if (!depth.empty()) WritePng((fs::path(root_) / depth_rel).string(), depth);
  // Before the frame is listed: a line for a frame that a crash left unlisted is ignored, where a
  // listed frame without its line would read as unreported.
  if (exposure_s > 0) {
    if (!exposure_) {
      exposure_ = std::make_unique<AppendLog>(
          OpenList(fs::path(root_) / "exposure.txt", "# exposure the camera reported",
                   "# recorded by relume; timestamp exposure_s"));
    }
    char e[32];
    std::snprintf(e, sizeof e, "%.9g", exposure_s);
    exposure_->Append(stamp + " " + e);
  }
  rgb_.Append(stamp + " " + rgb_rel);
  if (!depth.empty()) {
    try {
      depth_.Append(depth_stamp + " " + depth_rel);
    } catch (...) {
      rgb_.RollBackLast();  // the lists keep listing the same frames
      throw;
    }
  }
  ++frames_;
}

void TumWriter::WritePose(int64_t stamp_ns, const Eigen::Isometry3d& world_from_camera) {
  groundtruth_.Append(FormatTumPose(stamp_ns, world_from_camera));
}

void TumWriter::WriteCalibration(const core::CameraCalibration& calibration) {
  // The poses written are the graph's, the colour camera's: a replay must not move them again.
  core::CameraCalibration written = calibration;
  written.tracked_from_color = Eigen::Isometry3d::Identity();
  SaveCalibration(written, (fs::path(root_) / "calib" / "camera.yaml").string());
}

}  // namespace relume::io
