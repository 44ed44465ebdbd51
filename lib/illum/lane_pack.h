#pragma once
// LanePack<V, G>: G native GCC vectors of double (V: 2, 4 or 8 of them, for SSE2, AVX2 or
// AVX-512), used as one vector of G * width lanes. Each operation is done group by group, in
// registers: a wider GCC vector type would be kept in memory and lowered element by element.
// Several groups give the core independent dependency chains to overlap (ReplayModels is bound
// by the latency of one update, not by its arithmetic). LaneMask is its comparison result and
// also holds integer lanes (counters).
//
// Every function is always_inline: instantiated in a function built for AVX-512, it must be
// compiled for AVX-512 too, never called through the default target's calling convention.

#include <bit>
#include <cstdint>

#include "lib/illum/weight_exp.h"

#define RELUME_LANES_INLINE [[gnu::always_inline]] inline

namespace relume::illum::lanes {

template <class V>
struct MaskOf {
  typedef int64_t type __attribute__((vector_size(sizeof(V))));
};

template <class V, int G>
struct LaneMask;

template <class V, int G>
struct LanePack {
  static constexpr int kWidth = sizeof(V) / sizeof(double);
  static constexpr int kLanes = kWidth * G;
  using Mask = LaneMask<V, G>;
  V v[G];

  RELUME_LANES_INLINE static LanePack Splat(double x) {
    LanePack r;
    for (int g = 0; g < G; ++g) r.v[g] = V{} + x;
    return r;
  }
  RELUME_LANES_INLINE double operator[](int l) const { return v[l / kWidth][l % kWidth]; }
  RELUME_LANES_INLINE void Set(int l, double x) { v[l / kWidth][l % kWidth] = x; }
};

template <class V, int G>
struct LaneMask {
  using M = typename MaskOf<V>::type;
  static constexpr int kWidth = sizeof(V) / sizeof(double);
  M v[G];

  RELUME_LANES_INLINE static LaneMask Splat(int64_t x) {
    LaneMask r;
    for (int g = 0; g < G; ++g) r.v[g] = M{} + x;
    return r;
  }
  RELUME_LANES_INLINE int64_t operator[](int l) const { return v[l / kWidth][l % kWidth]; }
  RELUME_LANES_INLINE void Set(int l, int64_t x) { v[l / kWidth][l % kWidth] = x; }
};

#define RELUME_LANES_BINARY(OP)                                                       \
  template <class V, int G>                                                           \
  RELUME_LANES_INLINE LanePack<V, G> operator OP(const LanePack<V, G>& a,             \
                                                 const LanePack<V, G>& b) {           \
    LanePack<V, G> r;                                                                 \
    for (int g = 0; g < G; ++g) r.v[g] = a.v[g] OP b.v[g];                            \
    return r;                                                                         \
  }                                                                                   \
  template <class V, int G>                                                           \
  RELUME_LANES_INLINE LanePack<V, G> operator OP(const LanePack<V, G>& a, double b) { \
    LanePack<V, G> r;                                                                 \
    for (int g = 0; g < G; ++g) r.v[g] = a.v[g] OP b;                                 \
    return r;                                                                         \
  }                                                                                   \
  template <class V, int G>                                                           \
  RELUME_LANES_INLINE LanePack<V, G> operator OP(double a, const LanePack<V, G>& b) { \
    LanePack<V, G> r;                                                                 \
    for (int g = 0; g < G; ++g) r.v[g] = a OP b.v[g];                                 \
    return r;                                                                         \
  }
RELUME_LANES_BINARY(+)
RELUME_LANES_BINARY(-)
RELUME_LANES_BINARY(*)
RELUME_LANES_BINARY(/)
#undef RELUME_LANES_BINARY

template <class V, int G>
RELUME_LANES_INLINE LanePack<V, G> operator-(const LanePack<V, G>& a) {
  LanePack<V, G> r;
  for (int g = 0; g < G; ++g) r.v[g] = -a.v[g];
  return r;
}

// GCC 12 expands a combination of two vector comparisons (say (a < b) & (c < d)) element by
// element for AVX-512, where comparisons give mask registers; an empty asm makes each one a
// vector of 0 / -1 that the combination then takes as it is.
template <class M>
RELUME_LANES_INLINE M Opaque(M m) {
#if defined(__clang__)
  return m;  // clang needs no help here, and refuses "+v" for vectors wider than a register
#else
  asm("" : "+v"(m));
  return m;
#endif
}

#define RELUME_LANES_COMPARE(OP)                                                        \
  template <class V, int G>                                                             \
  RELUME_LANES_INLINE LaneMask<V, G> operator OP(const LanePack<V, G>& a,               \
                                                 const LanePack<V, G>& b) {             \
    LaneMask<V, G> r;                                                                   \
    for (int g = 0; g < G; ++g) r.v[g] = Opaque(a.v[g] OP b.v[g]);                      \
    return r;                                                                           \
  }                                                                                     \
  /* GCC compares a vector with a scalar element by element: splat the scalar first. */ \
  template <class V, int G>                                                             \
  RELUME_LANES_INLINE LaneMask<V, G> operator OP(const LanePack<V, G>& a, double b) {   \
    LaneMask<V, G> r;                                                                   \
    const V bv = V{} + b;                                                               \
    for (int g = 0; g < G; ++g) r.v[g] = Opaque(a.v[g] OP bv);                          \
    return r;                                                                           \
  }                                                                                     \
  template <class V, int G>                                                             \
  RELUME_LANES_INLINE LaneMask<V, G> operator OP(const LaneMask<V, G>& a, int64_t b) {  \
    LaneMask<V, G> r;                                                                   \
    const typename LaneMask<V, G>::M bv = typename LaneMask<V, G>::M{} + b;             \
    for (int g = 0; g < G; ++g) r.v[g] = a.v[g] OP bv;                                  \
    return r;                                                                           \
  }
RELUME_LANES_COMPARE(<)
RELUME_LANES_COMPARE(<=)
RELUME_LANES_COMPARE(>)
RELUME_LANES_COMPARE(>=)
RELUME_LANES_COMPARE(==)
#undef RELUME_LANES_COMPARE

#define RELUME_LANES_INTEGER(OP)                                                       \
  template <class V, int G>                                                            \
  RELUME_LANES_INLINE LaneMask<V, G> operator OP(const LaneMask<V, G>& a,              \
                                                 const LaneMask<V, G>& b) {            \
    LaneMask<V, G> r;                                                                  \
    for (int g = 0; g < G; ++g) r.v[g] = a.v[g] OP b.v[g];                             \
    return r;                                                                          \
  }                                                                                    \
  template <class V, int G>                                                            \
  RELUME_LANES_INLINE LaneMask<V, G> operator OP(const LaneMask<V, G>& a, int64_t b) { \
    LaneMask<V, G> r;                                                                  \
    for (int g = 0; g < G; ++g) r.v[g] = a.v[g] OP b;                                  \
    return r;                                                                          \
  }
RELUME_LANES_INTEGER(&)
RELUME_LANES_INTEGER(|)
RELUME_LANES_INTEGER(+)
RELUME_LANES_INTEGER(-)
#undef RELUME_LANES_INTEGER

template <class V, int G>
RELUME_LANES_INLINE LaneMask<V, G> operator~(const LaneMask<V, G>& a) {
  LaneMask<V, G> r;
  for (int g = 0; g < G; ++g) r.v[g] = ~a.v[g];
  return r;
}
template <class V, int G>
RELUME_LANES_INLINE LaneMask<V, G>& operator&=(LaneMask<V, G>& a, const LaneMask<V, G>& b) {
  return a = a & b;
}

// m ? a : b, lane by lane (m: 0 or -1 per lane).
template <class V, int G>
RELUME_LANES_INLINE LanePack<V, G> SelectLanes(const LaneMask<V, G>& m, const LanePack<V, G>& a,
                                               const LanePack<V, G>& b) {
  LanePack<V, G> r;
  for (int g = 0; g < G; ++g) r.v[g] = m.v[g] ? a.v[g] : b.v[g];
  return r;
}
template <class V, int G>
RELUME_LANES_INLINE LaneMask<V, G> SelectLanes(const LaneMask<V, G>& m, const LaneMask<V, G>& a,
                                               const LaneMask<V, G>& b) {
  LaneMask<V, G> r;
  for (int g = 0; g < G; ++g) r.v[g] = m.v[g] ? a.v[g] : b.v[g];
  return r;
}

template <class V, int G>
RELUME_LANES_INLINE LaneMask<V, G> Finite(const LanePack<V, G>& x) {  // false for NaN, +-Inf
  return (x - x) == 0.0;
}

template <class V, int G>
RELUME_LANES_INLINE bool Any(const LaneMask<V, G>& m) {
  typename LaneMask<V, G>::M a = m.v[0];
  for (int g = 1; g < G; ++g) a |= m.v[g];
  int64_t r = 0;
  for (int l = 0; l < LaneMask<V, G>::kWidth; ++l) r |= a[l];
  return r != 0;
}

// What storing in a float and reading it back gives.
template <class V, int G>
RELUME_LANES_INLINE LanePack<V, G> RoundToFloat(const LanePack<V, G>& x) {
  typedef float F __attribute__((vector_size(sizeof(V) / 2)));
  LanePack<V, G> r;
  for (int g = 0; g < G; ++g) {
    r.v[g] = __builtin_convertvector(__builtin_convertvector(x.v[g], F), V);
  }
  return r;
}

// ExpNonPositive's 2^k from its rounded argument t (weight_exp.h), group by group.
template <class V, int G>
RELUME_LANES_INLINE LanePack<V, G> Pow2FromRounded(const LanePack<V, G>& t) {
  LanePack<V, G> r;
  for (int g = 0; g < G; ++g) r.v[g] = ::relume::illum::Pow2FromRounded(t.v[g]);
  return r;
}

}  // namespace relume::illum::lanes
