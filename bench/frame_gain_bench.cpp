// The per-frame photometric gain on a recorded sequence: the learner node's steps (FrameSampler,
// EstimateFrameGain against the field before the frame, ApplyFrameGain, LearnFrame), with each
// frame's fitted gain printed beside the truth when the sequence was made by `relume simulate`
// (effects_truth.json; the truth is relative to the first frame, which fixes the scale).
//   frame_gain_bench DATASET [pixel_stride=2]
//   GAIN_DRY=1 frame_gain_bench ...   fit each frame but learn it undivided: the fit's own bias
//                                     against a field learned at face value, without feedback
// Prints per frame: seq, fitted RGB, true RGB (relative), and at the end the RMS and worst
// relative error of the fitted gains, and the drift of the last frame.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <vector>

#include <nlohmann/json.hpp>

#include "lib/core/stats.h"
#include "lib/geometry/frame_sampler.h"
#include "lib/geometry/mesh_io.h"
#include "lib/illum/frame_gain.h"
#include "lib/illum/illumination_learner.h"
#include "lib/illum/sample_batch_view.h"
#include "lib/io/calibration_io.h"
#include "lib/io/rgbd_dataset.h"

namespace fs = std::filesystem;
using namespace relume;

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: frame_gain_bench DATASET [pixel_stride]\n");
    return 2;
  }
  const std::string root = argv[1];
  const int stride = argc > 2 ? std::atoi(argv[2]) : 2;
  io::RgbdDataset ds = io::OpenRgbdDataset(root);
  const core::CameraCalibration calib = io::LoadCalibration(ds.calibration_path);
  geometry::SurfaceSamplerParams sp;
  sp.pixel_stride = stride;
  geometry::FrameSampler sampler(
      geometry::LoadMeshScene((fs::path(root) / "mesh" / "scene.ply").string()), sp);
  std::vector<Eigen::Vector3d> truth;
  if (std::ifstream in(fs::path(root) / "effects_truth.json"); in) {
    nlohmann::json j;
    in >> j;
    for (const auto& f : j["frames"]) {
      truth.emplace_back(f["gain_rgb"][0].get<double>(), f["gain_rgb"][1].get<double>(),
                         f["gain_rgb"][2].get<double>());
    }
  }
  illum::IlluminationLearner learner;
  illum::FrameGainTracker tracker;
  std::vector<Eigen::Vector3f> scaled;
  double sq = 0, worst = 0;
  std::vector<double> gain_ms;
  int compared = 0;
  Eigen::Vector3d last = Eigen::Vector3d::Ones();
  size_t k = 0;
  for (const auto& f : ds.frames) {
    const size_t seq = k++;
    if (!f.world_from_camera) continue;
    io::FrameImages im =
        io::LoadFrameImages(f, ds.layout, calib.intrinsics.width, calib.intrinsics.height);
    const core::SurfaceSampleSet s =
        sampler.Sample(im.color_bgr8, im.depth_raw, calib, *f.world_from_camera);
    illum::SampleBatch b = illum::BatchView(s);
    illum::FrameGain g;
    const auto t0 = std::chrono::steady_clock::now();
    {
      const auto field = learner.models() > 0 ? learner.Snapshot() : nullptr;
      g = tracker.Next(field.get(), b, s.saturation_linear);
    }
    gain_ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    if (!std::getenv("GAIN_DRY")) {
      scaled.resize(b.count);
      illum::ApplyFrameGain(g, b, scaled.data());
      b.radiance = scaled.data();
    }
    learner.LearnFrame(b);
    Eigen::Vector3d t = Eigen::Vector3d::Constant(NAN);
    if (seq < truth.size()) t = truth[seq].cwiseQuotient(truth[0]);
    std::printf("%4zu  fitted %.4f %.4f %.4f  true %.4f %.4f %.4f  %s\n", seq, g.gain[0], g.gain[1],
                g.gain[2], t[0], t[1], t[2], g.estimated ? "" : "(held)");
    if (t.allFinite() && seq > 0) {
      const Eigen::Vector3d e = g.gain.cwiseQuotient(t) - Eigen::Vector3d::Ones();
      sq += e.squaredNorm() / 3;
      worst = std::max(worst, e.cwiseAbs().maxCoeff());
      ++compared;
      last = g.gain.cwiseQuotient(t);
    }
  }
  std::printf("gain fit: %.2f ms per frame (median)\n", core::Percentile(gain_ms, 0.5));
  if (compared) {
    std::printf(
        "gain error over %d frames: RMS %.4f, worst %.4f; last frame fitted/true %.4f %.4f "
        "%.4f\n",
        compared, std::sqrt(sq / compared), worst, last[0], last[1], last[2]);
  }
  return 0;
}
