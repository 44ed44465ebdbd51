// Learning on a reference sequence: time per 640x480 frame (ray-cast + update), memory, and the
// accuracy of the Eq. 4 estimate at the held-out eval views, against voxel-average volumes built
// from the same samples in the same run.
//
//   learning_bench [dataset=../shared/data/room_a] [pixel_stride=1] [adaptive=1]
//   [initial_bandwidth_px=1.5] [learning_rate=1]
//
// Accuracy follows shared/data/README.md: RMSE and PSNR (peak 1) on pixels whose ground truth is
// unsaturated (max channel < 1), and the fraction of those pixels the estimate covers.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <thread>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "lib/geometry/embree_scene.h"
#include "lib/geometry/mesh_io.h"
#include "lib/geometry/pixel_rays.h"
#include "lib/core/sample_flags.h"
#include "lib/geometry/surface_sampler.h"
#include "lib/graph/process_setup.h"
#include "lib/illum/illumination_learner.h"
#include "lib/illum/model_replay.h"
#include "lib/illum/sample_batch_view.h"
#include "lib/illum/voxel_volume.h"
#include "lib/io/calibration_io.h"
#include "lib/io/color_linearizer.h"
#include "lib/io/image_file.h"
#include "lib/io/rgbd_dataset.h"

using namespace relume;
using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;

static double Ms(Clock::time_point a) {
  return std::chrono::duration<double, std::milli>(Clock::now() - a).count();
}
static double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

struct Score {
  double rmse = 0, psnr = 0, coverage = 0;
};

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
  core::CameraCalibration calib = io::LoadCalibration(ds.calibration_path);
  auto device = std::make_shared<const geometry::EmbreeDevice>();
  geometry::EmbreeScene scene(device);
  scene.AddMesh(geometry::LoadMesh((fs::path(root) / "mesh" / "scene.ply").string()));
  scene.Commit();
  geometry::PixelRayTable table(calib.intrinsics);
  io::ColorLinearizer lin(calib);
  illum::LearnerParams lp;
  lp.bandwidth.adaptive = adaptive;
  if (argc > 4) lp.initial_bandwidth_px = std::atof(argv[4]);
  if (argc > 5) lp.bandwidth.learning_rate = std::atof(argv[5]);
  illum::IlluminationLearner learner(lp);
  const std::vector<double> voxel_sizes = {0.005, 0.01, 0.02, 0.04};
  std::vector<illum::VoxelVolume> voxels;
  for (double v : voxel_sizes) voxels.emplace_back(v);
  geometry::SurfaceSamplerParams sp;
  sp.pixel_stride = stride;
  std::vector<double> cast_ms, learn_ms, voxel_ms, phase_ms[4], pairs_per_sample, pairs_per_model,
      total_ms;
  for (const auto& f : ds.frames) {
    if (!f.world_from_camera) continue;
    io::FrameImages im =
        io::LoadFrameImages(f, ds.layout, calib.intrinsics.width, calib.intrinsics.height);
    auto t0 = Clock::now();
    core::SurfaceSampleSet s =
        geometry::SampleSurface(scene, table, lin, *f.world_from_camera, im.color_bgr8,
                                im.depth_raw, calib.depth_scale, sp);
    cast_ms.push_back(Ms(t0));
    const illum::SampleBatch b =
        illum::BatchView(s);
    t0 = Clock::now();
    const illum::LearnStats st = learner.LearnFrame(b);
    learn_ms.push_back(Ms(t0));
    phase_ms[0].push_back(st.neighbours_ms);
    phase_ms[1].push_back(st.create_ms);
    phase_ms[2].push_back(st.bucket_ms);
    phase_ms[3].push_back(st.update_ms);
    pairs_per_sample.push_back(st.used ? static_cast<double>(st.pairs) / st.used : 0);
    pairs_per_model.push_back(st.updated_models ? static_cast<double>(st.pairs) / st.updated_models
                                                : 0);
    total_ms.push_back(cast_ms.back() + learn_ms.back());
    t0 = Clock::now();
    for (auto& v : voxels) {
      for (size_t i = 0; i < s.size(); ++i) {
        if (!(s.flags[i] & core::kSampleRejectMask))
          v.Add(s.position_world[i], s.radiance_linear[i]);
      }
    }
    voxel_ms.push_back(Ms(t0) / voxels.size());
  }
  auto field = learner.Snapshot();

  // Eval views.
  std::ifstream vj(fs::path(root) / "eval" / "views.json");
  nlohmann::json views = nlohmann::json::parse(vj);
  std::vector<Score> model_scores, voxel_scores[4];
  for (const auto& view : views) {
    Eigen::Matrix4d M;
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c) M(r, c) = view["pose"][r][c].get<double>();
    }
    Eigen::Isometry3d T(M);
    cv::Mat gt = io::ReadImage(
        (fs::path(root) / "eval" / (view["name"].get<std::string>() + "_real_linear.exr"))
            .string());
    std::vector<uint32_t> pixels(gt.total());
    for (uint32_t i = 0; i < pixels.size(); ++i) pixels[i] = i;
    std::vector<geometry::Ray> rays;
    std::vector<geometry::Hit> hits;
    geometry::CastPixelRays(scene, table, T, pixels, &rays, &hits);
    auto score = [&](const core::RadianceField& field_or_voxels) {
      double sq = 0;
      size_t valid = 0, covered = 0;
      for (size_t i = 0; i < pixels.size(); ++i) {
        const cv::Vec3f g = gt.at<cv::Vec3f>(static_cast<int>(i));
        if (!(std::max({g[0], g[1], g[2]}) < 1.0f) || !hits[i].valid()) continue;
        ++valid;
        Eigen::Vector3f n = hits[i].Ng;
        if (n.dot(rays[i].direction) > 0) n = -n;
        Eigen::Vector3f L;
        if (!field_or_voxels.Query(rays[i].origin + hits[i].t * rays[i].direction, n, &L)) continue;
        ++covered;
        sq += std::pow(L.z() - g[0], 2) + std::pow(L.y() - g[1], 2) + std::pow(L.x() - g[2], 2);
      }
      Score s;
      s.rmse = std::sqrt(sq / std::max<size_t>(1, 3 * covered));
      s.psnr = 20 * std::log10(1.0 / s.rmse);
      s.coverage = static_cast<double>(covered) / std::max<size_t>(1, valid);
      return s;
    };
    model_scores.push_back(score(*field));
    for (size_t k = 0; k < voxels.size(); ++k) voxel_scores[k].push_back(score(voxels[k]));
  }
  auto mean = [](const std::vector<Score>& v) {
    Score m;
    for (const auto& s : v) {
      m.rmse += s.rmse / v.size();
      m.psnr += s.psnr / v.size();
      m.coverage += s.coverage / v.size();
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
      Median(cast_ms), Median(learn_ms), Median(total_ms), Median(voxel_ms),
      Median(learn_ms) / std::max(1e-9, Median(voxel_ms)));
  std::printf(
      "  learn phases, ms/frame median: neighbours %.1f, creation %.1f, bucketing %.1f, updates "
      "%.1f; %.2f (model, sample) pairs per sample, %.1f per updated model\n",
      Median(phase_ms[0]), Median(phase_ms[1]), Median(phase_ms[2]), Median(phase_ms[3]),
      Median(pairs_per_sample), Median(pairs_per_model));
  const Score ms = mean(model_scores);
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
    const Score vs = mean(voxel_scores[k]);
    char name[64];
    std::snprintf(name, sizeof name, "voxels %.1f cm", voxel_sizes[k] * 100);
    std::printf("  %-22s %9zu %10.1f %8.2f %9.3f\n", name, voxels[k].voxels(),
                voxels[k].MemoryBytes() / 1e6, vs.psnr, vs.coverage);
  }
  return 0;
}
