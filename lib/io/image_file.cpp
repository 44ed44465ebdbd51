#include "lib/io/image_file.h"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <regex>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>

#include "lib/io/rgbd_dataset.h"

namespace relume::io {
namespace fs = std::filesystem;

namespace {
void EnableOpenExr() {
  setenv("OPENCV_IO_ENABLE_OPENEXR", "1", 0);
}

std::string Extension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  for (auto& c : ext) c = static_cast<char>(std::tolower(c));
  return ext;
}
}  // namespace

void WriteImage(const std::string& path, const cv::Mat& image) {
  if (image.empty()) throw std::runtime_error(path + ": refusing to write an empty image");
  const std::string ext = Extension(path);
  const fs::path parent = fs::path(path).parent_path();
  if (!parent.empty()) {
    std::error_code ec;
    fs::create_directories(parent, ec);
    if (ec) throw std::runtime_error(parent.string() + ": cannot create: " + ec.message());
  }
  cv::Mat out = image;
  bool ok = false;
  try {
    if (ext == ".exr") {
      EnableOpenExr();
      if (image.depth() != CV_32F)
        image.convertTo(out, CV_32F, image.depth() == CV_8U ? 1 / 255.0 : 1.0);
      ok = cv::imwrite(path, out);
    } else if (ext == ".png" || ext == ".jpg" || ext == ".jpeg") {
      if (image.depth() == CV_32F || image.depth() == CV_64F) {
        cv::Mat clamped;
        cv::min(cv::max(image, 0.0), 1.0, clamped);
        clamped.setTo(0, clamped != clamped);  // NaN (no estimate) to black
        clamped.convertTo(out, CV_8U, 255.0);
      }
      ok = cv::imwrite(path, out);
    } else {
      throw std::runtime_error(path + ": unsupported image extension '" + ext +
                               "' (use .png, .jpg or .exr)");
    }
  } catch (const cv::Exception& e) {
    throw std::runtime_error(path + ": cannot write image: " + e.err);
  }
  if (!ok) throw std::runtime_error(path + ": cannot write image");
}

cv::Mat ReadImage(const std::string& path) {
  if (!fs::exists(path)) throw std::runtime_error(path + ": file not found");
  const std::string ext = Extension(path);
  if (ext == ".exr") EnableOpenExr();
  cv::Mat m;
  try {
    m = cv::imread(path, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    throw std::runtime_error(path + ": cannot read image: " + e.err);
  }
  if (m.empty()) throw std::runtime_error(path + ": cannot decode image");
  return m;
}

std::string ExpandPattern(const std::string& pattern, const std::string& name, uint64_t seq,
                          int64_t stamp_ns) {
  static const std::regex kField(R"(\{(name|seq|stamp|stamp_ns)(?::0(\d))?\})");
  std::string out;
  auto begin = std::sregex_iterator(pattern.begin(), pattern.end(), kField);
  size_t last = 0;
  for (auto it = begin; it != std::sregex_iterator(); ++it) {
    const std::smatch& m = *it;
    out += pattern.substr(last, m.position() - last);
    const std::string field = m[1];
    if (field == "name") {
      out += name;
    } else if (field == "seq") {
      char buf[32];
      const int width = m[2].matched ? std::stoi(m[2]) : 0;
      std::snprintf(buf, sizeof buf, "%0*llu", width, static_cast<unsigned long long>(seq));
      out += buf;
    } else if (field == "stamp") {
      out += FormatStamp(stamp_ns);
    } else {
      out += std::to_string(stamp_ns);
    }
    last = m.position() + m.length();
  }
  out += pattern.substr(last);
  return out;
}

}  // namespace relume::io
