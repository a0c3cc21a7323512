// Binned-SAH BVH build (bvh.h has the contract), flattened into the shared BvhNode layout.
//
// The build is bound by passes over the triangles (one binning and one partition pass per level,
// ~20 levels at 1 M triangles), so the layout is chosen for those passes:
//  - each triangle is one 32-byte record (box min + original index, box max), so binning and
//    partitioning stream through memory instead of chasing an index array into the input boxes;
//  - a node's partition writes its two halves into a second buffer (left half growing up, right half
//    growing down), without branches: the side a record goes to is unpredictable. The children then
//    bin and partition from that buffer back into the first;
//  - the centroid bounds of both halves are gathered during that partition, so a child needs one
//    binning pass and one partition pass, and nothing is allocated per node.
// Centroids are kept doubled (min + max), which bins the same as (min + max) / 2 and saves a multiply.
// tests/unit/test_bvh.cpp (BuildRateOnAMillionTriangles) prints the rate.
#include "bvh/bvh.h"

#include <algorithm>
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

namespace clpt {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr int kMaxBins = 64;  // BvhBuildSettings::bin_count is clamped to [2, 64]

// ---- 4-wide helpers (lane 3 unused) ----
// min/max keep the SSE rule min(a, b) = a < b ? a : b: a NaN in `a` yields `b`, so passing the
// accumulator second keeps NaNs out of every box and bound.
#if CLPT_BVH_SSE
struct V4 {
  __m128 m;
};
inline V4 v4(float x, float y, float z, float w) { return {_mm_set_ps(w, z, y, x)}; }
inline V4 v4(float s) { return {_mm_set1_ps(s)}; }
inline V4 vmin(V4 a, V4 b) { return {_mm_min_ps(a.m, b.m)}; }
inline V4 vmax(V4 a, V4 b) { return {_mm_max_ps(a.m, b.m)}; }
inline V4 vadd(V4 a, V4 b) { return {_mm_add_ps(a.m, b.m)}; }
inline V4 vsub(V4 a, V4 b) { return {_mm_sub_ps(a.m, b.m)}; }
inline V4 vmul(V4 a, V4 b) { return {_mm_mul_ps(a.m, b.m)}; }
inline float lane(V4 a, int i) {
  alignas(16) float f[4];
  _mm_store_ps(f, a.m);
  return f[i];
}
// Truncates lanes (already clamped to [0, bins - 1]) to bin indices.
inline void to_bins(V4 f, int out[4]) {
  _mm_storeu_si128(reinterpret_cast<__m128i*>(out), _mm_cvttps_epi32(f.m));
}
// Masks are all-ones lanes; sel(m, a, b) = m ? a : b per lane; bits() packs lane signs.
inline V4 vlt(V4 a, V4 b) { return {_mm_cmplt_ps(a.m, b.m)}; }
inline V4 veq(V4 a, V4 b) { return {_mm_cmpeq_ps(a.m, b.m)}; }
inline V4 vsel(V4 m, V4 a, V4 b) { return {_mm_or_ps(_mm_and_ps(m.m, a.m), _mm_andnot_ps(m.m, b.m))}; }
inline int bits(V4 m) { return _mm_movemask_ps(m.m); }
inline V4 vcount(const uint32_t c[4]) {
  return {_mm_cvtepi32_ps(_mm_load_si128(reinterpret_cast<const __m128i*>(c)))};
}
#else
struct V4 {
  float f[4];
};
inline V4 v4(float x, float y, float z, float w) { return {{x, y, z, w}}; }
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
#undef CLPT_V4_OP
inline float lane(V4 a, int i) { return a.f[i]; }
inline void to_bins(V4 f, int out[4]) {
  for (int i = 0; i < 4; ++i) out[i] = static_cast<int>(f.f[i]);
}
inline V4 mask_of(bool b0, bool b1, bool b2, bool b3) {
  const bool b[4] = {b0, b1, b2, b3};
  V4 r;
  for (int i = 0; i < 4; ++i) {
    uint32_t u = b[i] ? ~0u : 0u;
    std::memcpy(&r.f[i], &u, 4);
  }
  return r;
}
inline bool lane_set(V4 m, int i) {
  uint32_t u;
  std::memcpy(&u, &m.f[i], 4);
  return u != 0;
}
inline V4 vlt(V4 a, V4 b) {
  return mask_of(a.f[0] < b.f[0], a.f[1] < b.f[1], a.f[2] < b.f[2], a.f[3] < b.f[3]);
}
inline V4 veq(V4 a, V4 b) {
  return mask_of(a.f[0] == b.f[0], a.f[1] == b.f[1], a.f[2] == b.f[2], a.f[3] == b.f[3]);
}
inline V4 vsel(V4 m, V4 a, V4 b) {
  V4 r;
  for (int i = 0; i < 4; ++i) r.f[i] = lane_set(m, i) ? a.f[i] : b.f[i];
  return r;
}
inline int bits(V4 m) {
  int r = 0;
  for (int i = 0; i < 4; ++i) r |= lane_set(m, i) ? 1 << i : 0;
  return r;
}
inline V4 vcount(const uint32_t c[4]) {
  return v4(static_cast<float>(c[0]), static_cast<float>(c[1]), static_cast<float>(c[2]),
            static_cast<float>(c[3]));
}
#endif

struct Box4 {
  V4 lo = v4(kInf);
  V4 hi = v4(-kInf);
  void grow(const Box4& b) { lo = vmin(b.lo, lo), hi = vmax(b.hi, hi); }
};

// Half the surface area; 0 for empty boxes (lo > hi), NaN-free for finite boxes.
inline float half_area(const Box4& b) {
  V4 e = vmax(vsub(b.hi, b.lo), v4(0.0f));
  float x = lane(e, 0), y = lane(e, 1), z = lane(e, 2);
  return x * y + y * z + z * x;
}

// One triangle: box min (lane 3 = original index, as bits) and box max (lane 3 = 0).
struct alignas(16) Prim {
  float lo[4];
  float hi[4];
};
static_assert(sizeof(Prim) == 32, "Prim is two 16-byte vectors");

#if CLPT_BVH_SSE
inline V4 prim_lo_raw(const Prim& p) { return {_mm_load_ps(p.lo)}; }  // lane 3: index bits
inline V4 prim_lo(const Prim& p) {  // lane 3 masked: the index bits would be a denormal float
  const __m128 xyz = _mm_castsi128_ps(_mm_set_epi32(0, -1, -1, -1));
  return {_mm_and_ps(_mm_load_ps(p.lo), xyz)};
}
inline V4 prim_hi(const Prim& p) { return {_mm_load_ps(p.hi)}; }
inline void store_prim(Prim* d, V4 lo_raw, V4 hi) {
  _mm_store_ps(d->lo, lo_raw.m), _mm_store_ps(d->hi, hi.m);
}
#else
inline V4 prim_lo_raw(const Prim& p) { return v4(p.lo[0], p.lo[1], p.lo[2], p.lo[3]); }
inline V4 prim_lo(const Prim& p) { return v4(p.lo[0], p.lo[1], p.lo[2], 0.0f); }
inline V4 prim_hi(const Prim& p) { return v4(p.hi[0], p.hi[1], p.hi[2], 0.0f); }
inline void store_prim(Prim* d, V4 lo_raw, V4 hi) {
  std::memcpy(d->lo, lo_raw.f, 16), std::memcpy(d->hi, hi.f, 16);
}
#endif
// The top levels stream tens of MB per pass; fetching 1 KiB ahead hides most of the memory latency
// (measured: a third less time in nodes above 64 triangles). Address arithmetic in integers: the
// hint may point past the buffer, which is harmless for a prefetch but not for a pointer.
inline void prefetch_ahead(const Prim* p) {
#if CLPT_BVH_SSE
  _mm_prefetch(reinterpret_cast<const char*>(reinterpret_cast<uintptr_t>(p) + 1024), _MM_HINT_T0);
#else
  (void)p;
#endif
}
inline uint32_t prim_index(const Prim& p) {
  uint32_t i;
  std::memcpy(&i, &p.lo[3], 4);
  return i;
}

// A range of records that becomes a node or a leaf. `box` bounds the triangles, `cbox` their
// (doubled) centroids; `src` holds the records, `dst` is the other buffer.
struct Range {
  uint32_t begin, end;
  Box4 box, cbox;
  Prim* src;
  Prim* dst;
};

// Maps doubled centroids to bin indices; the same arithmetic bins and partitions, so both agree.
struct Binner {
  V4 origin, scale, max_bin;
  bool usable[3];
  Binner(const Box4& cbox, int bins) {
    origin = cbox.lo;
    V4 extent = vsub(cbox.hi, cbox.lo);
    float s[3];
    for (int a = 0; a < 3; ++a) {
      float e = lane(extent, a);
      // Axes without spread (or with non-finite bounds) cannot separate centroids.
      usable[a] = e > 0.0f && e < kInf;
      s[a] = usable[a] ? static_cast<float>(bins) / e : 0.0f;
    }
    scale = v4(s[0], s[1], s[2], 0.0f);
    max_bin = v4(static_cast<float>(bins - 1));
  }
  // The bin coordinate, clamped to [0, bins - 1]; its integer part is the bin. max(f, 0) first: a
  // NaN (from infinite boxes) lands in bin 0, never in an undefined conversion.
  V4 clamped(V4 centroid2) const {
    V4 f = vmul(vsub(centroid2, origin), scale);
    return vmin(vmax(f, v4(0.0f)), max_bin);
  }
};

// Bins of all three axes. Two sets take alternate records in large nodes, so that consecutive
// records falling into the same bin do not wait on each other's load-min-store.
struct BinSet {
  Box4 box[3][kMaxBins];
  alignas(16) uint32_t count[kMaxBins][4];  // [bin][axis]: the sweep reads one bin's three counts at once
};

struct Split {
  enum Kind { kLeaf, kSah, kMedian } kind = kLeaf;
  int axis = 0;
  int bin = 0;  // records in bins < bin go left
  Box4 left, right;
};

// (half_area(b0), half_area(b1), half_area(b2), 0) from the boxes' extents: the sweep below is the
// per-node cost that dominates small nodes, so the three axes share one vector computation.
inline V4 half_areas(V4 e0, V4 e1, V4 e2) {
#if CLPT_BVH_SSE
  const __m128 zero = _mm_setzero_ps();
  __m128 t0 = _mm_unpacklo_ps(e0.m, e1.m), t1 = _mm_unpackhi_ps(e0.m, e1.m);
  __m128 t2 = _mm_unpacklo_ps(e2.m, zero), t3 = _mm_unpackhi_ps(e2.m, zero);
  __m128 x = _mm_movelh_ps(t0, t2), y = _mm_movehl_ps(t2, t0), z = _mm_movelh_ps(t1, t3);
  return {_mm_add_ps(_mm_add_ps(_mm_mul_ps(x, y), _mm_mul_ps(y, z)), _mm_mul_ps(z, x))};
#else
  const V4* e[3] = {&e0, &e1, &e2};
  V4 r = v4(0.0f);
  for (int a = 0; a < 3; ++a) {
    const float* f = e[a]->f;
    r.f[a] = f[0] * f[1] + f[1] * f[2] + f[2] * f[0];
  }
  return r;
#endif
}
inline V4 extent(const Box4& b) { return vmax(vsub(b.hi, b.lo), v4(0.0f)); }

class Builder {
 public:
  Builder(const BvhBuildSettings& s, Bvh* out)
      : bins_(std::clamp(s.bin_count, 2, kMaxBins)),
        leaf_max_(std::max<uint32_t>(s.max_leaf_size, 1)),
        leaf_hard_(std::max(s.max_leaf_size_hard, leaf_max_)),
        max_depth_(s.max_depth),
        trav_(s.traversal_cost),
        tri_(s.triangle_cost),
        out_(out) {}

  // Returns the child slot for r: a leaf, or an inner node built recursively.
  BvhChild build(Range r, uint32_t level) {
    Split split = choose(r, level);
    if (split.kind == Split::kLeaf) return make_leaf(r);

    const uint32_t node = static_cast<uint32_t>(out_->nodes.size());
    out_->nodes.emplace_back();
    out_->depth = std::max(out_->depth, level);
    sah_ += static_cast<double>(trav_) * half_area(r.box);

    Range left, right;
    if (split.kind == Split::kSah) {
      partition(r, split, &left, &right);
    } else {
      median(r, &left, &right);
    }
    BvhChild c0 = build(left, level + 1);
    BvhChild c1 = build(right, level + 1);
    out_->nodes[node].child[0] = c0;
    out_->nodes[node].child[1] = c1;
    return make_slot(r.box, node, 0);
  }

  double sah() const { return sah_; }

  static BvhChild make_slot(const Box4& b, uint32_t index, uint32_t count) {
    BvhChild c;
    if (!(lane(b.lo, 0) <= lane(b.hi, 0) && lane(b.lo, 1) <= lane(b.hi, 1) &&
          lane(b.lo, 2) <= lane(b.hi, 2))) {
      // Empty (or all-NaN) box: the canonical inverted box of layout.h, which no ray enters.
      c.min_x = c.min_y = c.min_z = 1e30f;
      c.max_x = c.max_y = c.max_z = -1e30f;
    } else {
      c.min_x = lane(b.lo, 0), c.min_y = lane(b.lo, 1), c.min_z = lane(b.lo, 2);
      c.max_x = lane(b.hi, 0), c.max_y = lane(b.hi, 1), c.max_z = lane(b.hi, 2);
    }
    c.index = index;
    c.count = count;
    return c;
  }

 private:
  BvhChild make_leaf(const Range& r) {
    for (uint32_t i = r.begin; i < r.end; ++i) out_->triangle_order[i] = prim_index(r.src[i]);
    out_->leaf_count++;
    sah_ += static_cast<double>(tri_) * (r.end - r.begin) * half_area(r.box);
    return make_slot(r.box, r.begin, r.end - r.begin);
  }

  Split choose(const Range& r, uint32_t level) {
    const uint32_t n = r.end - r.begin;
    Split s;
    if (n <= leaf_max_) return s;  // kLeaf
    if (level > max_depth_) {
      s.kind = Split::kMedian;
      return s;
    }
    Binner binner(r.cbox, bins_);
    if (!binner.usable[0] && !binner.usable[1] && !binner.usable[2]) {
      // All centroids equal: no plane separates them.
      if (n > leaf_hard_) s.kind = Split::kMedian;
      return s;
    }
    bin(r, binner);
    const BinSet& b = sets_[0];

    // ---- Sweeps, the three axes in the lanes of one vector ----
    // cost_i = A_L·N_L + A_R·N_R for "bins < i go left", the part of the SAH that varies between
    // candidates; +inf where a side is empty (so unusable axes, all in bin 0, never win).
    const V4 inf = v4(kInf), zero = v4(0.0f);
    Box4 acc[3];
    V4 k = zero;
    for (int i = bins_ - 1; i > 0; --i) {
      for (int a = 0; a < 3; ++a) acc[a].grow(b.box[a][i]);
      k = vadd(k, vcount(b.count[i]));
      V4 cost = vmul(half_areas(extent(acc[0]), extent(acc[1]), extent(acc[2])), k);
      right_cost_[i] = vsel(veq(k, zero), inf, cost);
    }
    acc[0] = acc[1] = acc[2] = Box4();
    k = zero;
    V4 best_cost = inf, best_bin = zero;
    for (int i = 1; i < bins_; ++i) {
      for (int a = 0; a < 3; ++a) acc[a].grow(b.box[a][i - 1]);
      k = vadd(k, vcount(b.count[i - 1]));
      V4 cost = vadd(vmul(half_areas(extent(acc[0]), extent(acc[1]), extent(acc[2])), k), right_cost_[i]);
      cost = vsel(veq(k, zero), inf, cost);
      V4 better = vlt(cost, best_cost);  // NaN costs never win; ties keep the lower bin
      best_cost = vsel(better, cost, best_cost);
      best_bin = vsel(better, v4(static_cast<float>(i)), best_bin);
    }
    float best = kInf;
    for (int a = 0; a < 3; ++a) {
      if (binner.usable[a] && lane(best_cost, a) < best) {
        best = lane(best_cost, a), s.axis = a, s.bin = static_cast<int>(lane(best_bin, a));
      }
    }
    if (!(best < kInf)) {  // nothing finite to choose from (infinite boxes)
      if (n > leaf_hard_) s.kind = Split::kMedian;
      return s;
    }
    // SAH termination, multiplied through by the node area A (so A = 0 needs no division):
    //   split: traversal·A + triangle·(A_L·N_L + A_R·N_R)   against   leaf: triangle·N·A.
    const float area = half_area(r.box);
    const float split_cost = trav_ * area + tri_ * best;
    const float leaf_cost = tri_ * static_cast<float>(n) * area;
    if (n <= leaf_hard_ && !(split_cost < leaf_cost)) return s;  // kLeaf
    s.kind = Split::kSah;
    for (int i = 0; i < s.bin; ++i) s.left.grow(b.box[s.axis][i]);
    for (int i = s.bin; i < bins_; ++i) s.right.grow(b.box[s.axis][i]);
    return s;
  }

  static void bin_one(BinSet& set, const Binner& binner, const Prim& p) {
    alignas(16) int idx[4];
    V4 lo = prim_lo(p), hi = prim_hi(p);
    to_bins(binner.clamped(vadd(lo, hi)), idx);
    for (int a = 0; a < 3; ++a) {
      Box4& bx = set.box[a][idx[a]];
      bx.lo = vmin(lo, bx.lo), bx.hi = vmax(hi, bx.hi);
      set.count[idx[a]][a]++;
    }
  }

  // Fills sets_[0] with the bins of r.
  void bin(const Range& r, const Binner& binner) {
    const bool two = r.end - r.begin >= 128;  // below that, clearing and merging a set costs more
    for (int s = 0; s < (two ? 2 : 1); ++s) {
      for (int a = 0; a < 3; ++a) {
        for (int i = 0; i < bins_; ++i) sets_[s].box[a][i] = Box4();
      }
      std::memset(sets_[s].count, 0, sizeof(sets_[s].count));
    }
    uint32_t i = r.begin;
    if (two) {
      for (; i + 1 < r.end; i += 2) {
        prefetch_ahead(r.src + i);
        bin_one(sets_[0], binner, r.src[i]);
        bin_one(sets_[1], binner, r.src[i + 1]);
      }
    }
    for (; i < r.end; ++i) bin_one(sets_[0], binner, r.src[i]);
    if (two) {
      for (int a = 0; a < 3; ++a) {
        for (int j = 0; j < bins_; ++j) {
          sets_[0].box[a][j].grow(sets_[1].box[a][j]);
          sets_[0].count[j][a] += sets_[1].count[j][a];
        }
      }
    }
  }

  // Writes the records of r into r.dst: bins < split.bin from the front, the rest from the back.
  void partition(const Range& r, const Split& split, Range* left, Range* right) {
    const Binner binner(r.cbox, bins_);
    const int axis = split.axis;
    const V4 split_at = v4(static_cast<float>(split.bin));  // bin < split ⟺ clamped coordinate < split
    uint32_t l = r.begin, h = r.end;
    // +inf on the side a record does not go to keeps its centroid out of that side's bounds.
    const V4 off[2] = {v4(kInf), v4(0.0f)};
    Box4 cl, cr;
    for (uint32_t i = r.begin; i < r.end; ++i) {
      const Prim& p = r.src[i];
      prefetch_ahead(&p);
      const V4 lo_raw = prim_lo_raw(p), hi = prim_hi(p);
      const V4 c = vadd(prim_lo(p), hi);
      const int go_left = (bits(vlt(binner.clamped(c), split_at)) >> axis) & 1;
      // The slot is computed, not branched to: which side a record goes to is unpredictable.
      const uint32_t mask = 0u - static_cast<uint32_t>(go_left);
      store_prim(&r.dst[((l ^ (h - 1)) & mask) ^ (h - 1)], lo_raw, hi);
      l += go_left;
      h -= 1 - go_left;
      const V4 ol = off[go_left], orr = off[1 - go_left];
      cl.lo = vmin(vadd(c, ol), cl.lo), cl.hi = vmax(vsub(c, ol), cl.hi);
      cr.lo = vmin(vadd(c, orr), cr.lo), cr.hi = vmax(vsub(c, orr), cr.hi);
    }
    *left = Range{r.begin, l, split.left, cl, r.dst, r.src};
    *right = Range{l, r.end, split.right, cr, r.dst, r.src};
  }

  // Object median along the widest centroid axis (in place), or simply halves the range when all
  // centroids coincide. Used past max_depth and where binning finds no plane.
  void median(const Range& r, Range* left, Range* right) {
    const uint32_t mid = r.begin + (r.end - r.begin) / 2;
    V4 e = vsub(r.cbox.hi, r.cbox.lo);
    int axis = -1;
    float widest = 0.0f;
    for (int a = 0; a < 3; ++a) {
      float w = lane(e, a);
      if (w > widest && w < kInf) widest = w, axis = a;
    }
    if (axis >= 0) {
      // NaN centroids sort first, so the comparison stays a strict weak order.
      auto key = [axis](const Prim& p) {
        float c = p.lo[axis] + p.hi[axis];
        return c == c ? c : -kInf;
      };
      std::nth_element(r.src + r.begin, r.src + mid, r.src + r.end,
                       [&key](const Prim& a, const Prim& b) { return key(a) < key(b); });
    }
    *left = bounds_of(r.begin, mid, r.src, r.dst);
    *right = bounds_of(mid, r.end, r.src, r.dst);
  }

  static Range bounds_of(uint32_t begin, uint32_t end, Prim* src, Prim* dst) {
    Range r{begin, end, Box4(), Box4(), src, dst};
    for (uint32_t i = begin; i < end; ++i) {
      V4 lo = prim_lo(src[i]), hi = prim_hi(src[i]);
      r.box.lo = vmin(lo, r.box.lo), r.box.hi = vmax(hi, r.box.hi);
      V4 c = vadd(lo, hi);
      r.cbox.lo = vmin(c, r.cbox.lo), r.cbox.hi = vmax(c, r.cbox.hi);
    }
    return r;
  }

  const int bins_;
  const uint32_t leaf_max_, leaf_hard_, max_depth_;
  const float trav_, tri_;
  Bvh* out_;
  double sah_ = 0.0;
  BinSet sets_[2];
  V4 right_cost_[kMaxBins];  // per candidate bin, lanes = axes
};

}  // namespace

Bvh build_bvh(const std::vector<Aabb>& triangle_bounds, const BvhBuildSettings& settings) {
  Bvh bvh;
  const uint32_t n = static_cast<uint32_t>(triangle_bounds.size());
  BvhChild empty = Builder::make_slot(Box4(), CLPT_INVALID_INDEX, 0);
  if (n == 0) {
    bvh.nodes.push_back(BvhNode{{empty, empty}});
    return bvh;
  }

  // ---- Records: NaN boxes become empty boxes (centroid 0), so they bound nothing ----
  // Two record buffers (the partition ping-pongs between them), left uninitialised: a zeroing pass
  // over 64 MB would cost as much as a level of the build.
  std::unique_ptr<Prim[]> buffer(new Prim[2 * static_cast<size_t>(n)]);
  Prim* a = buffer.get();
  Range root{0, n, Box4(), Box4(), a, a + n};
  for (uint32_t i = 0; i < n; ++i) {
    const Aabb& t = triangle_bounds[i];
    Prim& p = a[i];
    bool nan = std::isnan(t.min.x) || std::isnan(t.min.y) || std::isnan(t.min.z) || std::isnan(t.max.x) ||
               std::isnan(t.max.y) || std::isnan(t.max.z);
    p.lo[0] = nan ? 1e30f : t.min.x, p.lo[1] = nan ? 1e30f : t.min.y, p.lo[2] = nan ? 1e30f : t.min.z;
    p.hi[0] = nan ? -1e30f : t.max.x, p.hi[1] = nan ? -1e30f : t.max.y, p.hi[2] = nan ? -1e30f : t.max.z;
    std::memcpy(&p.lo[3], &i, 4);
    p.hi[3] = 0.0f;
    V4 lo = prim_lo(p), hi = prim_hi(p);
    root.box.lo = vmin(lo, root.box.lo), root.box.hi = vmax(hi, root.box.hi);
    V4 c = vadd(lo, hi);
    root.cbox.lo = vmin(c, root.cbox.lo), root.cbox.hi = vmax(c, root.cbox.hi);
  }

  bvh.triangle_order.resize(n);
  bvh.nodes.reserve(n);  // a binary tree over ≤ n leaves has < n inner nodes: no reallocation
  auto builder = std::make_unique<Builder>(settings, &bvh);  // bins are a few tens of KiB
  BvhChild top = builder->build(root, 0);
  if (top.count > 0) {
    // One leaf: node 0 still exists (the kernel always starts there) and holds it in child 0.
    bvh.nodes.push_back(BvhNode{{top, empty}});
    // The root node is visited (two box tests) even though it was not a split.
    bvh.sah_cost = settings.traversal_cost + settings.triangle_cost * static_cast<double>(n);
    return bvh;
  }
  bvh.nodes.shrink_to_fit();  // typically a third of the reservation is used
  const double root_area = half_area(root.box);
  bvh.sah_cost = root_area > 0.0 && std::isfinite(root_area) ? builder->sah() / root_area : builder->sah();
  return bvh;
}

}  // namespace clpt
