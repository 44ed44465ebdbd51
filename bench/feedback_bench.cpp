// The live feedback's query (Eq. 4 and the confidence at a frame's pixels): the tile query the
// learner node ships (illum::PixelQuery) against the point-by-point one it replaced
// (illum::EstimateAndConfidenceBatch), on the same fields and points in the same run, with how
// far their answers differ.
//
//   feedback_bench [dataset=../shared/data/room_a] [tile_points=8] [every=3]
//
// The points are each frame's unrejected samples, as the node asks for them; the field is the
// learner's snapshot after that frame, every `every`-th frame.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "lib/core/sample_flags.h"
#include "lib/core/stats.h"
#include "lib/geometry/frame_sampler.h"
#include "lib/geometry/mesh_io.h"
#include "lib/graph/process_setup.h"
#include "lib/illum/confidence.h"
#include "lib/illum/illumination_learner.h"
#include "lib/illum/pixel_query.h"
#include "lib/illum/sample_batch_view.h"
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
  const int tile_points = argc > 2 ? std::atoi(argv[2]) : 8;
  const int every = argc > 3 ? std::max(1, std::atoi(argv[3])) : 3;
  if (!fs::exists(fs::path(root) / "rgb.txt")) {
    std::fprintf(stderr, "feedback_bench: no dataset at %s\n", root.c_str());
    return 2;
  }
  io::RgbdDataset ds = io::OpenRgbdDataset(root);
  const core::CameraCalibration calib = io::LoadCalibration(ds.calibration_path);
  geometry::FrameSampler sampler(
      geometry::LoadMeshScene((fs::path(root) / "mesh" / "scene.ply").string()), {});
  illum::IlluminationLearner learner(illum::LearnerParams{});
  illum::PixelQuery tiles({.tile_points = tile_points, .confidence = {}});
  std::vector<double> point_ms, tile_ms;
  size_t points = 0, answered = 0, differ = 0, nan_differ = 0;
  double max_rel = 0;
  int frame = 0;
  for (const auto& f : ds.frames) {
    if (!f.world_from_camera) continue;
    io::FrameImages im =
        io::LoadFrameImages(f, ds.layout, calib.intrinsics.width, calib.intrinsics.height);
    const core::SurfaceSampleSet s =
        sampler.Sample(im.color_bgr8, im.depth_raw, calib, *f.world_from_camera);
    learner.LearnFrame(illum::BatchView(s));
    if (++frame % every) continue;
    const auto field = learner.Snapshot();
    std::vector<Eigen::Vector3f> x, n;
    std::vector<uint32_t> pixel;
    for (size_t i = 0; i < s.size(); ++i) {
      if (s.flags[i] & core::kSampleRejectMask) continue;
      x.push_back(s.position_world[i]);
      n.push_back(s.normal_world[i]);
      pixel.push_back(s.pixel_index[i]);
    }
    std::vector<Eigen::Vector3f> L0(x.size()), L1(x.size());
    std::vector<float> c0(x.size()), c1(x.size());
    auto t0 = Clock::now();
    illum::EstimateAndConfidenceBatch(*field, x.data(), n.data(), x.size(), L0.data(), c0.data());
    point_ms.push_back(Ms(t0));
    t0 = Clock::now();
    tiles.Run(*field, x.data(), n.data(), pixel.data(), x.size(), s.image_width, s.image_height,
              L1.data(), c1.data());
    tile_ms.push_back(Ms(t0));
    for (size_t i = 0; i < x.size(); ++i) {
      ++points;
      if (std::isnan(L0[i].x()) != std::isnan(L1[i].x())) {
        ++nan_differ;
        continue;
      }
      if (std::isnan(L0[i].x())) continue;
      ++answered;
      const double rel =
          (L0[i] - L1[i]).cwiseAbs().maxCoeff() / std::max(1e-3f, L0[i].cwiseAbs().maxCoeff()) +
          std::abs(c0[i] - c1[i]);
      max_rel = std::max(max_rel, rel);
      differ += rel > 1e-4;
    }
  }
  std::printf("feedback query on %s: %zu fields of %zu models (the last), %zu points each\n",
              root.c_str(), point_ms.size(), learner.models(),
              points / std::max<size_t>(1, point_ms.size()));
  std::printf(
      "  ms median: point by point %.2f, tiles of %d points %.2f (ratio %.2f); %.1f models weighed "
      "a tile\n",
      core::Median(point_ms), tile_points, core::Median(tile_ms),
      core::Median(point_ms) / std::max(1e-9, core::Median(tile_ms)),
      static_cast<double>(tiles.models_weighed()) / std::max<size_t>(1, tiles.tiles()));
  std::printf(
      "  answers: %zu of %zu points differ by more than 1e-4 (relative, plus confidence), largest "
      "%.3g; %zu answered by one and not the other\n",
      differ, answered, max_rel, nan_differ);
  return 0;
}
