#pragma once
// Recorded RGB-D sequences on disk.
//
//  - TUM RGB-D layout (also ICL-NUIM's TUM-compatible release and relume's own recordings):
//    rgb.txt and depth.txt list "timestamp path" per line, '#' starts a comment; groundtruth.txt
//    (optional) lists "timestamp tx ty tz qx qy qz qw", camera-to-world. Colour and depth are
//    associated by nearest timestamp within max_difference_s, greedily by smallest difference,
//    each used once, as the TUM associate.py tool does.
//  - 7-Scenes layout: frame-NNNNNN.color.png (or .jpg), frame-NNNNNN.depth.png (millimetres,
//    65535 = invalid), frame-NNNNNN.pose.txt (4x4 camera-to-world). No stamps are recorded; frames
//    are stamped at 30 Hz.
//
// Stamps are parsed from text to integer nanoseconds exactly, so that a round trip through a
// recording reproduces them bit for bit.

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

namespace relume::io {

class DatasetError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class DatasetLayout { kTum, kSevenScenes };

struct DatasetFrame {
  int64_t stamp_ns = 0;
  std::string color_path;  // absolute or relative to the working directory
  std::string depth_path;  // empty when the frame has no depth
  std::optional<Eigen::Isometry3d> world_from_camera;
  // The associated depth image's own stamp (TUM layout); empty in the 7-Scenes layout.
  std::optional<int64_t> depth_stamp_ns;
  double exposure_s = 0;  // from exposure.txt (TUM layout) where the camera reported it; 0 = not
};

struct RgbdDataset {
  std::string root;
  DatasetLayout layout = DatasetLayout::kTum;
  std::vector<DatasetFrame> frames;  // by increasing stamp
  bool has_groundtruth = false;
  std::string calibration_path;  // <root>/calib/camera.yaml when present, else empty
};

// Colour, depth and pose stamps further apart than this are not associated (the TUM tools').
inline constexpr double kAssociationToleranceS = 0.02;

RgbdDataset OpenRgbdDataset(const std::string& root,
                            double max_difference_s = kAssociationToleranceS);

struct StampedPath {
  int64_t stamp_ns;
  std::string path;
};
struct StampedPose {
  int64_t stamp_ns;
  Eigen::Isometry3d world_from_camera;
};

// Greedy nearest-stamp association of two stamp lists, each sorted: pairs (i, j) with
// |a[i] - b[j]| <= max_diff_ns, smallest differences first, each stamp used at most once, as the
// TUM associate.py tool does; returned by i.
std::vector<std::pair<size_t, size_t>> AssociateStamps(const std::vector<int64_t>& a,
                                                       const std::vector<int64_t>& b,
                                                       int64_t max_diff_ns);

// "1305031102.175304" -> 1305031102175304000. Throws on anything but a plain decimal number.
int64_t ParseStampNs(const std::string& text);
// Inverse: six decimals when that is exact, nine otherwise.
std::string FormatStamp(int64_t stamp_ns);

std::vector<StampedPath> ReadTumList(const std::string& path);
// A TUM-layout folder's exposure.txt, written by relume's recorder for a camera that reports its
// exposure: "timestamp exposure_s" lines, each exposure finite and > 0 (else a DatasetError
// naming the file and line).
struct StampedExposure {
  int64_t stamp_ns;
  double exposure_s;
};
std::vector<StampedExposure> ReadExposureList(const std::string& path);
std::vector<StampedPose> ReadTumTrajectory(const std::string& path);
// A 7-Scenes frame-NNNNNN.pose.txt: 16 numbers, a rigid 4x4 camera-to-world (|R^T R - I| and
// the last row's error within kPoseRigidityTolerance, det R > 0), returned with R made exactly
// orthonormal.
inline constexpr double kPoseRigidityTolerance = 1e-3;
Eigen::Isometry3d ReadSevenScenesPose(const std::string& path);
std::string FormatTumPose(int64_t stamp_ns, const Eigen::Isometry3d& world_from_camera);

// Pose at stamp_ns from a trajectory sorted by stamp: interpolated (lerp + slerp) between the
// bracketing samples when they are at most 2 * max_difference apart, else the nearest sample
// within max_difference, else nothing.
std::optional<Eigen::Isometry3d> PoseAt(const std::vector<StampedPose>& trajectory,
                                        int64_t stamp_ns, int64_t max_difference_ns);

}  // namespace relume::io

namespace relume::io {

struct FrameImages {
  cv::Mat color_bgr8;  // CV_8UC3
  cv::Mat depth_raw;   // CV_16UC1, or empty when the frame has no depth
};

// Reads one frame's images and checks them against the calibration's size. Throws DatasetError
// naming the file when one is missing, unreadable, of the wrong type or of the wrong size.
FrameImages LoadFrameImages(const DatasetFrame& frame, DatasetLayout layout, int width, int height);

}  // namespace relume::io
