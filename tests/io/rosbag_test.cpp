// ROS 1 bags: bags written by python3-rosbag (tests/io/make_test_bag.py, an implementation
// independent of relume's) read back to their closed-form content; every bad bag refused with
// the bag, the topic and the message index; and relume's writer round-trips a TUM sequence bit for
// bit through the shipped launch files.
#include "lib/geometry/depth_registration.h"
#include "lib/io/rosbag_log.h"

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "apps/relume/cli.h"
#include "lib/io/image_file.h"
#include "lib/io/tum_writer.h"

namespace relume::io {
namespace {

namespace fs = std::filesystem;

fs::path Dir() {
  const fs::path d = fs::temp_directory_path() / "relume_rosbag_test";
  fs::create_directories(d);
  return d;
}

bool HavePythonRosbag() {
  static const bool ok = std::system(
                             "/usr/bin/python3 -c 'import rosbag, sensor_msgs.msg, tf2_msgs.msg' "
                             ">/dev/null 2>&1") == 0;
  return ok;
}

// The test bag of the given variant, written by python3-rosbag.
std::string Bag(const std::string& variant) {
  const fs::path out = Dir() / (variant + ".bag");
  const std::string cmd = "/usr/bin/python3 " + std::string(RELUME_SOURCE_DIR) +
                          "/tests/io/make_test_bag.py " + out.string() + " " + variant;
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  return out.string();
}

#define REQUIRE_PYTHON_ROSBAG()                                                         \
  if (!HavePythonRosbag())                                                              \
  GTEST_SKIP() << "python3-rosbag (with python3-sensor-msgs, python3-tf2-msgs) is not " \
                  "installed: scripts/install-deps.sh installs it"

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "no error";
}

constexpr int W = 8, H = 6;

double ColourStampS(int i) {
  return 100.0 + i / 30.0;
}

void ExpectFrameContent(const BagFrame& f, int i, double depth_scale, double depth_unit_m) {
  for (int r = 0; r < H; ++r) {
    for (int c = 0; c < W; ++c) {
      const cv::Vec3b p = f.color_bgr8.at<cv::Vec3b>(r, c);
      ASSERT_EQ(p, cv::Vec3b(250 - r, 20 + 2 * c + i, 10 * r + c)) << i << " " << r << " " << c;
      const uint16_t raw = f.depth_raw.at<uint16_t>(r, c);
      if ((r == 0 && c == 0) || (r == 5 && c == 7 && depth_scale * 20 > 65535)) {
        EXPECT_EQ(raw, 0) << r << " " << c;
        continue;
      }
      const double m = r == 5 && c == 7 ? 20.0 : 0.5 + 0.1 * r + 0.01 * c + 0.001 * i;
      // The bag holds the depth rounded to its own unit, then relume's.
      const double in_bag =
          depth_unit_m > 0 ? std::round(m / depth_unit_m) * depth_unit_m : static_cast<float>(m);
      EXPECT_EQ(raw, std::lround(in_bag * depth_scale)) << r << " " << c;
    }
  }
}

// world_from_kinect(t) = translation (t - 100, 0, 1); kinect_from_optical = (0.1, 0, 0) and 90
// degrees about z.
Eigen::Isometry3d ExpectedPose(double t) {
  Eigen::Isometry3d wk = Eigen::Isometry3d::Identity();
  wk.translation() = Eigen::Vector3d(t - 100.0, 0, 1);
  Eigen::Isometry3d ko = Eigen::Isometry3d::Identity();
  ko.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  ko.translation() = Eigen::Vector3d(0.1, 0, 0);
  return wk * ko;
}

TEST(Rosbag, ReadsATumStyleBagWithPosesFromATfChain) {
  REQUIRE_PYTHON_ROSBAG();
  RosbagReader reader(Bag("good"), RosbagTopics{});
  // Five colour frames; the depth message at 99 s pairs with none.
  EXPECT_EQ(reader.frames(), 5u);
  EXPECT_EQ(reader.frames_with_pose(), 5u) << reader.first_pose_failure();
  ASSERT_TRUE(reader.camera_info());
  EXPECT_EQ(reader.camera_info()->K[4], 510.0);
  EXPECT_EQ(reader.depth_encoding(), "32FC1");
  for (int i = 0; i < 5; ++i) {
    auto f = reader.Next(5000, W, H);
    ASSERT_TRUE(f);
    EXPECT_NEAR(f->stamp_ns * 1e-9, ColourStampS(i), 1e-6);
    EXPECT_EQ(f->color_index, static_cast<size_t>(i));
    EXPECT_EQ(f->depth_index, static_cast<size_t>(i + 1));  // after the unpaired one
    ExpectFrameContent(*f, i, 5000, 0);
    EXPECT_EQ(f->depth_out_of_range, 1u);  // 20 m in 1/5000 m
    ASSERT_TRUE(f->world_from_camera);
    // tf interpolates between its 100 Hz samples: exact for a linear motion.
    const Eigen::Isometry3d want = ExpectedPose(f->stamp_ns * 1e-9);
    EXPECT_LT((f->world_from_camera->matrix() - want.matrix()).cwiseAbs().maxCoeff(), 1e-9);
  }
  EXPECT_FALSE(reader.Next(5000, W, H));
  reader.Rewind();
  EXPECT_TRUE(reader.Next(5000, W, H));
}

TEST(Rosbag, ReadsCompressedColourAndDepthAndPoseStamped) {
  REQUIRE_PYTHON_ROSBAG();
  {
    RosbagReader reader(Bag("compressed"), RosbagTopics{});
    ASSERT_EQ(reader.frames(), 5u);
    for (int i = 0; i < 5; ++i) {
      auto f = reader.Next(1000, W, H);
      ASSERT_TRUE(f);
      ExpectFrameContent(*f, i, 1000, 1e-3);  // millimetres in the PNG
    }
  }
  RosbagTopics t;
  t.pose = "/pose";
  RosbagReader reader(Bag("posestamped"), t);
  ASSERT_EQ(reader.frames_with_pose(), 5u) << reader.first_pose_failure();
  for (int i = 0; i < 5; ++i) {
    auto f = reader.Next(5000, W, H);
    ASSERT_TRUE(f && f->world_from_camera);
    EXPECT_NEAR(f->world_from_camera->translation().x(), ColourStampS(i) - 100.0, 1e-6);
    EXPECT_EQ(f->world_from_camera->translation().y(), 2.0);
  }
}

// relume_msgs/FrameExposure written by genpy from the .msg file: each frame gets the exposure of
// its colour stamp, a frame without one gets 0, one that no frame has is ignored; a bad value is
// refused by topic and index.
TEST(Rosbag, EachFrameGetsTheExposureOfItsColourStamp) {
  REQUIRE_PYTHON_ROSBAG();
  const std::string bag = Bag("exposure");
  RosbagReader reader(bag, RosbagTopics{});
  ASSERT_EQ(reader.frames(), 5u);
  EXPECT_EQ(reader.frames_with_exposure(), 4u);
  for (int i = 0; i < 5; ++i) {
    auto f = reader.Next(5000, W, H);
    ASSERT_TRUE(f);
    EXPECT_EQ(f->exposure_s, i == 2 ? 0.0 : (i + 1) / 1000.0) << i;
  }
  RosbagTopics none;
  none.exposure = "";
  RosbagReader without(bag, none);
  EXPECT_EQ(without.frames_with_exposure(), 0u);
  EXPECT_EQ(without.Next(5000, W, H)->exposure_s, 0.0);
  // A bag without the topic reads as before.
  EXPECT_EQ(RosbagReader(Bag("good"), RosbagTopics{}).frames_with_exposure(), 0u);

  const std::string bad = Bag("bad_exposure");
  const std::string e = ErrorOf([&] { RosbagReader r(bad, RosbagTopics{}); });
  // #0 is the one at 99.5 s, then frames 0, 1, 2.
  EXPECT_NE(e.find(bad + ": topic '/camera/rgb/exposure' message #3: exposure_s is nan"),
            std::string::npos)
      << e;
  RosbagTopics wrong;
  wrong.exposure = "/camera/rgb/camera_info";
  const std::string e2 = ErrorOf([&] { RosbagReader r(bag, wrong); });
  EXPECT_NE(e2.find(bag + ": exposure topic '/camera/rgb/camera_info' carries "
                          "sensor_msgs/CameraInfo, not relume_msgs/FrameExposure"),
            std::string::npos)
      << e2;
}

TEST(Rosbag, BadBagsNameTheBagTheTopicAndTheMessage) {
  REQUIRE_PYTHON_ROSBAG();
  const std::string bad = Bag("bad_encoding");
  RosbagReader reader(bad, RosbagTopics{});
  const std::string e = ErrorOf([&] { reader.Next(5000, W, H); });
  EXPECT_NE(e.find(bad + ": topic '/camera/rgb/image_color' message #0: colour encoding 'yuv422'"),
            std::string::npos)
      << e;

  // A cut message: that frame fails, naming it, and the next frames still read.
  const std::string short_bag = Bag("short_data");
  RosbagReader cut(short_bag, RosbagTopics{});
  EXPECT_TRUE(cut.Next(5000, W, H));
  EXPECT_TRUE(cut.Next(5000, W, H));
  const std::string e2 = ErrorOf([&] { cut.Next(5000, W, H); });
  EXPECT_NE(e2.find("topic '/camera/rgb/image_color' message #2: data holds"), std::string::npos)
      << e2;
  EXPECT_TRUE(cut.Next(5000, W, H));
  EXPECT_TRUE(cut.Next(5000, W, H));
  EXPECT_FALSE(cut.Next(5000, W, H));

  const std::string e3 = ErrorOf([&] { RosbagReader(Bag("no_depth_pairs"), RosbagTopics{}); });
  EXPECT_NE(e3.find("no message of colour topic '/camera/rgb/image_color' (5) has a message of "
                    "depth topic '/camera/depth/image' (6) within 0.02"),
            std::string::npos)
      << e3;
  // Bytes that do not deserialise as the topic's type: named, not an uncaught ROS exception.
  const std::string e8 = ErrorOf([&] { RosbagReader(Bag("garbled"), RosbagTopics{}); });
  EXPECT_NE(e8.find("topic '/camera/depth/image' message #1: "), std::string::npos) << e8;
  EXPECT_NE(e8.find("garbled.bag: "), std::string::npos) << e8;
  const std::string e4 = ErrorOf([&] { RosbagReader(Bag("no_depth_topic"), RosbagTopics{}); });
  EXPECT_NE(e4.find("depth topic '/camera/depth/image' is not in the bag; it has "),
            std::string::npos)
      << e4;
  RosbagTopics wrong;
  wrong.depth = "/tf";
  const std::string e5 = ErrorOf([&] { RosbagReader(Bag("good"), wrong); });
  EXPECT_NE(e5.find("depth topic '/tf' carries tf2_msgs/TFMessage"), std::string::npos) << e5;

  // A bag cut short loses its index (written last): refused at open, naming the bag.
  const std::string good = Bag("good");
  const fs::path truncated = Dir() / "truncated.bag";
  fs::copy_file(good, truncated, fs::copy_options::overwrite_existing);
  fs::resize_file(truncated, fs::file_size(good) / 2);
  const std::string e6 = ErrorOf([&] { RosbagReader(truncated.string(), RosbagTopics{}); });
  EXPECT_NE(e6.find(truncated.string() + ": cannot be read as a ROS bag"), std::string::npos) << e6;
  EXPECT_NE(e6.find("rosbag reindex"), std::string::npos) << e6;
  const std::string e7 = ErrorOf([&] { RosbagReader((Dir() / "absent.bag").string(), {}); });
  EXPECT_NE(e7.find("absent.bag: cannot be read as a ROS bag"), std::string::npos) << e7;

  // A tf chain that does not reach the camera: frames come without a pose, and say why.
  RosbagTopics other;
  other.world_frame = "map";
  RosbagReader no_pose(good, other);
  EXPECT_EQ(no_pose.frames_with_pose(), 0u);
  EXPECT_NE(no_pose.first_pose_failure().find("tf has no map -> openni_rgb_optical_frame"),
            std::string::npos)
      << no_pose.first_pose_failure();
}

int RunRelume(std::vector<std::string> words, std::string* err) {
  std::vector<char*> argv;
  words.insert(words.begin(), "relume");
  for (auto& w : words) argv.push_back(w.data());
  testing::internal::CaptureStderr();
  const int rc = cli::RelumeMain(static_cast<int>(argv.size()), argv.data());
  *err = testing::internal::GetCapturedStderr();
  return rc;
}

// TUM folder src -> launch/replay_rosbag.yaml -> bag -> launch/rosbag_record.yaml (poses from
// /relume/pose) -> TUM folder back. Returns "" or what failed.
std::string TumToBagAndBack(const fs::path& src, const fs::path& bag, const fs::path& back) {
  std::string err;
  if (RunRelume({"run", std::string(RELUME_SOURCE_DIR) + "/launch/replay_rosbag.yaml",
                 "dataset=" + src.string(), "out=" + bag.string(), "--stats", ""},
                &err) != 0) {
    return "replay_rosbag.yaml: " + err;
  }
  if (RunRelume({"run", std::string(RELUME_SOURCE_DIR) + "/launch/rosbag_record.yaml",
                 "bag=" + bag.string(), "out=" + back.string(), "world_frame=world",
                 "pose_topic=/relume/pose", "--stats", ""},
                &err) != 0) {
    return "rosbag_record.yaml: " + err;
  }
  return "";
}

// TUM folder -> launch/replay_rosbag.yaml -> bag -> launch/rosbag_record.yaml -> TUM folder: the
// images come back bit for bit, the poses to rounding, through the shipped launch files.
TEST(Rosbag, LaunchFilesRoundTripATumSequenceBitForBit) {
  const fs::path src = Dir() / "src", back = Dir() / "back", bag = Dir() / "trip.bag";
  fs::remove_all(src);
  fs::remove_all(back);
  const int w = 16, h = 12;
  std::vector<Eigen::Isometry3d> poses;
  {
    TumWriter writer(src.string());
    core::CameraCalibration c;
    c.intrinsics = {w, h, 20, 21, 7.5, 5.5, {0.01, -0.02, 0, 0, 0}};
    writer.WriteCalibration(c);
    cv::RNG rng(7);
    for (int i = 0; i < 4; ++i) {
      cv::Mat color(h, w, CV_8UC3), depth(h, w, CV_16UC1);
      rng.fill(color, cv::RNG::UNIFORM, 0, 256);
      rng.fill(depth, cv::RNG::UNIFORM, 0, 65536);
      depth.at<uint16_t>(0, 0) = 0;
      depth.at<uint16_t>(0, 1) = 65535;
      const int64_t t = 1305031102175304000 + i * 33333333;
      // A camera that reports its exposure for some frames (frame 2 none).
      writer.WriteFrame(t, color, depth, i == 2 ? 0.0 : 1.0 / (60 + 7 * i));
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      T.linear() = Eigen::AngleAxisd(0.3 * i, Eigen::Vector3d(1, 2, 3).normalized()).matrix();
      T.translation() = Eigen::Vector3d(0.5 * i, -1.25, 2.0 + i);
      writer.WritePose(t, T);
      poses.push_back(T);
    }
  }
  // No calibration file on the way back: the intrinsics come from the bag's CameraInfo.
  ASSERT_EQ(TumToBagAndBack(src, bag, back), "");
  std::string err;
  const RgbdDataset a = OpenRgbdDataset(src.string()), b = OpenRgbdDataset(back.string());
  ASSERT_EQ(a.frames.size(), 4u);
  ASSERT_EQ(b.frames.size(), 4u);
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(a.frames[i].stamp_ns, b.frames[i].stamp_ns);
    for (auto [pa, pb] : {std::pair{a.frames[i].color_path, b.frames[i].color_path},
                          {a.frames[i].depth_path, b.frames[i].depth_path}}) {
      const cv::Mat ia = ReadImage(pa), ib = ReadImage(pb);
      ASSERT_EQ(ia.type(), ib.type());
      EXPECT_EQ(cv::norm(ia, ib, cv::NORM_INF), 0) << pb;
    }
    ASSERT_TRUE(b.frames[i].world_from_camera);
    EXPECT_LT((b.frames[i].world_from_camera->matrix() - poses[i].matrix()).cwiseAbs().maxCoeff(),
              1e-12);
    EXPECT_EQ(b.frames[i].exposure_s, a.frames[i].exposure_s) << i;
  }
  EXPECT_EQ(a.frames[2].exposure_s, 0.0);
  EXPECT_GT(a.frames[3].exposure_s, 0.0);
  // ROS's own Python library decodes relume's exposure messages from the bag's definition.
  if (HavePythonRosbag()) {
    const fs::path listed = Dir() / "exposures.txt";
    const std::string cmd = "/usr/bin/python3 " + std::string(RELUME_SOURCE_DIR) +
                            "/tests/io/bag_exposures.py " + bag.string() +
                            " /camera/rgb/exposure > " + listed.string();
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
    std::ifstream in(listed);
    for (size_t i : {0, 1, 3}) {
      int64_t t = 0;
      double e = 0;
      ASSERT_TRUE(in >> t >> e) << i;
      EXPECT_EQ(t, a.frames[i].stamp_ns);
      EXPECT_EQ(e, a.frames[i].exposure_s);
    }
    int64_t more;
    EXPECT_FALSE(in >> more);
  }
  // And through /tf instead of the PoseStamped topic: the same poses.
  fs::remove_all(back);
  ASSERT_EQ(RunRelume({"run", std::string(RELUME_SOURCE_DIR) + "/launch/rosbag_record.yaml",
                       "bag=" + bag.string(), "out=" + back.string(), "--stats", ""},
                      &err),
            0)
      << err;
  const RgbdDataset c = OpenRgbdDataset(back.string());
  ASSERT_EQ(c.frames.size(), 4u);
  for (size_t i = 0; i < 4; ++i) {
    ASSERT_TRUE(c.frames[i].world_from_camera) << i;
    EXPECT_LT((c.frames[i].world_from_camera->matrix() - poses[i].matrix()).cwiseAbs().maxCoeff(),
              1e-12);
  }
}

// A rig whose depth camera sits beside the colour camera: the bag carries one CameraInfo, the
// colour camera's, so its depth goes in registered to colour, and comes back as the registrar
// makes it.
TEST(Rosbag, ADepthCamerasOwnMapsAreWrittenRegisteredToColour) {
  const fs::path src = Dir() / "rig_src", back = Dir() / "rig_back", bag = Dir() / "rig.bag";
  fs::remove_all(src);
  fs::remove_all(back);
  const int w = 32, h = 24;
  core::CameraCalibration c;
  c.intrinsics = {w, h, 30, 30, 15.5, 11.5, {}};
  c.depth_camera = core::DepthCamera{{w, h, 34, 33, 16.5, 11, {}},
                                     Eigen::Isometry3d(Eigen::Translation3d(0.05, 0, 0))};
  std::vector<cv::Mat> depths;
  {
    TumWriter writer(src.string());
    writer.WriteCalibration(c);
    for (int i = 0; i < 2; ++i) {
      cv::Mat color(h, w, CV_8UC3, cv::Scalar(10, 20, 30 + i)), depth(h, w, CV_16UC1);
      for (int v = 0; v < h; ++v) {
        for (int u = 0; u < w; ++u) depth.at<uint16_t>(v, u) = 5000 + 100 * u + 37 * v + 50 * i;
      }
      depths.push_back(depth);
      writer.WriteFrame(1305031102175304000 + i * 33333333, color, depth, 0.0);
      writer.WritePose(1305031102175304000 + i * 33333333, Eigen::Isometry3d::Identity());
    }
  }
  ASSERT_EQ(TumToBagAndBack(src, bag, back), "");
  const RgbdDataset b = OpenRgbdDataset(back.string());
  ASSERT_EQ(b.frames.size(), 2u);
  geometry::DepthRegistrar registrar;
  for (size_t i = 0; i < 2; ++i) {
    const cv::Mat expected = registrar.InColor(depths[i], c);
    const cv::Mat got = ReadImage(b.frames[i].depth_path);
    ASSERT_EQ(got.type(), CV_16UC1);
    EXPECT_EQ(cv::norm(got, expected, cv::NORM_INF), 0) << i;
    EXPECT_GT(cv::norm(got, depths[i], cv::NORM_INF), 100) << "registration moved the map";
  }
}

// room_a's frames written by ROS's own Python library (tests/io/tum_to_bag.py decodes the PNGs
// itself) as rgb8, 32FC1 and PoseStamped, through launch/rosbag_record.yaml: colour comes back
// bit-identical, depth within one raw unit, poses within 1e-9.
TEST(Rosbag, PythonWrittenRoomAFramesRecordBack) {
  REQUIRE_PYTHON_ROSBAG();
  const fs::path room = fs::path(RELUME_SHARED_DATA_DIR) / "room_a";
  if (!fs::exists(room / "rgb.txt")) GTEST_SKIP() << room << " is absent";
  const fs::path bag = Dir() / "py_room_a.bag", out = Dir() / "py_room_a";
  fs::remove_all(out);
  // RELUME_ROSBAG_ROOM_FRAMES=90 checks the whole sequence (about a minute of Python).
  const char* frames = std::getenv("RELUME_ROSBAG_ROOM_FRAMES");
  const int n = frames ? std::atoi(frames) : 3;
  const std::string cmd = "/usr/bin/python3 " + std::string(RELUME_SOURCE_DIR) +
                          "/tests/io/tum_to_bag.py " + room.string() + " " + bag.string() + " " +
                          std::to_string(n);
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  std::string err;
  ASSERT_EQ(RunRelume({"run", std::string(RELUME_SOURCE_DIR) + "/launch/rosbag_record.yaml",
                       "bag=" + bag.string(), "out=" + out.string(), "pose_topic=/camera/pose",
                       "calibration=" + (room / "calib" / "camera.yaml").string(), "--stats", ""},
                      &err),
            0)
      << err;
  const RgbdDataset a = OpenRgbdDataset(room.string()), b = OpenRgbdDataset(out.string());
  ASSERT_EQ(b.frames.size(), static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    EXPECT_EQ(a.frames[i].stamp_ns, b.frames[i].stamp_ns);
    const cv::Mat ca = ReadImage(a.frames[i].color_path), cb = ReadImage(b.frames[i].color_path);
    ASSERT_EQ(ca.size(), cb.size());
    EXPECT_EQ(cv::norm(ca, cb, cv::NORM_INF), 0) << "colour of frame " << i;
    const cv::Mat da = ReadImage(a.frames[i].depth_path), db = ReadImage(b.frames[i].depth_path);
    ASSERT_EQ(da.type(), CV_16UC1);
    EXPECT_LE(cv::norm(da, db, cv::NORM_INF), 1) << "depth of frame " << i;
    ASSERT_TRUE(a.frames[i].world_from_camera && b.frames[i].world_from_camera);
    EXPECT_LT((a.frames[i].world_from_camera->matrix() - b.frames[i].world_from_camera->matrix())
                  .cwiseAbs()
                  .maxCoeff(),
              1e-9);
  }
}

TEST(Rosbag, LaunchErrorsNameTheBag) {
  REQUIRE_PYTHON_ROSBAG();
  const std::string bag = Bag("no_depth_topic");
  std::string err;
  EXPECT_NE(RunRelume({"run", std::string(RELUME_SOURCE_DIR) + "/launch/rosbag_record.yaml",
                       "bag=" + bag, "out=" + (Dir() / "never").string(), "--stats", ""},
                      &err),
            0);
  EXPECT_NE(err.find(bag + ": depth topic '/camera/depth/image' is not in the bag"),
            std::string::npos)
      << err;
  EXPECT_NE(err.find("node 'replay'"), std::string::npos) << err;
}

}  // namespace
}  // namespace relume::io
