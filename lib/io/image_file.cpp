#include "lib/io/image_file.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <regex>
#include <stdexcept>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "lib/io/durable_file.h"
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

bool WritesFloat(const std::string& path) {
  return Extension(path) == ".exr";
}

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
  try {
    if (ext == ".exr") {
      EnableOpenExr();
      if (image.depth() != CV_32F)
        image.convertTo(out, CV_32F, image.depth() == CV_8U ? 1 / 255.0 : 1.0);
      // OpenCV encodes EXR only to a file: write it beside the target and rename it into place,
      // so that a full disk never leaves a truncated image under the final name.
      const std::string tmp = path + ".partial.exr";
      std::error_code ec;
      if (!cv::imwrite(tmp, out) || fs::file_size(tmp, ec) == 0 || ec) {
        fs::remove(tmp, ec);
        throw std::runtime_error(path + ": cannot write image");
      }
      fs::rename(tmp, path, ec);
      if (ec) {
        fs::remove(tmp, ec);
        throw std::runtime_error(path + ": cannot write image: " + ec.message());
      }
    } else if (ext == ".png" || ext == ".jpg" || ext == ".jpeg") {
      if (image.depth() == CV_32F || image.depth() == CV_64F) {
        cv::Mat clamped;
        cv::min(cv::max(image, 0.0), 1.0, clamped);
        clamped.setTo(0, clamped != clamped);  // NaN (no estimate) to black
        clamped.convertTo(out, CV_8U, 255.0);
      }
      std::vector<uint8_t> bytes;
      if (!cv::imencode(ext, out, bytes)) throw std::runtime_error(path + ": cannot encode image");
      WriteFileAtomically(path, bytes);
    } else {
      throw std::runtime_error(path + ": unsupported image extension '" + ext +
                               "' (use .png, .jpg or .exr)");
    }
  } catch (const cv::Exception& e) {
    throw std::runtime_error(path + ": cannot write image: " + e.err);
  }
}

cv::Mat DecodeImageBuffer(const uint8_t* data, size_t size, const std::string& ext,
                          int imread_flags, const std::string& what) {
  auto starts = [&](std::initializer_list<uint8_t> magic) {
    return size >= magic.size() && std::equal(magic.begin(), magic.end(), data);
  };
  auto too_large = [&](int64_t w, int64_t h) {
    return w < 1 || h < 1 || w > kMaxImagePixels || h > kMaxImagePixels || w * h > kMaxImagePixels;
  };
  // OpenCV's own bound on a decoded image, for the formats whose size is not read here. Set
  // once: setenv beside another thread's getenv is a race.
  static const bool pixel_limit_set =
      setenv("OPENCV_IO_MAX_IMAGE_PIXELS", std::to_string(kMaxImagePixels).c_str(), 0) == 0;
  (void)pixel_limit_set;
  // imdecode reads a Mat header over the bytes; it copies nothing.
  const cv::Mat bytes(1, static_cast<int>(std::min<size_t>(size, INT32_MAX)), CV_8UC1,
                      const_cast<uint8_t*>(data));
  try {
    if (ext == ".png") {
      if (!starts({0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'}) || size < 24)
        throw std::runtime_error(what + ": not a PNG file");
      auto be32 = [&](size_t at) {
        return (int64_t{data[at]} << 24) | (int64_t{data[at + 1]} << 16) |
               (int64_t{data[at + 2]} << 8) | int64_t{data[at + 3]};
      };
      if (too_large(be32(16), be32(20))) {
        throw std::runtime_error(what + ": PNG declares " + std::to_string(be32(16)) + "x" +
                                 std::to_string(be32(20)) + " pixels");
      }
      return cv::imdecode(bytes, imread_flags);
    }
    if (ext == ".jpg" || ext == ".jpeg") {
      if (!starts({0xff, 0xd8, 0xff})) throw std::runtime_error(what + ": not a JPEG file");
      return cv::imdecode(bytes, imread_flags);
    }
  } catch (const cv::Exception& e) {
    throw std::runtime_error(what + ": cannot read image: " + e.err);
  }
  throw std::runtime_error(what + ": unsupported image format '" + ext + "' (use .png or .jpg)");
}

cv::Mat DecodeImageFile(const std::string& path, int imread_flags) {
  if (!fs::exists(path)) throw std::runtime_error(path + ": file not found");
  const std::string ext = Extension(path);
  if (ext == ".exr") {
    std::ifstream in(path, std::ios::binary);
    char magic[4] = {};
    in.read(magic, 4);
    if (in.gcount() != 4 || std::memcmp(magic, "\x76\x2f\x31\x01", 4) != 0)
      throw std::runtime_error(path + ": not an EXR file");
    EnableOpenExr();
    try {
      return cv::imread(path, imread_flags);
    } catch (const cv::Exception& e) {
      throw std::runtime_error(path + ": cannot read image: " + e.err);
    }
  }
  if (ext != ".png" && ext != ".jpg" && ext != ".jpeg") {
    throw std::runtime_error(path + ": unsupported image extension '" + ext +
                             "' (use .png, .jpg or .exr)");
  }
  std::ifstream in(path, std::ios::binary);
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                             std::istreambuf_iterator<char>());
  return DecodeImageBuffer(bytes.data(), bytes.size(), ext, imread_flags, path);
}

cv::Mat ReadImage(const std::string& path) {
  const cv::Mat m = DecodeImageFile(path, cv::IMREAD_UNCHANGED);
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
