// Ray-casting a full 640x480 frame onto a room mesh, in ms per frame.
//
//   raycast_bench [mesh.ply] [frames=30]
//
// With no mesh, a built-in box room with furniture is used. Figures: the whole SampleSurface call
// (rays, batched Embree packets on all cores, flags, radiance), the ray-cast alone, and the
// baseline of the same rays traced one at a time (rtcIntersect1) on one thread, with the ratio;
// and registering a rig's depth to the colour camera (lib/geometry/depth_registration.h), with
// its ratio to the SampleSurface call.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <thread>

#include <tbb/global_control.h>

#include "lib/core/stats.h"
#include "lib/geometry/depth_registration.h"
#include "lib/geometry/embree_scene.h"
#include "lib/geometry/mesh_io.h"
#include "lib/geometry/pixel_rays.h"
#include "lib/geometry/surface_sampler.h"
#include "lib/graph/process_setup.h"
#include "lib/io/color_linearizer.h"
#include "tests/geometry/scenes.h"

using Clock = std::chrono::steady_clock;

int main(int argc, char** argv) {
  using namespace relume;
  // RELUME_DEFAULT_MALLOC=1 measures the cost of glibc's defaults (see process_setup.h).
  if (!std::getenv("RELUME_DEFAULT_MALLOC")) graph::ConfigureProcessForStreaming();
  const int frames = argc > 2 ? std::atoi(argv[2]) : 30;
  core::TriangleMesh mesh = argc > 1 ? geometry::LoadMesh(argv[1]) : test::FurnishedRoom();
  const auto room = geometry::MakeMeshScene(mesh);
  const geometry::EmbreeScene& scene = *room;
  core::CameraCalibration calib;
  calib.intrinsics = {640, 480, 426.67, 426.67, 319.5, 239.5, {}};
  geometry::PixelRayTable table(calib.intrinsics);
  io::ColorLinearizer lin(calib);
  cv::Mat color(480, 640, CV_8UC3, cv::Scalar(100, 120, 140));
  // A saturated lamp, so that the saturation-edge rejection has a rim to find.
  color(cv::Rect(280, 40, 80, 60)).setTo(cv::Scalar(255, 255, 255));
  cv::Mat depth;  // no depth check: the bench measures the casting
  geometry::SurfaceSamplerParams params, no_saturation_edge;
  no_saturation_edge.saturation_edge_px = 0;
  std::vector<double> full_ms, plain_ms, cast_ms, single_ms, register_ms;
  // A Kinect-like rig: the depth camera 25 mm beside the colour camera, turned 1 degree.
  core::CameraCalibration rig = calib;
  rig.depth_camera = core::DepthCamera{
      {640, 480, 570, 570, 320.5, 238.5, {}},
      Eigen::Translation3d(0.025, 0, 0) * Eigen::AngleAxisd(M_PI / 180, Eigen::Vector3d::UnitY())};
  const geometry::PixelRayTable depth_table(rig.depth_camera->intrinsics);
  geometry::DepthRegistrar registrar;
  std::vector<uint32_t> pixels(640 * 480);
  for (uint32_t i = 0; i < pixels.size(); ++i) pixels[i] = i;
  std::vector<geometry::Ray> rays;
  std::vector<geometry::Hit> hits;
  for (int f = 0; f < frames; ++f) {
    // Sweep the view around the room so that frames differ.
    const double yaw = 2 * M_PI * f / frames;
    Eigen::Isometry3d T = test::LookFrom(Eigen::Vector3d(0.3, -0.2, 1.4), yaw, -0.2);
    auto t0 = Clock::now();
    auto s = geometry::SampleSurface(scene, table, lin, T, color, depth, 5000, params);
    full_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
    t0 = Clock::now();
    geometry::SampleSurface(scene, table, lin, T, color, depth, 5000, no_saturation_edge);
    plain_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
    t0 = Clock::now();
    geometry::CastPixelRays(scene, table, T, pixels, &rays, &hits);
    cast_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
    t0 = Clock::now();
    size_t n_hit = 0;
    for (const auto& r : rays) n_hit += scene.Intersect(r).valid();
    single_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
    const cv::Mat rig_depth =
        test::RenderDepth(scene, depth_table, T * rig.depth_camera->color_from_depth);
    t0 = Clock::now();
    registrar.InColor(rig_depth, rig);
    register_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
    if (n_hit != static_cast<size_t>(s.counts.pixels - s.counts.no_hit)) {
      std::fprintf(stderr, "packet and single-ray hit counts differ\n");
      return 1;
    }
  }
  std::printf("ray-casting 640x480 (%zu triangles), %d frames, %u hw threads\n",
              mesh.triangles.size(), frames, std::thread::hardware_concurrency());
  std::printf("  SampleSurface        %7.2f ms/frame (median)\n", core::Median(full_ms));
  std::printf("  without the saturation-edge rejection %7.2f ms/frame (ratio x%.2f)\n",
              core::Median(plain_ms), core::Median(full_ms) / core::Median(plain_ms));
  std::printf("  packets, all cores   %7.2f ms/frame\n", core::Median(cast_ms));
  std::printf("  single rays, 1 core  %7.2f ms/frame   (packet speed-up x%.2f)\n",
              core::Median(single_ms), core::Median(single_ms) / core::Median(cast_ms));
  std::printf("  depth registration   %7.2f ms/frame   (x%.2f of SampleSurface)\n",
              core::Median(register_ms), core::Median(register_ms) / core::Median(full_ms));
  return 0;
}
