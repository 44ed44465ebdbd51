#include "lib/io/calibration_io.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <regex>
#include <set>
#include <sstream>
#include <vector>

#include <yaml-cpp/yaml.h>
#include <opencv2/core.hpp>

namespace relume::io {

namespace {

[[noreturn]] void Fail(const std::string& path, const std::string& field, const std::string& what) {
  throw CalibrationError(path + ": field '" + field + "': " + what);
}

std::string Num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

double FiniteScalar(const cv::FileNode& n, const std::string& path, const std::string& field) {
  if (!n.isReal() && !n.isInt()) Fail(path, field, "expected a number");
  double v = static_cast<double>(n);
  if (!std::isfinite(v)) Fail(path, field, "must be finite, got " + Num(v));
  return v;
}

cv::Mat ReadMatrix(const cv::FileNode& n, const std::string& path, const std::string& field) {
  cv::Mat m;
  try {
    if (n.isMap()) {
      // OpenCV allocates rows x cols before it reads the data: a corrupt size would ask for
      // gigabytes. No calibration matrix is larger than 4x4 (or 1x14).
      const cv::FileNode rows = n["rows"], cols = n["cols"], data = n["data"];
      if (!rows.isInt() || !cols.isInt() || static_cast<int>(rows) < 1 ||
          static_cast<int>(cols) < 1 || static_cast<int>(rows) > 16 ||
          static_cast<int>(cols) > 16 || !data.isSeq() ||
          data.size() != static_cast<size_t>(static_cast<int>(rows) * static_cast<int>(cols)))
        Fail(path, field, "needs rows and cols within 1..16 and rows x cols data");
      n >> m;
    } else if (n.isSeq()) {
      std::vector<double> v;
      n >> v;
      m = cv::Mat(v, true).reshape(1, 1);
    }
  } catch (const cv::Exception& e) {
    Fail(path, field, std::string("not a matrix: ") + e.err);
  }
  if (m.empty() && !(n.isSeq() && n.size() == 0)) Fail(path, field, "expected an !!opencv-matrix");
  m.convertTo(m, CV_64F);
  for (int i = 0; i < static_cast<int>(m.total()); ++i) {
    if (!std::isfinite(m.at<double>(i))) Fail(path, field, "contains NaN or Inf");
  }
  return m;
}

}  // namespace

namespace {
core::CameraCalibration ReadCalibration(const std::string& path);
}  // namespace

core::CameraCalibration LoadCalibration(const std::string& path) {
  // OpenCV's FileStorage asserts (cv::Exception) on some malformed files as it reads nodes: the
  // error must still name the file.
  try {
    return ReadCalibration(path);
  } catch (const CalibrationError&) {
    throw;
  } catch (const cv::Exception& e) {
    throw CalibrationError(path + ": malformed calibration file: " + e.err);
  } catch (const std::exception& e) {
    throw CalibrationError(path + ": malformed calibration file: " + e.what());
  }
}

namespace {

// OpenCV 4.6's FileStorage parser loops forever on some malformed YAML (fuzz/run.sh found
// several: stray directives, a second document), asserts on others, and allocates what a
// matrix header claims. So it never sees the file: yaml-cpp reads it, its shape is checked (a
// map of scalars, lists of scalars, and !!opencv-matrix maps of rows, cols, dt and data), and
// OpenCV parses a canonical text written from that, in the form it writes itself.
std::string CanonicalCalibrationText(const std::string& path) {
  constexpr uintmax_t kMaxBytes = 1 << 20;
  if (std::filesystem::file_size(path) > kMaxBytes)
    throw CalibrationError(path + ": larger than 1 MiB; not a calibration file");
  std::ifstream in(path);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  // OpenCV's header "%YAML:1.0" is not a YAML 1.2 directive: yaml-cpp reads the rest.
  if (!text.empty() && text[0] == '%') {
    const std::string first = text.substr(0, text.find('\n'));
    static const std::regex kHeader(R"(^%YAML[: ]1\.[0-2]\s*$)");
    if (!std::regex_match(first, kHeader))
      throw CalibrationError(path + ":1: expected the header '%YAML:1.0', got '" +
                             first.substr(0, 40) + "'");
    text.replace(0, first.size(), "");
  }
  // One document: a "---" only before any content, no "..." (yaml-cpp 0.7's LoadAll loops
  // forever on some inputs, a lone "," among them, so documents are counted here).
  {
    std::istringstream lines(text);
    bool content = false;
    int number = 0;
    for (std::string l; std::getline(lines, l);) {
      ++number;
      const bool marker = l.rfind("---", 0) == 0 || l.rfind("...", 0) == 0;
      if (marker && (content || l[0] == '.')) {
        throw CalibrationError(path + ":" + std::to_string(number) +
                               ": a second YAML document; a calibration file holds one");
      }
      const size_t first = l.find_first_not_of(" \t\r");
      if (!marker && first != std::string::npos && l[first] != '#') content = true;
    }
  }
  std::vector<YAML::Node> docs(1);
  try {
    docs[0] = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw CalibrationError(path + ": malformed YAML: " + e.what());
  }
  if (!docs[0].IsMap())
    throw CalibrationError(path + ": expected one YAML document, a map of calibration fields");
  static const std::regex kKey(R"(^[A-Za-z_][A-Za-z0-9_]{0,63}$)");
  // YAML's .inf and .nan pass through as numbers, for the field checks to name.
  static const std::regex kNumber(
      R"(^([-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?|[-+]?\.(inf|Inf|INF)|\.(nan|NaN|NAN))$)");
  static const std::regex kText(R"(^[A-Za-z0-9 ._+-]{0,64}$)");
  auto line = [&](const YAML::Node& n) { return path + ":" + std::to_string(n.Mark().line + 1); };
  // A plain number as it was written (so integers stay integers); anything else quoted.
  auto scalar = [&](const YAML::Node& n, const std::string& key) -> std::string {
    const std::string& v = n.Scalar();
    if (n.Tag() != "!" && std::regex_match(v, kNumber)) return v;
    if (!std::regex_match(v, kText)) {
      throw CalibrationError(line(n) + ": field '" + key + "': '" + v.substr(0, 40) +
                             "' is neither a number nor a plain word");
    }
    return "\"" + v + "\"";
  };
  auto list = [&](const YAML::Node& n, const std::string& key) {
    std::string out = "[";
    for (size_t i = 0; i < n.size(); ++i) {
      if (!n[i].IsScalar())
        throw CalibrationError(line(n) + ": field '" + key + "': a list of numbers");
      out += (i ? ", " : " ") + scalar(n[i], key);
    }
    return out + " ]";
  };
  std::string out = "%YAML:1.0\n---\n";
  for (const auto& kv : docs[0]) {
    const std::string key = kv.first.IsScalar() ? kv.first.Scalar() : "";
    if (!std::regex_match(key, kKey))
      throw CalibrationError(line(kv.first) + ": '" + key.substr(0, 40) + "' is not a field name");
    const YAML::Node& v = kv.second;
    if (v.IsScalar()) {
      out += key + ": " + scalar(v, key) + "\n";
    } else if (v.IsSequence()) {
      out += key + ": " + list(v, key) + "\n";
    } else if (v.IsMap()) {
      const YAML::Node rows = v["rows"], cols = v["cols"], dt = v["dt"], data = v["data"];
      auto small = [](const YAML::Node& n) {
        return n && n.IsScalar() && std::regex_match(n.Scalar(), std::regex(R"(^\d{1,2}$)")) &&
               std::stoi(n.Scalar()) >= 1 && std::stoi(n.Scalar()) <= 16;
      };
      if (v.size() != 4 || !small(rows) || !small(cols) || !dt || !dt.IsScalar() ||
          !std::regex_match(dt.Scalar(), std::regex("^[ucswifd]$")) || !data ||
          !data.IsSequence() ||
          data.size() != static_cast<size_t>(std::stoi(rows.Scalar()) * std::stoi(cols.Scalar())))
        throw CalibrationError(line(v) + ": field '" + key +
                               "': an !!opencv-matrix needs rows and cols in 1..16, dt and "
                               "rows x cols data");
      out += key + ": !!opencv-matrix\n   rows: " + rows.Scalar() + "\n   cols: " + cols.Scalar() +
             "\n   dt: " + dt.Scalar() + "\n   data: " + list(data, key) + "\n";
    } else {
      throw CalibrationError(line(v) + ": field '" + key + "' is empty");
    }
  }
  return out;
}

// A 4x4 rigid transform in metres.
Eigen::Isometry3d ReadRigid(const cv::FileNode& root, const std::string& path, const char* key) {
  cv::Mat T = ReadMatrix(root[key], path, key);
  if (T.rows != 4 || T.cols != 4) Fail(path, key, "expected a 4x4 matrix");
  Eigen::Matrix4d M;
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) M(i, j) = T.at<double>(i, j);
  }
  Eigen::Matrix3d R = M.topLeftCorner<3, 3>();
  if ((R * R.transpose() - Eigen::Matrix3d::Identity()).norm() > 1e-5 || R.determinant() < 0 ||
      M.row(3).transpose() != Eigen::Vector4d(0, 0, 0, 1)) {
    Fail(path, key, "not a rigid transform (rotation must be orthonormal)");
  }
  Eigen::Isometry3d out;
  out.matrix() = M;
  return out;
}

// Reads a 3x3 pinhole matrix [fx 0 cx; 0 fy cy; 0 0 1] from root[key] into *k.
void ReadCameraMatrix(const cv::FileNode& root, const std::string& path, const char* key,
                      core::CameraIntrinsics* k) {
  if (root[key].empty()) Fail(path, key, "missing");
  cv::Mat K = ReadMatrix(root[key], path, key);
  if (K.rows != 3 || K.cols != 3) {
    Fail(path, key, "expected 3x3, got " + std::to_string(K.rows) + "x" + std::to_string(K.cols));
  }
  k->fx = K.at<double>(0, 0);
  k->fy = K.at<double>(1, 1);
  k->cx = K.at<double>(0, 2);
  k->cy = K.at<double>(1, 2);
  if (!(k->fx > 0) || !(k->fy > 0)) {
    Fail(path, key, "fx and fy must be > 0, got fx=" + Num(k->fx) + " fy=" + Num(k->fy));
  }
  if (K.at<double>(0, 1) != 0 || K.at<double>(1, 0) != 0 || K.at<double>(2, 0) != 0 ||
      K.at<double>(2, 1) != 0 || K.at<double>(2, 2) != 1) {
    Fail(path, key, "expected [fx 0 cx; 0 fy cy; 0 0 1] (no skew)");
  }
}

// Reads OpenCV distortion coefficients, when root[key] is present, into k->distortion.
void ReadDistortion(const cv::FileNode& root, const std::string& path, const char* key,
                    core::CameraIntrinsics* k) {
  if (root[key].empty()) return;
  cv::Mat d = ReadMatrix(root[key], path, key);
  const int n = static_cast<int>(d.total());
  if (n != 0 && n != 4 && n != 5 && n != 8 && n != 12 && n != 14) {
    Fail(path, key, "expected 0, 4, 5, 8, 12 or 14 coefficients, got " + std::to_string(n));
  }
  if (d.rows != 1 && d.cols != 1 && n != 0) Fail(path, key, "expected a row or column vector");
  bool any = false;
  for (int i = 0; i < n; ++i) any |= d.at<double>(i) != 0;
  if (any) k->distortion.assign(d.ptr<double>(), d.ptr<double>() + n);
}

core::CameraCalibration ReadCalibration(const std::string& path) {
  if (!std::filesystem::is_regular_file(path)) {
    throw CalibrationError(path + ": calibration file not found");
  }
  const std::string canonical = CanonicalCalibrationText(path);
  cv::FileStorage fs;
  try {
    if (!fs.open(canonical,
                 cv::FileStorage::READ | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML)) {
      throw CalibrationError(path + ": cannot open calibration file");
    }
  } catch (const cv::Exception& e) {
    throw CalibrationError(path + ": malformed calibration file: " + e.err);
  }
  core::CameraCalibration c;
  c.source = path;
  auto root = fs.root();

  for (const char* f : {"image_width", "image_height"}) {
    if (root[f].empty()) Fail(path, f, "missing");
    if (!root[f].isInt()) Fail(path, f, "expected an integer");
    int v = static_cast<int>(root[f]);
    if (v <= 0 || v > 65535) Fail(path, f, "must be in [1, 65535], got " + std::to_string(v));
    (std::string(f) == "image_width" ? c.intrinsics.width : c.intrinsics.height) = v;
  }

  ReadCameraMatrix(root, path, "camera_matrix", &c.intrinsics);
  ReadDistortion(root, path, "distortion_coefficients", &c.intrinsics);

  if (!root["depth_scale"].empty()) {
    c.depth_scale = FiniteScalar(root["depth_scale"], path, "depth_scale");
    if (!(c.depth_scale > 0)) Fail(path, "depth_scale", "must be > 0, got " + Num(c.depth_scale));
  }

  if (!root["exposure"].empty()) {
    c.exposure = FiniteScalar(root["exposure"], path, "exposure");
    if (!(c.exposure > 0)) Fail(path, "exposure", "must be > 0, got " + Num(c.exposure));
  }

  if (const cv::FileNode e = root["exposure_fixed"]; !e.empty()) {
    const std::string s = e.isString() ? static_cast<std::string>(e)
                          : e.isInt()  ? std::to_string(static_cast<int>(e))
                                       : "";
    if (s != "true" && s != "false" && s != "1" && s != "0") {
      Fail(path, "exposure_fixed", "must be true or false");
    }
    c.exposure_fixed = s == "true" || s == "1";
  }

  if (const cv::FileNode r = root["color_response"]; !r.empty()) {
    if (r.isString()) {
      std::string s = static_cast<std::string>(r);
      std::istringstream words(s);
      std::string kind;
      words >> kind;
      if (kind == "srgb" && words.eof()) {
        c.response = core::CameraResponse::Srgb();
      } else if (kind == "linear" && words.eof()) {
        c.response = core::CameraResponse::Linear();
      } else if (kind == "gamma") {
        double g = 0;
        std::string rest;
        if (!(words >> g) || (words >> rest) || !std::isfinite(g) || !(g > 0) || g > 10) {
          Fail(path, "color_response",
               "'gamma <g>' needs one exponent in (0, 10], got '" + s + "'");
        }
        c.response = core::CameraResponse::Gamma(g);
      } else {
        Fail(path, "color_response",
             "expected 'srgb', 'linear', 'gamma <g>' or a 256-entry table, got '" + s + "'");
      }
    } else if (r.isSeq()) {
      if (r.size() != 256) {
        Fail(path, "color_response", "a table needs 256 entries, got " + std::to_string(r.size()));
      }
      std::array<float, 256> table{};
      for (int i = 0; i < 256; ++i) {
        double v = FiniteScalar(r[i], path, "color_response");
        if (v < 0 || v > 1) Fail(path, "color_response", "table entries must be in [0, 1]");
        if (i > 0 && v < table[i - 1]) {
          Fail(path, "color_response",
               "table must be non-decreasing (entry " + std::to_string(i) + ")");
        }
        table[i] = static_cast<float>(v);
      }
      c.response = core::CameraResponse::Table(table);
    } else {
      Fail(path, "color_response", "expected a string or a list of 256 numbers");
    }
  }

  if (!root["tracked_from_color"].empty()) {
    c.tracked_from_color = ReadRigid(root, path, "tracked_from_color");
  }
  if (!root["color_from_depth"].empty()) {
    core::DepthCamera depth;
    depth.color_from_depth = ReadRigid(root, path, "color_from_depth");
    depth.intrinsics.width = c.intrinsics.width;
    depth.intrinsics.height = c.intrinsics.height;
    ReadCameraMatrix(root, path, "depth_camera_matrix", &depth.intrinsics);
    ReadDistortion(root, path, "depth_distortion_coefficients", &depth.intrinsics);
    c.depth_camera = depth;
  } else {
    for (const char* f : {"depth_camera_matrix", "depth_distortion_coefficients"}) {
      if (!root[f].empty()) Fail(path, f, "needs color_from_depth (the depth camera's pose)");
    }
  }

  for (const auto& key : root.keys()) {
    static const std::set<std::string> known = {"image_width",
                                                "image_height",
                                                "camera_matrix",
                                                "distortion_coefficients",
                                                "depth_scale",
                                                "color_response",
                                                "exposure",
                                                "color_from_depth",
                                                "exposure_fixed",
                                                "depth_camera_matrix",
                                                "depth_distortion_coefficients",
                                                "tracked_from_color"};
    if (!known.count(key)) Fail(path, key, "unknown field");
  }
  return c;
}
}  // namespace

namespace {
cv::Mat RigidMat(const Eigen::Isometry3d& T) {
  cv::Mat M(4, 4, CV_64F);
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) M.at<double>(i, j) = T.matrix()(i, j);
  }
  return M;
}

void WriteIntrinsics(const core::CameraIntrinsics& k, const char* matrix_key,
                     const char* distortion_key, cv::FileStorage* fs) {
  cv::Mat K = (cv::Mat_<double>(3, 3) << k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1);
  *fs << matrix_key << K;
  std::vector<double> d = k.distortion;
  if (d.empty()) d.assign(5, 0.0);
  *fs << distortion_key << cv::Mat(d, true).reshape(1, 1);
}
}  // namespace

void SaveCalibration(const core::CameraCalibration& c, const std::string& path) {
  cv::FileStorage fs(path, cv::FileStorage::WRITE | cv::FileStorage::FORMAT_YAML);
  if (!fs.isOpened()) throw CalibrationError(path + ": cannot write calibration file");
  fs << "image_width" << c.intrinsics.width;
  fs << "image_height" << c.intrinsics.height;
  WriteIntrinsics(c.intrinsics, "camera_matrix", "distortion_coefficients", &fs);
  fs << "depth_scale" << c.depth_scale;
  switch (c.response.kind()) {
    case core::CameraResponse::Kind::kTable: {
      fs << "color_response"
         << "[";
      for (float v : c.response.table()) fs << v;
      fs << "]";
      break;
    }
    default:
      fs << "color_response" << c.response.Describe();
  }
  fs << "exposure" << c.exposure;
  if (c.exposure_fixed) fs << "exposure_fixed" << 1;
  if (!c.tracked_from_color.isApprox(Eigen::Isometry3d::Identity(), 0)) {
    fs << "tracked_from_color" << RigidMat(c.tracked_from_color);
  }
  if (c.depth_camera) {
    fs << "color_from_depth" << RigidMat(c.depth_camera->color_from_depth);
    WriteIntrinsics(c.depth_camera->intrinsics, "depth_camera_matrix",
                    "depth_distortion_coefficients", &fs);
  }
}

core::CameraCalibration NominalCalibration(int width, int height, double hfov_deg,
                                           double depth_scale) {
  core::CameraCalibration c;
  c.source = "nominal";
  const double f = 0.5 * width / std::tan(0.5 * hfov_deg * M_PI / 180.0);
  c.intrinsics = {width, height, f, f, (width - 1) / 2.0, (height - 1) / 2.0, {}};
  c.depth_scale = depth_scale;
  return c;
}

core::CameraCalibration CalibrationForStream(const std::string& path, int width, int height,
                                             double depth_scale) {
  if (path.empty()) return NominalCalibration(width, height, 60.0, depth_scale);
  core::CameraCalibration c = LoadCalibration(path);
  if (c.intrinsics.width != width || c.intrinsics.height != height) {
    throw CalibrationError(path + ": calibration is for " + std::to_string(c.intrinsics.width) +
                           "x" + std::to_string(c.intrinsics.height) + ", the stream is " +
                           std::to_string(width) + "x" + std::to_string(height));
  }
  return c;
}

}  // namespace relume::io
