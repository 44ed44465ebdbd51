// Tracking on a reference sequence: relume's frame-to-mesh ICP against OpenCV's frame-to-frame
// rgbd::ICPOdometry (opencv_contrib), both seeded with the first ground-truth pose, in one run.
//
//   tracking_bench [dataset=../shared/data/room_a] [frames=40]
//
// frames = 40 covers room_a up to its first cut. A frame counts as tracked when the method
// reports success; its error is against groundtruth.txt.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>

#include <Eigen/Geometry>
#include <opencv2/core/eigen.hpp>
#include <opencv2/rgbd.hpp>

#include "lib/core/stats.h"
#include "lib/geometry/embree_scene.h"
#include "lib/geometry/mesh_icp.h"
#include "lib/geometry/mesh_io.h"
#include "lib/geometry/pixel_rays.h"
#include "lib/graph/process_setup.h"
#include "lib/io/calibration_io.h"
#include "lib/io/rgbd_dataset.h"

using namespace relume;
using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;

struct Tally {
  int tracked = 0;
  std::vector<double> err_m, err_deg, ms;
};

static void Print(const char* name, const Tally& t, int frames) {
  std::printf("  %-34s tracked %2d/%d  error median %.4f m %.2f deg, max %.4f m  %.1f ms/frame\n",
              name, t.tracked, frames, core::Median(t.err_m), core::Median(t.err_deg),
              t.err_m.empty() ? NAN : *std::max_element(t.err_m.begin(), t.err_m.end()),
              core::Median(t.ms));
}

int main(int argc, char** argv) {
  graph::ConfigureProcessForStreaming();
  const std::string root = argc > 1 ? argv[1] : "../shared/data/room_a";
  const int frames = argc > 2 ? std::atoi(argv[2]) : 40;
  if (!fs::exists(fs::path(root) / "rgb.txt")) {
    std::fprintf(stderr, "tracking_bench: no dataset at %s\n", root.c_str());
    return 2;
  }
  io::RgbdDataset ds = io::OpenRgbdDataset(root);
  core::CameraCalibration calib = io::LoadCalibration(ds.calibration_path);
  auto scene = geometry::LoadMeshScene((fs::path(root) / "mesh" / "scene.ply").string());
  geometry::PixelRayTable table(calib.intrinsics);
  const int n = std::min<int>(frames, static_cast<int>(ds.frames.size()));
  std::vector<io::FrameImages> images;
  for (int i = 0; i < n; ++i)
    images.push_back(io::LoadFrameImages(ds.frames[i], ds.layout, calib.intrinsics.width,
                                         calib.intrinsics.height));
  auto error = [&](const Eigen::Isometry3d& est, int i, Tally* t) {
    const Eigen::Isometry3d gt = *ds.frames[i].world_from_camera;
    t->err_m.push_back((est.translation() - gt.translation()).norm());
    t->err_deg.push_back(Eigen::AngleAxisd((gt.inverse() * est).rotation()).angle() * 180 / M_PI);
  };

  // relume: frame-to-mesh ICP from the constant-velocity prediction and the last good pose.
  Tally ours;
  {
    geometry::IcpParams p;
    Eigen::Isometry3d last = *ds.frames[0].world_from_camera, before = last;
    bool have_before = false;
    for (int i = 1; i < n; ++i) {
      const auto t0 = Clock::now();
      std::vector<Eigen::Isometry3d> guesses;
      if (have_before) guesses.push_back(last * (before.inverse() * last));
      guesses.push_back(last);
      geometry::IcpResult best;
      bool any = false;
      for (const auto& g : guesses) {
        auto r =
            geometry::AlignDepthToMesh(*scene, table, images[i].depth_raw, calib.depth_scale, g, p);
        const auto moved = g.inverse() * r.world_from_camera;
        if (moved.translation().norm() > 0.5 ||
            Eigen::AngleAxisd(moved.rotation()).angle() > 30 * M_PI / 180)
          r.ok = false;
        if (!any || (r.ok && !best.ok) || (r.ok == best.ok && r.inlier_ratio > best.inlier_ratio))
          best = r;
        any = true;
      }
      ours.ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
      if (best.ok) {
        ++ours.tracked;
        error(best.world_from_camera, i, &ours);
        before = last;
        last = best.world_from_camera;
        have_before = true;
      } else {
        have_before = false;
      }
    }
  }

  // OpenCV: frame-to-frame ICP odometry, chained from the first pose.
  Tally cvodo;
  {
    cv::Mat K = (cv::Mat_<float>(3, 3) << calib.intrinsics.fx, 0, calib.intrinsics.cx, 0,
                 calib.intrinsics.fy, calib.intrinsics.cy, 0, 0, 1);
    cv::Ptr<cv::rgbd::ICPOdometry> odo = cv::rgbd::ICPOdometry::create(K, 0.1f, 4.0f, 0.3f);
    // Its defaults refuse motions above 0.15 m and 15 degrees; room_a moves ~0.2 m per frame.
    odo->setMaxTranslation(0.5);
    odo->setMaxRotation(30);
    auto depth_m = [&](int i) {
      cv::Mat d;
      images[i].depth_raw.convertTo(d, CV_32F, 1.0 / calib.depth_scale);
      return d;
    };
    Eigen::Isometry3d pose = *ds.frames[0].world_from_camera;
    cv::Mat prev = depth_m(0);
    for (int i = 1; i < n; ++i) {
      cv::Mat cur = depth_m(i);
      cv::Mat Rt;
      const auto t0 = Clock::now();
      cv::Mat gray(cur.size(), CV_8UC1, cv::Scalar(0));
      bool ok = false;
      try {
        ok = odo->compute(gray, prev, cv::Mat(), gray, cur, cv::Mat(), Rt);
      } catch (const cv::Exception&) {
        ok = false;
      }
      cvodo.ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
      if (ok) {
        Eigen::Matrix4d M;
        cv::cv2eigen(Rt, M);
        // Rt maps points of the source (previous) frame into the destination (current) frame.
        pose = pose * Eigen::Isometry3d(M).inverse();
        ++cvodo.tracked;
        error(pose, i, &cvodo);
      }
      prev = cur;
    }
  }
  std::printf("tracking %s, frames 1..%d from the first ground-truth pose\n", root.c_str(), n - 1);
  Print("relume frame-to-mesh ICP", ours, n - 1);
  Print("OpenCV rgbd::ICPOdometry (f2f)", cvodo, n - 1);
  return 0;
}
