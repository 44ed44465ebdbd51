// The live feedback's query (Eq. 4 and the confidence at a frame's pixels): the tile query the
// learner node ships (illum::PixelQuery) against the point-by-point one it replaced
// (illum::EstimateAndConfidenceBatch), on the same fields and points in the same run, with how
// far their answers differ; then the images the node makes (illum::FeedbackImage) at strides 1,
// 2 and 4, with their time and how far the blended ones differ from stride 1's.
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
#include <iterator>
#include <memory>

#include "lib/core/sample_flags.h"
#include "lib/core/stats.h"
#include "lib/geometry/frame_sampler.h"
#include "lib/geometry/mesh_io.h"
#include "lib/graph/process_setup.h"
#include "lib/illum/confidence.h"
#include "lib/illum/feedback_image.h"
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
  // The images the node makes, at strides 1, 2 and 4, against stride 1's.
  constexpr int kStrides[] = {1, 2, 4};
  std::vector<std::unique_ptr<illum::FeedbackImage>> imagers;
  for (int k : kStrides) {
    illum::FeedbackImageParams fp;
    fp.stride = k;
    fp.query.tile_points = tile_points;
    imagers.push_back(std::make_unique<illum::FeedbackImage>(fp));
  }
  std::vector<std::vector<double>> image_ms(std::size(kStrides));
  std::vector<double> sq_err(std::size(kStrides), 0), queried(std::size(kStrides), 0);
  std::vector<size_t> compared(std::size(kStrides), 0), finite_differ(std::size(kStrides), 0);
  std::vector<std::vector<double>> rel_err(std::size(kStrides));
  std::vector<std::vector<float>> bgr, conf;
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
    // Kept between frames, as the node's pooled images are.
    const size_t px = size_t(s.image_width) * s.image_height;
    bgr.resize(std::size(kStrides));
    conf.resize(std::size(kStrides));
    for (size_t k = 0; k < std::size(kStrides); ++k) bgr[k].resize(3 * px), conf[k].resize(px);
    for (size_t k = 0; k < std::size(kStrides); ++k) {
      const auto t = Clock::now();
      imagers[k]->Make(*field, s, bgr[k].data(), conf[k].data());
      image_ms[k].push_back(Ms(t));
      queried[k] += imagers[k]->queried();
      for (size_t p = 0; p < 3 * px; ++p) {
        const float e = bgr[0][p], a = bgr[k][p];
        if (std::isfinite(e) != std::isfinite(a)) {
          ++finite_differ[k];
          continue;
        }
        if (!std::isfinite(e)) continue;
        ++compared[k];
        sq_err[k] += double(a - e) * (a - e);
        if (p % 3 == 0) rel_err[k].push_back(std::abs(a - e) / std::max(1e-3f, std::abs(e)));
      }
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
  for (size_t k = 0; k < std::size(kStrides); ++k) {
    std::vector<double>& r = rel_err[k];
    std::sort(r.begin(), r.end());
    const auto at = [&](double q) { return r.empty() ? 0.0 : r[size_t(q * (r.size() - 1))]; };
    std::printf(
        "  images (FeedbackImage), stride %d: %.2f ms median, %.0f points asked a frame; against "
        "stride 1: PSNR %.1f dB (peak 1), relative error (blue) median %.2g, p99 %.2g, p99.9 %.2g; "
        "%zu channel values finite in one and not the other\n",
        kStrides[k], core::Median(image_ms[k]), queried[k] / std::max<size_t>(1, point_ms.size()),
        k == 0 ? 99.0 : 10 * std::log10(compared[k] / std::max(1e-30, sq_err[k])), at(0.5),
        at(0.99), at(0.999), finite_differ[k]);
  }
  return 0;
}
