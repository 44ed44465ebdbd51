#include "lib/io/rgbd_dataset.h"

#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "lib/graph/executor.h"
#include "lib/graph/graph.h"
#include "lib/graph/launch_file.h"
#include "lib/io/calibration_io.h"
#include "lib/io/image_file.h"

namespace relume::io {
namespace {

namespace fs = std::filesystem;

fs::path Fresh(const std::string& name) {
  fs::path dir = fs::temp_directory_path() / ("relume_dataset_test_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

void WriteCalib(const fs::path& root, int w, int h) {
  core::CameraCalibration c;
  c.intrinsics = {w, h, 10, 10, (w - 1) / 2.0, (h - 1) / 2.0, {}};
  fs::create_directories(root / "calib");
  SaveCalibration(c, (root / "calib" / "camera.yaml").string());
}

cv::Mat Color(int w, int h, int k) {
  return cv::Mat(h, w, CV_8UC3, cv::Scalar(k, 2 * k, 3 * k));
}
cv::Mat Depth(int w, int h, int k) {
  return cv::Mat(h, w, CV_16UC1, cv::Scalar(1000 + k));
}

// A TUM-layout sequence whose depth stamps are offset from colour stamps by 5 ms and whose
// ground truth runs at twice the frame rate, as with TUM's motion capture.
fs::path MakeTum(const std::string& name, int n, int w = 8, int h = 6) {
  fs::path root = Fresh(name);
  fs::create_directories(root / "rgb");
  fs::create_directories(root / "depth");
  std::ofstream rgb(root / "rgb.txt"), depth(root / "depth.txt"), gt(root / "groundtruth.txt");
  rgb << "# colour\n";
  depth << "# depth\n";
  gt << "# timestamp tx ty tz qx qy qz qw\n";
  for (int i = 0; i < n; ++i) {
    const double t = 10 + i * 0.1;
    char s[32], d[32];
    std::snprintf(s, sizeof s, "%.6f", t);
    std::snprintf(d, sizeof d, "%.6f", t + 0.005);
    cv::imwrite((root / "rgb" / (std::string(s) + ".png")).string(), Color(w, h, i));
    cv::imwrite((root / "depth" / (std::string(d) + ".png")).string(), Depth(w, h, i));
    rgb << s << " rgb/" << s << ".png\n";
    depth << d << " depth/" << d << ".png\n";
  }
  for (int k = 0; k < 2 * n; ++k) {
    const double t = 10 + k * 0.05;
    // Translation along x at 1 m/s; rotation about z at 0.5 rad/s.
    const double a = 0.25 * (t - 10);
    gt << std::fixed << std::setprecision(6) << t << " " << (t - 10) << " 0 0 0 0 " << std::sin(a)
       << " " << std::cos(a) << "\n";
  }
  WriteCalib(root, w, h);
  return root;
}

TEST(Stamps, ParseExactlyAndFormatBack) {
  EXPECT_EQ(ParseStampNs("1305031102.175304"), 1305031102175304000LL);
  EXPECT_EQ(ParseStampNs("1"), 1000000000LL);
  EXPECT_EQ(ParseStampNs("0.000000001"), 1);
  EXPECT_EQ(FormatStamp(1305031102175304000LL), "1305031102.175304");
  EXPECT_EQ(FormatStamp(1000000001LL), "1.000000001");
  EXPECT_THROW(ParseStampNs("1e9"), DatasetError);
  EXPECT_THROW(ParseStampNs("-1.0"), DatasetError);
  EXPECT_THROW(ParseStampNs("nan"), DatasetError);
}

TEST(TumDataset, AssociatesColourDepthAndInterpolatesGroundTruth) {
  fs::path root = MakeTum("assoc", 6);
  RgbdDataset d = OpenRgbdDataset(root.string());
  ASSERT_EQ(d.frames.size(), 6u);
  EXPECT_EQ(d.layout, DatasetLayout::kTum);
  EXPECT_TRUE(d.has_groundtruth);
  EXPECT_EQ(d.calibration_path, (root / "calib" / "camera.yaml").string());
  for (size_t i = 0; i < d.frames.size(); ++i) {
    EXPECT_EQ(d.frames[i].stamp_ns, 10000000000LL + static_cast<int64_t>(i) * 100000000LL);
    EXPECT_NE(d.frames[i].depth_path.find(FormatStamp(d.frames[i].stamp_ns + 5000000)),
              std::string::npos)
        << d.frames[i].depth_path;
    EXPECT_EQ(d.frames[i].depth_stamp_ns, d.frames[i].stamp_ns + 5000000);
    ASSERT_TRUE(d.frames[i].world_from_camera);
    EXPECT_NEAR(d.frames[i].world_from_camera->translation().x(), 0.1 * i, 1e-9);
  }
  // With a 1 ms tolerance, no depth is near enough: no frames.
  EXPECT_THROW(OpenRgbdDataset(root.string(), 0.001), DatasetError);
}

TEST(TumDataset, PoseInterpolationMatchesSlerp) {
  std::vector<StampedPose> traj(2);
  traj[0].stamp_ns = 0;
  traj[0].world_from_camera = Eigen::Isometry3d::Identity();
  traj[1].stamp_ns = 100;
  traj[1].world_from_camera =
      Eigen::Translation3d(1, 2, 3) * Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ());
  auto p = PoseAt(traj, 25, 100);
  ASSERT_TRUE(p);
  EXPECT_TRUE(p->translation().isApprox(Eigen::Vector3d(0.25, 0.5, 0.75)));
  EXPECT_NEAR(Eigen::AngleAxisd(p->rotation()).angle(), 0.1, 1e-12);
  EXPECT_FALSE(PoseAt(traj, 25, 10)) << "bracket wider than 2x tolerance and no sample near";
  EXPECT_TRUE(PoseAt(traj, 95, 10)) << "nearest sample within tolerance";
  EXPECT_FALSE(PoseAt(traj, 500, 10));
}

TEST(TumDataset, MalformedListsNameFileAndLine) {
  fs::path root = MakeTum("malformed", 2);
  std::ofstream(root / "rgb.txt", std::ios::app) << "12.5\n";
  try {
    OpenRgbdDataset(root.string());
    FAIL();
  } catch (const DatasetError& e) {
    EXPECT_NE(std::string(e.what()).find("rgb.txt:4"), std::string::npos) << e.what();
  }
  root = MakeTum("badquat", 2);
  std::ofstream(root / "groundtruth.txt", std::ios::app) << "11.0 0 0 0 0 0 0 2\n";
  try {
    OpenRgbdDataset(root.string());
    FAIL();
  } catch (const DatasetError& e) {
    EXPECT_NE(std::string(e.what()).find("groundtruth.txt"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("unit length"), std::string::npos) << e.what();
  }
  EXPECT_THROW(OpenRgbdDataset((root / "nothing").string()), DatasetError);
  fs::path empty = Fresh("empty");
  try {
    OpenRgbdDataset(empty.string());
    FAIL();
  } catch (const DatasetError& e) {
    EXPECT_NE(std::string(e.what()).find("rgb.txt"), std::string::npos) << e.what();
  }
}

TEST(SevenScenes, ReadsFramesPosesAndInvalidDepth) {
  fs::path root = Fresh("7scenes");
  for (int i = 0; i < 3; ++i) {
    char stem[32];
    std::snprintf(stem, sizeof stem, "frame-%06d", i);
    cv::imwrite((root / (std::string(stem) + ".color.png")).string(), Color(8, 6, i));
    cv::Mat depth = Depth(8, 6, i);
    depth.at<uint16_t>(0, 0) = 65535;
    cv::imwrite((root / (std::string(stem) + ".depth.png")).string(), depth);
    std::ofstream(root / (std::string(stem) + ".pose.txt"))
        << "1 0 0 " << i << "\n0 1 0 0\n0 0 1 0\n0 0 0 1\n";
  }
  RgbdDataset d = OpenRgbdDataset(root.string());
  EXPECT_EQ(d.layout, DatasetLayout::kSevenScenes);
  ASSERT_EQ(d.frames.size(), 3u);
  EXPECT_TRUE(d.has_groundtruth);
  EXPECT_DOUBLE_EQ(d.frames[2].world_from_camera->translation().x(), 2.0);
  EXPECT_EQ(d.frames[1].stamp_ns, 1000000000LL / 30);
  FrameImages im = LoadFrameImages(d.frames[0], d.layout, 8, 6);
  EXPECT_EQ(im.depth_raw.at<uint16_t>(0, 0), 0) << "65535 must become 'no reading'";
  EXPECT_EQ(im.depth_raw.at<uint16_t>(1, 1), 1000);
}

std::string PoseError(const std::string& text) {
  const fs::path path = Fresh("7scenes_pose") / "frame-000000.pose.txt";
  std::ofstream(path) << text;
  try {
    ReadSevenScenesPose(path.string());
  } catch (const DatasetError& e) {
    EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
    return e.what();
  }
  return "(accepted)";
}

TEST(SevenScenes, MalformedAndNonRigidPosesAreNamed) {
  EXPECT_NE(PoseError("1 0 0 0\n0 1 0 0\n0 0 1\n").find("expected 16 numbers"), std::string::npos);
  EXPECT_NE(PoseError("1 0 0 0\n0 1 0 0\n0 0 1 x\n0 0 0 1\n").find("entry 12"), std::string::npos);
  EXPECT_NE(PoseError("1 0 0 0\n0 1 0 0\n0 0 1 nan\n0 0 0 1\n").find("not a finite number"),
            std::string::npos);
  EXPECT_NE(PoseError("1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1 7").find("more than 16"), std::string::npos);
  EXPECT_NE(PoseError("1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 1 1\n").find("last row"), std::string::npos);
  EXPECT_NE(PoseError("2 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n").find("not a rotation"),
            std::string::npos);  // a scale
  EXPECT_NE(PoseError("-1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n").find("not a rotation"),
            std::string::npos);  // a reflection
  // Printed to six digits, as KinectFusion's files are: accepted, and made exactly orthonormal.
  const double c = std::cos(0.3), s = std::sin(0.3);
  std::ostringstream text;
  text << std::setprecision(6) << c << " " << -s << " 0 1.5\n"
       << s << " " << c << " 0 -2\n0 0 1 0.25\n0 0 0 1\n";
  EXPECT_EQ(PoseError(text.str()), "(accepted)");
  const Eigen::Isometry3d T = ReadSevenScenesPose(
      (fs::temp_directory_path() / "relume_dataset_test_7scenes_pose" / "frame-000000.pose.txt")
          .string());
  EXPECT_LT((T.linear().transpose() * T.linear() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_NEAR(T.linear()(1, 0), s, 1e-6);
  EXPECT_EQ(T.translation(), Eigen::Vector3d(1.5, -2, 0.25));
}

TEST(FrameImages, WrongSizeMissingAndCorruptFilesAreNamed) {
  fs::path root = MakeTum("badframes", 3);
  RgbdDataset d = OpenRgbdDataset(root.string());
  EXPECT_NO_THROW(LoadFrameImages(d.frames[0], d.layout, 8, 6));
  cv::imwrite(d.frames[1].depth_path, Depth(4, 3, 0));
  try {
    LoadFrameImages(d.frames[1], d.layout, 8, 6);
    FAIL();
  } catch (const DatasetError& e) {
    EXPECT_NE(std::string(e.what()).find(d.frames[1].depth_path), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("4x3"), std::string::npos) << e.what();
  }
  std::ofstream(d.frames[2].color_path, std::ios::trunc) << "not a png";
  try {
    LoadFrameImages(d.frames[2], d.layout, 8, 6);
    FAIL();
  } catch (const DatasetError& e) {
    EXPECT_NE(std::string(e.what()).find("not a PNG file"), std::string::npos) << e.what();
  }
  // A PNG signature with a corrupt body.
  std::ofstream(d.frames[2].color_path, std::ios::trunc | std::ios::binary)
      << std::string("\x89PNG\r\n\x1a\n\0\0\0\rIHDR\0\0\0\x08\0\0\0\x06garbage", 31);
  try {
    LoadFrameImages(d.frames[2], d.layout, 8, 6);
    FAIL();
  } catch (const DatasetError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot decode"), std::string::npos) << e.what();
  }
  // A PNG that declares more pixels than any frame has is refused before it is decoded.
  std::ofstream(d.frames[2].color_path, std::ios::trunc | std::ios::binary)
      << std::string("\x89PNG\r\n\x1a\n\0\0\0\rIHDR\x7f\0\0\0\x7f\0\0\0", 24);
  try {
    LoadFrameImages(d.frames[2], d.layout, 8, 6);
    FAIL();
  } catch (const DatasetError& e) {
    EXPECT_NE(std::string(e.what()).find("PNG declares"), std::string::npos) << e.what();
  }
  fs::remove(d.frames[0].color_path);
  EXPECT_THROW(LoadFrameImages(d.frames[0], d.layout, 8, 6), DatasetError);
}

graph::RunResult RunLaunch(const std::string& file,
                           const std::map<std::string, std::string>& args) {
  return graph::RunGraph(graph::BuildGraph(graph::LoadLaunchFile(file, args)));
}

graph::RunResult RunYaml(const std::string& yaml) {
  return graph::RunGraph(graph::BuildGraph(graph::LoadLaunchString(yaml, "g.yaml")));
}

TEST(DatasetReplay, SkipsOrStopsOnBadFrames) {
  fs::path root = MakeTum("replay_bad", 5);
  RgbdDataset d = OpenRgbdDataset(root.string());
  std::ofstream(d.frames[2].color_path, std::ios::trunc) << "garbage";
  fs::path out = Fresh("replay_bad_out");
  auto yaml = [&](const std::string& policy) {
    return "nodes:\n  - {type: dataset_replay, name: replay, params: {path: " + root.string() +
           ", on_bad_frame: " + policy + "}}\n  - {type: recorder, params: {out: " + out.string() +
           "}}\n";
  };
  graph::RunResult r = RunYaml(yaml("skip"));
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_EQ(OpenRgbdDataset(out.string()).frames.size(), 4u);
  r = RunYaml(yaml("stop"));
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.failed_node, "replay");
  EXPECT_NE(r.error.find(d.frames[2].color_path), std::string::npos) << r.error;
}

TEST(DatasetReplay, RangeStrideAndBadParameters) {
  fs::path root = MakeTum("replay_range", 10);
  fs::path out = Fresh("replay_range_out");
  graph::RunResult r = RunYaml(
      "nodes:\n  - {type: dataset_replay, params: {path: " + root.string() +
      ", start: 1, end: 8, stride: 3}}\n  - {type: recorder, params: {out: " + out.string() +
      "}}\n");
  ASSERT_TRUE(r.ok) << r.error;
  RgbdDataset rec = OpenRgbdDataset(out.string());
  ASSERT_EQ(rec.frames.size(), 3u);  // frames 1, 4, 7
  EXPECT_EQ(rec.frames[1].stamp_ns, 10400000000LL);
  try {
    graph::BuildGraph(graph::LoadLaunchString(
        "nodes:\n  - {type: dataset_replay, params: {path: x, stride: 0}}\n", "g.yaml"));
    FAIL();
  } catch (const graph::LaunchError& e) {
    EXPECT_NE(std::string(e.what()).find("g.yaml:2"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("parameter 'stride'"), std::string::npos) << e.what();
  }
  r = RunYaml("nodes:\n  - {type: dataset_replay, name: rp, params: {path: /no/such/dataset}}\n");
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.failed_node, "rp");
  EXPECT_NE(r.error.find("/no/such/dataset"), std::string::npos) << r.error;
}

// The same sequence read twice must agree frame by frame: stamps exact, pixels exact, poses to
// within 1e-12 (they pass through a rotation matrix and back to a quaternion).
void ExpectSameSequence(const RgbdDataset& a, const RgbdDataset& b, int w, int h) {
  ASSERT_EQ(a.frames.size(), b.frames.size());
  for (size_t i = 0; i < a.frames.size(); ++i) {
    EXPECT_EQ(a.frames[i].stamp_ns, b.frames[i].stamp_ns) << i;
    EXPECT_EQ(a.frames[i].exposure_s, b.frames[i].exposure_s) << "exposure of frame " << i;
    EXPECT_EQ(a.frames[i].depth_stamp_ns, b.frames[i].depth_stamp_ns) << "depth stamp of " << i;
    FrameImages x = LoadFrameImages(a.frames[i], a.layout, w, h);
    FrameImages y = LoadFrameImages(b.frames[i], b.layout, w, h);
    EXPECT_EQ(cv::norm(x.color_bgr8, y.color_bgr8, cv::NORM_INF), 0) << "colour of frame " << i;
    EXPECT_EQ(cv::norm(x.depth_raw, y.depth_raw, cv::NORM_INF), 0) << "depth of frame " << i;
    ASSERT_EQ(a.frames[i].world_from_camera.has_value(), b.frames[i].world_from_camera.has_value());
    if (a.frames[i].world_from_camera) {
      EXPECT_LT((a.frames[i].world_from_camera->matrix() - b.frames[i].world_from_camera->matrix())
                    .cwiseAbs()
                    .maxCoeff(),
                1e-12)
          << "pose of frame " << i;
    }
  }
}

TEST(RoundTrip, RecordThenReplayReproducesASyntheticSequence) {
  fs::path root = MakeTum("roundtrip_src", 7);
  fs::path out = Fresh("roundtrip_out");
  graph::RunResult r = RunLaunch(std::string(RELUME_SOURCE_DIR) + "/launch/replay_record.yaml",
                                 {{"dataset", root.string()}, {"out", out.string()}});
  ASSERT_TRUE(r.ok) << r.error;
  ExpectSameSequence(OpenRgbdDataset(root.string()), OpenRgbdDataset(out.string()), 8, 6);
  core::CameraCalibration c = LoadCalibration((out / "calib" / "camera.yaml").string());
  EXPECT_EQ(c.intrinsics.width, 8);
}

// A log whose poses are the depth camera's (7-Scenes) is played with the colour camera's, which
// the calibration places on the rig; its recording holds those poses and says so, so that
// replaying the recording moves nothing again.
TEST(RoundTrip, LoggedPosesAreCarriedToTheColourCameraOnItsRig) {
  fs::path root = MakeTum("rig_src", 5);
  core::CameraCalibration c = LoadCalibration((root / "calib" / "camera.yaml").string());
  c.tracked_from_color =
      Eigen::Translation3d(-0.025, 0.002, 0) * Eigen::AngleAxisd(-0.02, Eigen::Vector3d::UnitY());
  SaveCalibration(c, (root / "calib" / "camera.yaml").string());
  const fs::path out = Fresh("rig_out"), again = Fresh("rig_again");
  for (const auto& [from, to] : {std::pair{root, out}, std::pair{out, again}}) {
    graph::RunResult r = RunLaunch(std::string(RELUME_SOURCE_DIR) + "/launch/replay_record.yaml",
                                   {{"dataset", from.string()}, {"out", to.string()}});
    ASSERT_TRUE(r.ok) << r.error;
  }
  const RgbdDataset logged = OpenRgbdDataset(root.string());
  const RgbdDataset recorded = OpenRgbdDataset(out.string());
  ASSERT_EQ(recorded.frames.size(), logged.frames.size());
  for (size_t i = 0; i < logged.frames.size(); ++i) {
    const Eigen::Isometry3d color = *logged.frames[i].world_from_camera * c.tracked_from_color;
    EXPECT_TRUE(recorded.frames[i].world_from_camera->isApprox(color, 1e-9)) << i;
  }
  EXPECT_TRUE(LoadCalibration((out / "calib" / "camera.yaml").string())
                  .tracked_from_color.isApprox(Eigen::Isometry3d::Identity(), 0));
  ExpectSameSequence(recorded, OpenRgbdDataset(again.string()), 8, 6);
}

// A camera that reports its exposure (a webcam under auto exposure) has it listed by stamp in
// exposure.txt; a frame without a line reported none. The recorder keeps each through a replay.
TEST(RoundTrip, ReportedExposuresAreReadRecordedAndReplayed) {
  fs::path root = MakeTum("exposure_src", 7);
  {
    std::ofstream e(root / "exposure.txt");
    e << "# timestamp exposure_s\n";
    for (int i = 1; i <= 5; ++i) {
      char st[32];
      std::snprintf(st, sizeof st, "%.6f", 10 + i * 0.1);
      e << st << " " << 0.01 * (1 + 0.25 * i) << "\n";
    }
  }
  const RgbdDataset src = OpenRgbdDataset(root.string());
  ASSERT_EQ(src.frames.size(), 7u);
  for (int i = 0; i < 7; ++i) {
    EXPECT_DOUBLE_EQ(src.frames[i].exposure_s, i >= 1 && i <= 5 ? 0.01 * (1 + 0.25 * i) : 0.0) << i;
  }
  fs::path out = Fresh("exposure_out");
  graph::RunResult r = RunLaunch(std::string(RELUME_SOURCE_DIR) + "/launch/replay_record.yaml",
                                 {{"dataset", root.string()}, {"out", out.string()}});
  ASSERT_TRUE(r.ok) << r.error;
  ExpectSameSequence(src, OpenRgbdDataset(out.string()), 8, 6);

  for (const char* bad : {"10.100000 0", "10.100000 -0.01", "10.100000 nan", "10.1 0.01 3"}) {
    std::ofstream(root / "exposure.txt") << "# exposures\n" << bad << "\n";
    try {
      OpenRgbdDataset(root.string());
      FAIL() << bad;
    } catch (const DatasetError& e) {
      EXPECT_NE(std::string(e.what()).find("exposure.txt:2"), std::string::npos) << e.what();
    }
  }
}

TEST(RoundTrip, RoomA) {
  const fs::path room = fs::path(RELUME_SHARED_DATA_DIR) / "room_a";
  if (!fs::exists(room / "rgb.txt")) GTEST_SKIP() << "shared data not found at " << room;
  fs::path out = Fresh("roundtrip_room_a");
  graph::RunResult r = RunLaunch(std::string(RELUME_SOURCE_DIR) + "/launch/replay_record.yaml",
                                 {{"dataset", room.string()}, {"out", out.string()}});
  ASSERT_TRUE(r.ok) << r.error;
  RgbdDataset src = OpenRgbdDataset(room.string());
  RgbdDataset rec = OpenRgbdDataset(out.string());
  EXPECT_EQ(src.frames.size(), 90u);
  ExpectSameSequence(src, rec, 640, 480);
  // And a second generation: replaying the recording gives the recording again.
  fs::path out2 = Fresh("roundtrip_room_a_2");
  r = RunLaunch(std::string(RELUME_SOURCE_DIR) + "/launch/replay_record.yaml",
                {{"dataset", out.string()}, {"out", out2.string()}});
  ASSERT_TRUE(r.ok) << r.error;
  ExpectSameSequence(rec, OpenRgbdDataset(out2.string()), 640, 480);
}

TEST(ImageFile, PatternsAndFormats) {
  EXPECT_EQ(ExpandPattern("o/{name}_{seq:06}.png", "ar", 42, 0), "o/ar_000042.png");
  EXPECT_EQ(ExpandPattern("{stamp}-{stamp_ns}-{seq}", "", 3, 1500000000), "1.500000-1500000000-3");
  fs::path dir = Fresh("imagefile");
  cv::Mat f(4, 5, CV_32FC3, cv::Scalar(0.25f, 2.5f, -1.0f));
  f.at<cv::Vec3f>(0, 0)[0] = std::nanf("");
  WriteImage((dir / "x.exr").string(), f);
  cv::Mat back = ReadImage((dir / "x.exr").string());
  ASSERT_EQ(back.type(), CV_32FC3);
  EXPECT_NEAR(back.at<cv::Vec3f>(1, 1)[1], 2.5f, 1e-3) << "EXR keeps values above 1 (half float)";
  EXPECT_TRUE(std::isnan(back.at<cv::Vec3f>(0, 0)[0])) << "EXR keeps NaN (no estimate)";
  WriteImage((dir / "x.png").string(), f);
  cv::Mat png = ReadImage((dir / "x.png").string());
  ASSERT_EQ(png.type(), CV_8UC3);
  EXPECT_EQ(png.at<cv::Vec3b>(1, 1), cv::Vec3b(64, 255, 0));
  EXPECT_THROW(WriteImage((dir / "x.bmpx").string(), f), std::runtime_error);
  // The extension is read in any case: an .EXR is float too.
  WriteImage((dir / "y.EXR").string(), f);
  EXPECT_EQ(ReadImage((dir / "y.EXR").string()).type(), CV_32FC3);
  EXPECT_TRUE(WritesFloat("a/b.EXR"));
  EXPECT_TRUE(WritesFloat("b.exr"));
  EXPECT_FALSE(WritesFloat("b.PNG"));
  EXPECT_FALSE(WritesFloat("b.exr.png"));
  EXPECT_THROW(ReadImage((dir / "none.png").string()), std::runtime_error);
}

}  // namespace
}  // namespace relume::io
