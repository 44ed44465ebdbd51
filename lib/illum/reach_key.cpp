#include "lib/illum/reach_key.h"

#include <algorithm>
#include <array>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

namespace relume::illum {

size_t ExceedingPairs(const uint32_t* ids, size_t count, KeyTable keys, const ReachTest& test,
                      const Eigen::Vector3f& x_rel, const Eigen::Vector3f& n, uint32_t sample,
                      ReachPair* out, ReachLanes*) {
  // The reach test passes about one candidate in six: the survivors are compacted, then
  // weighed, each without a branch.
  constexpr size_t kChunk = 64;
  size_t no = 0;
  for (size_t k0 = 0; k0 < count; k0 += kChunk) {
    uint32_t near[kChunk];
    const size_t nn =
        CompactReachable(ids, k0, std::min(count, k0 + kChunk), keys, test, x_rel, near);
    for (size_t k = 0; k < nn; ++k) {
      out[no] = {near[k], sample};
      no += test.Exceeds(keys[near[k]], x_rel, n);
    }
  }
  return no;
}

#if defined(__x86_64__)
namespace {

// For each 8-bit mask, the lanes it sets, in order, then zeros: a compaction by one permute.
constexpr std::array<std::array<uint32_t, 8>, 256> kCompactLanes = [] {
  std::array<std::array<uint32_t, 8>, 256> t{};
  for (uint32_t m = 0; m < 256; ++m) {
    uint32_t j = 0;
    for (uint32_t l = 0; l < 8; ++l) {
      if (m & (1u << l)) t[m][j++] = l;
    }
  }
  return t;
}();

// Eight keys, one per lane of each field: the 8x8 transpose of their 32-byte lines.
struct KeyLanes {
  __m256 x, y, z, reach2, nx, ny, nz, b;
};

[[gnu::target("avx2,avx")]] inline KeyLanes Transpose(KeyTable keys, const uint32_t* id) {
  __m256 r[8];
  for (int l = 0; l < 8; ++l) r[l] = _mm256_load_ps(&keys[id[l]].x);
  // Per 128-bit half: (x y z r2) of key l in the low half, (nx ny nz b) in the high one.
  const __m256 t0 = _mm256_unpacklo_ps(r[0], r[1]), t1 = _mm256_unpackhi_ps(r[0], r[1]);
  const __m256 t2 = _mm256_unpacklo_ps(r[2], r[3]), t3 = _mm256_unpackhi_ps(r[2], r[3]);
  const __m256 t4 = _mm256_unpacklo_ps(r[4], r[5]), t5 = _mm256_unpackhi_ps(r[4], r[5]);
  const __m256 t6 = _mm256_unpacklo_ps(r[6], r[7]), t7 = _mm256_unpackhi_ps(r[6], r[7]);
  const __m256 u0 = _mm256_shuffle_ps(t0, t2, 0x44), u1 = _mm256_shuffle_ps(t0, t2, 0xee);
  const __m256 u2 = _mm256_shuffle_ps(t1, t3, 0x44), u3 = _mm256_shuffle_ps(t1, t3, 0xee);
  const __m256 u4 = _mm256_shuffle_ps(t4, t6, 0x44), u5 = _mm256_shuffle_ps(t4, t6, 0xee);
  const __m256 u6 = _mm256_shuffle_ps(t5, t7, 0x44), u7 = _mm256_shuffle_ps(t5, t7, 0xee);
  KeyLanes k;
  k.x = _mm256_permute2f128_ps(u0, u4, 0x20);
  k.nx = _mm256_permute2f128_ps(u0, u4, 0x31);
  k.y = _mm256_permute2f128_ps(u1, u5, 0x20);
  k.ny = _mm256_permute2f128_ps(u1, u5, 0x31);
  k.z = _mm256_permute2f128_ps(u2, u6, 0x20);
  k.nz = _mm256_permute2f128_ps(u2, u6, 0x31);
  k.reach2 = _mm256_permute2f128_ps(u3, u7, 0x20);
  k.b = _mm256_permute2f128_ps(u3, u7, 0x31);
  return k;
}

// Every group of ids[0, count) into c: its keys transposed, and its ids.
[[gnu::target("avx2,avx")]] void TransposeList(const uint32_t* ids, size_t count, KeyTable keys,
                                               ReachLanes& c) {
  const size_t groups = (count + 7) / 8;
  c.ids = ids;
  c.count = count;
  c.lanes.resize(groups * 64);
  c.groups.resize(groups * 8);
  for (size_t g = 0; g < groups; ++g) {
    const size_t k = 8 * g, live = std::min<size_t>(8, count - k);
    uint32_t* group = &c.groups[k];
    for (size_t l = 0; l < 8; ++l) group[l] = ids[k + std::min(l, live - 1)];
    const KeyLanes t = Transpose(keys, group);
    float* f = &c.lanes[64 * g];
    const __m256 fields[] = {t.x, t.y, t.z, t.reach2, t.nx, t.ny, t.nz, t.b};
    for (int q = 0; q < 8; ++q) _mm256_storeu_ps(f + 8 * q, fields[q]);
  }
}

[[gnu::target("avx2,avx")]] size_t ExceedingPairsAvx2Impl(const uint32_t* ids, size_t count,
                                                          KeyTable keys, const ReachTest& test,
                                                          const Eigen::Vector3f& x_rel,
                                                          const Eigen::Vector3f& n, uint32_t sample,
                                                          ReachPair* out, ReachLanes* lanes) {
  ReachLanes own;
  ReachLanes& c = lanes ? *lanes : own;
  if (c.ids != ids || c.count != count) TransposeList(ids, count, keys, c);
  const __m256 px = _mm256_set1_ps(x_rel.x()), py = _mm256_set1_ps(x_rel.y()),
               pz = _mm256_set1_ps(x_rel.z());
  const __m256 qx = _mm256_set1_ps(n.x()), qy = _mm256_set1_ps(n.y()), qz = _mm256_set1_ps(n.z());
  const __m256 cos_gate = _mm256_set1_ps(test.cos_gate);
  const __m256 plane_gate = _mm256_set1_ps(test.plane_gate);
  const __m256 two_ln_inv_eps = _mm256_set1_ps(test.two_ln_inv_eps);
  const __m256 sign = _mm256_set1_ps(-0.0f);
  const __m256i s = _mm256_set1_epi32(static_cast<int>(sample));
  size_t no = 0;
  for (size_t k = 0; k < count; k += 8) {
    const size_t live = std::min<size_t>(8, count - k);
    const float* f = &c.lanes[8 * k];
    const __m256 cx = _mm256_loadu_ps(f), cy = _mm256_loadu_ps(f + 8), cz = _mm256_loadu_ps(f + 16);
    const __m256 reach2 = _mm256_loadu_ps(f + 24), nx = _mm256_loadu_ps(f + 32),
                 ny = _mm256_loadu_ps(f + 40), nz = _mm256_loadu_ps(f + 48),
                 b = _mm256_loadu_ps(f + 56);
    // MayReach and Exceeds, operation for operation.
    const __m256 dx = _mm256_sub_ps(cx, px), dy = _mm256_sub_ps(cy, py), dz = _mm256_sub_ps(cz, pz);
    const __m256 d2 = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)),
                                    _mm256_mul_ps(dz, dz));
    const __m256 pd = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(nx, dx), _mm256_mul_ps(ny, dy)),
                                    _mm256_mul_ps(nz, dz));
    const __m256 h = _mm256_mul_ps(plane_gate, b);
    const __m256 nd = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(nx, qx), _mm256_mul_ps(ny, qy)),
                                    _mm256_mul_ps(nz, qz));
    const __m256 reach = _mm256_cmp_ps(d2, reach2, _CMP_LE_OQ);
    const __m256 facing = _mm256_cmp_ps(nd, cos_gate, _CMP_GE_OQ);
    const __m256 below = _mm256_cmp_ps(pd, h, _CMP_LE_OQ);
    const __m256 above = _mm256_cmp_ps(pd, _mm256_xor_ps(h, sign), _CMP_GE_OQ);
    const __m256 inside =
        _mm256_cmp_ps(_mm256_sub_ps(d2, _mm256_mul_ps(pd, pd)),
                      _mm256_mul_ps(_mm256_mul_ps(two_ln_inv_eps, b), b), _CMP_LT_OQ);
    const __m256 pass = _mm256_and_ps(_mm256_and_ps(_mm256_and_ps(reach, facing), below),
                                      _mm256_and_ps(above, inside));
    const unsigned mask = static_cast<unsigned>(_mm256_movemask_ps(pass)) & ((1u << live) - 1);
    if (mask == 0) continue;
    const __m256i idv = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(&c.groups[k]));
    const __m256i order =
        _mm256_loadu_si256(reinterpret_cast<const __m256i*>(kCompactLanes[mask].data()));
    const __m256i kept = _mm256_permutevar8x32_epi32(idv, order);
    // (id, sample) pairs: in-lane interleaves, then the halves put in order.
    const __m256i lo = _mm256_unpacklo_epi32(kept, s), hi = _mm256_unpackhi_epi32(kept, s);
    __m256i* dst = reinterpret_cast<__m256i*>(out + no);
    _mm256_storeu_si256(dst, _mm256_permute2x128_si256(lo, hi, 0x20));
    _mm256_storeu_si256(dst + 1, _mm256_permute2x128_si256(lo, hi, 0x31));
    no += static_cast<size_t>(__builtin_popcount(mask));
  }
  return no;
}

}  // namespace

ExceedingPairsFn ExceedingPairsAvx2() {
  static const bool ok = __builtin_cpu_supports("avx2");
  return ok ? &ExceedingPairsAvx2Impl : nullptr;
}
#else
ExceedingPairsFn ExceedingPairsAvx2() {
  return nullptr;
}
#endif

ExceedingPairsFn BestExceedingPairs() {
  const ExceedingPairsFn wide = ExceedingPairsAvx2();
  return wide ? wide : &ExceedingPairs;
}

}  // namespace relume::illum
