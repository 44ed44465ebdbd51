#include "lib/io/calibration_io.h"

#include <cmath>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "lib/io/color_linearizer.h"

namespace relume::io {
namespace {

namespace fs = std::filesystem;

const char* kGood = R"(%YAML:1.0
---
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 500., 0., 319.5, 0., 510., 239.5, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0.1, -0.2, 0.001, 0.002, 0.05 ]
depth_scale: 1000.0
color_response: "gamma 2.2"
exposure: 2.0
)";

// ctest runs tests in parallel processes: each test writes into a folder of its own.
fs::path WriteCalib(const std::string& name, const std::string& text) {
  fs::path dir = fs::temp_directory_path() / "relume_calib_test" /
                 ::testing::UnitTest::GetInstance()->current_test_info()->name();
  fs::create_directories(dir);
  std::ofstream(dir / name) << text;
  return dir / name;
}

std::string Replace(std::string text, const std::string& from, const std::string& to) {
  size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return text.replace(at, from.size(), to);
}

std::string ErrorOf(const std::string& text) {
  try {
    LoadCalibration(WriteCalib("bad.yaml", text).string());
  } catch (const CalibrationError& e) {
    return e.what();
  }
  return "";
}

TEST(Calibration, LoadsEveryField) {
  core::CameraCalibration c = LoadCalibration(WriteCalib("good.yaml", kGood).string());
  EXPECT_EQ(c.intrinsics.width, 640);
  EXPECT_EQ(c.intrinsics.height, 480);
  EXPECT_DOUBLE_EQ(c.intrinsics.fx, 500);
  EXPECT_DOUBLE_EQ(c.intrinsics.fy, 510);
  EXPECT_DOUBLE_EQ(c.intrinsics.cx, 319.5);
  EXPECT_DOUBLE_EQ(c.intrinsics.cy, 239.5);
  ASSERT_EQ(c.intrinsics.distortion.size(), 5u);
  EXPECT_DOUBLE_EQ(c.intrinsics.distortion[4], 0.05);
  EXPECT_DOUBLE_EQ(c.depth_scale, 1000);
  EXPECT_EQ(c.response.kind(), core::CameraResponse::Kind::kGamma);
  EXPECT_DOUBLE_EQ(c.response.gamma(), 2.2);
  EXPECT_DOUBLE_EQ(c.exposure, 2.0);
}

TEST(Calibration, SaveThenLoadRoundTrips) {
  core::CameraCalibration c = LoadCalibration(WriteCalib("good.yaml", kGood).string());
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translate(Eigen::Vector3d(0.025, 0, 0));
  core::DepthCamera depth;
  depth.color_from_depth = T;
  depth.intrinsics = {c.intrinsics.width,  c.intrinsics.height, 580, 581, 320.5, 240.5,
                      {0.1, -0.2, 0, 0, 0}};
  c.depth_camera = depth;
  fs::path out = WriteCalib("saved.yaml", "");
  SaveCalibration(c, out.string());
  core::CameraCalibration d = LoadCalibration(out.string());
  EXPECT_EQ(d.intrinsics.width, c.intrinsics.width);
  EXPECT_EQ(d.intrinsics.distortion, c.intrinsics.distortion);
  EXPECT_DOUBLE_EQ(d.response.gamma(), 2.2);
  ASSERT_TRUE(d.depth_camera);
  EXPECT_TRUE(d.depth_camera->color_from_depth.isApprox(T));
  EXPECT_EQ(d.depth_camera->intrinsics.fx, 580);
  EXPECT_EQ(d.depth_camera->intrinsics.cy, 240.5);
  EXPECT_EQ(d.depth_camera->intrinsics.width, c.intrinsics.width);
  EXPECT_EQ(d.depth_camera->intrinsics.distortion, depth.intrinsics.distortion);
  EXPECT_FALSE(d.exposure_fixed);
  c.exposure_fixed = true;  // a camera that holds its exposure says so, and keeps saying so
  SaveCalibration(c, out.string());
  EXPECT_TRUE(LoadCalibration(out.string()).exposure_fixed);
  for (const char* yes : {"true", "1"}) {
    EXPECT_TRUE(
        LoadCalibration(
            WriteCalib("fixed.yaml", Replace(kGood, "exposure: 2.0",
                                             std::string("exposure: 2.0\nexposure_fixed: ") + yes))
                .string())
            .exposure_fixed)
        << yes;
  }
}

// One bad value per field; each message must name the file and the field.
struct BadCase {
  const char* field;
  const char* from;
  const char* to;
  const char* expect;
};

TEST(Calibration, EachBadFieldIsNamed) {
  const BadCase cases[] = {
      {"image_width", "image_width: 640", "image_width: -3", "[1, 65535]"},
      {"image_width", "image_width: 640", "image_width: wide", "expected an integer"},
      {"image_width", "image_width: 640\n", "", "missing"},
      {"image_height", "image_height: 480", "image_height: 0", "[1, 65535]"},
      {"camera_matrix", "500., 0., 319.5", "-500., 0., 319.5", "fx and fy must be > 0"},
      {"camera_matrix", "rows: 3\n   cols: 3", "rows: 1\n   cols: 9", "expected 3x3"},
      {"camera_matrix", "0., 0., 1. ]", "0., 0., 2. ]", "no skew"},
      {"camera_matrix", "500., 0., 319.5", ".nan, 0., 319.5", "NaN or Inf"},
      {"distortion_coefficients", "cols: 5\n   dt: d\n   data: [ 0.1, -0.2, 0.001, 0.002, 0.05 ]",
       "cols: 3\n   dt: d\n   data: [ 0.1, -0.2, 0.001 ]", "expected 0, 4, 5, 8, 12 or 14"},
      {"depth_scale", "depth_scale: 1000.0", "depth_scale: 0", "must be > 0"},
      {"depth_scale", "depth_scale: 1000.0", "depth_scale: .inf", "must be finite"},
      {"depth_scale", "depth_scale: 1000.0", "depth_scale: \"deep\"", "expected a number"},
      {"color_response", "\"gamma 2.2\"", "\"sepia\"", "expected 'srgb', 'linear', 'gamma <g>'"},
      {"color_response", "\"gamma 2.2\"", "\"gamma -1\"", "needs one exponent"},
      {"color_response", "\"gamma 2.2\"", "[ 0, 0.5, 1 ]", "needs 256 entries"},
      {"exposure", "exposure: 2.0", "exposure: -1", "must be > 0"},
      {"exposure_fixed", "exposure: 2.0", "exposure: 2.0\nexposure_fixed: maybe", "true or false"},
      {"colour_response", "exposure: 2.0", "exposure: 2.0\ncolour_response: srgb", "unknown field"},
  };
  for (const auto& c : cases) {
    std::string e = ErrorOf(Replace(kGood, c.from, c.to));
    EXPECT_NE(e.find("bad.yaml"), std::string::npos) << c.field << ": " << e;
    EXPECT_NE(e.find(std::string("field '") + c.field + "'"), std::string::npos) << e;
    EXPECT_NE(e.find(c.expect), std::string::npos) << c.field << ": " << e;
  }
}

TEST(Calibration, NonRigidExtrinsicIsRejected) {
  for (const std::string field : {"color_from_depth", "tracked_from_color"}) {
    std::string text =
        std::string(kGood) + field +
        ": !!opencv-matrix\n   rows: 4\n   cols: 4\n   dt: d\n"
        "   data: [ 2., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1. ]\n";
    std::string e = ErrorOf(text);
    EXPECT_NE(e.find("field '" + field + "'"), std::string::npos) << e;
    EXPECT_NE(e.find("rigid"), std::string::npos) << e;
  }
}

// A rig whose logged poses are another frame's keeps the colour camera's place through a save,
// and a calibration without one says the poses are the colour camera's.
TEST(Calibration, TheColourCamerasPlaceOnTheRigRoundTrips) {
  core::CameraCalibration c = LoadCalibration(WriteCalib("good.yaml", kGood).string());
  EXPECT_TRUE(c.tracked_from_color.isApprox(Eigen::Isometry3d::Identity(), 0));
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translate(Eigen::Vector3d(-0.025, 0.001, 0.002));
  T.rotate(Eigen::AngleAxisd(0.02, Eigen::Vector3d(0.3, 1, 0).normalized()));
  c.tracked_from_color = T;
  const fs::path out = WriteCalib("saved.yaml", "");
  SaveCalibration(c, out.string());
  const core::CameraCalibration d = LoadCalibration(out.string());
  EXPECT_TRUE(d.tracked_from_color.isApprox(T, 1e-12));
  const Eigen::Isometry3d world_from_tracked =
      Eigen::Translation3d(1, 2, 3) * Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ());
  EXPECT_TRUE(
      core::ColorPoseFromTracked(d, world_from_tracked).isApprox(world_from_tracked * T, 1e-12));
}

TEST(Calibration, ADepthCameraNeedsBothItsPoseAndItsMatrix) {
  const std::string pose =
      "color_from_depth: !!opencv-matrix\n   rows: 4\n   cols: 4\n   dt: d\n"
      "   data: [ 1., 0., 0., 0.025, 0., 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1. ]\n";
  const std::string matrix =
      "depth_camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
      "   data: [ 585., 0., 320., 0., 585., 240., 0., 0., 1. ]\n";
  std::string e = ErrorOf(std::string(kGood) + pose);
  EXPECT_NE(e.find("field 'depth_camera_matrix'"), std::string::npos) << e;
  EXPECT_NE(e.find("missing"), std::string::npos) << e;
  e = ErrorOf(std::string(kGood) + matrix);
  EXPECT_NE(e.find("field 'depth_camera_matrix'"), std::string::npos) << e;
  EXPECT_NE(e.find("color_from_depth"), std::string::npos) << e;
  const core::CameraCalibration c =
      LoadCalibration(WriteCalib("depth.yaml", std::string(kGood) + pose + matrix).string());
  ASSERT_TRUE(c.depth_camera);
  EXPECT_EQ(c.depth_camera->intrinsics.fx, 585);
  EXPECT_EQ(c.depth_camera->color_from_depth.translation().x(), 0.025);
}

TEST(Calibration, TableResponseMustBeMonotone) {
  std::string table = "[";
  for (int i = 0; i < 256; ++i)
    table += (i ? ", " : "") + std::to_string(i == 100 ? 0.0 : i / 255.0);
  table += "]";
  std::string e = ErrorOf(Replace(kGood, "\"gamma 2.2\"", table));
  EXPECT_NE(e.find("non-decreasing"), std::string::npos) << e;
}

TEST(Calibration, MissingAndMalformedFiles) {
  try {
    LoadCalibration("/no/such/camera.yaml");
    FAIL();
  } catch (const CalibrationError& e) {
    EXPECT_NE(std::string(e.what()).find("/no/such/camera.yaml"), std::string::npos);
  }
  std::string e = ErrorOf("%YAML:1.0\n---\nimage_width: [1, 2\n");
  EXPECT_NE(e.find("bad.yaml"), std::string::npos) << e;
}

TEST(Calibration, ShippedCalibrationsLoad) {
  for (const char* name : {"room_a.yaml", "tum_fr1.yaml", "tum_fr2.yaml", "tum_fr3.yaml",
                           "icl_nuim.yaml", "seven_scenes.yaml", "webcam_640x480.yaml"}) {
    const std::string path = std::string(RELUME_SOURCE_DIR) + "/calib/" + name;
    EXPECT_NO_THROW(LoadCalibration(path)) << path;
  }
  core::CameraCalibration fr1 =
      LoadCalibration(std::string(RELUME_SOURCE_DIR) + "/calib/tum_fr1.yaml");
  EXPECT_DOUBLE_EQ(fr1.intrinsics.fx, 517.3);  // TUM's published freiburg1 intrinsics
  EXPECT_DOUBLE_EQ(fr1.intrinsics.cy, 255.3);
  ASSERT_EQ(fr1.intrinsics.distortion.size(), 5u);
  EXPECT_DOUBLE_EQ(fr1.intrinsics.distortion[0], 0.2624);
}

// sRGB decode against the IEC 61966-2-1 closed form, and exposure division, at every code.
TEST(ColorLinearizer, SrgbMatchesTheClosedForm) {
  core::CameraCalibration c;
  c.response = core::CameraResponse::Srgb();
  c.exposure = 0.5;
  ColorLinearizer lin(c);
  for (int code = 0; code < 256; ++code) {
    const double v = code / 255.0;
    const double expected = (v <= 0.04045 ? v / 12.92 : std::pow((v + 0.055) / 1.055, 2.4)) / 0.5;
    EXPECT_NEAR(lin.Linear(static_cast<uint8_t>(code)), expected, 1e-6 * std::max(1.0, expected))
        << "code " << code;
  }
  EXPECT_FLOAT_EQ(lin.Linear(255), 2.0f);
  EXPECT_FLOAT_EQ(lin.Linear(0), 0.0f);
}

TEST(ColorLinearizer, FlagsSaturationAndRoundTripsCodes) {
  core::CameraCalibration c;
  ColorLinearizer lin(c);
  cv::Mat img(1, 3, CV_8UC3);
  img.at<cv::Vec3b>(0, 0) = {10, 20, 30};
  img.at<cv::Vec3b>(0, 1) = {255, 0, 0};
  img.at<cv::Vec3b>(0, 2) = {254, 254, 254};
  cv::Mat linear, sat;
  lin.LinearizeImage(img, &linear, &sat);
  EXPECT_EQ(sat.at<uint8_t>(0, 0), 0);
  EXPECT_EQ(sat.at<uint8_t>(0, 1), 255);
  EXPECT_EQ(sat.at<uint8_t>(0, 2), 0);
  cv::Mat back = lin.Encode(linear);
  EXPECT_EQ(cv::norm(back, img, cv::NORM_INF), 0) << "sRGB encode(decode(code)) must be the code";
  // Channel order: LinearRgb swaps OpenCV's BGR.
  Eigen::Vector3f rgb = lin.LinearRgb({10, 20, 30});
  EXPECT_FLOAT_EQ(rgb.x(), lin.Linear(30));
  EXPECT_FLOAT_EQ(rgb.z(), lin.Linear(10));
}

TEST(CameraResponse, GammaAndTableInvert) {
  core::CameraResponse g = core::CameraResponse::Gamma(2.2);
  for (int code : {0, 1, 17, 128, 254, 255}) {
    EXPECT_NEAR(g.ToLinear(static_cast<uint8_t>(code)), std::pow(code / 255.0, 2.2), 1e-6);
    EXPECT_EQ(g.ToCode(g.ToLinear(static_cast<uint8_t>(code))), code);
  }
  std::array<float, 256> t{};
  for (int i = 0; i < 256; ++i) t[i] = static_cast<float>(i * i) / (255.0f * 255.0f);
  core::CameraResponse tab = core::CameraResponse::Table(t);
  for (int code : {0, 3, 100, 255}) EXPECT_EQ(tab.ToCode(t[code]), code);
  EXPECT_EQ(core::CameraResponse::Srgb().ToCode(std::nanf("")), 0);
  EXPECT_EQ(core::CameraResponse::Srgb().ToCode(1e30f), 255);
}

}  // namespace
}  // namespace relume::io
