#pragma once
// ReachKey: what the learner's neighbour search asks of a model, in one 32-byte line. The
// centre relative to a fixed origin in float, the squared reach of its eps support (padded for
// that rounding), the normal and the bandwidth. Both of the neighbour search's tests read only
// this line, never the 144-byte record, whose read would be a cache miss: one at a time, a
// candidate costs a 16-byte read for the reach test, and the ~20% inside their reach take the
// weight test from the rest of the line; eight at a time (AVX2), the lines are transposed and
// both tests run on all eight.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "lib/illum/local_model.h"

namespace relume::illum {

struct alignas(32) ReachKey {
  float x, y, z, reach2;
  float nx, ny, nz, b;
};

// Keys by model id, where they are stored in chunks of kChunk (ModelStore keeps each chunk's keys
// beside its records, so that a snapshot shares both): chunks[id / kChunk][id % kChunk].
struct KeyTable {
  static constexpr int kShift = 11;
  static constexpr uint32_t kChunk = 1u << kShift;
  const ReachKey* const* chunks = nullptr;
  const ReachKey& operator[](uint32_t id) const { return chunks[id >> kShift][id & (kChunk - 1)]; }
};

// The thresholds of LocalModel::Weight(x, n) > eps, in float.
struct ReachTest {
  ReachTest(const WeightGate& gate, double eps)
      : cos_gate(static_cast<float>(std::cos(gate.max_normal_angle_deg * M_PI / 180.0))),
        plane_gate(static_cast<float>(gate.plane_distance_bandwidths)),
        two_ln_inv_eps(static_cast<float>(2 * std::log(1 / eps))),
        reach_per_b(std::sqrt(2 * std::log(1 / eps) +
                              gate.plane_distance_bandwidths * gate.plane_distance_bandwidths)) {}

  // The key of model m; `origin` is the origin of the float coordinates, search_radius_m the
  // farthest a sample can be from a centre it is tested against.
  ReachKey Key(const LocalModel& m, const Eigen::Vector3d& origin, double search_radius_m) const {
    const Eigen::Vector3d c = m.x_c - origin;
    // Rounding both points to float moves their difference by at most ~2e-7 of the
    // coordinates' magnitude; the reach grows by more. The reach is where the weight can
    // exceed eps: |xbar|^2 < 2 ln(1/eps) b^2 in the tangent plane, and the plane gate across it.
    const double pad = 5e-7 * (c.cwiseAbs().maxCoeff() + search_radius_m);
    const double r = reach_per_b * m.b * (1 + 1e-5) + pad;
    return {static_cast<float>(c.x()),
            static_cast<float>(c.y()),
            static_cast<float>(c.z()),
            static_cast<float>(r * r),
            m.N_c.x(),
            m.N_c.y(),
            m.N_c.z(),
            m.b};
  }
  // Whether a sample at x_rel (relative to the origin) may weigh more than eps: never false
  // where the weight does.
  bool MayReach(const ReachKey& k, const Eigen::Vector3f& x_rel) const {
    const float dx = k.x - x_rel.x(), dy = k.y - x_rel.y(), dz = k.z - x_rel.z();
    return dx * dx + dy * dy + dz * dz <= k.reach2;
  }
  // Weight(x, n) > eps, from the key alone: the normal gate, the plane gate, and
  // |xbar|^2 = |x - x_c|^2 - (N_c . (x - x_c))^2 < 2 ln(1/eps) b^2 (t_u, t_v, N_c orthonormal).
  // Float rounding decides differently only within about 1e-5 of a threshold
  // (tests/illum/reach_key_test.cpp), and the replay weighs every pair exactly.
  bool Exceeds(const ReachKey& k, const Eigen::Vector3f& x_rel, const Eigen::Vector3f& n) const {
    const float dx = k.x - x_rel.x(), dy = k.y - x_rel.y(), dz = k.z - x_rel.z();
    const float pd = k.nx * dx + k.ny * dy + k.nz * dz;
    const float h = plane_gate * k.b;
    return (k.nx * n.x() + k.ny * n.y() + k.nz * n.z() >= cos_gate) & (pd <= h) & (pd >= -h) &
           (dx * dx + dy * dy + dz * dz - pd * pd < two_ln_inv_eps * k.b * k.b);
  }

  float cos_gate, plane_gate, two_ln_inv_eps;
  double reach_per_b;
};

// ids[begin, end) whose keys may reach x_rel (with kLimited, only those below `limit`), in their
// order, into near (room for end - begin); returns how many. The reach test passes candidates in
// no pattern a branch predictor could learn, so the survivors are compacted without a branch.
// The learner's neighbour search knows every id and has no limit to test.
template <bool kLimited = false>
inline size_t CompactReachable(const uint32_t* ids, size_t begin, size_t end, KeyTable keys,
                               const ReachTest& test, const Eigen::Vector3f& x_rel, uint32_t* near,
                               uint32_t limit = 0) {
  size_t nn = 0;
  for (size_t k = begin; k < end; ++k) {
    const uint32_t id = ids[k];
    if constexpr (kLimited) {
      if (id >= limit) continue;  // e.g. created after a snapshot
    }
    near[nn] = id;
    nn += test.MayReach(keys[id], x_rel);
  }
  return nn;
}

// One (model, sample) pair of the learner's neighbour search.
struct ReachPair {
  ReachPair() {}  // left uninitialised: buffers of them are grown, then written
  ReachPair(uint32_t model_id, uint32_t sample_index) : model(model_id), sample(sample_index) {}
  uint32_t model;
  uint32_t sample;
};

// The keys of the last candidate list a wide kernel was given, transposed eight to a group, so
// that the samples after it that share the list skip the transpose: neighbouring pixels fall in
// one grid cell (room_a: a cell changes every three samples), and the transpose was over half of
// the kernel's work. Valid while neither that list nor the keys change: one per pass over a
// frame's samples, never kept across an insertion.
struct ReachLanes {
  const uint32_t* ids = nullptr;
  size_t count = 0;
  std::vector<float> lanes;      // per group: x, y, z, reach2, nx, ny, nz, b, eight lanes each
  std::vector<uint32_t> groups;  // per group: its eight ids, a last partial group's last repeated
};

// Of ids[0, count), the models whose keys pass MayReach and then Exceeds for a sample at x_rel
// with normal n, in their order, as (id, sample) pairs into out; returns how many. out needs
// room for count + kExceedingPairsSlack pairs (a wide kernel stores whole vectors). lanes, where
// not null, keeps a wide kernel's transposed keys for the next call with the same list.
constexpr size_t kExceedingPairsSlack = 8;
using ExceedingPairsFn = size_t (*)(const uint32_t* ids, size_t count, KeyTable keys,
                                    const ReachTest& test, const Eigen::Vector3f& x_rel,
                                    const Eigen::Vector3f& n, uint32_t sample, ReachPair* out,
                                    ReachLanes* lanes);
// The one-candidate-at-a-time definition (it needs no lanes), and eight at a time with AVX2
// (the same pairs, to the bit: the same float operations in the same order, none fused); null
// where the CPU or the build has no AVX2.
size_t ExceedingPairs(const uint32_t* ids, size_t count, KeyTable keys, const ReachTest& test,
                      const Eigen::Vector3f& x_rel, const Eigen::Vector3f& n, uint32_t sample,
                      ReachPair* out, ReachLanes* lanes = nullptr);
ExceedingPairsFn ExceedingPairsAvx2();
// The widest this CPU runs.
ExceedingPairsFn BestExceedingPairs();

}  // namespace relume::illum
