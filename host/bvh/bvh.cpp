// Binned-SAH BVH build (bvh.h has the contract), flattened into the shared BvhNode layout.
//
// Single-threaded, the build is bound by passes over the triangles (~16 levels of binned nodes at
// 1 M triangles), by the per-node work of the ~300 k small nodes at the bottom, and by the page
// faults of its buffers (~1.3 µs per 4 KiB page here). The layout follows from that:
//  - each triangle is one 32-byte record (box min + original index, −box max). Storing −max makes
//    every bound a minimum, so a box grows by one min instruction;
//  - a bin is one 64-byte record per axis: box, triangle count, centroid bounds. A triangle updates
//    three of them. The centroid bounds of a child are the union of its bins', which is what lets a
//    node's partition bin its children in the same pass: one pass per level, not two;
//  - the partition is in place (branchless Lomuto: the side is unpredictable). A second record
//    buffer would cost as much again in page faults (~11 ms per 1 M triangles). (A two-ended block
//    partition, which reads each record once, measured slower: its bookkeeping costs more than the
//    memory traffic it saves.)
//  - subtrees of up to kSmall triangles (most nodes: leaves hold ≤ 4) are not binned: they are
//    built from centroids sorted once per axis, by an exact SAH sweep over every distinct centroid.
//    Subsets are bit masks over at most 16 records, so nothing moves in memory. Greedy choices are
//    only locally best, so where the exact choice differs from the one 16 bins would make, that
//    subtree is built both ways and the cheaper kept: never a worse SAH than binning.
// Centroids are kept doubled (min + max), which bins the same as (min + max) / 2.
//
// Two code paths build bit-identical trees: the portable one (SSE2 or scalar), and AVX-512 kernels
// for the passes and the small subtrees, chosen at run time where the CPU has them. Both do the
// same float operations in the same order; build_bvh_portable() lets the tests compare them.
// tests/unit/test_bvh.cpp (BuildRateOnAMillionTriangles) prints the rate.
#include "bvh/bvh.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>

#if defined(__SSE2__) || defined(_M_X64)
#include <emmintrin.h>
#define CLPT_BVH_SSE 1
#else
#define CLPT_BVH_SSE 0
#endif

// The AVX-512 kernels are compiled for that target inside this file only (the build uses the
// compiler's default target) and run only where the CPU reports the features.
#if (defined(__GNUC__) || defined(__clang__)) && defined(__x86_64__)
// GCC 12's AVX-512 headers trip its own -Wuninitialized (the `__Y = __Y` idiom, GCC bug 105593);
// the warning is located in the header, so it is silenced for the header's lines only.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#if !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <immintrin.h>
#pragma GCC diagnostic pop
#define CLPT_BVH_AVX512 1
#else
#define CLPT_BVH_AVX512 0
#endif

// The two paths must round alike: no fused multiply-adds, whatever the compiler's default (GCC's
// is set in the AVX-512 section below).
#if defined(__clang__)
#pragma clang fp contract(off)
#endif

// Helpers that GCC and Clang spell as builtins.
#if defined(__GNUC__) || defined(__clang__)
#define CLPT_BVH_ALWAYS_INLINE inline __attribute__((always_inline))
#else
#define CLPT_BVH_ALWAYS_INLINE inline
#endif

namespace clpt {
namespace {

inline uint32_t popcount(uint32_t x) {
#if defined(__GNUC__) || defined(__clang__)
  return static_cast<uint32_t>(__builtin_popcount(x));
#else
  uint32_t c = 0;
  for (; x; x &= x - 1) ++c;
  return c;
#endif
}

constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr int kMaxBins = 64;     // BvhBuildSettings::bin_count is clamped to [2, 64]
constexpr uint32_t kSmall = 16;  // subtrees of up to this many triangles: exact sweep (one 16-lane vector)

// min with the SSE rule min(a, b) = a < b ? a : b: a NaN in `a` yields `b`, so passing the
// accumulator second keeps NaNs out of every bound. Every path uses this rule.
inline float mn(float a, float b) { return a < b ? a : b; }

// ---- Records ----
// One triangle: box min (lane 3 = original index, as bits) and −box max (lane 3 = 0). Zeros are
// canonical (+0 in lo, −0 in nhi), so a minimum never depends on the order it was taken in.
struct alignas(32) Prim {
  float lo[4];
  float nhi[4];
};
static_assert(sizeof(Prim) == 32, "Prim is two 16-byte vectors");

inline uint32_t prim_index(const Prim& p) {
  uint32_t i;
  std::memcpy(&i, &p.lo[3], 4);
  return i;
}
inline float centroid2(const Prim& p, int a) { return p.lo[a] - p.nhi[a]; }

// A box as (min, −max); all +inf is empty. Lane 3 stays 0.
struct alignas(32) Bounds {
  float lo[4] = {kInf, kInf, kInf, 0.0f};
  float nhi[4] = {kInf, kInf, kInf, 0.0f};
  void grow(const float* l, const float* nh) {
    for (int a = 0; a < 3; ++a) lo[a] = mn(l[a], lo[a]), nhi[a] = mn(nh[a], nhi[a]);
  }
  void grow(const Bounds& b) { grow(b.lo, b.nhi); }
};

// Half the surface area from the negated extents min(lo − max, 0): 0 for empty boxes, NaN-free for
// finite ones. (The products of negated extents equal those of the extents.)
inline float half_area(const float* lo, const float* nhi) {
  const float x = mn(lo[0] + nhi[0], 0.0f), y = mn(lo[1] + nhi[1], 0.0f), z = mn(lo[2] + nhi[2], 0.0f);
  return x * y + y * z + z * x;
}
inline float half_area(const Bounds& b) { return half_area(b.lo, b.nhi); }

// ---- Bins ----
struct alignas(64) BinRec {
  float lo[4], nhi[4];    // box of the triangles in the bin; lo[3] holds their count (uint32 bits)
  float clo[4], cnhi[4];  // bounds of their doubled centroids; lanes 3 stay 0
};
inline uint32_t count_of(const BinRec& r) {
  uint32_t c;
  std::memcpy(&c, &r.lo[3], 4);
  return c;
}
// [bin][axis]: axis 3 is padding, so the offset of (bin, axis) is 256·bin + 64·axis bytes.
struct BinSet {
  BinRec rec[kMaxBins][4];
};

void clear_bins(BinSet* s, int bins) {
  for (int i = 0; i < bins; ++i) {
    for (int a = 0; a < 3; ++a) {
      BinRec& r = s->rec[i][a];
      for (int k = 0; k < 3; ++k) r.lo[k] = r.nhi[k] = r.clo[k] = r.cnhi[k] = kInf;
      r.lo[3] = r.nhi[3] = r.clo[3] = r.cnhi[3] = 0.0f;
    }
  }
}

// Maps doubled centroids to bins; binning and partition use exactly this arithmetic, so they agree.
struct Grid {
  alignas(16) float origin[4] = {0, 0, 0, 0};
  alignas(16) float scale[4] = {0, 0, 0, 0};
  float max_bin = 0.0f;
  bool usable[3] = {false, false, false};
  Grid() = default;
  Grid(const Bounds& cbox, int bins) {
    for (int a = 0; a < 3; ++a) {
      const float e = -cbox.nhi[a] - cbox.lo[a];
      // Axes without spread (or with non-finite bounds) cannot separate centroids.
      usable[a] = e > 0.0f && e < kInf;
      origin[a] = cbox.lo[a];
      scale[a] = usable[a] ? static_cast<float>(bins) / e : 0.0f;
    }
    max_bin = static_cast<float>(bins - 1);
  }
  bool any() const { return usable[0] || usable[1] || usable[2]; }
  // The unclamped bin coordinate. Clamped to [0, bins − 1] (max first: a NaN lands in bin 0) its
  // integer part is the bin; bin < s ⟺ !(t >= s) for an integer s ≥ 1, NaN included.
  float coordinate(float c2, int a) const { return (c2 - origin[a]) * scale[a]; }
  int bin(float c2, int a) const {
    float t = coordinate(c2, a);
    t = t > 0.0f ? t : 0.0f;
    return static_cast<int>(mn(t, max_bin));
  }
  bool left(const Prim& p, int axis, float split) const {
    return !(coordinate(centroid2(p, axis), axis) >= split);
  }
};

// ---- 4-wide helpers for the sweep (lane 3 unused) ----
#if CLPT_BVH_SSE
struct V4 {
  __m128 m;
};
inline V4 vload(const float* p) { return {_mm_load_ps(p)}; }
// Lanes 0–2 (lane 3 of a bin's box min is its count).
inline V4 vload3(const float* p) {
  return {_mm_and_ps(_mm_load_ps(p), _mm_castsi128_ps(_mm_set_epi32(0, -1, -1, -1)))};
}
inline V4 v4(float s) { return {_mm_set1_ps(s)}; }
inline void vstore(float* p, V4 a) { _mm_store_ps(p, a.m); }
inline V4 vmin(V4 a, V4 b) { return {_mm_min_ps(a.m, b.m)}; }
inline V4 vmax(V4 a, V4 b) { return {_mm_max_ps(a.m, b.m)}; }
inline V4 vadd(V4 a, V4 b) { return {_mm_add_ps(a.m, b.m)}; }
inline V4 vsub(V4 a, V4 b) { return {_mm_sub_ps(a.m, b.m)}; }
inline V4 vmul(V4 a, V4 b) { return {_mm_mul_ps(a.m, b.m)}; }
inline V4 vneg(V4 a) { return {_mm_xor_ps(a.m, _mm_set1_ps(-0.0f))}; }
// Truncates lanes 0–2 (in [0, bins − 1]) to bin indices.
inline void vbins(V4 a, int out[4]) { _mm_storeu_si128(reinterpret_cast<__m128i*>(out), _mm_cvttps_epi32(a.m)); }
inline float lane(V4 a, int i) {
  alignas(16) float f[4];
  _mm_store_ps(f, a.m);
  return f[i];
}
inline V4 vlt(V4 a, V4 b) { return {_mm_cmplt_ps(a.m, b.m)}; }
inline V4 veq(V4 a, V4 b) { return {_mm_cmpeq_ps(a.m, b.m)}; }
inline V4 vsel(V4 m, V4 a, V4 b) { return {_mm_or_ps(_mm_and_ps(m.m, a.m), _mm_andnot_ps(m.m, b.m))}; }
inline V4 vcount(const uint32_t c[4]) {
  return {_mm_cvtepi32_ps(_mm_load_si128(reinterpret_cast<const __m128i*>(c)))};
}
// (half_area(b0), half_area(b1), half_area(b2), 0) from negated extents, the three axes in lanes.
inline V4 half_areas(V4 e0, V4 e1, V4 e2) {
  const __m128 zero = _mm_setzero_ps();
  __m128 t0 = _mm_unpacklo_ps(e0.m, e1.m), t1 = _mm_unpackhi_ps(e0.m, e1.m);
  __m128 t2 = _mm_unpacklo_ps(e2.m, zero), t3 = _mm_unpackhi_ps(e2.m, zero);
  __m128 x = _mm_movelh_ps(t0, t2), y = _mm_movehl_ps(t2, t0), z = _mm_movelh_ps(t1, t3);
  return {_mm_add_ps(_mm_add_ps(_mm_mul_ps(x, y), _mm_mul_ps(y, z)), _mm_mul_ps(z, x))};
}
#else
struct V4 {
  float f[4];
};
inline V4 vload(const float* p) { return {{p[0], p[1], p[2], p[3]}}; }
inline V4 vload3(const float* p) { return {{p[0], p[1], p[2], 0.0f}}; }
inline void vstore(float* p, V4 a) { std::memcpy(p, a.f, sizeof a.f); }
inline V4 vneg(V4 a) { return {{-a.f[0], -a.f[1], -a.f[2], -a.f[3]}}; }
inline void vbins(V4 a, int out[4]) {
  for (int i = 0; i < 4; ++i) out[i] = static_cast<int>(a.f[i]);
}
inline V4 v4(float s) { return {{s, s, s, s}}; }
#define CLPT_V4_OP(name, expr)                   \
  inline V4 name(V4 a, V4 b) {                   \
    V4 r;                                        \
    for (int i = 0; i < 4; ++i) r.f[i] = (expr); \
    return r;                                    \
  }
CLPT_V4_OP(vmin, a.f[i] < b.f[i] ? a.f[i] : b.f[i])
CLPT_V4_OP(vmax, a.f[i] > b.f[i] ? a.f[i] : b.f[i])
CLPT_V4_OP(vadd, a.f[i] + b.f[i])
CLPT_V4_OP(vsub, a.f[i] - b.f[i])
CLPT_V4_OP(vmul, a.f[i] * b.f[i])
// Masks as 1.0f / 0.0f (only vsel reads them).
CLPT_V4_OP(vlt, a.f[i] < b.f[i] ? 1.0f : 0.0f)
CLPT_V4_OP(veq, a.f[i] == b.f[i] ? 1.0f : 0.0f)
#undef CLPT_V4_OP
inline float lane(V4 a, int i) { return a.f[i]; }
inline V4 vsel(V4 m, V4 a, V4 b) {
  V4 r;
  for (int i = 0; i < 4; ++i) r.f[i] = m.f[i] != 0.0f ? a.f[i] : b.f[i];
  return r;
}
inline V4 vcount(const uint32_t c[4]) {
  return {{static_cast<float>(c[0]), static_cast<float>(c[1]), static_cast<float>(c[2]),
           static_cast<float>(c[3])}};
}
inline V4 half_areas(V4 e0, V4 e1, V4 e2) {
  const V4* e[3] = {&e0, &e1, &e2};
  V4 r = v4(0.0f);
  for (int a = 0; a < 3; ++a) {
    const float* f = e[a]->f;
    r.f[a] = f[0] * f[1] + f[1] * f[2] + f[2] * f[0];
  }
  return r;
}
#endif
struct Box4 {
  V4 lo = v4(kInf);
  V4 nhi = v4(kInf);
  void grow(const BinRec& b) { lo = vmin(vload3(b.lo), lo), nhi = vmin(vload(b.nhi), nhi); }
};
inline V4 neg_extent(const Box4& b) { return vmin(vadd(b.lo, b.nhi), v4(0.0f)); }

// ---- The sweep over a node's bins ----
struct Sweep {
  float cost = kInf;  // A_L·N_L + A_R·N_R of the best candidate
  int axis = 0, bin = 0;
  uint32_t left_count = 0;
  Bounds left, right, left_c, right_c;  // the children's bounds and centroid bounds
};

// The three axes in the lanes of one vector: cost_i = A_L·N_L + A_R·N_R for "bins < i go left",
// the part of the SAH that varies between candidates; +inf where a side is empty (so unusable
// axes, all in bin 0, never win). Ties keep the lower bin, then the lower axis. Always inlined:
// each code path's wrapper compiles it for its own instruction set (the arithmetic is the same).
CLPT_BVH_ALWAYS_INLINE Sweep sweep_bins(const BinSet& b, int bins, const Grid& grid) {
  alignas(16) uint32_t count[kMaxBins][4];
  for (int i = 0; i < bins; ++i) {
    for (int a = 0; a < 3; ++a) count[i][a] = count_of(b.rec[i][a]);
    count[i][3] = 0;
  }
  V4 right_cost[kMaxBins];
  const V4 inf = v4(kInf), zero = v4(0.0f);
  Box4 acc[3];
  V4 k = zero;
  for (int i = bins - 1; i > 0; --i) {
    for (int a = 0; a < 3; ++a) acc[a].grow(b.rec[i][a]);
    k = vadd(k, vcount(count[i]));
    V4 cost = vmul(half_areas(neg_extent(acc[0]), neg_extent(acc[1]), neg_extent(acc[2])), k);
    right_cost[i] = vsel(veq(k, zero), inf, cost);
  }
  acc[0] = acc[1] = acc[2] = Box4();
  k = zero;
  V4 best_cost = inf, best_bin = zero;
  for (int i = 1; i < bins; ++i) {
    for (int a = 0; a < 3; ++a) acc[a].grow(b.rec[i - 1][a]);
    k = vadd(k, vcount(count[i - 1]));
    V4 cost = vadd(vmul(half_areas(neg_extent(acc[0]), neg_extent(acc[1]), neg_extent(acc[2])), k),
                   right_cost[i]);
    cost = vsel(veq(k, zero), inf, cost);
    V4 better = vlt(cost, best_cost);  // NaN costs never win; ties keep the lower bin
    best_cost = vsel(better, cost, best_cost);
    best_bin = vsel(better, v4(static_cast<float>(i)), best_bin);
  }
  Sweep s;
  for (int a = 0; a < 3; ++a) {
    if (grid.usable[a] && lane(best_cost, a) < s.cost) {
      s.cost = lane(best_cost, a), s.axis = a, s.bin = static_cast<int>(lane(best_bin, a));
    }
  }
  if (!(s.cost < kInf)) return s;
  // ---- The children: unions of the bins on each side along the chosen axis ----
  Box4 side[2], cside[2];
  for (int i = 0; i < bins; ++i) {
    const BinRec& r = b.rec[i][s.axis];
    const int w = i < s.bin ? 0 : 1;
    side[w].lo = vmin(vload3(r.lo), side[w].lo), side[w].nhi = vmin(vload(r.nhi), side[w].nhi);
    cside[w].lo = vmin(vload(r.clo), cside[w].lo), cside[w].nhi = vmin(vload(r.cnhi), cside[w].nhi);
    if (w == 0) s.left_count += count[i][s.axis];
  }
  Bounds* out[4] = {&s.left, &s.right, &s.left_c, &s.right_c};
  const Box4* in[4] = {&side[0], &side[1], &cside[0], &cside[1]};
  for (int j = 0; j < 4; ++j) {
    for (int a = 0; a < 3; ++a) out[j]->lo[a] = lane(in[j]->lo, a), out[j]->nhi[a] = lane(in[j]->nhi, a);
  }
  return s;
}

// ---- Portable binning, four lanes at a time ----
// The centroid grid of one side as vectors; lanes 3 stay 0 (lane 3 of a record's lo is its index,
// masked off so that it never enters arithmetic as a denormal).
struct GridV4 {
  V4 origin, scale, max_bin;
  explicit GridV4(const Grid& g) : origin(vload(g.origin)), scale(vload(g.scale)), max_bin(v4(g.max_bin)) {}
  // Grid::bin for the three axes at once (the same operations).
  void bins(V4 c, int out[4]) const {
    vbins(vmin(vmax(vmul(vsub(c, origin), scale), v4(0.0f)), max_bin), out);
  }
};

// Adds a record (lo with lane 3 masked, nhi, doubled centroid c) to its bins b[0..2]; counts go to
// a separate array and are written into the bins by finish_counts().
inline void add_to_bins(BinSet* set, uint32_t (*count)[4], const int* b, V4 lo, V4 nhi, V4 c) {
  const V4 nc = vneg(c);
  for (int a = 0; a < 3; ++a) {
    BinRec& r = set->rec[b[a]][a];
    vstore(r.lo, vmin(lo, vload(r.lo)));
    vstore(r.nhi, vmin(nhi, vload(r.nhi)));
    vstore(r.clo, vmin(c, vload(r.clo)));
    vstore(r.cnhi, vmin(nc, vload(r.cnhi)));
    count[b[a]][a]++;
  }
}
inline void finish_counts(BinSet* set, const uint32_t (*count)[4], int bins) {
  for (int i = 0; i < bins; ++i) {
    for (int a = 0; a < 3; ++a) std::memcpy(&set->rec[i][a].lo[3], &count[i][a], 4);
  }
}

// ---- Small subtrees: an exact sweep over sorted centroids ----
// A node of a small subtree is a mask over its ≤ 16 records (bit i = record i of the subtree). The
// candidates along an axis are the planes between consecutive distinct centroids; the cost is the
// binned sweep's A_L·N_L + A_R·N_R. Ties keep the lower candidate, then the lower axis.
// The same sweep also finds the split that binning would choose (candidates restricted to the bin
// boundaries of the node's own centroid grid, as decide() would build it): greedy choices are only
// locally best, so a small subtree is built both ways wherever the two choices differ, and the
// cheaper kept.
struct SmallSplit {
  bool found = false;
  float cost = kInf;
  uint32_t left = 0;  // mask of the left child
  Bounds lbox, rbox;
  bool on_boundary = false;  // (exact) the split is also a bin boundary of the node's grid
};

// The portable solver; the AVX-512 one below computes the same values 16 lanes at a time.
class SmallPortable {
 public:
  void init(const Prim* p, uint32_t n, int bins) {
    n_ = n;
    bins_ = bins;
    for (uint32_t i = 0; i < n; ++i) {
      rec_[i] = p[i];
      for (int a = 0; a < 3; ++a) {
        const float c = centroid2(p[i], a);
        key_[a][i] = c == c ? c : -kInf;  // NaN centroids (infinite boxes) sort first, as they bin first
        nan_[a][i] = c != c;
      }
    }
    // Sorted by (key, record) through ranks, branch-free (the comparisons are unpredictable).
    for (int a = 0; a < 3; ++a) {
      for (uint32_t i = 0; i < n; ++i) {
        uint32_t rank = 0;
        for (uint32_t j = 0; j < n; ++j) {
          rank += (key_[a][j] < key_[a][i]) | ((key_[a][j] == key_[a][i]) & (j < i));
        }
        order_[a][rank] = static_cast<uint8_t>(i);
      }
    }
  }

  // The best exact split into `exact` and the best binned one into `binned` (either may be null).
  void evaluate(uint32_t mask, uint32_t n, SmallSplit* exact, SmallSplit* binned) const {
    for (int a = 0; a < 3; ++a) {
      uint8_t q[kSmall + 1];
      uint32_t m = 0;
      for (uint32_t r = 0; r < n_; ++r) q[m] = order_[a][r], m += mask >> order_[a][r] & 1u;
      Bounds suffix[kSmall];
      Box4 acc;
      for (uint32_t k = n; k-- > 0;) {
        acc.lo = vmin(vload3(rec_[q[k]].lo), acc.lo), acc.nhi = vmin(vload(rec_[q[k]].nhi), acc.nhi);
        vstore(suffix[k].lo, acc.lo), vstore(suffix[k].nhi, acc.nhi);
      }
      // The node's grid along a, as decide() would build it: centroid bounds without NaNs.
      int bin[kSmall];
      if (binned) {
        float lo = kInf, nhi = kInf;
        for (uint32_t k = 0; k < n; ++k) {
          if (!nan_[a][q[k]]) lo = mn(key_[a][q[k]], lo), nhi = mn(-key_[a][q[k]], nhi);
        }
        const float e = -nhi - lo;
        const bool usable = e > 0.0f && e < kInf;
        const float scale = usable ? static_cast<float>(bins_) / e : 0.0f, max_bin = static_cast<float>(bins_ - 1);
        for (uint32_t k = 0; k < n; ++k) {
          float t = (key_[a][q[k]] - lo) * scale;
          t = t > 0.0f ? t : 0.0f;
          bin[k] = usable ? static_cast<int>(mn(t, max_bin)) : 0;
        }
      }
      acc = Box4();
      float best[2] = {kInf, kInf};
      uint32_t best_k[2] = {0, 0};
      Bounds best_left[2];
      for (uint32_t k = 1; k < n; ++k) {
        acc.lo = vmin(vload3(rec_[q[k - 1]].lo), acc.lo), acc.nhi = vmin(vload(rec_[q[k - 1]].nhi), acc.nhi);
        if (!(key_[a][q[k - 1]] < key_[a][q[k]])) continue;  // no plane between equal centroids
        Bounds left;
        vstore(left.lo, acc.lo), vstore(left.nhi, acc.nhi);
        const float cost = half_area(left) * static_cast<float>(k) +
                           half_area(suffix[k]) * (static_cast<float>(n) - static_cast<float>(k));
        if (cost < best[0]) best[0] = cost, best_k[0] = k, best_left[0] = left;
        if (binned && bin[k - 1] < bin[k] && cost < best[1]) best[1] = cost, best_k[1] = k, best_left[1] = left;
      }
      SmallSplit* out[2] = {exact, binned};
      for (int w = 0; w < 2; ++w) {
        if (!out[w] || !(best[w] < out[w]->cost)) continue;
        out[w]->found = true;
        out[w]->cost = best[w];
        out[w]->left = 0;
        for (uint32_t k = 0; k < best_k[w]; ++k) out[w]->left |= 1u << q[k];
        out[w]->lbox = best_left[w];
        out[w]->rbox = suffix[best_k[w]];
      }
    }
  }

  Bounds box_of(uint32_t mask) const {
    Bounds b;
    for (uint32_t i = 0; i < n_; ++i) {
      if (mask >> i & 1u) b.grow(rec_[i].lo, rec_[i].nhi);
    }
    return b;
  }

  // Original indices of the records in mask, in record order.
  void indices(uint32_t mask, uint32_t* out) const {
    uint32_t packed[kSmall + 1], m = 0;
    for (uint32_t i = 0; i < n_; ++i) packed[m] = prim_index(rec_[i]), m += mask >> i & 1u;
    std::memcpy(out, packed, m * sizeof(uint32_t));
  }

 private:
  uint32_t n_ = 0;
  int bins_ = 16;
  Prim rec_[kSmall];
  float key_[3][kSmall];
  bool nan_[3][kSmall];
  uint8_t order_[3][kSmall];
};

// ---- Portable kernels ----
// Bins of the two children, filled by the partition of their parent.
struct ChildBins {
  const Grid* grid[2];
  BinSet* set[2];
};

// Converts the input boxes to records and returns their bounds and centroid bounds. NaN boxes
// become empty boxes (centroid 0), so they bound nothing; + 0.0f makes zeros +0, so −max holds −0
// only and minima are the same in any order.
inline void convert_record(const Aabb& t, uint32_t i, Prim* p) {
  const bool nan = std::isnan(t.min.x) || std::isnan(t.min.y) || std::isnan(t.min.z) || std::isnan(t.max.x) ||
                   std::isnan(t.max.y) || std::isnan(t.max.z);
  p->lo[0] = nan ? 1e30f : t.min.x + 0.0f, p->lo[1] = nan ? 1e30f : t.min.y + 0.0f;
  p->lo[2] = nan ? 1e30f : t.min.z + 0.0f;
  p->nhi[0] = nan ? 1e30f : -(t.max.x + 0.0f), p->nhi[1] = nan ? 1e30f : -(t.max.y + 0.0f);
  p->nhi[2] = nan ? 1e30f : -(t.max.z + 0.0f);
  std::memcpy(&p->lo[3], &i, 4);
  p->nhi[3] = 0.0f;
}

struct Portable {
  using Small = SmallPortable;

  static void records(const Aabb* in, uint32_t n, Prim* out, Bounds* box, Bounds* cbox) {
    for (uint32_t i = 0; i < n; ++i) {
      Prim& p = out[i];
      convert_record(in[i], i, &p);
      box->grow(p.lo, p.nhi);
      float c[3], nc[3];
      for (int a = 0; a < 3; ++a) c[a] = centroid2(p, a), nc[a] = -c[a];
      cbox->grow(c, nc);
    }
  }

  static Sweep sweep(const BinSet& b, int bins, const Grid& g) { return sweep_bins(b, bins, g); }

  // The passes bin in batches: bin indices of the whole batch first, then the bin updates. An update
  // whose address comes from the record just loaded would run ahead of an earlier update of the
  // same bin (common in meshes) and the CPU would replay it (see the AVX-512 kernels).
  static constexpr uint32_t kBatch = 32;
  // Large nodes stream from beyond the L2 cache: the batch after next is fetched ahead (the hint
  // may point past the records, which is harmless for a prefetch).
  static void prefetch(const Prim* a, const Prim* b) {
#if defined(__GNUC__) || defined(__clang__)
    for (uint32_t k = 0; k < kBatch; k += 2) __builtin_prefetch(a + k), __builtin_prefetch(b + k);
#else
    (void)a, (void)b;
#endif
  }

  static void bin(const Prim* p, uint32_t n, const Grid& g, BinSet* out, int bins) {
    clear_bins(out, bins);
    uint32_t count[kMaxBins][4] = {};
    const GridV4 gv(g);
    int idx[kBatch][4];
    for (uint32_t i = 0; i < n; i += kBatch) {
      const uint32_t m = std::min(kBatch, n - i);
      for (uint32_t j = 0; j < m; ++j) {
        const V4 lo = vload3(p[i + j].lo), nhi = vload(p[i + j].nhi);
        gv.bins(vsub(lo, nhi), idx[j]);
      }
      for (uint32_t j = 0; j < m; ++j) {
        const V4 lo = vload3(p[i + j].lo), nhi = vload(p[i + j].nhi);
        add_to_bins(out, count, idx[j], lo, nhi, vsub(lo, nhi));
      }
    }
    finish_counts(out, count, bins);
  }

  // Moves the records that go left (bin < split along axis) to the front; returns their number.
  // Branchless Lomuto: each record is swapped with the first right one, and the boundary advances
  // if it went left. With `children`, each record is also binned into its side's bins.
  static uint32_t partition(Prim* p, uint32_t n, const Grid& g, int axis, int split,
                            const ChildBins* children, int bins) {
    const float at = static_cast<float>(split);
    uint32_t l = 0;
    if (!children) {
      for (uint32_t i = 0; i < n; ++i) {
        const Prim x = p[i];
        const uint32_t left = g.left(x, axis, at);
        p[i] = p[l];
        p[l] = x;
        l += left;
      }
      return l;
    }
    clear_bins(children->set[0], bins), clear_bins(children->set[1], bins);
    uint32_t count[2][kMaxBins][4] = {};
    const GridV4 gv[2] = {GridV4(*children->grid[0]), GridV4(*children->grid[1])};
    int idx[kBatch][4];
    uint32_t side[kBatch];
    for (uint32_t i = 0; i < n; i += kBatch) {
      const uint32_t m = std::min(kBatch, n - i);
      if (n >= 4096) prefetch(p + i + 2 * kBatch, p + l + 2 * kBatch);
      for (uint32_t j = 0; j < m; ++j) {
        const Prim& x = p[i + j];
        side[j] = g.left(x, axis, at) ? 0 : 1;
        const V4 lo = vload3(x.lo), nhi = vload(x.nhi);
        gv[side[j]].bins(vsub(lo, nhi), idx[j]);
      }
      for (uint32_t j = 0; j < m; ++j) {
        const V4 lo = vload3(p[i + j].lo), nhi = vload(p[i + j].nhi);
        add_to_bins(children->set[side[j]], count[side[j]], idx[j], lo, nhi, vsub(lo, nhi));
      }
      for (uint32_t j = 0; j < m; ++j) {
        const Prim x = p[i + j];
        p[i + j] = p[l];
        p[l] = x;
        l += 1 - side[j];
      }
    }
    finish_counts(children->set[0], count[0], bins), finish_counts(children->set[1], count[1], bins);
    return l;
  }
};

#if CLPT_BVH_AVX512
// ---- AVX-512 kernels ----
#if defined(__clang__)
#pragma clang attribute push(__attribute__((target("avx512f,avx512vl,avx512dq,avx512bw,bmi,bmi2,popcnt"))), \
                             apply_to = function)
#else
#pragma GCC push_options
#pragma GCC target("avx512f,avx512vl,avx512dq,avx512bw,bmi,bmi2,popcnt")
// GCC contracts a·b + c into an FMA in C++ by default (the target has FMA, the portable code does
// not): that would round differently from the portable path.
#pragma GCC optimize("fp-contract=off")
#endif
class SmallAvx512 {
 public:
  // Transposes the records into 16-lane columns (lane i = record i; lanes ≥ n empty) and sorts the
  // three centroid keys by (key, record): a bitonic network on 64-bit (key, lane) pairs.
  void init(const Prim* p, uint32_t n, int bins) {
    n_ = n;
    bins_ = bins;
    valid_ = static_cast<__mmask16>((1u << n) - 1u);
    const __m512 inf = _mm512_set1_ps(kInf);
    const float* f = p[0].lo;
    __m512 z[8];
    for (int j = 0; j < 8; ++j) {
      const uint32_t first = 2 * j;  // records 2j, 2j + 1
      const uint32_t have = n > first ? std::min<uint32_t>(n - first, 2) : 0;
      const __mmask16 m = static_cast<__mmask16>(have == 2 ? 0xFFFF : have == 1 ? 0x00FF : 0);
      z[j] = _mm512_mask_loadu_ps(inf, m, f + 16 * j);
    }
    // Stage 1: 4 records × columns 0–3 and 4–7; stage 2: 8 records × 2 columns; stage 3: columns.
    const __m512i s1a = _mm512_setr_epi32(0, 8, 16, 24, 1, 9, 17, 25, 2, 10, 18, 26, 3, 11, 19, 27);
    const __m512i s1b = _mm512_add_epi32(s1a, _mm512_set1_epi32(4));
    const __m512i s2a = _mm512_setr_epi32(0, 1, 2, 3, 16, 17, 18, 19, 4, 5, 6, 7, 20, 21, 22, 23);
    const __m512i s2b = _mm512_add_epi32(s2a, _mm512_set1_epi32(8));
    const __m512i s3a = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 16, 17, 18, 19, 20, 21, 22, 23);
    const __m512i s3b = _mm512_add_epi32(s3a, _mm512_set1_epi32(8));
    __m512 a[4], b[4];
    for (int m = 0; m < 4; ++m) {
      a[m] = _mm512_permutex2var_ps(z[2 * m], s1a, z[2 * m + 1]);
      b[m] = _mm512_permutex2var_ps(z[2 * m], s1b, z[2 * m + 1]);
    }
    __m512 e[2][4];  // [records 0–7, 8–15][column pairs (0,1) (2,3) (4,5) (6,7)]
    for (int h = 0; h < 2; ++h) {
      e[h][0] = _mm512_permutex2var_ps(a[2 * h], s2a, a[2 * h + 1]);
      e[h][1] = _mm512_permutex2var_ps(a[2 * h], s2b, a[2 * h + 1]);
      e[h][2] = _mm512_permutex2var_ps(b[2 * h], s2a, b[2 * h + 1]);
      e[h][3] = _mm512_permutex2var_ps(b[2 * h], s2b, b[2 * h + 1]);
    }
    __m512 col[8];
    for (int c = 0; c < 4; ++c) {
      col[2 * c] = _mm512_permutex2var_ps(e[0][c], s3a, e[1][c]);
      col[2 * c + 1] = _mm512_permutex2var_ps(e[0][c], s3b, e[1][c]);
    }
    for (int k = 0; k < 3; ++k) {
      _mm512_store_ps(lo_[k], col[k]);
      _mm512_store_ps(nhi_[k], col[4 + k]);
    }
    _mm512_store_ps(reinterpret_cast<float*>(index_), col[3]);

    // Keys: NaN → −inf; empty lanes +inf (after every record: ties break by lane). Sorted as
    // 64-bit (order-preserving int of the key, lane), so the network's order is the total order.
    const __m512i lanes_lo = _mm512_setr_epi64(0, 1, 2, 3, 4, 5, 6, 7);
    const __m512i lanes_hi = _mm512_setr_epi64(8, 9, 10, 11, 12, 13, 14, 15);
    for (int k = 0; k < 3; ++k) {
      __m512 c = _mm512_sub_ps(col[k], col[4 + k]);
      const __mmask16 nan = _mm512_mask_cmp_ps_mask(valid_, c, c, _CMP_UNORD_Q);
      nan_[k] = nan;
      c = _mm512_mask_mov_ps(c, nan, _mm512_set1_ps(-kInf));
      c = _mm512_mask_mov_ps(inf, valid_, c);
      _mm512_store_ps(key_[k], c);
      const __m512i bits = _mm512_castps_si512(c);
      const __m512i ord = _mm512_xor_si512(bits, _mm512_srli_epi32(_mm512_srai_epi32(bits, 31), 1));
      __m512i lo = _mm512_or_si512(_mm512_slli_epi64(_mm512_cvtepi32_epi64(_mm512_castsi512_si256(ord)), 32), lanes_lo);
      __m512i hi = _mm512_or_si512(
          _mm512_slli_epi64(_mm512_cvtepi32_epi64(_mm512_extracti64x4_epi64(ord, 1)), 32), lanes_hi);
      sort16(&lo, &hi);
      const __m512i order = _mm512_inserti64x4(_mm512_castsi256_si512(_mm512_cvtepi64_epi32(lo)),
                                               _mm512_cvtepi64_epi32(hi), 1);
      _mm512_store_si512(order_[k], order);
    }
  }

  // The best exact split into `exact` and the best binned one into `binned` (either may be null).
  // When the exact split lies on a bin boundary it is also the binned one (the minimum over a
  // superset, with the same tie rules), so the binned search runs only where it does not.
  void evaluate(uint32_t mask, uint32_t n, SmallSplit* exact, SmallSplit* binned) const {
    if (exact && binned) {
      evaluate(mask, n, exact, nullptr);
      if (exact->found && exact->on_boundary) {
        *binned = *exact;
        return;
      }
      exact = nullptr;
    }
    if (n <= 8) {
      evaluate8(mask, n, exact, binned);
    } else {
      evaluate16(mask, n, exact, binned);
    }
  }

  Bounds box_of(uint32_t mask) const {
    Bounds b;
    const __mmask16 m = static_cast<__mmask16>(mask);
    for (int c = 0; c < 3; ++c) {
      b.lo[c] = _mm512_mask_reduce_min_ps(m, _mm512_load_ps(lo_[c]));
      b.nhi[c] = _mm512_mask_reduce_min_ps(m, _mm512_load_ps(nhi_[c]));
    }
    return b;
  }

  void indices(uint32_t mask, uint32_t* out) const {
    const __mmask16 m = static_cast<__mmask16>(mask);
    const __m512i packed = _mm512_maskz_compress_epi32(m, _mm512_load_si512(index_));
    _mm512_mask_storeu_epi32(out, static_cast<__mmask16>((1u << _mm_popcnt_u32(mask)) - 1u), packed);
  }

 private:
  // One compare-exchange step of a bitonic network on 16 (key, lane) pairs, lanes 0–7 in one
  // register and 8–15 in the other: partner lane i ^ j; lanes in `take_max` keep the larger.
  template <int J>
  static __m512i step(__m512i v, __mmask8 take_max) {
    const __m512i partner = _mm512_permutexvar_epi64(
        _mm512_setr_epi64(0 ^ J, 1 ^ J, 2 ^ J, 3 ^ J, 4 ^ J, 5 ^ J, 6 ^ J, 7 ^ J), v);
    return _mm512_mask_blend_epi64(take_max, _mm512_min_epi64(v, partner), _mm512_max_epi64(v, partner));
  }
  // Stages k = 2, 4, 8, 16 with partner distances j = k/2 … 1; take_max(i) = (i & j ≠ 0) xor
  // (i & k ≠ 0) for global lane i (the k = 16 stage with j = 8 pairs the two registers).
  static void sort16(__m512i* lo, __m512i* hi) {
    *lo = step<1>(*lo, 0x66), *hi = step<1>(*hi, 0x66);
    *lo = step<2>(*lo, 0x3C), *hi = step<2>(*hi, 0x3C);
    *lo = step<1>(*lo, 0x5A), *hi = step<1>(*hi, 0x5A);
    *lo = step<4>(*lo, 0xF0), *hi = step<4>(*hi, 0x0F);
    *lo = step<2>(*lo, 0xCC), *hi = step<2>(*hi, 0x33);
    *lo = step<1>(*lo, 0xAA), *hi = step<1>(*hi, 0x55);
    const __m512i a = _mm512_min_epi64(*lo, *hi), b = _mm512_max_epi64(*lo, *hi);
    *lo = step<4>(a, 0xF0), *hi = step<4>(b, 0xF0);
    *lo = step<2>(*lo, 0xCC), *hi = step<2>(*hi, 0xCC);
    *lo = step<1>(*lo, 0xAA), *hi = step<1>(*hi, 0xAA);
  }

  static __m512 area16(const __m512* b) {
    const __m512 zero = _mm512_setzero_ps();
    const __m512 x = _mm512_min_ps(_mm512_add_ps(b[0], b[3]), zero);
    const __m512 y = _mm512_min_ps(_mm512_add_ps(b[1], b[4]), zero);
    const __m512 z = _mm512_min_ps(_mm512_add_ps(b[2], b[5]), zero);
    return _mm512_add_ps(_mm512_add_ps(_mm512_mul_ps(x, y), _mm512_mul_ps(y, z)), _mm512_mul_ps(z, x));
  }

  // Picks the lowest-cost valid candidate of one axis (lanes `ok` of cost); false if none beats out.
  static bool pick(__m512 cost, __mmask16 ok, const SmallSplit* out, float* best, uint32_t* k) {
    if (!out) return false;
    ok = _mm512_mask_cmp_ps_mask(ok, cost, _mm512_set1_ps(kInf), _CMP_LT_OQ);  // NaN, +inf never win
    if (!ok) return false;
    const __m512 costs = _mm512_mask_mov_ps(_mm512_set1_ps(kInf), ok, cost);
    *best = _mm512_reduce_min_ps(costs);
    if (!(*best < out->cost)) return false;
    *k = static_cast<uint32_t>(_tzcnt_u32(_mm512_mask_cmp_ps_mask(ok, costs, _mm512_set1_ps(*best), _CMP_EQ_OQ)));
    return true;
  }

  // Candidates at the bin boundaries of the node's own grid along axis a (what decide() would
  // build): ks holds the node's keys in sorted order, `prev` moves lane k − 1 to lane k.
  __mmask16 bin_boundaries(uint32_t mask, uint32_t n, int a, __m512 ks, __m512i prev) const {
    alignas(64) float kv[16];
    _mm512_store_ps(kv, ks);
    const uint32_t nans = static_cast<uint32_t>(_mm_popcnt_u32(mask & nan_[a]));  // sorted first, as −inf
    if (nans >= n) return 0;
    const float lo = kv[nans], e = kv[n - 1] - lo;
    if (!(e > 0.0f && e < kInf)) return 0;
    const __m512 scale = _mm512_set1_ps(static_cast<float>(bins_) / e);
    __m512 t = _mm512_mul_ps(_mm512_sub_ps(ks, _mm512_set1_ps(lo)), scale);
    t = _mm512_min_ps(_mm512_max_ps(t, _mm512_setzero_ps()), _mm512_set1_ps(static_cast<float>(bins_ - 1)));
    const __m512i b = _mm512_cvttps_epi32(t);
    return _mm512_cmplt_epi32_mask(_mm512_permutexvar_epi32(prev, b), b);
  }

  // Up to 8 records: lanes 0–7 hold the sorted records (prefix bounds after the scan), lanes 8–15
  // the same records reversed (suffix bounds), so one scan serves both directions.
  void evaluate8(uint32_t mask, uint32_t n, SmallSplit* exact, SmallSplit* binned) const {
    alignas(64) static constexpr int32_t kShift[3][16] = {
        {0, 0, 1, 2, 3, 4, 5, 6, 8, 8, 9, 10, 11, 12, 13, 14},
        {0, 1, 0, 1, 2, 3, 4, 5, 8, 9, 8, 9, 10, 11, 12, 13},
        {0, 1, 2, 3, 0, 1, 2, 3, 8, 9, 10, 11, 8, 9, 10, 11}};
    static constexpr __mmask16 kKeep[3] = {0xFEFE, 0xFCFC, 0xF0F0};
    const __m512 inf = _mm512_set1_ps(kInf);
    const __m512i bmask = _mm512_set1_epi32(static_cast<int>(mask)), one = _mm512_set1_epi32(1);
    const __m512i iota = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 0, 1, 2, 3, 4, 5, 6, 7);
    const __m512i nm1 = _mm512_set1_epi32(static_cast<int>(n) - 1);
    // Lane l < 8: sorted position l; lane 8 + l: position n − 1 − l.
    const __m512i dir = _mm512_mask_sub_epi32(iota, 0xFF00, nm1, iota);
    const __mmask16 used = static_cast<__mmask16>(((1u << n) - 1u) * 0x0101u);
    const __m512i prev = _mm512_max_epi32(_mm512_sub_epi32(iota, one), _mm512_setzero_si512());  // k → k − 1
    const __m512i suffix = _mm512_sub_epi32(_mm512_set1_epi32(8 + static_cast<int>(n) - 1), iota);  // k → 8 + n − 1 − k
    const __m512 kf = _mm512_setr_ps(0, 1, 2, 3, 4, 5, 6, 7, 0, 0, 0, 0, 0, 0, 0, 0);
    const __m512 nk = _mm512_sub_ps(_mm512_set1_ps(static_cast<float>(n)), kf);
    const __mmask16 cand = static_cast<__mmask16>(((1u << n) - 1u) & ~1u);
    int steps = n > 4 ? 3 : n > 2 ? 2 : 1;
    alignas(64) float s_best[6][16];
    for (int a = 0; a < 3; ++a) {
      const __m512i order = _mm512_load_si512(order_[a]);
      const __mmask16 member = _mm512_mask_test_epi32_mask(valid_, _mm512_srlv_epi32(bmask, order), one);
      const __m512i q = _mm512_permutexvar_epi32(dir, _mm512_maskz_compress_epi32(member, order));
      __m512 s[6];
      for (int c = 0; c < 3; ++c) {
        s[c] = _mm512_mask_permutexvar_ps(inf, used, q, _mm512_load_ps(lo_[c]));
        s[3 + c] = _mm512_mask_permutexvar_ps(inf, used, q, _mm512_load_ps(nhi_[c]));
      }
      for (int t = 0; t < steps; ++t) {
        const __m512i sh = _mm512_load_si512(kShift[t]);
        for (int c = 0; c < 6; ++c) {
          s[c] = _mm512_mask_min_ps(s[c], kKeep[t], _mm512_permutexvar_ps(sh, s[c]), s[c]);
        }
      }
      const __m512 area = area16(s);
      const __m512 cost = _mm512_add_ps(_mm512_mul_ps(_mm512_permutexvar_ps(prev, area), kf),
                                        _mm512_mul_ps(_mm512_permutexvar_ps(suffix, area), nk));
      const __m512 ks = _mm512_permutexvar_ps(q, _mm512_load_ps(key_[a]));
      const __mmask16 distinct = _mm512_mask_cmp_ps_mask(cand, _mm512_permutexvar_ps(prev, ks), ks, _CMP_LT_OQ);
      float best[2] = {kInf, kInf};
      uint32_t k[2] = {0, 0};
      SmallSplit* out[2] = {exact, binned};
      bool better[2];
      better[0] = pick(cost, distinct, exact, &best[0], &k[0]);
      better[1] = binned && pick(cost, distinct & bin_boundaries(mask, n, a, ks, prev), binned, &best[1], &k[1]);
      if (!better[0] && !better[1]) continue;
      if (better[0]) exact->on_boundary = bin_boundaries(mask, n, a, ks, prev) >> k[0] & 1u;
      for (int c = 0; c < 6; ++c) _mm512_store_ps(s_best[c], s[c]);
      alignas(64) float kv[16];
      _mm512_store_ps(kv, ks);
      for (int w = 0; w < 2; ++w) {
        if (!better[w]) continue;
        const uint32_t kw = k[w];
        out[w]->found = true;
        out[w]->cost = best[w];
        out[w]->left = mask & _mm512_mask_cmp_ps_mask(valid_, _mm512_load_ps(key_[a]), _mm512_set1_ps(kv[kw]), _CMP_LT_OQ);
        for (int c = 0; c < 3; ++c) {
          out[w]->lbox.lo[c] = s_best[c][kw - 1], out[w]->lbox.nhi[c] = s_best[3 + c][kw - 1];
          out[w]->rbox.lo[c] = s_best[c][8 + n - 1 - kw], out[w]->rbox.nhi[c] = s_best[3 + c][8 + n - 1 - kw];
        }
      }
    }
  }

  void evaluate16(uint32_t mask, uint32_t n, SmallSplit* exact, SmallSplit* binned) const {
    const __m512 inf = _mm512_set1_ps(kInf), zero = _mm512_setzero_ps();
    const __m512i bmask = _mm512_set1_epi32(static_cast<int>(mask)), one = _mm512_set1_epi32(1);
    const __mmask16 used = static_cast<__mmask16>((1u << n) - 1u);  // sorted positions 0..n−1
    const __mmask16 cand = static_cast<__mmask16>(used & ~1u);       // candidates k = 1..n−1
    const __m512 kf = _mm512_setr_ps(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
    const __m512 nk = _mm512_sub_ps(_mm512_set1_ps(static_cast<float>(n)), kf);
    alignas(64) float pre[6][16], suf[6][16], keys[16];
    for (int a = 0; a < 3; ++a) {
      const __m512i order = _mm512_load_si512(order_[a]);
      const __mmask16 member = _mm512_mask_test_epi32_mask(valid_, _mm512_srlv_epi32(bmask, order), one);
      const __m512i q = _mm512_maskz_compress_epi32(member, order);  // the node's records, sorted
      __m512 l[6], r[6];
      for (int k = 0; k < 3; ++k) {
        l[k] = _mm512_mask_permutexvar_ps(inf, used, q, _mm512_load_ps(lo_[k]));
        l[3 + k] = _mm512_mask_permutexvar_ps(inf, used, q, _mm512_load_ps(nhi_[k]));
      }
      for (int c = 0; c < 6; ++c) r[c] = l[c];
      // Prefix (l) and suffix (r) bounds: log-step scans, +inf shifted in (n > 8: all four steps).
      const __m512i infi = _mm512_castps_si512(inf);
      for (int c = 0; c < 6; ++c) {
        __m512i li = _mm512_castps_si512(l[c]), ri = _mm512_castps_si512(r[c]);
#define CLPT_SCAN_STEP(s)                                                                      \
  li = _mm512_castps_si512(_mm512_min_ps(_mm512_castsi512_ps(_mm512_alignr_epi32(li, infi, 16 - s)), \
                                         _mm512_castsi512_ps(li)));                             \
  ri = _mm512_castps_si512(_mm512_min_ps(_mm512_castsi512_ps(_mm512_alignr_epi32(infi, ri, s)),      \
                                         _mm512_castsi512_ps(ri)));
        CLPT_SCAN_STEP(1)
        CLPT_SCAN_STEP(2)
        CLPT_SCAN_STEP(4)
        CLPT_SCAN_STEP(8)
#undef CLPT_SCAN_STEP
        l[c] = _mm512_castsi512_ps(li), r[c] = _mm512_castsi512_ps(ri);
      }
      // Candidate k: left = sorted 0..k−1 (prefix lane k − 1), right = k..n−1 (suffix lane k).
      const __m512 left_area = _mm512_castsi512_ps(
          _mm512_alignr_epi32(_mm512_castps_si512(area16(l)), _mm512_castps_si512(zero), 15));
      const __m512 ks = _mm512_permutexvar_ps(q, _mm512_load_ps(key_[a]));
      const __m512 kprev =
          _mm512_castsi512_ps(_mm512_alignr_epi32(_mm512_castps_si512(ks), _mm512_castps_si512(inf), 15));
      const __m512 cost = _mm512_add_ps(_mm512_mul_ps(left_area, kf), _mm512_mul_ps(area16(r), nk));
      const __mmask16 distinct = _mm512_mask_cmp_ps_mask(cand, kprev, ks, _CMP_LT_OQ);
      const __m512i prev = _mm512_setr_epi32(0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14);
      float best[2] = {kInf, kInf};
      uint32_t k[2] = {0, 0};
      SmallSplit* out[2] = {exact, binned};
      bool better[2];
      better[0] = pick(cost, distinct, exact, &best[0], &k[0]);
      better[1] = binned && pick(cost, distinct & bin_boundaries(mask, n, a, ks, prev), binned, &best[1], &k[1]);
      if (!better[0] && !better[1]) continue;
      if (better[0]) exact->on_boundary = bin_boundaries(mask, n, a, ks, prev) >> k[0] & 1u;
      for (int c = 0; c < 6; ++c) _mm512_store_ps(pre[c], l[c]), _mm512_store_ps(suf[c], r[c]);
      _mm512_store_ps(keys, ks);
      for (int w = 0; w < 2; ++w) {
        if (!better[w]) continue;
        const uint32_t kw = k[w];
        out[w]->found = true;
        out[w]->cost = best[w];
        const __m512 at = _mm512_set1_ps(keys[kw]);  // records with a key below the k-th go left
        out[w]->left = mask & _mm512_mask_cmp_ps_mask(valid_, _mm512_load_ps(key_[a]), at, _CMP_LT_OQ);
        for (int c = 0; c < 3; ++c) {
          out[w]->lbox.lo[c] = pre[c][kw - 1], out[w]->lbox.nhi[c] = pre[3 + c][kw - 1];
          out[w]->rbox.lo[c] = suf[c][kw], out[w]->rbox.nhi[c] = suf[3 + c][kw];
        }
      }
    }
  }

  uint32_t n_ = 0;
  int bins_ = 16;
  __mmask16 valid_ = 0;
  __mmask16 nan_[3] = {0, 0, 0};  // records whose centroid is NaN, per axis
  alignas(64) float lo_[3][16];
  alignas(64) float nhi_[3][16];
  alignas(64) float key_[3][16];
  alignas(64) uint32_t index_[16];
  alignas(64) int32_t order_[3][16];
};

// The passes run in batches of 32 records: first the bin offsets and bin contributions of the whole
// batch are computed (and the records moved), then the bins are updated. A bin update whose
// address is computed from the record itself would otherwise run ahead of an earlier update of
// the same bin (the norm in meshes, where neighbours share bins): the CPU then replays the load,
// which cost ~30 cycles per record here.
//
// Bin updates are read-modify-writes of 64-byte records: ~3 cycles each when scattered, ~10 when
// consecutive records hit the same bin (each waits for the previous store). In meshes 95–98 % of
// consecutive triangles share each bin, so a batch that is mostly such runs accumulates them in
// registers instead (two interleaved streams, half a batch each, per axis a running bound and a
// count) and writes a bin only when its stream moves on: ~4 cycles per record instead of ~12.
// Incoherent batches (triangle soups) take the plain path. Both leave the same bins.
struct Avx512 {
  using Small = SmallAvx512;
  static constexpr int kBatch = 32;

  static Sweep sweep(const BinSet& b, int bins, const Grid& g) { return sweep_bins(b, bins, g); }

  // convert_record() for all records; 12-byte masked loads never read past the input.
  static void records(const Aabb* in, uint32_t n, Prim* out, Bounds* box, Bounds* cbox) {
    static_assert(sizeof(Aabb) == 24, "Aabb is two packed vec3");
    const __m128 zero = _mm_setzero_ps(), sign = _mm_set1_ps(-0.0f), empty = _mm_set1_ps(1e30f);
    __m128 blo = _mm_set1_ps(kInf), bnhi = blo, clo = blo, cnhi = blo;
    const float* f = reinterpret_cast<const float*>(in);
    for (uint32_t i = 0; i < n; ++i, f += 6) {
      const __m128 lo = _mm_maskz_loadu_ps(0x7, f), hi = _mm_maskz_loadu_ps(0x7, f + 3);
      const bool nan = _mm_cmp_ps_mask(lo, hi, _CMP_UNORD_Q) != 0;
      const __m128 l = nan ? empty : _mm_add_ps(lo, zero);
      const __m128 nh = nan ? empty : _mm_xor_ps(_mm_add_ps(hi, zero), sign);
      const __m128 lz = _mm_mask_mov_ps(l, 0x8, zero), nhz = _mm_mask_mov_ps(nh, 0x8, zero);
      const __m128 c = _mm_sub_ps(lz, nhz);
      blo = _mm_min_ps(lz, blo), bnhi = _mm_min_ps(nhz, bnhi);
      clo = _mm_min_ps(c, clo), cnhi = _mm_min_ps(_mm_xor_ps(c, sign), cnhi);
      const __m128 li = _mm_castsi128_ps(_mm_mask_mov_epi32(_mm_castps_si128(l), 0x8, _mm_set1_epi32(static_cast<int>(i))));
      _mm256_store_ps(out[i].lo, _mm256_insertf128_ps(_mm256_castps128_ps256(li), nhz, 1));
    }
    alignas(16) float v[4][4];
    _mm_store_ps(v[0], blo), _mm_store_ps(v[1], bnhi), _mm_store_ps(v[2], clo), _mm_store_ps(v[3], cnhi);
    for (int a = 0; a < 3; ++a) box->lo[a] = v[0][a], box->nhi[a] = v[1][a], cbox->lo[a] = v[2][a], cbox->nhi[a] = v[3][a];
  }

  struct Stash {
    alignas(64) float z[kBatch][16];      // bin contribution: box, doubled centroid, −centroid
    alignas(64) uint32_t off[kBatch][4];  // byte offsets of its three bins
  };

  // Runs of equal bins per stream and axis, pending in registers.
  struct Runs {
    __m512 acc[2][3];
    uint32_t at[2][3];
    uint32_t count[2][3];
    Runs() {
      for (int s = 0; s < 2; ++s) {
        for (int a = 0; a < 3; ++a) acc[s][a] = _mm512_set1_ps(kInf), at[s][a] = 64u * a, count[s][a] = 0;
      }
    }
  };

  // Bins with all bounds +inf, count and unused lanes 0.
  static __m512 empty_bin() { return _mm512_mask_mov_ps(_mm512_setzero_ps(), 0x7777, _mm512_set1_ps(kInf)); }
  static void clear(BinSet* s, int bins) {
    const __m512 e = empty_bin();
    for (int i = 0; i < bins; ++i) {
      for (int a = 0; a < 3; ++a) _mm512_store_ps(s->rec[i][a].lo, e);
    }
  }
  // Lanes 0–2 of each quarter take the minimum, lane 3 (the count) the sum.
  static __m512 combine(__m512 add, __m512 old) {
    const __m512 m = _mm512_mask_min_ps(old, 0x7777, add, old);
    return _mm512_castsi512_ps(
        _mm512_mask_add_epi32(_mm512_castps_si512(m), 0x8, _mm512_castps_si512(old), _mm512_castps_si512(add)));
  }

  // Doubled centroids of the records in x01 = (r0, r1), x23 = (r2, r3), one per 128-bit lane.
  static __m512 centroids(__m512 x01, __m512 x23) {
    const __m512 lo = _mm512_shuffle_f32x4(x01, x23, 0x88), nhi = _mm512_shuffle_f32x4(x01, x23, 0xDD);
    return _mm512_maskz_sub_ps(0x7777, lo, nhi);
  }
  // Bin offsets (grid origin, scale, last bin and offset base per lane) and contributions of four
  // records, into slots q..q+3 of the stash. Returns the offsets.
  static __m512i stash4(Stash* st, int q, __m512 x01, __m512 x23, __m512 c, __m512 origin, __m512 scale,
                        __m512 max_bin, __m512i base) {
    __m512 t = _mm512_mul_ps(_mm512_sub_ps(c, origin), scale);
    t = _mm512_min_ps(_mm512_max_ps(t, _mm512_setzero_ps()), max_bin);
    const __m512i off = _mm512_add_epi32(_mm512_slli_epi32(_mm512_cvttps_epi32(t), 8), base);
    _mm512_store_si512(st->off[q], off);
    const __m512 nc = _mm512_xor_ps(c, _mm512_set1_ps(-0.0f));
    const __m512 ca = _mm512_permutex2var_ps(c, _mm512_setr_epi32(0, 1, 2, 3, 16, 17, 18, 19, 4, 5, 6, 7, 20, 21, 22, 23), nc);
    const __m512 cb = _mm512_permutex2var_ps(c, _mm512_setr_epi32(8, 9, 10, 11, 24, 25, 26, 27, 12, 13, 14, 15, 28, 29, 30, 31), nc);
    _mm512_store_ps(st->z[q + 0], _mm512_shuffle_f32x4(x01, ca, 0x44));
    _mm512_store_ps(st->z[q + 1], _mm512_shuffle_f32x4(x01, ca, 0xEE));
    _mm512_store_ps(st->z[q + 2], _mm512_shuffle_f32x4(x23, cb, 0x44));
    _mm512_store_ps(st->z[q + 3], _mm512_shuffle_f32x4(x23, cb, 0xEE));
    return off;
  }
  // How many of the quad's bin offsets (three per record) equal those of the record before it.
  static int repeats(__m512i off, __m512i* prev) {
    const __m512i before = _mm512_alignr_epi32(off, *prev, 12);
    *prev = off;
    return _mm_popcnt_u32(_mm512_mask_cmpeq_epi32_mask(0x7777, off, before));
  }
  // The same for one record (batch tails), with the same arithmetic.
  static void stash1(Stash* st, int q, const Prim& x, const Grid& g, uint32_t base) {
    float c[3];
    for (int a = 0; a < 3; ++a) {
      c[a] = centroid2(x, a);
      st->off[q][a] = (static_cast<uint32_t>(g.bin(c[a], a)) << 8) + base + 64u * a;
    }
    std::memcpy(st->z[q], &x, sizeof(Prim));
    for (int a = 0; a < 3; ++a) st->z[q][8 + a] = c[a], st->z[q][12 + a] = -c[a];
    st->z[q][11] = 0.0f, st->z[q][15] = -0.0f;
  }

  // Adds stash slots 0..count−1 to their bins, one update per record and axis.
  static void scatter(char* bins, const Stash& st, int count) {
    const __m512 one = _mm512_castsi512_ps(_mm512_set1_epi32(1));
    for (int j = 0; j < count; ++j) {
      const __m512 z = _mm512_mask_mov_ps(_mm512_load_ps(st.z[j]), 0x8, one);  // count lane: +1
      for (int a = 0; a < 3; ++a) {
        float* b = reinterpret_cast<float*>(bins + st.off[j][a]);
        _mm512_store_ps(b, combine(z, _mm512_load_ps(b)));
      }
    }
  }
  static void flush(char* bins, Runs* r, int s, int a) {
    float* b = reinterpret_cast<float*>(bins + r->at[s][a]);
    const __m512 v = _mm512_mask_mov_ps(r->acc[s][a], 0x8, _mm512_castsi512_ps(_mm512_set1_epi32(static_cast<int>(r->count[s][a]))));
    _mm512_store_ps(b, combine(v, _mm512_load_ps(b)));
  }
  // The same through the runs (count even; the halves are the two streams).
  static void scatter_runs(char* bins, const Stash& st, int count, Runs* r) {
    const int half = count / 2;
    for (int j = 0; j < half; ++j) {
      for (int s = 0; s < 2; ++s) {
        const int q = j + s * half;
        const __m512 z = _mm512_load_ps(st.z[q]);
        for (int a = 0; a < 3; ++a) {
          const uint32_t o = st.off[q][a];
          if (o == r->at[s][a]) {
            r->acc[s][a] = _mm512_min_ps(z, r->acc[s][a]), r->count[s][a]++;
          } else {
            if (r->count[s][a]) flush(bins, r, s, a);
            r->acc[s][a] = z, r->at[s][a] = o, r->count[s][a] = 1;
          }
        }
      }
    }
  }
  static void finish_runs(char* bins, Runs* r) {
    for (int s = 0; s < 2; ++s) {
      for (int a = 0; a < 3; ++a) {
        if (r->count[s][a]) flush(bins, r, s, a);
      }
    }
  }
  // A batch is run through the registers when at least this many of its 96 offsets repeat (below
  // ~85 % of repeats the mispredicted run ends cost more than the plain updates).
  static constexpr int kRunsFrom = 84;
  static void update(char* bins, const Stash& st, int count, int repeated, Runs* r) {
    if (repeated >= kRunsFrom * count / kBatch && count % 2 == 0) {
      scatter_runs(bins, st, count, r);
    } else {
      scatter(bins, st, count);
    }
  }

  static __m512 quads(const float* v) { return _mm512_broadcast_f32x4(_mm_load_ps(v)); }
  // Offset base per lane: 64 bytes per axis, plus `side` (the right child's bins).
  static __m512i lane_base(uint32_t side) {
    return _mm512_add_epi32(_mm512_set1_epi32(static_cast<int32_t>(side)),
                            _mm512_setr_epi32(0, 64, 128, 192, 0, 64, 128, 192, 0, 64, 128, 192, 0, 64, 128, 192));
  }

  static void bin(const Prim* p, uint32_t n, const Grid& g, BinSet* out, int bins) {
    clear(out, bins);
    const __m512 origin = quads(g.origin), scale = quads(g.scale), max_bin = _mm512_set1_ps(g.max_bin);
    const __m512i base = lane_base(0);
    char* b = reinterpret_cast<char*>(out);
    Stash st;
    Runs runs;
    __m512i prev = _mm512_set1_epi32(-1);
    const bool far = n >= 4096;  // larger ranges stream from beyond the L2 cache
    uint32_t i = 0;
    while (i + 4 <= n) {
      const int batch = static_cast<int>(std::min<uint32_t>(kBatch, (n - i) & ~3u));
      int repeated = 0;
      if (far) {
        for (int k = 0; k < kBatch; k += 2) {
          _mm_prefetch(reinterpret_cast<const char*>(p + i + 2 * kBatch + k), _MM_HINT_T0);
        }
      }
      for (int q = 0; q < batch; q += 4) {
        const __m512 x01 = _mm512_loadu_ps(p[i + q].lo), x23 = _mm512_loadu_ps(p[i + q + 2].lo);
        const __m512 c = centroids(x01, x23);
        repeated += repeats(stash4(&st, q, x01, x23, c, origin, scale, max_bin, base), &prev);
      }
      update(b, st, batch, repeated, &runs);
      i += static_cast<uint32_t>(batch);
    }
    finish_runs(b, &runs);
    int q = 0;
    for (; i < n; ++i) stash1(&st, q++, p[i], g, 0);
    scatter(b, st, q);
  }

  static uint32_t partition(Prim* p, uint32_t n, const Grid& g, int axis, int split,
                            const ChildBins* children, int bins) {
    const float at = static_cast<float>(split);
    uint32_t l = 0;
    if (!children) {
      for (uint32_t i = 0; i < n; ++i) {
        const __m256 x = _mm256_load_ps(p[i].lo);
        const uint32_t left = g.left(p[i], axis, at);
        _mm256_store_ps(p[i].lo, _mm256_load_ps(p[l].lo));
        _mm256_store_ps(p[l].lo, x);
        l += left;
      }
      return l;
    }
    clear(children->set[0], bins);
    clear(children->set[1], bins);
    char* b = reinterpret_cast<char*>(children->set[0]);
    const uint32_t right_base = static_cast<uint32_t>(reinterpret_cast<char*>(children->set[1]) - b);
    const Grid& gl = *children->grid[0];
    const Grid& gr = *children->grid[1];
    const __m512 po = quads(g.origin), ps = quads(g.scale), at16 = _mm512_set1_ps(at);
    const __m512i axis_lane = _mm512_set1_epi32(axis);
    const __m512 ol = quads(gl.origin), sl = quads(gl.scale), ml = _mm512_set1_ps(gl.max_bin);
    const __m512 orr = quads(gr.origin), sr = quads(gr.scale), mr = _mm512_set1_ps(gr.max_bin);
    const __m512i bl = lane_base(0), br = lane_base(right_base);
    Stash st;
    Runs runs;
    __m512i prev = _mm512_set1_epi32(-1);
    char* pl = reinterpret_cast<char*>(p);  // the first record that went right: p[l]
    // Larger nodes stream from beyond the L2 cache: the batch after next is fetched ahead, at both
    // ends of the Lomuto swap (the hints may point past the records, harmless for a prefetch).
    const bool far = n >= 4096;
    uint32_t i = 0;
    while (i + 4 <= n) {
      const int batch = static_cast<int>(std::min<uint32_t>(kBatch, (n - i) & ~3u));
      int repeated = 0;
      if (far) {
        for (int k = 0; k < kBatch; k += 2) {
          _mm_prefetch(reinterpret_cast<const char*>(p + i + 2 * kBatch + k), _MM_HINT_T0);
          _mm_prefetch(pl + (2 * kBatch + k) * sizeof(Prim), _MM_HINT_T0);
        }
      }
      for (int q = 0; q < batch; q += 4) {
        Prim* src = p + i + q;
        const __m512 x01 = _mm512_loadu_ps(src[0].lo), x23 = _mm512_loadu_ps(src[2].lo);
        const __m512 c = centroids(x01, x23);
        const __m512 t = _mm512_permutevar_ps(_mm512_mul_ps(_mm512_sub_ps(c, po), ps), axis_lane);
        const __mmask16 left = _mm512_cmp_ps_mask(t, at16, _CMP_NGE_UQ);
        repeated += repeats(stash4(&st, q, x01, x23, c, _mm512_mask_blend_ps(left, orr, ol),
                                   _mm512_mask_blend_ps(left, sr, sl), _mm512_mask_blend_ps(left, mr, ml),
                                   _mm512_mask_blend_epi32(left, br, bl)),
                            &prev);
        const uint32_t bits = static_cast<uint32_t>(left) << 5;
        const __m256 x[4] = {_mm512_castps512_ps256(x01), _mm512_extractf32x8_ps(x01, 1),
                             _mm512_castps512_ps256(x23), _mm512_extractf32x8_ps(x23, 1)};
        for (int r = 0; r < 4; ++r) {
          _mm256_store_ps(src[r].lo, _mm256_load_ps(reinterpret_cast<const float*>(pl)));
          _mm256_store_ps(reinterpret_cast<float*>(pl), x[r]);
          pl += (bits >> (4 * r)) & 32u;
        }
      }
      update(b, st, batch, repeated, &runs);
      i += static_cast<uint32_t>(batch);
    }
    finish_runs(b, &runs);
    l = static_cast<uint32_t>((pl - reinterpret_cast<char*>(p)) / sizeof(Prim));
    int q = 0;
    for (; i < n; ++i) {
      const Prim x = p[i];
      const uint32_t left = g.left(x, axis, at);
      stash1(&st, q++, x, left ? gl : gr, left ? 0u : right_base);
      p[i] = p[l];
      p[l] = x;
      l += left;
    }
    scatter(b, st, q);
    return l;
  }
};

#if defined(__clang__)
#pragma clang attribute pop
#else
#pragma GCC pop_options
#endif

bool have_avx512() {
  return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl") &&
         __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512bw") &&
         __builtin_cpu_supports("bmi") && __builtin_cpu_supports("bmi2") && __builtin_cpu_supports("popcnt");
}
#endif  // CLPT_BVH_AVX512

// ---- The build ----
// A range of records that becomes a node or a leaf: `box` bounds the triangles, `cbox` their
// doubled centroids.
struct Range {
  uint32_t begin, end;
  Bounds box, cbox;
};

// What a range becomes, decided from its bins as soon as they are complete (right after the
// parent's partition), so that only the two children's bins need to exist at any time.
struct Decision {
  enum Kind { kLeaf, kSmall, kSah, kMedian } kind = kLeaf;
  int axis = 0;
  int bin = 0;  // records in bins < bin go left
  uint32_t left_count = 0;
  Bounds left, right, left_c, right_c;
  Grid grid;  // the range's grid (kSah)
};

template <class Isa>
class Builder {
 public:
  Builder(const BvhBuildSettings& s, Prim* prims, Bvh* out)
      : bins_(std::clamp(s.bin_count, 2, kMaxBins)),
        leaf_max_(std::max<uint32_t>(s.max_leaf_size, 1)),
        leaf_hard_(std::max(s.max_leaf_size_hard, leaf_max_)),
        max_depth_(s.max_depth),
        trav_(s.traversal_cost),
        tri_(s.triangle_cost),
        prims_(prims),
        out_(out) {}

  // Returns the root's slot: a leaf, or node 0.
  BvhChild build_root(const Range& r) {
    build(r, decide(r, 0, Grid(r.cbox, bins_), nullptr), 0, Dest{kRootSlot, 0});
    return root_slot_;
  }

  double sah() const { return sah_; }

  static void set_slot(BvhChild* c, const Bounds& b, uint32_t index, uint32_t count) {
    if (!(b.lo[0] <= -b.nhi[0] && b.lo[1] <= -b.nhi[1] && b.lo[2] <= -b.nhi[2])) {
      // Empty box: the canonical inverted box of layout.h, which no ray enters.
      c->min_x = c->min_y = c->min_z = 1e30f;
      c->max_x = c->max_y = c->max_z = -1e30f;
    } else {
      c->min_x = b.lo[0], c->min_y = b.lo[1], c->min_z = b.lo[2];
      c->max_x = -b.nhi[0], c->max_y = -b.nhi[1], c->max_z = -b.nhi[2];
    }
    c->index = index;
    c->count = count;
  }

 private:
  // Where a subtree's slot goes: child k of a node, or the root slot. Slots are written in place
  // (not returned by value: copying a just-written slot stalls on its stores) and addressed by
  // index, as the node array may grow during the subtree's recursion.
  static constexpr uint32_t kRootSlot = ~0u;
  struct Dest {
    uint32_t node;
    int k;
  };
  BvhChild* slot(Dest d) { return d.node == kRootSlot ? &root_slot_ : &out_->nodes[d.node].child[d.k]; }

  // Writes the slot for r into dst: a leaf, or an inner node built recursively.
  void build(const Range& r, const Decision& d, uint32_t level, Dest dst) {
    if (d.kind == Decision::kLeaf) return make_leaf(r, dst);
    if (d.kind == Decision::kSmall) {
      const uint32_t n = r.end - r.begin;
      small_.init(prims_ + r.begin, n, bins_);
      small_pos_ = r.begin;
      return small_node((1u << n) - 1u, n, r.box, level, SmallMode::kBoth, dst);
    }
    const uint32_t node = new_node(r.box, level);
    Range left, right;
    Decision dl, dr;
    if (d.kind == Decision::kSah) {
      left = Range{r.begin, r.begin + d.left_count, d.left, d.left_c};
      right = Range{left.end, r.end, d.right, d.right_c};
      // Children that will be binned get their bins from this partition.
      const Grid gl(left.cbox, bins_), gr(right.cbox, bins_);
      const bool bl = needs_bins(left, gl, level + 1), br = needs_bins(right, gr, level + 1);
      ChildBins cb{{&gl, &gr}, {&children_[0], &children_[1]}};
      const uint32_t l = Isa::partition(prims_ + r.begin, r.end - r.begin, d.grid, d.axis, d.bin,
                                        bl || br ? &cb : nullptr, bins_);
      assert(l == d.left_count && "the partition tests bins exactly as binning chose them");
      (void)l;
      dl = decide(left, level + 1, gl, bl ? &children_[0] : nullptr);
      dr = decide(right, level + 1, gr, br ? &children_[1] : nullptr);
    } else {
      median(r, &left, &right);
      dl = decide(left, level + 1, Grid(left.cbox, bins_), nullptr);
      dr = decide(right, level + 1, Grid(right.cbox, bins_), nullptr);
    }
    build(left, dl, level + 1, Dest{node, 0});
    build(right, dr, level + 1, Dest{node, 1});
    set_slot(slot(dst), r.box, node, 0);
  }

  uint32_t new_node(const Bounds& box, uint32_t level) {
    const uint32_t node = static_cast<uint32_t>(out_->nodes.size());
    out_->nodes.emplace_back();
    out_->depth = std::max(out_->depth, level);
    sah_ += static_cast<double>(trav_) * half_area(box);
    return node;
  }

  void make_leaf(const Range& r, Dest dst) {
    for (uint32_t i = r.begin; i < r.end; ++i) out_->triangle_order[i] = prim_index(prims_[i]);
    out_->leaf_count++;
    sah_ += static_cast<double>(tri_) * (r.end - r.begin) * half_area(r.box);
    set_slot(slot(dst), r.box, r.begin, r.end - r.begin);
  }

  // Every inner node of a small subtree stays within max_depth (each split removes ≥ 1 record).
  bool small_ok(uint32_t n, uint32_t level) const { return n <= kSmall && level + n <= max_depth_ + 1; }

  // Whether decide() will sweep bins for r.
  bool needs_bins(const Range& r, const Grid& g, uint32_t level) const {
    const uint32_t n = r.end - r.begin;
    return n > leaf_max_ && !small_ok(n, level) && level <= max_depth_ && g.any();
  }

  // ---- Decisions from bins ----
  // `bins` holds r's bins, or is null when r has none yet (they are computed here if needed);
  // `grid` is r's grid.
  Decision decide(const Range& r, uint32_t level, const Grid& grid, const BinSet* bins) {
    const uint32_t n = r.end - r.begin;
    Decision d;
    if (n <= leaf_max_) return d;  // kLeaf
    if (small_ok(n, level)) {
      d.kind = Decision::kSmall;
      return d;
    }
    if (level > max_depth_) {
      d.kind = Decision::kMedian;
      return d;
    }
    if (!grid.any()) {
      // All centroids equal: no plane separates them.
      if (n > leaf_hard_) d.kind = Decision::kMedian;
      return d;
    }
    if (!bins) {
      Isa::bin(prims_ + r.begin, n, grid, &scratch_, bins_);
      bins = &scratch_;
    }
    const Sweep sw = Isa::sweep(*bins, bins_, grid);
    if (!(sw.cost < kInf)) {  // nothing finite to choose from (infinite boxes)
      if (n > leaf_hard_) d.kind = Decision::kMedian;
      return d;
    }
    const float best = sw.cost;
    // SAH termination, multiplied through by the node area A (so A = 0 needs no division):
    //   split: traversal·A + triangle·(A_L·N_L + A_R·N_R)   against   leaf: triangle·N·A.
    const float area = half_area(r.box);
    const float split_cost = trav_ * area + tri_ * best;
    const float leaf_cost = tri_ * static_cast<float>(n) * area;
    if (n <= leaf_hard_ && !(split_cost < leaf_cost)) return d;  // kLeaf
    d.kind = Decision::kSah;
    d.grid = grid;
    d.axis = sw.axis, d.bin = sw.bin, d.left_count = sw.left_count;
    d.left = sw.left, d.right = sw.right, d.left_c = sw.left_c, d.right_c = sw.right_c;
    return d;
  }

  // ---- Small subtrees ----
  // kBoth follows the exact and the binned choice while they agree; where they differ, the node's
  // subtree is built both ways (each mode on its own from there) and the cheaper one kept.
  enum class SmallMode { kBoth, kExact, kBinned };
  struct SmallChoice {
    bool leaf = true;
    uint32_t left = 0;
    Bounds lbox, rbox;
  };

  void small_leaf(uint32_t mask, uint32_t n, const Bounds& box, Dest dst) {
    small_.indices(mask, out_->triangle_order.data() + small_pos_);
    out_->leaf_count++;
    sah_ += static_cast<double>(tri_) * n * half_area(box);
    set_slot(slot(dst), box, small_pos_, n);
    small_pos_ += n;
  }

  // What a split search leads to: SAH termination as in decide(), halves where nothing splits.
  SmallChoice small_choice(const SmallSplit& s, uint32_t mask, uint32_t n, const Bounds& box) const {
    SmallChoice c;
    if (!s.found) {
      // All centroids equal on every axis: no plane separates them. Halve by record order.
      if (n <= leaf_hard_) return c;
      c.leaf = false;
      uint32_t m = mask;
      for (uint32_t k = 0; k < n / 2; ++k) c.left |= m & (0u - m), m &= m - 1;
      c.lbox = small_.box_of(c.left);
      c.rbox = small_.box_of(mask & ~c.left);
      return c;
    }
    const float area = half_area(box);
    const float split_cost = trav_ * area + tri_ * s.cost;
    const float leaf_cost = tri_ * static_cast<float>(n) * area;
    if (n <= leaf_hard_ && !(split_cost < leaf_cost)) return c;
    c.leaf = false;
    c.left = s.left;
    c.lbox = s.lbox;
    c.rbox = s.rbox;
    return c;
  }

  void small_apply(const SmallChoice& c, uint32_t mask, uint32_t n, const Bounds& box, uint32_t level,
                   SmallMode mode, Dest dst) {
    if (c.leaf) return small_leaf(mask, n, box, dst);
    const uint32_t node = new_node(box, level);
    const uint32_t nl = popcount(c.left);
    small_node(c.left, nl, c.lbox, level + 1, mode, Dest{node, 0});
    small_node(mask & ~c.left, n - nl, c.rbox, level + 1, mode, Dest{node, 1});
    set_slot(slot(dst), box, node, 0);
  }

  void small_node(uint32_t mask, uint32_t n, const Bounds& box, uint32_t level, SmallMode mode, Dest dst) {
    if (n <= leaf_max_) return small_leaf(mask, n, box, dst);
    SmallSplit exact, binned;
    small_.evaluate(mask, n, mode != SmallMode::kBinned ? &exact : nullptr,
                    mode != SmallMode::kExact ? &binned : nullptr);
    if (mode != SmallMode::kBoth) {
      return small_apply(small_choice(mode == SmallMode::kExact ? exact : binned, mask, n, box), mask, n, box,
                         level, mode, dst);
    }
    const SmallChoice ce = small_choice(exact, mask, n, box), cb = small_choice(binned, mask, n, box);
    if (ce.leaf == cb.leaf && (ce.leaf || ce.left == cb.left)) return small_apply(ce, mask, n, box, level, mode, dst);

    // ---- Diverged: the exact subtree, kept aside; then the binned one; the cheaper stays ----
    const size_t nodes0 = out_->nodes.size();
    const uint32_t leaves0 = out_->leaf_count, depth0 = out_->depth, pos0 = small_pos_;
    const double sah0 = sah_;
    small_apply(ce, mask, n, box, level, SmallMode::kExact, dst);
    const BvhChild a = *slot(dst);
    const size_t nodes_a = out_->nodes.size() - nodes0;
    BvhNode saved_nodes[kSmall];
    uint32_t saved_order[kSmall];
    std::copy(out_->nodes.begin() + static_cast<std::ptrdiff_t>(nodes0), out_->nodes.end(), saved_nodes);
    std::copy_n(out_->triangle_order.begin() + pos0, n, saved_order);
    const uint32_t leaves_a = out_->leaf_count, depth_a = out_->depth;
    const double sah_a = sah_;
    out_->nodes.resize(nodes0);
    out_->leaf_count = leaves0, out_->depth = depth0, small_pos_ = pos0, sah_ = sah0;
    small_apply(cb, mask, n, box, level, SmallMode::kBinned, dst);
    if (sah_ <= sah_a) return;  // ties: the binned subtree, which decide() would have built
    out_->nodes.resize(nodes0);
    out_->nodes.insert(out_->nodes.end(), saved_nodes, saved_nodes + nodes_a);
    std::copy_n(saved_order, n, out_->triangle_order.begin() + pos0);
    out_->leaf_count = leaves_a, out_->depth = depth_a, small_pos_ = pos0 + n, sah_ = sah_a;
    *slot(dst) = a;
  }

  // Object median along the widest centroid axis (in place), or simply halves the range when all
  // centroids coincide. Used past max_depth and where binning finds no plane.
  void median(const Range& r, Range* left, Range* right) {
    const uint32_t mid = r.begin + (r.end - r.begin) / 2;
    int axis = -1;
    float widest = 0.0f;
    for (int a = 0; a < 3; ++a) {
      float w = -r.cbox.nhi[a] - r.cbox.lo[a];
      if (w > widest && w < kInf) widest = w, axis = a;
    }
    if (axis >= 0) {
      // NaN centroids sort first, so the comparison stays a strict weak order.
      auto key = [axis](const Prim& p) {
        float c = centroid2(p, axis);
        return c == c ? c : -kInf;
      };
      std::nth_element(prims_ + r.begin, prims_ + mid, prims_ + r.end,
                       [&key](const Prim& a, const Prim& b) { return key(a) < key(b); });
    }
    *left = bounds_of(r.begin, mid);
    *right = bounds_of(mid, r.end);
  }

  Range bounds_of(uint32_t begin, uint32_t end) const {
    Range r{begin, end, Bounds(), Bounds()};
    for (uint32_t i = begin; i < end; ++i) {
      const Prim& p = prims_[i];
      r.box.grow(p.lo, p.nhi);
      float c[3], nc[3];
      for (int a = 0; a < 3; ++a) c[a] = centroid2(p, a), nc[a] = -c[a];
      r.cbox.grow(c, nc);
    }
    return r;
  }

  const int bins_;
  const uint32_t leaf_max_, leaf_hard_, max_depth_;
  const float trav_, tri_;
  Prim* prims_;
  Bvh* out_;
  double sah_ = 0.0;
  BinSet children_[2];  // bins of the children of the node being partitioned
  BinSet scratch_;      // bins of a range without a binned parent (root, median halves)
  typename Isa::Small small_;
  uint32_t small_pos_ = 0;  // next triangle_order slot of the small subtree being built
  BvhChild root_slot_{};
};

template <class Isa>
Bvh build_with(const std::vector<Aabb>& triangle_bounds, const BvhBuildSettings& settings) {
  Bvh bvh;
  const uint32_t n = static_cast<uint32_t>(triangle_bounds.size());
  BvhChild empty;
  Builder<Isa>::set_slot(&empty, Bounds(), CLPT_INVALID_INDEX, 0);
  if (n == 0) {
    bvh.nodes.push_back(BvhNode{{empty, empty}});
    return bvh;
  }

  // ---- Records ----
  // One record buffer, left uninitialised: zeroing it would cost as much as a level of the build.
  std::unique_ptr<Prim[]> prims(new Prim[n]);
  Range root{0, n, Bounds(), Bounds()};
  Isa::records(triangle_bounds.data(), n, prims.get(), &root.box, &root.cbox);

  bvh.triangle_order.resize(n);
  // Inner nodes are one fewer than leaves, ~n/3 with the default leaf sizes. Pages of the reserve
  // that are never written cost nothing; shrinking to fit would copy the array (and fault it in
  // again), which at 1 M triangles costs as much as several levels of the build.
  bvh.nodes.reserve(std::max<size_t>(2, n / 2));
  auto builder = std::make_unique<Builder<Isa>>(settings, prims.get(), &bvh);  // bins: ~200 KiB
  BvhChild top = builder->build_root(root);
  if (top.count > 0) {
    // One leaf: node 0 still exists (the kernel always starts there) and holds it in child 0.
    bvh.nodes.push_back(BvhNode{{top, empty}});
    // The root node is visited (two box tests) even though it was not a split.
    bvh.sah_cost = settings.traversal_cost + settings.triangle_cost * static_cast<double>(n);
    return bvh;
  }
  const double root_area = half_area(root.box);
  bvh.sah_cost = root_area > 0.0 && std::isfinite(root_area) ? builder->sah() / root_area : builder->sah();
  return bvh;
}

}  // namespace

Bvh build_bvh(const std::vector<Aabb>& triangle_bounds, const BvhBuildSettings& settings) {
#if CLPT_BVH_AVX512
  if (have_avx512()) {
    Bvh bvh = build_with<Avx512>(triangle_bounds, settings);
    optimize_bvh(&bvh, settings);
    return bvh;
  }
#endif
  return build_bvh_portable(triangle_bounds, settings);
}

Bvh build_bvh_portable(const std::vector<Aabb>& triangle_bounds, const BvhBuildSettings& settings) {
  Bvh bvh = build_with<Portable>(triangle_bounds, settings);
  optimize_bvh(&bvh, settings);
  return bvh;
}

}  // namespace clpt
