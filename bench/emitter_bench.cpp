// The emitter fit on a reference sequence: learn it (every frame_stride-th frame, ground-truth
// poses), fit the emitters, and print each beside the truth in meta.json (an answer, read only
// here): area, recovered radiance, whether it was identified, the fit's time. Baseline in the
// same run: one learning frame.
//
//   emitter_bench [dataset=../shared/data/room_a] [frame_stride=1]
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "lib/core/stats.h"
#include "lib/geometry/frame_sampler.h"
#include "lib/geometry/mesh_io.h"
#include "lib/graph/process_setup.h"
#include "lib/illum/emitter_fit.h"
#include "lib/illum/illumination_learner.h"
#include "lib/illum/sample_batch_view.h"
#include "lib/io/calibration_io.h"
#include "lib/io/rgbd_dataset.h"

using namespace relume;
using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;

int main(int argc, char** argv) {
  graph::ConfigureProcessForStreaming();
  const std::string root = argc > 1 ? argv[1] : "../shared/data/room_a";
  const int stride = argc > 2 ? std::max(1, std::atoi(argv[2])) : 1;
  if (!fs::exists(fs::path(root) / "rgb.txt")) {
    std::fprintf(stderr, "emitter_bench: no dataset at %s\n", root.c_str());
    return 2;
  }
  io::RgbdDataset ds = io::OpenRgbdDataset(root);
  const core::CameraCalibration calib = io::LoadCalibration(ds.calibration_path);
  const core::TriangleMesh mesh =
      geometry::LoadMesh((fs::path(root) / "mesh" / "scene.ply").string());
  auto scene = geometry::MakeMeshScene(mesh);
  geometry::FrameSampler sampler(scene, {});
  illum::IlluminationLearner learner;
  std::vector<double> learn_ms;
  for (size_t i = 0; i < ds.frames.size(); i += stride) {
    const auto& f = ds.frames[i];
    if (!f.world_from_camera) continue;
    const auto im =
        io::LoadFrameImages(f, ds.layout, calib.intrinsics.width, calib.intrinsics.height);
    const auto s = sampler.Sample(im.color_bgr8, im.depth_raw, calib, *f.world_from_camera);
    const auto t0 = Clock::now();
    learner.LearnFrame(illum::BatchView(s));
    learn_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  }
  auto field = learner.Snapshot();
  illum::EmitterFitParams p;
  p.saturation_level = 1.0 / calib.exposure;
  const core::EmitterSet set = illum::FitEmitters(mesh, *scene, *field, p);
  nlohmann::json meta;
  if (std::ifstream in{fs::path(root) / "meta.json"}) in >> meta;
  std::printf(
      "emitters of %s: %zu found, %zu points, fit %.1f ms (a learning frame: %.1f ms median), rms "
      "relative residual %.3f\n",
      root.c_str(), set.emitters.size(), set.points, set.fit_ms, core::Median(learn_ms),
      set.rms_relative_residual);
  std::printf("  median rho of the fitted triangles: %.3f %.3f %.3f\n", set.median_rho.x(),
              set.median_rho.y(), set.median_rho.z());
  std::printf("  E_u directions with no estimate: %.1f %% of the light, scaled %.3f %.3f %.3f\n",
              100 * set.unseen_share, set.unseen_scale_rgb.x(), set.unseen_scale_rgb.y(),
              set.unseen_scale_rgb.z());
  for (const auto& e : set.emitters) {
    std::string truth = "-";
    double best = 1e9;
    if (meta.contains("emitters")) {
      for (const auto& t : meta["emitters"]) {
        const Eigen::Vector3f c(t["center_m"][0].get<float>(), t["center_m"][1].get<float>(),
                                t["center_m"][2].get<float>());
        const double d = (c - e.centroid_world).norm();
        if (d < best) {
          best = d;
          char b[160];
          std::snprintf(b, sizeof b, "%s (%.1f, %.1f, %.1f)", t["name"].get<std::string>().c_str(),
                        t["radiance_rgb"][0].get<double>(), t["radiance_rgb"][1].get<double>(),
                        t["radiance_rgb"][2].get<double>());
          truth = b;
        }
      }
    }
    std::printf(
        "  at (%.2f %.2f %.2f) %.3f m2, %zu triangles, %zu saturated models: L = (%.2f %.2f %.2f) "
        ">= (%.2f %.2f %.2f), %s, share %.2f, sigma %.3f%s%s; truth %s\n",
        e.centroid_world.x(), e.centroid_world.y(), e.centroid_world.z(), e.area_m2,
        e.triangles.size(), e.saturated_models, e.radiance_rgb.x(), e.radiance_rgb.y(),
        e.radiance_rgb.z(), e.radiance_lower_rgb.x(), e.radiance_lower_rgb.y(),
        e.radiance_lower_rgb.z(), e.identified ? "identified" : "NOT identified",
        e.max_irradiance_share, e.relative_uncertainty, e.why.empty() ? "" : ": ", e.why.c_str(),
        truth.c_str());
  }
  // The reflectance the fit gives each horizontal surface above the floor (tables, shelves).
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const Eigen::Vector3i& f = mesh.triangles[t];
    const Eigen::Vector3f c = (mesh.vertices[f[0]] + mesh.vertices[f[1]] + mesh.vertices[f[2]]) / 3;
    const Eigen::Vector3f n = (mesh.vertices[f[1]] - mesh.vertices[f[0]])
                                  .cross(mesh.vertices[f[2]] - mesh.vertices[f[0]])
                                  .normalized();
    if (std::abs(n.z()) > 0.9f && c.z() > 0.2f && c.z() < 2.0f && set.triangle_rho[t].allFinite()) {
      std::printf("  triangle %zu at (%.2f %.2f %.2f): rho %.3f %.3f %.3f\n", t, c.x(), c.y(),
                  c.z(), set.triangle_rho[t].x(), set.triangle_rho[t].y(), set.triangle_rho[t].z());
    }
  }
  return 0;
}
