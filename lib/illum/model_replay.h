#pragma once
// ReplayModels: step 3 of IlluminationLearner::LearnFrame. Each model replays its samples of the
// frame: the gated weight (Eq. 3/5), weighted RLS (Eq. 6-7, as RlsUpdate computes it), change
// detection, and the bandwidth step (Eq. 8, as UpdateBandwidth computes it).
//
// Why lanes: one update reads the b, P and lambda that the one before wrote, through a chain of
// divisions and series (b -> w -> lambda^w -> gain -> P, and w -> W -> the step on b) about 150
// cycles long, so a model's updates run one after another at that latency. Models are
// independent, so many of them are stepped in lockstep, one model per vector lane
// (lib/illum/lane_pack.h), with a kernel per instruction set chosen at run time: the weight,
// the RLS update, change detection and the bandwidth step are all vector arithmetic, and the
// rare branches (the eigenvalue clamp, lambda far from 1, a large step) are finished lane by
// lane. Each model still sees its own samples in its own order with the same arithmetic, each
// operation correctly rounded and none fused, so the result does not depend on the kernel, the
// lanes, their filling or the thread count; tests/illum compare every kernel the CPU has with
// RlsUpdate and UpdateBandwidth, to the bit.

#include <cstdint>

#include <Eigen/Core>

#include "lib/illum/bandwidth.h"
#include "lib/illum/local_model.h"
#include "lib/illum/rls.h"

namespace relume::illum {

struct ReplayParams {
  RlsParams rls;
  BandwidthParams bandwidth;
  WeightGate gate;
  double cos_gate = 0;      // cos of gate.max_normal_angle_deg
  double change_ratio = 0;  // see LearnerParams
  int change_run = 3;
  double robust_k = 0;        // see LearnerParams; 0 = plain weighted RLS
  double b_cap = 1;           // no step takes b above it (metres)
  bool golden_stride = true;  // replay order: golden-ratio stride through the list, or the list
};

// One frame's samples, structure of arrays (SampleBatch's).
struct ReplaySamples {
  const Eigen::Vector3f* position_world = nullptr;
  const Eigen::Vector3f* normal_world = nullptr;
  const Eigen::Vector3f* radiance = nullptr;
  const uint8_t* flags = nullptr;  // may be null
  // May be null (all 1): each sample's gated weight is multiplied by it; a sample whose product
  // is not finite or below RlsParams::min_weight is refused, as any.
  const float* weight = nullptr;
};

// The instruction sets ReplayModels has a kernel for; each agrees to the bit with the others
// and with ReplayModelsReference.
enum class ReplayIsa { kSse2, kAvx2, kAvx512 };
bool ReplayIsaSupported(ReplayIsa isa);  // by this CPU
ReplayIsa BestReplayIsa();               // the widest supported
const char* ReplayIsaName(ReplayIsa isa);

// For k in [begin, end): *models[k] replays samples list[offset[k]] .. list[offset[k+1] - 1].
// Distinct models may be replayed concurrently. Throws std::invalid_argument for an isa this
// CPU lacks.
void ReplayModels(const ReplayParams& p, const ReplaySamples& s, LocalModel* const* models,
                  const uint32_t* list, const uint32_t* offset, size_t begin, size_t end,
                  ReplayIsa isa = BestReplayIsa());

// The same, one model and one sample at a time through RlsUpdate and UpdateBandwidth: the
// definition ReplayModels must agree with (tests/illum), and bench/replay_bench's baseline.
void ReplayModelsReference(const ReplayParams& p, const ReplaySamples& s, LocalModel* const* models,
                           const uint32_t* list, const uint32_t* offset, size_t begin, size_t end);

// The order ReplayModels visits a list of n: j -> j * stride mod n, stride the largest below
// n / phi coprime to n, so that each step jumps about 0.618 of the list.
uint32_t ReplayStride(uint32_t n);

}  // namespace relume::illum
