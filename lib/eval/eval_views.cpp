#include "lib/eval/eval_views.h"

#include <cmath>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "lib/io/image_file.h"

namespace relume::eval {
namespace {

namespace fs = std::filesystem;

cv::Mat ReadChecked(const fs::path& path, const std::string& what, int type, int width, int height,
                    bool required) {
  if (!fs::exists(path)) {
    if (!required) return cv::Mat();
    throw EvalDataError("the dataset lacks " + path.string() + " (" + what + ")");
  }
  cv::Mat m;
  try {
    m = type == CV_32FC3
            ? io::ReadImage(path.string())
            : cv::imread(path.string(), type == CV_16UC1 ? cv::IMREAD_UNCHANGED : cv::IMREAD_COLOR);
  } catch (const std::exception& e) {
    throw EvalDataError(path.string() + ": cannot read the " + what + ": " + e.what());
  }
  if (m.empty()) throw EvalDataError(path.string() + ": cannot read the " + what);
  if (m.type() != type || m.cols != width || m.rows != height) {
    throw EvalDataError(path.string() + ": the " + what + " must be " + std::to_string(width) +
                        "x" + std::to_string(height) + " " + cv::typeToString(type) + ", not " +
                        std::to_string(m.cols) + "x" + std::to_string(m.rows) + " " +
                        cv::typeToString(m.type()));
  }
  return m;
}

}  // namespace

std::vector<EvalView> LoadEvalViews(const std::string& dataset_dir, const EvalViewParts& parts,
                                    const core::CameraCalibration& calibration) {
  const int width = calibration.intrinsics.width, height = calibration.intrinsics.height;
  const fs::path eval_dir = fs::path(dataset_dir) / "eval";
  const fs::path list = eval_dir / "views.json";
  std::ifstream in(list);
  if (!in) throw EvalDataError("the dataset lacks " + list.string() + " (eval views)");
  nlohmann::json j;
  try {
    in >> j;
  } catch (const std::exception& e) {
    throw EvalDataError(list.string() + ": not valid JSON: " + e.what());
  }
  if (!j.is_array() || j.empty()) throw EvalDataError(list.string() + ": no views");
  std::vector<EvalView> views;
  for (size_t k = 0; k < j.size(); ++k) {
    const std::string where = list.string() + ": view " + std::to_string(k);
    EvalView v;
    try {
      v.name = j[k].at("name").get<std::string>();
      Eigen::Matrix4d M;
      for (int r = 0; r < 4; ++r) {
        for (int c = 0; c < 4; ++c) M(r, c) = j[k].at("pose").at(r).at(c).get<double>();
      }
      if (!M.allFinite()) throw EvalDataError(where + ": 'pose' is not finite");
      const Eigen::Matrix3d R = M.topLeftCorner<3, 3>();
      if ((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-4 || R.determinant() < 0) {
        throw EvalDataError(where + ": 'pose' is not a rigid transform");
      }
      v.world_from_camera = core::ColorPoseFromTracked(calibration, Eigen::Isometry3d(M));
      if (j[k].contains("stamp")) {
        const double stamp_s = j[k]["stamp"].get<double>();
        if (!std::isfinite(stamp_s) || std::abs(stamp_s) > 9e9) {
          throw EvalDataError(where + ": 'stamp' must be finite seconds");
        }
        v.stamp_ns = std::llround(stamp_s * 1e9);
      }
    } catch (const nlohmann::json::exception& e) {
      throw EvalDataError(where + ": needs 'name' and a 4x4 'pose' (and 'stamp', if any, in " +
                          "seconds): " + e.what());
    }
    if (v.name.empty() || v.name.find('/') != std::string::npos) {
      throw EvalDataError(where + ": 'name' must be a plain file name");
    }
    const fs::path base = eval_dir / v.name;
    if (parts.truth) {
      v.truth_linear = ReadChecked(base.string() + "_real_linear.exr", "ground truth", CV_32FC3,
                                   width, height, true);
    }
    if (parts.real) {
      v.real_bgr8 =
          ReadChecked(base.string() + "_real.png", "AR background", CV_8UC3, width, height, true);
      v.real_depth = ReadChecked(base.string() + "_real_depth.png", "background depth", CV_16UC1,
                                 width, height, false);
    }
    if (parts.ar_reference) {
      v.ar_bgr8 =
          ReadChecked(base.string() + "_ar.png", "AR reference", CV_8UC3, width, height, true);
    }
    views.push_back(std::move(v));
  }
  return views;
}

bool HasVirtualObjects(const std::string& dataset_dir) {
  const fs::path p = fs::path(dataset_dir) / "virtual" / "objects.json";
  if (!fs::exists(p)) return false;
  std::ifstream in(p);
  nlohmann::json j;
  try {
    in >> j;
  } catch (const std::exception& e) {
    throw EvalDataError(p.string() + ": not valid JSON: " + e.what());
  }
  if (!j.is_array()) throw EvalDataError(p.string() + ": expected a list of objects");
  return !j.empty();
}

}  // namespace relume::eval
