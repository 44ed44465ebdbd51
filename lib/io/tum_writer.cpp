#include "lib/io/tum_writer.h"

#include <filesystem>

#include <opencv2/imgcodecs.hpp>

#include "lib/io/calibration_io.h"
#include "lib/io/rgbd_dataset.h"

namespace relume::io {
namespace fs = std::filesystem;

namespace {
std::ofstream OpenList(const fs::path& path, const char* header) {
  std::ofstream out(path, std::ios::trunc);
  if (!out) throw DatasetError(path.string() + ": cannot write");
  out << header << "\n";
  return out;
}
}  // namespace

TumWriter::TumWriter(const std::string& root) : root_(root) {
  std::error_code ec;
  for (const char* sub : {"rgb", "depth", "calib"}) {
    fs::create_directories(fs::path(root) / sub, ec);
    if (ec)
      throw DatasetError((fs::path(root) / sub).string() + ": cannot create: " + ec.message());
  }
  rgb_ = OpenList(fs::path(root) / "rgb.txt",
                  "# color images\n# recorded by relume; timestamp filename");
  depth_ = OpenList(fs::path(root) / "depth.txt",
                    "# depth maps\n# recorded by relume; timestamp filename");
  groundtruth_ = OpenList(fs::path(root) / "groundtruth.txt",
                          "# camera-to-world, optical axes\n# timestamp tx ty tz qx qy qz qw");
}

void TumWriter::WriteFrame(int64_t stamp_ns, const cv::Mat& color, const cv::Mat& depth) {
  const std::string stamp = FormatStamp(stamp_ns);
  const std::string rgb_rel = "rgb/" + stamp + ".png";
  if (color.type() != CV_8UC3) throw DatasetError("recorder: colour must be CV_8UC3");
  if (!cv::imwrite((fs::path(root_) / rgb_rel).string(), color)) {
    throw DatasetError((fs::path(root_) / rgb_rel).string() + ": cannot write");
  }
  rgb_ << stamp << " " << rgb_rel << std::endl;
  if (!depth.empty()) {
    if (depth.type() != CV_16UC1) throw DatasetError("recorder: depth must be CV_16UC1");
    const std::string depth_rel = "depth/" + stamp + ".png";
    if (!cv::imwrite((fs::path(root_) / depth_rel).string(), depth)) {
      throw DatasetError((fs::path(root_) / depth_rel).string() + ": cannot write");
    }
    depth_ << stamp << " " << depth_rel << std::endl;
  }
  ++frames_;
}

void TumWriter::WritePose(int64_t stamp_ns, const Eigen::Isometry3d& world_from_camera) {
  groundtruth_ << FormatTumPose(stamp_ns, world_from_camera) << std::endl;
}

void TumWriter::WriteCalibration(const core::CameraCalibration& calibration) {
  SaveCalibration(calibration, (fs::path(root_) / "calib" / "camera.yaml").string());
}

}  // namespace relume::io
