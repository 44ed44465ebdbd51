// AR frame time on a reference sequence: learn it (every frame_stride-th frame, ground-truth
// poses), fit the emitters (or, with emitters=0, HDR compensation once), then time 640x480 AR
// frames at each eval view, with and without the denoiser. Baseline in the same run: one primary
// ray per pixel through the same room (the cheapest possible full-frame pass), so the printed ratio
// survives a noisy, shared machine.
//
//   ar_render_bench [dataset=../shared/data/room_a] [spp=2] [repeats=5] [frame_stride=3]
//                   [emitters=1]

#include <chrono>
#include <cstdio>
#include <filesystem>

#include "lib/core/stats.h"
#include "lib/eval/eval_views.h"
#include "lib/eval/scoring.h"
#include "lib/geometry/frame_sampler.h"
#include "lib/geometry/mesh_io.h"
#include "lib/graph/process_setup.h"
#include "lib/illum/emitter_fit.h"
#include "lib/illum/illumination_learner.h"
#include "lib/illum/sample_batch_view.h"
#include "lib/io/calibration_io.h"
#include "lib/io/rgbd_dataset.h"
#include "lib/render/ar_renderer.h"
#include "lib/render/virtual_scene.h"

using namespace relume;
using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;

static double Ms(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

int main(int argc, char** argv) {
  graph::ConfigureProcessForStreaming();
  const std::string root = argc > 1 ? argv[1] : "../shared/data/room_a";
  const int spp = argc > 2 ? std::atoi(argv[2]) : 2;
  const int repeats = argc > 3 ? std::atoi(argv[3]) : 5;
  const int stride = argc > 4 ? std::atoi(argv[4]) : 3;
  const bool with_emitters = argc > 5 ? std::atoi(argv[5]) != 0 : true;
  if (!fs::exists(fs::path(root) / "virtual" / "objects.json")) {
    std::fprintf(stderr, "ar_render_bench: no dataset with virtual objects at %s\n", root.c_str());
    return 2;
  }
  io::RgbdDataset ds = io::OpenRgbdDataset(root);
  const core::CameraCalibration calib = io::LoadCalibration(ds.calibration_path);
  auto mesh = std::make_shared<const core::TriangleMesh>(
      geometry::LoadMesh((fs::path(root) / "mesh" / "scene.ply").string()));
  // The raycaster node's and the learner node's calls, frame by frame.
  geometry::FrameSampler sampler(geometry::MakeMeshScene(*mesh), {});
  illum::IlluminationLearner learner;
  for (size_t i = 0; i < ds.frames.size(); i += stride) {
    const auto& f = ds.frames[i];
    if (!f.world_from_camera) continue;
    const auto im =
        io::LoadFrameImages(f, ds.layout, calib.intrinsics.width, calib.intrinsics.height);
    learner.LearnFrame(
        illum::BatchView(sampler.Sample(im.color_bgr8, im.depth_raw, calib, *f.world_from_camera)));
  }
  const auto learned = learner.Snapshot();
  const std::shared_ptr<const core::RadianceField> field = learned;
  std::shared_ptr<const core::EmitterSet> emitters;
  if (with_emitters) {
    illum::EmitterFitParams fp;
    fp.saturation_level = 1.0 / calib.exposure;
    emitters = std::make_shared<const core::EmitterSet>(
        illum::FitEmitters(*mesh, sampler.room(), *learned, fp));
  }
  const auto objects =
      render::LoadVirtualScene((fs::path(root) / "virtual" / "objects.json").string());
  const std::vector<eval::EvalView> views = eval::LoadEvalViews(root, {.real = true}, calib);
  const geometry::PixelRayTable rays(calib.intrinsics);
  std::vector<double> base_ms, on_ms, off_ms, render_ms, traced;
  for (bool denoise : {true, false}) {
    render::ArRendererParams p;
    p.render.spp = spp;
    p.denoise = denoise;
    p.temporal = denoise;
    render::ArRenderer ar(mesh, p);
    ar.Place(objects);
    ar.SetEmitters(emitters);
    for (const eval::EvalView& view : views) {
      const Eigen::Isometry3d& T = view.world_from_camera;
      const cv::Mat& bg = view.real_bgr8;
      ar.Render(bg, calib, T, field, 0);  // the HDR fit happens here, once per placement
      for (int r = 0; r < repeats; ++r) {
        auto t0 = Clock::now();
        const cv::Mat est = eval::RenderEstimate(sampler.room(), rays, T, *field);
        if (denoise) base_ms.push_back(Ms(t0));
        const render::ArFrame f = ar.Render(bg, calib, T, field, static_cast<uint64_t>(r + 1));
        (denoise ? on_ms : off_ms).push_back(f.total_ms);
        if (denoise) {
          render_ms.push_back(f.render_ms);
          traced.push_back(static_cast<double>(f.diff.stats.pixels_traced) / f.diff.stats.pixels);
        }
      }
    }
  }
  const double base = core::Median(base_ms);
  std::printf("AR rendering on %s: %zu views x %d repeats, %dx%d, %d spp, %zu models, %s\n",
              root.c_str(), views.size(), repeats, calib.intrinsics.width, calib.intrinsics.height,
              spp, learner.models(),
              emitters ? (std::to_string(emitters->emitters.size()) + " emitters (NEE)").c_str()
                       : "no emitters (HDR compensation)");
  std::printf("  baseline (1 primary ray/pixel + Eq. 4 query, whole frame): %.1f ms\n", base);
  std::printf(
      "  AR frame, denoiser + temporal on:  %.1f ms median (ratio %.2f), of which path tracing "
      "%.1f ms\n",
      core::Median(on_ms), core::Median(on_ms) / base, core::Median(render_ms));
  std::printf("  AR frame, denoiser off:            %.1f ms median (ratio %.2f)\n",
              core::Median(off_ms), core::Median(off_ms) / base);
  std::printf("  pixels traced: %.1f%% median (the rest cannot see the local region)\n",
              100 * core::Median(traced));
  return 0;
}
