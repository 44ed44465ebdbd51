#include "lib/io/ros_image.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <limits>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "lib/io/image_file.h"

namespace relume::io {
namespace {

void CheckSize(const RosImageView& m, size_t bytes_per_pixel) {
  if (m.width == 0 || m.height == 0) {
    throw RosImageError("empty image (" + std::to_string(m.width) + "x" + std::to_string(m.height) +
                        ")");
  }
  if (m.width > kMaxRosImageSide || m.height > kMaxRosImageSide) {
    throw RosImageError("image of " + std::to_string(m.width) + "x" + std::to_string(m.height) +
                        " pixels is larger than " + std::to_string(kMaxRosImageSide) +
                        " on a side");
  }
  const size_t row = size_t{m.width} * bytes_per_pixel;
  if (m.step < row) {
    throw RosImageError("step " + std::to_string(m.step) + " is shorter than a row of " +
                        std::to_string(m.width) + " '" + m.encoding + "' pixels (" +
                        std::to_string(row) + " bytes)");
  }
  // The last row needs only its pixels, not a whole step.
  const size_t need = size_t{m.step} * (m.height - 1) + row;
  if (!m.data || m.size < need) {
    throw RosImageError("data holds " + std::to_string(m.size) + " bytes; " +
                        std::to_string(m.width) + "x" + std::to_string(m.height) + " '" +
                        m.encoding + "' with step " + std::to_string(m.step) + " needs " +
                        std::to_string(need));
  }
}

bool HostIsBigEndian() {
  const uint16_t one = 1;
  uint8_t first;
  std::memcpy(&first, &one, 1);
  return first == 0;
}

template <typename T>
T ReadValue(const uint8_t* p, bool swap) {
  uint8_t b[sizeof(T)];
  std::memcpy(b, p, sizeof(T));
  if (swap) std::reverse(b, b + sizeof(T));
  T v;
  std::memcpy(&v, b, sizeof(T));
  return v;
}

// Metres to depth_raw; 0 for no reading, or for one past the 16-bit range (counted).
uint16_t RawFromMetres(double m, double depth_scale, size_t* out_of_range) {
  if (!std::isfinite(m) || m <= 0) return 0;
  const double raw = std::round(m * depth_scale);
  if (raw > 65535.0) {
    if (out_of_range) ++*out_of_range;
    return 0;
  }
  return static_cast<uint16_t>(raw);
}

void CheckDepthScale(double depth_scale) {
  if (!(depth_scale > 0) || !std::isfinite(depth_scale)) {
    throw RosImageError("depth_scale must be finite and > 0, got " + std::to_string(depth_scale));
  }
}

// Millimetres to depth_raw: exact (a copy) when depth_scale is 1000.
cv::Mat DepthFromMillimetres(const cv::Mat& mm, double depth_scale, size_t* out_of_range) {
  if (depth_scale == 1000.0) return mm.clone();
  cv::Mat out(mm.size(), CV_16UC1);
  for (int r = 0; r < mm.rows; ++r) {
    const uint16_t* in = mm.ptr<uint16_t>(r);
    uint16_t* o = out.ptr<uint16_t>(r);
    for (int c = 0; c < mm.cols; ++c) {
      o[c] = in[c] ? RawFromMetres(in[c] * 1e-3, depth_scale, out_of_range) : 0;
    }
  }
  return out;
}

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

}  // namespace

cv::Mat ColorFromRosImage(const RosImageView& m) {
  const std::string& e = m.encoding;
  int channels = 0;
  if (e == "rgb8" || e == "bgr8") channels = 3;
  if (e == "rgba8" || e == "bgra8") channels = 4;
  if (e == "mono8" || e == "8UC1") channels = 1;
  if (channels == 0) {
    throw RosImageError("colour encoding '" + e +
                        "' is not supported (rgb8, bgr8, rgba8, bgra8, mono8)");
  }
  CheckSize(m, channels);
  const cv::Mat view(static_cast<int>(m.height), static_cast<int>(m.width), CV_8UC(channels),
                     const_cast<uint8_t*>(m.data), m.step);
  cv::Mat out;
  if (e == "bgr8") out = view.clone();
  if (e == "rgb8") cv::cvtColor(view, out, cv::COLOR_RGB2BGR);
  if (e == "rgba8") cv::cvtColor(view, out, cv::COLOR_RGBA2BGR);
  if (e == "bgra8") cv::cvtColor(view, out, cv::COLOR_BGRA2BGR);
  if (channels == 1) cv::cvtColor(view, out, cv::COLOR_GRAY2BGR);
  return out;
}

cv::Mat DepthFromRosImage(const RosImageView& m, double depth_scale, size_t* out_of_range) {
  CheckDepthScale(depth_scale);
  const bool swap = (m.is_bigendian != 0) != HostIsBigEndian();
  if (m.encoding == "16UC1" || m.encoding == "mono16") {
    CheckSize(m, 2);
    cv::Mat mm(static_cast<int>(m.height), static_cast<int>(m.width), CV_16UC1);
    for (int r = 0; r < mm.rows; ++r) {
      const uint8_t* row = m.data + size_t{m.step} * r;
      uint16_t* o = mm.ptr<uint16_t>(r);
      for (int c = 0; c < mm.cols; ++c) o[c] = ReadValue<uint16_t>(row + 2 * c, swap);
    }
    return DepthFromMillimetres(mm, depth_scale, out_of_range);
  }
  if (m.encoding == "32FC1") {
    CheckSize(m, 4);
    cv::Mat out(static_cast<int>(m.height), static_cast<int>(m.width), CV_16UC1);
    for (int r = 0; r < out.rows; ++r) {
      const uint8_t* row = m.data + size_t{m.step} * r;
      uint16_t* o = out.ptr<uint16_t>(r);
      for (int c = 0; c < out.cols; ++c) {
        o[c] = RawFromMetres(ReadValue<float>(row + 4 * c, swap), depth_scale, out_of_range);
      }
    }
    return out;
  }
  throw RosImageError("depth encoding '" + m.encoding +
                      "' is not supported (16UC1 or mono16 in millimetres, 32FC1 in metres)");
}

cv::Mat ColorFromCompressed(const std::string& format, const uint8_t* data, size_t size) {
  const std::string f = Lower(format);
  std::string ext;
  // "jpeg", "png", or "rgb8; jpeg compressed bgr8": the codec is the word after the ';'.
  const std::string codec = f.find(';') == std::string::npos ? f : f.substr(f.find(';') + 1);
  if (codec.find("jpeg") != std::string::npos || codec.find("jpg") != std::string::npos)
    ext = ".jpg";
  if (codec.find("png") != std::string::npos) ext = ".png";
  if (ext.empty() || f.find("compresseddepth") != std::string::npos) {
    throw RosImageError("compressed colour format '" + format + "' is not supported (jpeg or png)");
  }
  cv::Mat img;
  try {
    img = DecodeImageBuffer(data, size, ext, cv::IMREAD_COLOR, "compressed image");
  } catch (const std::runtime_error& e) {
    throw RosImageError(e.what());
  }
  if (img.empty()) throw RosImageError("compressed image ('" + format + "') does not decode");
  return img;
}

cv::Mat DepthFromCompressed(const std::string& format, const uint8_t* data, size_t size,
                            double depth_scale, size_t* out_of_range) {
  CheckDepthScale(depth_scale);
  const std::string f = Lower(format);
  const bool transport = f.find("compresseddepth") != std::string::npos;
  const bool inverse = transport && f.rfind("32fc1", 0) == 0;
  if (transport && !inverse && f.rfind("16uc1", 0) != 0) {
    throw RosImageError("compressedDepth format '" + format +
                        "' is not supported (16UC1 or 32FC1)");
  }
  if (!transport && f.find("png") == std::string::npos) {
    throw RosImageError("compressed depth format '" + format +
                        "' is not supported (16UC1 or 32FC1 compressedDepth, or a 16-bit png)");
  }
  // compressed_depth_image_transport's header: the format enum (4 bytes), then two floats.
  constexpr size_t kHeader = 12;
  const size_t skip = transport ? kHeader : 0;
  if (size < skip) {
    throw RosImageError("compressedDepth data of " + std::to_string(size) +
                        " bytes is shorter than its 12-byte header");
  }
  cv::Mat q;
  try {
    q = DecodeImageBuffer(data + skip, size - skip, ".png", cv::IMREAD_UNCHANGED,
                          "compressed depth");
  } catch (const std::runtime_error& e) {
    throw RosImageError(e.what());
  }
  if (q.empty()) throw RosImageError("compressed depth ('" + format + "') does not decode");
  if (q.type() != CV_16UC1) {
    throw RosImageError("compressed depth ('" + format + "') decodes to a " +
                        std::to_string(q.channels()) + "-channel " +
                        (q.depth() == CV_8U ? "8" : "16") + "-bit image, not 16-bit grey");
  }
  if (!inverse) return DepthFromMillimetres(q, depth_scale, out_of_range);
  float a, b;
  std::memcpy(&a, data + 4, 4);
  std::memcpy(&b, data + 8, 4);
  if (HostIsBigEndian()) {
    a = ReadValue<float>(data + 4, true);
    b = ReadValue<float>(data + 8, true);
  }
  if (!std::isfinite(a) || !std::isfinite(b)) {
    throw RosImageError("compressedDepth header's quantisation (" + std::to_string(a) + ", " +
                        std::to_string(b) + ") is not finite");
  }
  cv::Mat out(q.size(), CV_16UC1);
  for (int r = 0; r < q.rows; ++r) {
    const uint16_t* in = q.ptr<uint16_t>(r);
    uint16_t* o = out.ptr<uint16_t>(r);
    for (int c = 0; c < q.cols; ++c) {
      o[c] = in[c] ? RawFromMetres(a / (in[c] - b), depth_scale, out_of_range) : 0;
    }
  }
  return out;
}

namespace {
// A Mat of the given type as an Image payload: rows packed, host (little-endian) order.
RosImageData Packed(const cv::Mat& m, int type, const char* type_name, const char* encoding) {
  if (m.type() != type) throw RosImageError(std::string("image is not ") + type_name);
  RosImageData d{static_cast<uint32_t>(m.rows),
                 static_cast<uint32_t>(m.cols),
                 encoding,
                 static_cast<uint32_t>(m.cols * m.elemSize()),
                 {}};
  d.data.resize(size_t{d.step} * d.height);
  for (int r = 0; r < m.rows; ++r) {
    std::memcpy(d.data.data() + size_t{d.step} * r, m.ptr(r), d.step);
  }
  return d;
}
}  // namespace

RosImageData RosImageFromBgr8(const cv::Mat& color_bgr8) {
  return Packed(color_bgr8, CV_8UC3, "CV_8UC3", "bgr8");
}

RosImageData RosImageFromDepth(const cv::Mat& depth_raw, double depth_scale) {
  CheckDepthScale(depth_scale);
  if (depth_raw.type() != CV_16UC1) throw RosImageError("depth image is not CV_16UC1");
  cv::Mat m(depth_raw.size(), CV_32FC1);
  for (int r = 0; r < m.rows; ++r) {
    const uint16_t* in = depth_raw.ptr<uint16_t>(r);
    float* o = m.ptr<float>(r);
    for (int c = 0; c < m.cols; ++c) {
      o[c] =
          in[c] ? static_cast<float>(in[c] / depth_scale) : std::numeric_limits<float>::quiet_NaN();
    }
  }
  return RosImageFromMono32F(m);
}

RosImageData RosImageFromMono32F(const cv::Mat& mono) {
  return Packed(mono, CV_32FC1, "CV_32FC1", "32FC1");
}

RosImageData RosImageFromMillimetres(const cv::Mat& depth_mm) {
  return Packed(depth_mm, CV_16UC1, "CV_16UC1", "16UC1");
}

RosImageData RosImageFromMono8(const cv::Mat& mono) {
  return Packed(mono, CV_8UC1, "CV_8UC1", "mono8");
}

core::CameraIntrinsics IntrinsicsFromCameraInfo(const RosCameraInfo& info) {
  if (info.width == 0 || info.height == 0 || info.width > kMaxRosImageSide ||
      info.height > kMaxRosImageSide) {
    throw RosImageError("CameraInfo size " + std::to_string(info.width) + "x" +
                        std::to_string(info.height) + " is not a camera's");
  }
  const auto& K = info.K;
  for (double k : K) {
    if (!std::isfinite(k)) throw RosImageError("CameraInfo K is not finite");
  }
  if (!(K[0] > 0) || !(K[4] > 0) || K[1] != 0 || K[3] != 0 || K[6] != 0 || K[7] != 0 || K[8] != 1) {
    throw RosImageError(
        "CameraInfo K is not a pinhole matrix [fx 0 cx; 0 fy cy; 0 0 1] with fx, fy > 0 (an "
        "uncalibrated camera publishes zeros: give a calibration file)");
  }
  core::CameraIntrinsics k;
  k.width = static_cast<int>(info.width);
  k.height = static_cast<int>(info.height);
  k.fx = K[0];
  k.cx = K[2];
  k.fy = K[4];
  k.cy = K[5];
  const std::string& model = info.distortion_model;
  const bool any = std::any_of(info.D.begin(), info.D.end(), [](double d) { return d != 0; });
  if (any) {
    if (model != "plumb_bob" && model != "rational_polynomial") {
      throw RosImageError("CameraInfo distortion model '" + model +
                          "' is not supported (plumb_bob or rational_polynomial)");
    }
    const size_t n = info.D.size();
    if (n != 4 && n != 5 && n != 8) {
      throw RosImageError("CameraInfo D has " + std::to_string(n) +
                          " coefficients; OpenCV's model takes 4, 5 or 8");
    }
    for (double d : info.D) {
      if (!std::isfinite(d)) throw RosImageError("CameraInfo D is not finite");
    }
    k.distortion = info.D;
  }
  return k;
}

RosCameraInfo CameraInfoFromIntrinsics(const core::CameraIntrinsics& k) {
  RosCameraInfo info;
  info.width = static_cast<uint32_t>(k.width);
  info.height = static_cast<uint32_t>(k.height);
  info.K = {k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1};
  info.D = k.distortion;
  if (info.D.empty()) info.D.assign(5, 0.0);
  info.distortion_model = info.D.size() == 8 ? "rational_polynomial" : "plumb_bob";
  return info;
}

}  // namespace relume::io
