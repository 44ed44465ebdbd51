#include "lib/io/rgbd_dataset.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>

#include <Eigen/SVD>

#include "lib/io/image_file.h"

namespace relume::io {
namespace fs = std::filesystem;

int64_t ParseStampNs(const std::string& text) {
  static const std::regex kNumber(R"(^(\d+)(?:\.(\d*))?$)");
  std::smatch m;
  if (!std::regex_match(text, m, kNumber)) {
    throw DatasetError("'" + text + "' is not a timestamp in seconds");
  }
  // int64 nanoseconds reach 9.22e9 s (the year 2262).
  if (m[1].length() > 10 || std::stoll(m[1]) >= 9000000000LL)
    throw DatasetError("timestamp '" + text + "' is out of range");
  int64_t seconds = std::stoll(m[1]);
  std::string frac = m[2].matched ? m[2].str() : "";
  if (frac.size() > 9) {
    // Beyond nanoseconds: round half up on the tenth digit.
    bool up = frac[9] >= '5';
    frac = frac.substr(0, 9);
    int64_t f = std::stoll(frac) + (up ? 1 : 0);
    return seconds * 1000000000LL + f;
  }
  frac.append(9 - frac.size(), '0');
  return seconds * 1000000000LL + std::stoll(frac);
}

std::string FormatStamp(int64_t ns) {
  const int64_t s = ns / 1000000000LL;
  const int64_t f = ns % 1000000000LL;
  char buf[64];
  if (f % 1000 == 0) {
    std::snprintf(buf, sizeof buf, "%lld.%06lld", static_cast<long long>(s),
                  static_cast<long long>(f / 1000));
  } else {
    std::snprintf(buf, sizeof buf, "%lld.%09lld", static_cast<long long>(s),
                  static_cast<long long>(f));
  }
  return buf;
}

namespace {

std::vector<std::vector<std::string>> ReadTable(const std::string& path, size_t columns) {
  std::ifstream in(path);
  if (!in) throw DatasetError(path + ": cannot open");
  std::vector<std::vector<std::string>> rows;
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    size_t hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    std::istringstream words(line);
    std::vector<std::string> row;
    std::string w;
    while (words >> w) row.push_back(w);
    if (row.empty()) continue;
    if (row.size() != columns) {
      throw DatasetError(path + ":" + std::to_string(number) + ": expected " +
                         std::to_string(columns) + " columns, got " + std::to_string(row.size()));
    }
    row.push_back(std::to_string(number));
    rows.push_back(std::move(row));
  }
  return rows;
}

double ParseDouble(const std::string& text, const std::string& where) {
  size_t used = 0;
  double v = 0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || !std::isfinite(v)) {
    throw DatasetError(where + ": '" + text + "' is not a finite number");
  }
  return v;
}

int64_t StampAt(const std::string& text, const std::string& where) {
  try {
    return ParseStampNs(text);
  } catch (const DatasetError& e) {
    throw DatasetError(where + ": " + e.what());
  }
}

std::string Resolve(const std::string& root, const std::string& rel) {
  fs::path p(rel);
  return (p.is_absolute() ? p : fs::path(root) / p).lexically_normal().string();
}

std::vector<std::pair<size_t, size_t>> Associate(const std::vector<StampedPath>& a,
                                                 const std::vector<StampedPath>& b,
                                                 int64_t max_diff_ns) {
  std::vector<int64_t> sa(a.size()), sb(b.size());
  for (size_t i = 0; i < a.size(); ++i) sa[i] = a[i].stamp_ns;
  for (size_t j = 0; j < b.size(); ++j) sb[j] = b[j].stamp_ns;
  return AssociateStamps(sa, sb, max_diff_ns);
}

}  // namespace

Eigen::Isometry3d ReadSevenScenesPose(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw DatasetError(path + ": cannot open pose");
  Eigen::Matrix4d M;
  for (int i = 0; i < 16; ++i) {
    std::string w;
    if (!(in >> w)) throw DatasetError(path + ": expected 16 numbers for a 4x4 pose");
    M(i / 4, i % 4) = ParseDouble(w, path + ": entry " + std::to_string(i + 1));
  }
  if (std::string w; in >> w) throw DatasetError(path + ": more than 16 numbers for a 4x4 pose");
  if ((M.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > kPoseRigidityTolerance) {
    throw DatasetError(path + ": the last row of the pose is not 0 0 0 1");
  }
  const Eigen::Matrix3d R = M.topLeftCorner<3, 3>();
  const double off = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (off > kPoseRigidityTolerance || R.determinant() < 0) {
    throw DatasetError(path + ": the pose's rotation is not a rotation (|R^T R - I| = " +
                       std::to_string(off) + ", det " + std::to_string(R.determinant()) + ")");
  }
  // The nearest rotation, so that the small error left does not scale the room.
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = svd.matrixU() * svd.matrixV().transpose();
  T.translation() = M.topRightCorner<3, 1>();
  return T;
}

namespace {

RgbdDataset OpenSevenScenes(const std::string& root) {
  RgbdDataset d;
  d.root = root;
  d.layout = DatasetLayout::kSevenScenes;
  static const std::regex kColor(R"(^frame-(\d{6})\.color\.(png|jpg)$)");
  std::map<int, std::string> colors;
  for (const auto& e : fs::directory_iterator(root)) {
    std::smatch m;
    const std::string name = e.path().filename().string();
    if (std::regex_match(name, m, kColor)) colors[std::stoi(m[1])] = e.path().string();
  }
  bool all_poses = true;
  for (const auto& [index, color] : colors) {
    char stem[32];
    std::snprintf(stem, sizeof stem, "frame-%06d", index);
    DatasetFrame f;
    f.stamp_ns = static_cast<int64_t>(index) * 1000000000LL / 30;
    f.color_path = color;
    fs::path depth = fs::path(root) / (std::string(stem) + ".depth.png");
    if (fs::exists(depth)) f.depth_path = depth.string();
    fs::path pose = fs::path(root) / (std::string(stem) + ".pose.txt");
    if (fs::exists(pose)) {
      f.world_from_camera = ReadSevenScenesPose(pose.string());
    } else {
      all_poses = false;
    }
    d.frames.push_back(std::move(f));
  }
  d.has_groundtruth = all_poses && !d.frames.empty();
  return d;
}

}  // namespace

std::vector<StampedPath> ReadTumList(const std::string& path) {
  std::vector<StampedPath> out;
  for (const auto& row : ReadTable(path, 2)) {
    out.push_back({StampAt(row[0], path + ":" + row[2]), row[1]});
  }
  std::stable_sort(out.begin(), out.end(),
                   [](const auto& a, const auto& b) { return a.stamp_ns < b.stamp_ns; });
  return out;
}

std::vector<StampedExposure> ReadExposureList(const std::string& path) {
  std::vector<StampedExposure> out;
  for (const auto& row : ReadTable(path, 2)) {
    const std::string where = path + ":" + row[2];
    const double e = ParseDouble(row[1], where);
    if (!(e > 0)) throw DatasetError(where + ": exposure_s must be > 0, got " + row[1]);
    out.push_back({StampAt(row[0], where), e});
  }
  return out;
}

std::vector<StampedPose> ReadTumTrajectory(const std::string& path) {
  std::vector<StampedPose> out;
  for (const auto& row : ReadTable(path, 8)) {
    const std::string where = path + ":" + row[8];
    double v[7];
    for (int k = 0; k < 7; ++k) v[k] = ParseDouble(row[k + 1], where);
    Eigen::Quaterniond q(v[6], v[3], v[4], v[5]);
    const double n = q.norm();
    if (std::abs(n - 1.0) > 1e-3) {
      throw DatasetError(where + ": quaternion is not unit length (norm " + std::to_string(n) +
                         ")");
    }
    q.normalize();
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = q.toRotationMatrix();
    T.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
    out.push_back({StampAt(row[0], where), T});
  }
  std::stable_sort(out.begin(), out.end(),
                   [](const auto& a, const auto& b) { return a.stamp_ns < b.stamp_ns; });
  return out;
}

std::string FormatTumPose(int64_t stamp_ns, const Eigen::Isometry3d& T) {
  Eigen::Quaterniond q(T.rotation());
  const Eigen::Vector3d t = T.translation();
  char buf[256];
  // %.17g keeps every bit of a double, so poses survive a write-read round trip exactly.
  std::snprintf(buf, sizeof buf, "%s %.17g %.17g %.17g %.17g %.17g %.17g %.17g",
                FormatStamp(stamp_ns).c_str(), t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w());
  return buf;
}

std::optional<Eigen::Isometry3d> PoseAt(const std::vector<StampedPose>& traj, int64_t t,
                                        int64_t max_diff) {
  if (traj.empty()) return std::nullopt;
  auto it = std::lower_bound(traj.begin(), traj.end(), t,
                             [](const StampedPose& p, int64_t s) { return p.stamp_ns < s; });
  if (it != traj.end() && it->stamp_ns == t) return it->world_from_camera;
  if (it != traj.begin() && it != traj.end()) {
    const StampedPose& a = *(it - 1);
    const StampedPose& b = *it;
    if (b.stamp_ns - a.stamp_ns <= 2 * max_diff) {
      const double s = static_cast<double>(t - a.stamp_ns) / (b.stamp_ns - a.stamp_ns);
      Eigen::Quaterniond qa(a.world_from_camera.rotation()), qb(b.world_from_camera.rotation());
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      T.linear() = qa.slerp(s, qb).toRotationMatrix();
      T.translation() =
          (1 - s) * a.world_from_camera.translation() + s * b.world_from_camera.translation();
      return T;
    }
  }
  const StampedPose* best = nullptr;
  if (it != traj.end()) best = &*it;
  if (it != traj.begin() && (!best || t - (it - 1)->stamp_ns < best->stamp_ns - t))
    best = &*(it - 1);
  if (best && std::llabs(best->stamp_ns - t) <= max_diff) return best->world_from_camera;
  return std::nullopt;
}

std::vector<std::pair<size_t, size_t>> AssociateStamps(const std::vector<int64_t>& a,
                                                       const std::vector<int64_t>& b,
                                                       int64_t max_diff_ns) {
  std::vector<std::tuple<int64_t, size_t, size_t>> candidates;
  size_t lo = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    while (lo < b.size() && b[lo] < a[i] - max_diff_ns) ++lo;
    for (size_t j = lo; j < b.size() && b[j] <= a[i] + max_diff_ns; ++j) {
      candidates.emplace_back(std::llabs(a[i] - b[j]), i, j);
    }
  }
  std::sort(candidates.begin(), candidates.end());
  std::vector<bool> used_a(a.size()), used_b(b.size());
  std::vector<std::pair<size_t, size_t>> out;
  for (const auto& [d, i, j] : candidates) {
    if (used_a[i] || used_b[j]) continue;
    used_a[i] = used_b[j] = true;
    out.emplace_back(i, j);
  }
  std::sort(out.begin(), out.end());
  return out;
}

RgbdDataset OpenRgbdDataset(const std::string& root, double max_difference_s) {
  if (!fs::is_directory(root)) throw DatasetError(root + ": dataset folder not found");
  if (!(max_difference_s >= 0) || !std::isfinite(max_difference_s)) {
    throw DatasetError("max_difference_s must be finite and >= 0");
  }
  const int64_t max_diff = static_cast<int64_t>(std::llround(max_difference_s * 1e9));
  RgbdDataset d;
  const fs::path rgb_txt = fs::path(root) / "rgb.txt";
  if (fs::exists(rgb_txt)) {
    d.root = root;
    d.layout = DatasetLayout::kTum;
    std::vector<StampedPath> rgb = ReadTumList(rgb_txt.string());
    std::vector<StampedPath> depth;
    const fs::path depth_txt = fs::path(root) / "depth.txt";
    if (fs::exists(depth_txt)) depth = ReadTumList(depth_txt.string());
    std::vector<StampedPose> gt;
    const fs::path gt_txt = fs::path(root) / "groundtruth.txt";
    if (fs::exists(gt_txt)) gt = ReadTumTrajectory(gt_txt.string());
    if (depth.empty()) {
      for (const auto& c : rgb) d.frames.push_back({c.stamp_ns, Resolve(root, c.path), "", {}, {}});
    } else {
      for (const auto& [i, j] : Associate(rgb, depth, max_diff)) {
        d.frames.push_back({rgb[i].stamp_ns,
                            Resolve(root, rgb[i].path),
                            Resolve(root, depth[j].path),
                            {},
                            depth[j].stamp_ns});
      }
    }
    d.has_groundtruth = !gt.empty();
    for (auto& f : d.frames) f.world_from_camera = PoseAt(gt, f.stamp_ns, max_diff);
    // Written with each frame's own stamp: matched exactly, a frame without a line reported none.
    const fs::path exposure_txt = fs::path(root) / "exposure.txt";
    if (fs::exists(exposure_txt)) {
      std::map<int64_t, double> exposure;
      for (const auto& e : ReadExposureList(exposure_txt.string())) {
        exposure[e.stamp_ns] = e.exposure_s;
      }
      for (auto& f : d.frames) {
        if (const auto it = exposure.find(f.stamp_ns); it != exposure.end()) {
          f.exposure_s = it->second;
        }
      }
    }
  } else {
    d = OpenSevenScenes(root);
    if (d.frames.empty()) {
      throw DatasetError(root +
                         ": not a dataset: expected rgb.txt (TUM layout) or "
                         "frame-NNNNNN.color.png files (7-Scenes layout)");
    }
  }
  if (d.frames.empty())
    throw DatasetError(root + ": no frames (no colour and depth within " +
                       std::to_string(max_difference_s) + " s of each other)");
  const fs::path calib = fs::path(root) / "calib" / "camera.yaml";
  if (fs::exists(calib)) d.calibration_path = calib.string();
  return d;
}

}  // namespace relume::io

#include <opencv2/imgcodecs.hpp>

namespace relume::io {

FrameImages LoadFrameImages(const DatasetFrame& frame, DatasetLayout layout, int width,
                            int height) {
  FrameImages out;
  auto check_size = [&](const cv::Mat& m, const std::string& path) {
    if (m.cols != width || m.rows != height) {
      throw DatasetError(path + ": image is " + std::to_string(m.cols) + "x" +
                         std::to_string(m.rows) + ", the calibration says " +
                         std::to_string(width) + "x" + std::to_string(height));
    }
  };
  if (!fs::exists(frame.color_path)) throw DatasetError(frame.color_path + ": file not found");
  auto decode = [](const std::string& path, int flags) {
    try {
      return DecodeImageFile(path, flags);
    } catch (const std::runtime_error& e) {
      throw DatasetError(e.what());
    }
  };
  out.color_bgr8 = decode(frame.color_path, cv::IMREAD_COLOR);
  if (out.color_bgr8.empty()) throw DatasetError(frame.color_path + ": cannot decode image");
  check_size(out.color_bgr8, frame.color_path);
  if (!frame.depth_path.empty()) {
    if (!fs::exists(frame.depth_path)) throw DatasetError(frame.depth_path + ": file not found");
    out.depth_raw = decode(frame.depth_path, cv::IMREAD_ANYDEPTH);
    if (out.depth_raw.empty()) throw DatasetError(frame.depth_path + ": cannot decode image");
    if (out.depth_raw.type() != CV_16UC1) {
      throw DatasetError(frame.depth_path + ": depth must be 16-bit single-channel");
    }
    check_size(out.depth_raw, frame.depth_path);
    if (layout == DatasetLayout::kSevenScenes) {
      // 7-Scenes marks missing depth with 65535; relume's convention is 0.
      out.depth_raw.setTo(0, out.depth_raw == 65535);
    }
  }
  return out;
}

}  // namespace relume::io
