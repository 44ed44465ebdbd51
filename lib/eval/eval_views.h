#pragma once
// The held-out views of a reference sequence (shared/data/README.md): <dataset>/eval/views.json
// lists each view's name and camera-to-world pose (and, optionally, its stamp), and eval/ holds
// its images.

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "lib/core/camera_calibration.h"

namespace relume::eval {

class EvalDataError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct EvalView {
  std::string name;
  Eigen::Isometry3d world_from_camera = Eigen::Isometry3d::Identity();
  // When the view was taken, on the sequence's clock ('stamp', seconds as TUM lists give them):
  // optional; it places the view among the learned frames' exposures (view_gain.h).
  std::optional<int64_t> stamp_ns;
  cv::Mat truth_linear;  // <name>_real_linear.exr, CV_32FC3 linear BGR
  cv::Mat real_bgr8;     // <name>_real.png, the background I_B
  cv::Mat real_depth;    // <name>_real_depth.png, CV_16UC1; empty where the dataset has none
  cv::Mat ar_bgr8;       // <name>_ar.png, the AR reference
};

// What to read besides views.json.
struct EvalViewParts {
  bool truth = false;
  bool real = false;
  bool ar_reference = false;
};

// Reads the views and the parts asked for, each checked to be the calibration's size with the
// right type. A view's pose is logged as the sequence's are, so the calibration's rig offset
// (tracked_from_color) carries it to the colour camera. Throws EvalDataError naming the file (and
// the view) on anything missing or malformed.
std::vector<EvalView> LoadEvalViews(const std::string& dataset_dir, const EvalViewParts& parts,
                                    const core::CameraCalibration& calibration);

// True when <dataset>/virtual/objects.json lists at least one object: the sequence has an AR
// part (and its views must then have AR references). A log without objects is scored for its
// estimate only.
bool HasVirtualObjects(const std::string& dataset_dir);

}  // namespace relume::eval
