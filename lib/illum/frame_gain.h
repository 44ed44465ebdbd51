#pragma once
// Per-frame photometric gain: a camera with auto exposure or drifting white balance records the
// same radiance with a different scale in each frame, and a learner that takes every frame at
// face value learns the drift as light. The gain of a frame is its measurement over the current
// field's prediction at the same surface points, per channel,
//   y_c(x) = g_c L_c(x),
// fitted robustly: the samples whose ratio lies within clip_sigmas robust deviations of the
// median are kept, so that misregistered edges, view-dependent highlights and newly lit regions
// do not move it, and the gain is their ratio of sums. Dividing the frame by g makes it consistent
// with what was learned before it; the first frames, which the field does not yet cover, fix the
// scale of everything after.

#include <cstddef>

#include <Eigen/Core>

#include "lib/illum/illumination_field.h"
#include "lib/illum/illumination_learner.h"

namespace relume::illum {

struct FrameGainParams {
  // Samples compared with the field, in runs of run_samples neighbouring usable ones spread
  // evenly over the frame. A run's queries share their cells and models: spread one by one, each
  // of the 2048 missed every cache (room_a in relume evaluate: 1.39 ms a frame, 0.73 in runs of
  // 8); the fitted gains on the README's /tmp/sim_real sequence (frame_gain_bench, stride 2) err
  // RMS 0.0145 in runs of 8, 0.0194 of 16, 0.0169 of 32, against 0.0201 one by one.
  int max_samples = 2048;
  int run_samples = 8;
  // Fewer comparable samples than this: no estimate (the caller keeps the last gain).
  int min_samples = 128;
  // Samples are compared where the prediction (camera units) lies between min_radiance, below
  // which quantisation dominates, and max_radiance times the saturation level, above which the
  // measurement's noise would often clip.
  double min_radiance = 0.001;
  double max_radiance = 0.8;
  double clip_sigmas = 20.0;
  // Models whose intercept exceeds tau_max times the saturation level saturated (as the
  // learner's tau_max says): predictions they take part in are left out, as are those of any
  // model that learned a clipped sample.
  double tau_max = 0.95;
  // No step beyond this factor either way in one frame: a larger one is a failure of the
  // comparison (a relocalisation, a wrong pose), not of the camera.
  double max_gain = 4.0;
  // FrameGainTracker keeps its gain until a fit differs from it by more than this share in some
  // channel. A fit errs by a little in the same direction frame after frame (the kept samples'
  // noise is never quite symmetric), and each frame divided by it moves the field, against which
  // the next one is fitted: without the dead band a fixed exposure would drift by that error
  // times the frame count.
  double min_step = 0.01;
  // FrameGainTracker applies no gain (1) until some fit differs from 1 by more than this share:
  // a camera that holds its exposure then never pays for that small error, and one that adjusts
  // it shows steps far larger within its first frames. Chosen by measurement: the largest fit on
  // room_a's fixed exposure was 4.6 % off (green); the sim camera's auto exposure moves by 25 %
  // in its first frame.
  double activation_step = 0.1;
};

// Throws core::ParamError naming the first unusable parameter.
void Validate(const FrameGainParams& p);

struct FrameGain {
  Eigen::Vector3d gain = Eigen::Vector3d::Ones();   // RGB, measured / learned
  Eigen::Vector3d sigma = Eigen::Vector3d::Zero();  // RMS spread of the kept ratios y / L
  size_t compared = 0;  // samples with both a usable measurement and a prediction
  size_t kept = 0;      // of those, within clip_sigmas in every channel
  bool estimated = false;
};

// The gain of one frame against a field (typically the learner's state before the frame).
// expected_gain (the last frame's, say) places min_radiance and max_radiance in the camera's
// units.
FrameGain EstimateFrameGain(const IlluminationField& field, const SampleBatch& batch,
                            double saturation_level, const FrameGainParams& p = {},
                            const Eigen::Vector3d& expected_gain = Eigen::Vector3d::Ones());

// The gain each frame of a stream is divided by: the one fitted against the field, or, where the
// frame cannot be compared (it sees only what the field has not seen yet), the last one: an
// exposure changes by a step per frame, so the last gain is a far better guess than 1, and a new
// region learned at 1 would fix a wrong scale there for good.
class FrameGainTracker {
 public:
  explicit FrameGainTracker(const FrameGainParams& p = {});
  // field: the learner's state before the frame (null before anything is learned).
  FrameGain Next(const IlluminationField* field, const SampleBatch& batch, double saturation_level);
  const Eigen::Vector3d& gain() const { return gain_; }
  bool active() const { return active_; }

 private:
  FrameGainParams p_;
  Eigen::Vector3d gain_ = Eigen::Vector3d::Ones();
  bool active_ = false;
};

// radiance_out[i] = batch.radiance[i] / gain, for every sample (flags unchanged).
void ApplyFrameGain(const FrameGain& g, const SampleBatch& batch, Eigen::Vector3f* radiance_out);

}  // namespace relume::illum
