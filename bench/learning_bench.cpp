// Learning on a reference sequence: time per 640x480 frame (ray-cast + update), memory, and the
// accuracy of the Eq. 4 estimate at the held-out eval views, against voxel-average volumes built
// from the same samples in the same run.
//
//   learning_bench [dataset=../shared/data/room_a] [pixel_stride=1] [adaptive=1]
//   [initial_bandwidth_px=1.5] [learning_rate=1] [memory_budget_mb=0] [grazing_weight_deg=90]
//   [depth_edge_px=0] [saturation_edge_px=2] [sample_weight=1]
//
// grazing_weight_deg, depth_edge_px and saturation_edge_px are the ray-caster's
// (SurfaceSamplerParams; their defaults). sample_weight multiplies every sample's weight, as
// the ray-caster's motion-blur weights do (a floor of 0.05 at most blurred).
//
// Accuracy follows shared/data/README.md: RMSE and PSNR (peak 1) on pixels whose ground truth is
// unsaturated (max channel < 1), and the fraction of those pixels the estimate covers.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <numeric>
#include <thread>

#include "lib/core/stats.h"
#include "lib/eval/eval_views.h"
#include "lib/eval/scoring.h"
#include "lib/geometry/frame_sampler.h"
#include "lib/geometry/mesh_io.h"
#include "lib/graph/process_setup.h"
#include "lib/illum/illumination_learner.h"
#include "lib/illum/model_replay.h"
#include "lib/illum/sample_batch_view.h"
#include "lib/illum/voxel_volume.h"
#include "lib/io/calibration_io.h"
#include "lib/io/rgbd_dataset.h"

using namespace relume;
using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;

static double Ms(Clock::time_point a) {
  return std::chrono::duration<double, std::milli>(Clock::now() - a).count();
}

int main(int argc, char** argv) {
  graph::ConfigureProcessForStreaming();
  const std::string root = argc > 1 ? argv[1] : "../shared/data/room_a";
  const int stride = argc > 2 ? std::atoi(argv[2]) : 1;
  const bool adaptive = argc > 3 ? std::atoi(argv[3]) != 0 : true;
  if (!fs::exists(fs::path(root) / "rgb.txt")) {
    std::fprintf(stderr, "learning_bench: no dataset at %s\n", root.c_str());
    return 2;
  }
  io::RgbdDataset ds = io::OpenRgbdDataset(root);
  const core::CameraCalibration calib = io::LoadCalibration(ds.calibration_path);
  const std::string mesh = (fs::path(root) / "mesh" / "scene.ply").string();
  // The raycaster node's and the learner node's calls, frame by frame.
  geometry::SurfaceSamplerParams sp;
  sp.pixel_stride = stride;
  if (argc > 7) sp.grazing_weight_deg = std::atof(argv[7]);
  if (argc > 8) sp.depth_edge_px = std::atoi(argv[8]);
  if (argc > 9) sp.saturation_edge_px = std::atoi(argv[9]);
  const float sample_weight = argc > 10 ? static_cast<float>(std::atof(argv[10])) : 1.0f;
  if (!(sample_weight > 0 && sample_weight <= 1)) {
    std::fprintf(stderr, "learning_bench: sample_weight must be in (0, 1]\n");
    return 2;
  }
  std::vector<float> scaled_weight;
  geometry::FrameSampler sampler(geometry::LoadMeshScene(mesh), sp);
  illum::LearnerParams lp;
  lp.bandwidth.adaptive = adaptive;
  if (argc > 4) lp.initial_bandwidth_px = std::atof(argv[4]);
  if (argc > 5) lp.bandwidth.learning_rate = std::atof(argv[5]);
  if (argc > 6) lp.memory_budget_mb = std::atof(argv[6]);
  illum::IlluminationLearner learner(lp);
  const std::vector<double> voxel_sizes = {0.005, 0.01, 0.02, 0.04};
  std::vector<illum::VoxelVolume> voxels;
  for (double v : voxel_sizes) voxels.emplace_back(v);
  std::vector<double> cast_ms, learn_ms, voxel_ms, phase_ms[4], pairs_per_sample, pairs_per_model,
      total_ms;
  size_t prunes = 0, prune_rounds = 0;
  double prune_ms = 0, prune_max_ms = 0;
  for (const auto& f : ds.frames) {
    if (!f.world_from_camera) continue;
    io::FrameImages im =
        io::LoadFrameImages(f, ds.layout, calib.intrinsics.width, calib.intrinsics.height);
    auto t0 = Clock::now();
    const core::SurfaceSampleSet s =
        sampler.Sample(im.color_bgr8, im.depth_raw, calib, *f.world_from_camera);
    cast_ms.push_back(Ms(t0));
    t0 = Clock::now();
    illum::SampleBatch batch = illum::BatchView(s);
    if (sample_weight != 1) {
      scaled_weight.assign(batch.count, sample_weight);
      if (batch.weight) {
        for (size_t i = 0; i < batch.count; ++i) scaled_weight[i] *= batch.weight[i];
      }
      batch.weight = scaled_weight.data();
    }
    const illum::LearnStats st = learner.LearnFrame(batch);
    learn_ms.push_back(Ms(t0));
    phase_ms[0].push_back(st.neighbours_ms);
    phase_ms[1].push_back(st.create_ms);
    phase_ms[2].push_back(st.bucket_ms);
    phase_ms[3].push_back(st.update_ms);
    prunes += st.prunes;
    prune_rounds += st.prune_rounds;
    prune_ms += st.prune_ms;
    prune_max_ms = std::max(prune_max_ms, st.prune_ms);
    pairs_per_sample.push_back(st.used ? static_cast<double>(st.pairs) / st.used : 0);
    pairs_per_model.push_back(st.updated_models ? static_cast<double>(st.pairs) / st.updated_models
                                                : 0);
    total_ms.push_back(cast_ms.back() + learn_ms.back());
    t0 = Clock::now();
    for (auto& v : voxels) v.AddSamples(s);
    voxel_ms.push_back(Ms(t0) / voxels.size());
  }
  auto field = learner.Snapshot();

  // The held-out views, scored as the estimate_scorer node scores them.
  const std::vector<eval::EvalView> views = eval::LoadEvalViews(root, {.truth = true}, calib);
  const geometry::PixelRayTable rays(calib.intrinsics);
  auto mean = [&](const core::RadianceField& f) {
    eval::EstimateScore m;
    for (const auto& v : views) {
      const eval::EstimateScore s = eval::ScoreEstimate(
          eval::RenderEstimate(sampler.room(), rays, v.world_from_camera, f), v.truth_linear);
      m.psnr += s.psnr / views.size();
      m.coverage += s.coverage / views.size();
    }
    return m;
  };
  std::printf(
      "learning on %s: %zu frames, pixel stride %d, %s bandwidth, %u hw threads, %s update "
      "kernel\n",
      root.c_str(), cast_ms.size(), stride, adaptive ? "adaptive" : "constant",
      std::thread::hardware_concurrency(), illum::ReplayIsaName(illum::BestReplayIsa()));
  std::printf(
      "  ms/frame median: ray-cast %.1f, learn %.1f, ray-cast + learn %.1f; voxel-volume update "
      "%.1f (ratio learn/voxel %.1f)\n",
      core::Median(cast_ms), core::Median(learn_ms), core::Median(total_ms), core::Median(voxel_ms),
      core::Median(learn_ms) / std::max(1e-9, core::Median(voxel_ms)));
  std::printf(
      "  learn phases, ms/frame median: neighbours %.1f, creation %.1f, bucketing %.1f, updates "
      "%.1f; %.2f (model, sample) pairs per sample, %.1f per updated model\n",
      core::Median(phase_ms[0]), core::Median(phase_ms[1]), core::Median(phase_ms[2]),
      core::Median(phase_ms[3]), core::Median(pairs_per_sample), core::Median(pairs_per_model));
  if (prunes > 0) {
    std::printf(
        "  memory budget: %zu prunes in %zu rounds, %.0f ms in all (%.0f ms the longest frame's); "
        "learn ms/frame mean %.1f\n",
        prunes, prune_rounds, prune_ms, prune_max_ms,
        std::accumulate(learn_ms.begin(), learn_ms.end(), 0.0) /
            std::max<size_t>(1, learn_ms.size()));
  }
  const eval::EstimateScore ms = mean(*field);
  std::printf("  %-22s %9s %10s %8s %9s\n", "estimate", "models", "MB", "PSNR dB", "coverage");
  std::printf("  %-22s %9zu %10.1f %8.2f %9.3f\n", "local linear models", learner.models(),
              learner.MemoryBytes() / 1e6, ms.psnr, ms.coverage);
  if (const illum::ModelGrid* g = learner.grid()) {
    const double n = static_cast<double>(std::max<size_t>(1, learner.models()));
    std::printf(
        "  memory per model: %zu B record + %.1f B index (%zu cells, %.1f entries/model) + %.1f B "
        "reach key and scratch\n",
        sizeof(illum::LocalModel), static_cast<double>(g->MemoryBytes()) / n, g->cells(),
        static_cast<double>(g->entries()) / n,
        (static_cast<double>(learner.MemoryBytes()) - static_cast<double>(g->MemoryBytes())) / n -
            static_cast<double>(sizeof(illum::LocalModel)));
  }
  for (size_t k = 0; k < voxels.size(); ++k) {
    const eval::EstimateScore vs = mean(voxels[k]);
    char name[64];
    std::snprintf(name, sizeof name, "voxels %.1f cm", voxel_sizes[k] * 100);
    std::printf("  %-22s %9zu %10.1f %8.2f %9.3f\n", name, voxels[k].voxels(),
                voxels[k].MemoryBytes() / 1e6, vs.psnr, vs.coverage);
  }
  return 0;
}
