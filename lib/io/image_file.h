#pragma once
// Image files by extension: .png (8-bit or 16-bit), .jpg, and .exr (float, linear). Debian's
// OpenCV decodes EXR only with OPENCV_IO_ENABLE_OPENEXR=1 set before its first EXR call; these
// functions set it, so all EXR traffic must go through them.

#include <cstdint>
#include <string>

#include <opencv2/core.hpp>

namespace relume::io {

// Writes image to path; the extension picks the format. 32-bit float images go to .exr as they
// are; to .png/.jpg they are clamped to [0, 1] and scaled to 8 bits (no response applied: encode
// first if display codes are wanted). Throws std::runtime_error naming the path on failure.
void WriteImage(const std::string& path, const cv::Mat& image);
// Whether WriteImage keeps float values as they are at path (an .exr, in any case).
bool WritesFloat(const std::string& path);

// Reads an image; EXR as CV_32F with its channels, others as stored (IMREAD_UNCHANGED).
cv::Mat ReadImage(const std::string& path);

// Decodes path with the decoder its extension names (.png, .jpg/.jpeg, .exr) and no other, with
// cv::imread's flags. OpenCV otherwise picks a decoder by the file's first bytes, and Debian's
// hands unknown ones to GDAL and GDCM, which abort on malformed input (found by fuzz/run.sh).
// A file whose first bytes are not its format's, or whose declared size exceeds kMaxImagePixels,
// is a std::runtime_error naming the path; a file that then fails to decode gives an empty Mat.
inline constexpr int64_t kMaxImagePixels = int64_t{1} << 27;  // 134 Mpx
cv::Mat DecodeImageFile(const std::string& path, int imread_flags);
// The same checks and decoder choice for bytes in memory: ext is ".png" or ".jpg"; `what`
// names the source in errors.
cv::Mat DecodeImageBuffer(const uint8_t* data, size_t size, const std::string& ext,
                          int imread_flags, const std::string& what);

// Expands {name}, {seq}, {seq:0N}, {stamp} (seconds, TUM style) and {stamp_ns} in a pattern.
std::string ExpandPattern(const std::string& pattern, const std::string& name, uint64_t seq,
                          int64_t stamp_ns);

}  // namespace relume::io
