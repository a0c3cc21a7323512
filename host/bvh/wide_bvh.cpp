// host/bvh/wide_bvh — collapse of the binary BVH into compressed 8-wide nodes (see wide_bvh.h and
// layout.h's WideBvhNode for the encoding).
#include "bvh/wide_bvh.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <deque>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>

namespace clpt {
namespace {

constexpr uint32_t kWidth = 8;
constexpr uint32_t kMaxLeafTriangles = 3;  // a leaf slot's triangle count is 3 bits of unary

bool box_empty(const Aabb& b) { return !(b.min.x <= b.max.x && b.min.y <= b.max.y && b.min.z <= b.max.z); }

void grow(Aabb* b, const Aabb& o) {
  if (box_empty(o)) return;
  b->min = glm::min(b->min, o.min);
  b->max = glm::max(b->max, o.max);
}

float half_area(const Aabb& b) {
  if (box_empty(b)) return 0.0f;
  const glm::vec3 e = b.max - b.min;
  return e.x * e.y + e.y * e.z + e.z * e.x;
}

// What a slot of a wide node refers to while the node is being assembled.
struct Candidate {
  enum Kind { kInner, kLeaf, kWrappedLeaf } kind;
  uint32_t node = 0;         // kInner: binary node index
  uint32_t first = 0;        // kLeaf / kWrappedLeaf: first triangle (binary leaf order)
  uint32_t count = 0;
  Aabb box;
};

uint32_t slots_of(const Candidate& c) {
  return c.kind == Candidate::kLeaf ? (c.count + kMaxLeafTriangles - 1) / kMaxLeafTriangles : 1u;
}

// Work item: a wide node to fill from a binary inner node, or from one binary leaf (wrapped).
struct Pending {
  Candidate source;
  uint32_t wide_index;
  uint32_t level;
};

// 2^(e - 127) for a biased exponent byte e in [1, 254].
float exp2_biased(uint32_t e) {
  const uint32_t bits = e << 23;
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}

// Quantizes [lo, hi] on the grid (p, 2^(e - 127)) conservatively in the kernel's float arithmetic
// (p + q·scale: the product is exact, the sum rounds once). False when q_hi would exceed 255.
bool quantize(float lo, float hi, float p, uint32_t e, uint32_t* qlo, uint32_t* qhi) {
  const float scale = exp2_biased(e);
  double l = std::floor((double(lo) - double(p)) / double(scale));
  double h = std::ceil((double(hi) - double(p)) / double(scale));
  if (!(l >= 0.0)) l = 0.0;
  if (!(h <= 255.0)) return false;
  int32_t ql = int32_t(l), qh = int32_t(std::max(h, 0.0));
  while (ql > 0 && p + float(ql) * scale > lo) --ql;
  while (qh <= 255 && p + float(qh) * scale < hi) ++qh;
  if (qh > 255) return false;
  *qlo = uint32_t(ql);
  *qhi = uint32_t(qh);
  return true;
}

void set_byte(clpt_uint* words, uint32_t i, uint32_t value) {
  words[i >> 2] = (words[i >> 2] & ~(0xffu << (8 * (i & 3)))) | (value << (8 * (i & 3)));
}

uint32_t get_byte(const clpt_uint* words, uint32_t i) { return (words[i >> 2] >> (8 * (i & 3))) & 0xffu; }

}  // namespace

bool wide_child_box(const WideBvhNode& n, uint32_t slot, Aabb* box) {
  const clpt_uint meta[2] = {n.meta_lo, n.meta_hi};
  if (get_byte(meta, slot) == 0) return false;
  const float p[3] = {n.px, n.py, n.pz};
  const clpt_uint* qlo[3] = {n.qlo_x, n.qlo_y, n.qlo_z};
  const clpt_uint* qhi[3] = {n.qhi_x, n.qhi_y, n.qhi_z};
  for (int a = 0; a < 3; ++a) {
    const float scale = exp2_biased((n.exps_imask >> (8 * a)) & 0xffu);
    box->min[a] = p[a] + float(get_byte(qlo[a], slot)) * scale;
    box->max[a] = p[a] + float(get_byte(qhi[a], slot)) * scale;
  }
  return true;
}

WideBvh build_wide_bvh(Bvh* bvh, const std::vector<Aabb>& triangle_bounds, uint32_t max_children,
                       WideCollapse collapse) {
  if (max_children < 2 || max_children > kWidth)
    throw std::invalid_argument("build_wide_bvh: max_children " + std::to_string(max_children) + " is outside 2…8");
  WideBvh out;
  const std::vector<BvhNode>& bn = bvh->nodes;
  // Box of triangles [first, first + count) of the binary leaf order.
  auto leaf_box = [&](uint32_t first, uint32_t count) {
    Aabb b;
    for (uint32_t i = first; i < first + count; ++i) grow(&b, triangle_bounds[bvh->triangle_order[i]]);
    return b;
  };
  auto candidate = [&](const BvhChild& c) {
    Candidate k;
    k.box.min = glm::vec3(c.min_x, c.min_y, c.min_z);
    k.box.max = glm::vec3(c.max_x, c.max_y, c.max_z);
    if (c.count > 0) {
      if (c.count > kWidth * kMaxLeafTriangles)
        throw std::invalid_argument("build_wide_bvh: a binary leaf of " + std::to_string(c.count) +
                                    " triangles (at most 24 fit a wide node)");
      k.kind = Candidate::kLeaf, k.first = c.index, k.count = c.count;
    } else {
      k.kind = Candidate::kInner, k.node = c.index;
    }
    return k;
  };

  // ---- SAH-optimal collapse (WideCollapse::Sah): per binary inner node n and slot budget i (1…8),
  // cost[n][i] is the least SAH cost of n's subtree when it may occupy i slots of its parent's wide
  // node: as one slot (a wide node of its own: A(n)·c_node plus its children sharing max_children
  // slots) or, for i ≥ 2, with its two children sharing the i slots. open[n][i] records the choice
  // (0: one slot, j: the children share j ≤ i slots) and left[n][j] child 0's share of j slots. A
  // binary leaf costs A·c_tri·count in ceil(count / 3) slots, or a wide node of its own in one
  // slot when it gets fewer. ----
  constexpr float kNodeCost = 1.0f, kTriangleCost = 0.3f;
  constexpr float kInf = std::numeric_limits<float>::infinity();
  std::vector<float> dp_cost;
  std::vector<uint8_t> dp_open, dp_left;
  auto child_area = [](const BvhChild& c) {
    Aabb b;
    b.min = glm::vec3(c.min_x, c.min_y, c.min_z);
    b.max = glm::vec3(c.max_x, c.max_y, c.max_z);
    return half_area(b);
  };
  auto item_cost = [&](const BvhChild& c, uint32_t i) {
    if (c.count > 0) {
      const float leaf = child_area(c) * kTriangleCost * float(c.count);
      return (c.count + kMaxLeafTriangles - 1) / kMaxLeafTriangles <= i ? leaf : child_area(c) * kNodeCost + leaf;
    }
    return dp_cost[size_t(c.index) * kWidth + (i - 1)];
  };
  // Least cost of n's valid children sharing j slots, and child 0's share.
  auto share = [&](uint32_t n, uint32_t j, uint32_t* k_best) {
    const BvhChild& c0 = bn[n].child[0];
    const BvhChild& c1 = bn[n].child[1];
    const bool v0 = c0.index != CLPT_INVALID_INDEX, v1 = c1.index != CLPT_INVALID_INDEX;
    *k_best = 0;
    if (!v0 && !v1) return 0.0f;
    if (!v0 || !v1) {
      *k_best = v0 ? j : 0;
      return item_cost(v0 ? c0 : c1, j);
    }
    float best = kInf;
    for (uint32_t k = 1; k < j; ++k) {
      const float c = item_cost(c0, k) + item_cost(c1, j - k);
      if (c < best) best = c, *k_best = k;
    }
    return best;
  };
  if (collapse == WideCollapse::Sah && !bn.empty()) {
    dp_cost.assign(bn.size() * kWidth, kInf);
    dp_open.assign(bn.size() * kWidth, 0);
    dp_left.assign(bn.size() * kWidth, 0);
    // Post-order over the inner nodes reachable from the root.
    std::vector<uint32_t> order, stack{0u};
    while (!stack.empty()) {
      const uint32_t n = stack.back();
      stack.pop_back();
      order.push_back(n);
      for (const BvhChild& c : bn[n].child)
        if (c.index != CLPT_INVALID_INDEX && c.count == 0) stack.push_back(c.index);
    }
    for (auto it = order.rbegin(); it != order.rend(); ++it) {
      const uint32_t n = *it;
      float area = 0.0f;
      {
        Aabb b;
        for (const BvhChild& c : bn[n].child)
          if (c.index != CLPT_INVALID_INDEX) {
            Aabb cb;
            cb.min = glm::vec3(c.min_x, c.min_y, c.min_z);
            cb.max = glm::vec3(c.max_x, c.max_y, c.max_z);
            grow(&b, cb);
          }
        area = half_area(b);
      }
      float* cost = &dp_cost[size_t(n) * kWidth];
      uint8_t* open = &dp_open[size_t(n) * kWidth];
      uint8_t* left = &dp_left[size_t(n) * kWidth];
      float shared[kWidth];  // the children sharing j slots: shared[j - 1], child 0's share left[j - 1]
      for (uint32_t j = 1; j <= kWidth; ++j) {
        uint32_t k = 0;
        shared[j - 1] = share(n, j, &k);
        left[j - 1] = uint8_t(k);
      }
      cost[0] = area * kNodeCost + shared[max_children - 1];
      open[0] = 0;
      for (uint32_t i = 2; i <= kWidth; ++i) {
        cost[i - 1] = cost[i - 2];
        open[i - 1] = open[i - 2];
        if (shared[i - 1] < cost[i - 1]) cost[i - 1] = shared[i - 1], open[i - 1] = uint8_t(i);
      }
    }
  }
  // The slots the DP chose for an item given i slots, appended to *out.
  std::function<void(const BvhChild&, uint32_t, std::vector<Candidate>*)> expand;
  auto expand_children = [&](uint32_t n, uint32_t j, std::vector<Candidate>* slots_out) {
    const BvhChild& c0 = bn[n].child[0];
    const BvhChild& c1 = bn[n].child[1];
    const bool v0 = c0.index != CLPT_INVALID_INDEX, v1 = c1.index != CLPT_INVALID_INDEX;
    if (v0 && v1) {
      const uint32_t k = dp_left[size_t(n) * kWidth + (j - 1)];
      expand(c0, k, slots_out);
      expand(c1, j - k, slots_out);
    } else if (v0 || v1) {
      expand(v0 ? c0 : c1, j, slots_out);
    }
  };
  expand = [&](const BvhChild& c, uint32_t i, std::vector<Candidate>* slots_out) {
    Candidate k = candidate(c);
    if (c.count > 0) {
      if (slots_of(k) > i) k.kind = Candidate::kWrappedLeaf;
      slots_out->push_back(k);
      return;
    }
    const uint32_t j = dp_open[size_t(c.index) * kWidth + (i - 1)];
    if (j == 0) slots_out->push_back(k);
    else expand_children(c.index, j, slots_out);
  };

  // Node 0: the scene box, exact (the far-origin step must use the binary root's box bit for bit).
  WideBvhNode header{};
  Aabb scene;
  for (const BvhChild& c : bn[0].child)
    if (c.index != CLPT_INVALID_INDEX) {
      Aabb b;
      b.min = glm::vec3(c.min_x, c.min_y, c.min_z);
      b.max = glm::vec3(c.max_x, c.max_y, c.max_z);
      grow(&scene, b);
    }
  header.px = scene.min.x, header.py = scene.min.y, header.pz = scene.min.z;
  std::memcpy(&header.child_base, &scene.max.x, 4);
  std::memcpy(&header.triangle_base, &scene.max.y, 4);
  std::memcpy(&header.meta_lo, &scene.max.z, 4);
  out.nodes.push_back(header);
  out.nodes.emplace_back();  // the root, filled below

  // New position of each binary leaf's first triangle (binary leaf order → wide leaf order).
  std::vector<uint32_t> new_first(bvh->triangle_order.size() + 1, CLPT_INVALID_INDEX);
  out.triangle_order.reserve(bvh->triangle_order.size());

  std::deque<Pending> queue;
  {
    Candidate root;
    root.kind = Candidate::kInner;
    root.node = 0;
    queue.push_back(Pending{root, 1u, 0u});
  }
  while (!queue.empty()) {
    const Pending job = queue.front();
    queue.pop_front();
    out.depth = std::max(out.depth, job.level);

    // ---- The node's slots ----
    std::vector<Candidate> cand;
    if (job.source.kind == Candidate::kWrappedLeaf) {
      Candidate leaf = job.source;
      leaf.kind = Candidate::kLeaf;
      cand.push_back(leaf);
    } else {
      for (const BvhChild& c : bn[job.source.node].child)
        if (c.index != CLPT_INVALID_INDEX) cand.push_back(candidate(c));
    }
    auto used = [&]() {
      uint32_t s = 0;
      for (const Candidate& c : cand) s += slots_of(c);
      return s;
    };
    // Leaves that do not fit become nodes of their own, largest first. (A wrapped leaf's own node
    // may use up to 8 slots whatever max_children is.)
    const uint32_t limit = job.source.kind == Candidate::kWrappedLeaf ? kWidth : max_children;
    if (collapse == WideCollapse::Sah && job.source.kind == Candidate::kInner) {
      cand.clear();
      expand_children(job.source.node, limit, &cand);
    }
    while (used() > limit) {
      auto it = std::max_element(cand.begin(), cand.end(), [](const Candidate& a, const Candidate& b) {
        return (a.kind == Candidate::kLeaf ? a.count : 0u) < (b.kind == Candidate::kLeaf ? b.count : 0u);
      });
      it->kind = Candidate::kWrappedLeaf;
    }
    // Open inner children, largest surface area first, while the result fits (greedy collapse).
    for (; collapse == WideCollapse::Greedy;) {
      int best = -1;
      float best_area = -1.0f;
      const uint32_t now = used();
      for (size_t i = 0; i < cand.size(); ++i) {
        if (cand[i].kind != Candidate::kInner) continue;
        uint32_t after = now - 1;
        for (const BvhChild& c : bn[cand[i].node].child)
          if (c.index != CLPT_INVALID_INDEX) after += slots_of(candidate(c));
        if (after > limit) continue;
        const float a = half_area(cand[i].box);
        if (a > best_area) best_area = a, best = int(i);
      }
      if (best < 0) break;
      const uint32_t node = cand[size_t(best)].node;
      cand.erase(cand.begin() + best);
      for (const BvhChild& c : bn[node].child)
        if (c.index != CLPT_INVALID_INDEX) cand.push_back(candidate(c));
    }

    // ---- Split leaves into slots of ≤ 3 triangles ----
    struct Slot {
      Candidate c;  // kInner / kWrappedLeaf: a child node; kLeaf: ≤ 3 triangles
      glm::vec3 centroid;
    };
    std::vector<Slot> slots;
    for (const Candidate& c : cand) {
      if (c.kind == Candidate::kLeaf) {
        for (uint32_t f = c.first; f < c.first + c.count; f += kMaxLeafTriangles) {
          Candidate part = c;
          part.first = f;
          part.count = std::min(kMaxLeafTriangles, c.first + c.count - f);
          part.box = leaf_box(part.first, part.count);
          slots.push_back(Slot{part, glm::vec3(0.0f)});
        }
      } else {
        slots.push_back(Slot{c, glm::vec3(0.0f)});
      }
    }
    Aabb node_box;
    for (Slot& s : slots) {
      grow(&node_box, s.c.box);
      s.centroid = box_empty(s.c.box) ? glm::vec3(0.0f) : 0.5f * (s.c.box.min + s.c.box.max);
    }

    // ---- Slot assignment by octant: slot s is visited first by rays whose direction has, on each
    // axis a, the sign + where bit (2 − a) of s is set and − where it is clear (layout.h); it gets
    // the child nearest to the origin side for that direction. Greedy on ascending cost. ----
    std::array<int, kWidth> slot_of_child;
    slot_of_child.fill(-1);
    {
      const glm::vec3 c0 = box_empty(node_box) ? glm::vec3(0.0f) : 0.5f * (node_box.min + node_box.max);
      struct Pair {
        float cost;
        uint32_t child, slot;
      };
      std::vector<Pair> pairs;
      for (uint32_t i = 0; i < slots.size(); ++i)
        for (uint32_t s = 0; s < kWidth; ++s) {
          const glm::vec3 sgn((s & 4u) ? 1.0f : -1.0f, (s & 2u) ? 1.0f : -1.0f, (s & 1u) ? 1.0f : -1.0f);
          pairs.push_back(Pair{glm::dot(slots[i].centroid - c0, sgn), i, s});
        }
      std::stable_sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) { return a.cost < b.cost; });
      std::array<bool, kWidth> taken{};
      for (const Pair& p : pairs) {
        if (slot_of_child[p.child] >= 0 || taken[p.slot]) continue;
        slot_of_child[p.child] = int(p.slot);
        taken[p.slot] = true;
      }
    }

    // ---- Encode ----
    WideBvhNode n{};
    std::array<int, kWidth> child_at;  // slot → index into `slots`, −1 empty
    child_at.fill(-1);
    for (uint32_t i = 0; i < slots.size(); ++i) child_at[size_t(slot_of_child[i])] = int(i);
    // Grid per axis: origin at the node box's min, the smallest exponent at which every child fits.
    uint32_t e[3] = {1, 1, 1};
    const float p[3] = {box_empty(node_box) ? 0.0f : node_box.min.x, box_empty(node_box) ? 0.0f : node_box.min.y,
                        box_empty(node_box) ? 0.0f : node_box.min.z};
    uint32_t qlo[3][kWidth] = {}, qhi[3][kWidth] = {};
    for (int a = 0; a < 3; ++a) {
      if (!box_empty(node_box)) {
        const double extent = double(node_box.max[a]) - double(node_box.min[a]);
        int ex = 0;
        if (extent > 0.0) {
          std::frexp(extent / 255.0, &ex);  // extent / 255 < 2^ex
          ex -= 1;                          // start one below, the loop below settles it
        } else {
          ex = -126;
        }
        e[a] = uint32_t(std::clamp(ex + 127, 1, 254));
      }
      for (;;) {
        bool ok = true;
        for (uint32_t s = 0; s < kWidth && ok; ++s) {
          if (child_at[s] < 0) continue;
          const Aabb& b = slots[size_t(child_at[s])].c.box;
          if (box_empty(b)) {
            qlo[a][s] = 1, qhi[a][s] = 0;  // inverted: never hit
            continue;
          }
          ok = quantize(b.min[a], b.max[a], p[a], e[a], &qlo[a][s], &qhi[a][s]);
        }
        if (ok || e[a] >= 254) break;
        ++e[a];
      }
    }
    n.px = p[0], n.py = p[1], n.pz = p[2];
    uint32_t imask = 0, inner_count = 0;
    for (uint32_t s = 0; s < kWidth; ++s)
      if (child_at[s] >= 0 && slots[size_t(child_at[s])].c.kind != Candidate::kLeaf) imask |= 1u << s, ++inner_count;
    n.exps_imask = e[0] | e[1] << 8 | e[2] << 16 | imask << 24;
    n.child_base = inner_count ? uint32_t(out.nodes.size()) : 0u;
    n.triangle_base = uint32_t(out.triangle_order.size());
    out.nodes.resize(out.nodes.size() + inner_count);
    // Triangles in `slots` order (a binary leaf's parts are consecutive there, so the leaf stays
    // contiguous in the new order whichever slots its parts landed in).
    std::vector<uint32_t> offset_of(slots.size(), 0);
    for (uint32_t i = 0; i < slots.size(); ++i) {
      const Candidate& c = slots[i].c;
      if (c.kind != Candidate::kLeaf) continue;
      offset_of[i] = uint32_t(out.triangle_order.size()) - n.triangle_base;
      for (uint32_t t = c.first; t < c.first + c.count; ++t) {
        new_first[t] = uint32_t(out.triangle_order.size());
        out.triangle_order.push_back(bvh->triangle_order[t]);
      }
    }
    clpt_uint meta[2] = {0, 0};
    uint32_t next_child = n.child_base;
    for (uint32_t s = 0; s < kWidth; ++s) {
      if (child_at[s] < 0) continue;
      const Candidate& c = slots[size_t(child_at[s])].c;
      for (int a = 0; a < 3; ++a) {
        clpt_uint* lo = a == 0 ? n.qlo_x : (a == 1 ? n.qlo_y : n.qlo_z);
        clpt_uint* hi = a == 0 ? n.qhi_x : (a == 1 ? n.qhi_y : n.qhi_z);
        set_byte(lo, s, qlo[a][s]);
        set_byte(hi, s, qhi[a][s]);
      }
      if (c.kind == Candidate::kLeaf) {
        set_byte(meta, s, ((1u << c.count) - 1u) << 5 | offset_of[size_t(child_at[s])]);
        ++out.leaf_count;
      } else {
        set_byte(meta, s, 1u << 5 | (24u + s));
        queue.push_back(Pending{c, next_child++, job.level + 1});
      }
    }
    n.meta_lo = meta[0], n.meta_hi = meta[1];
    out.nodes[job.wide_index] = n;
  }

  // ---- The binary BVH in the same triangle order ----
  // Each binary leaf lies in one wide node, its triangles consecutive (checked, per triangle).
  std::vector<BvhNode>& nodes = bvh->nodes;
  for (BvhNode& nd : nodes)
    for (BvhChild& c : nd.child) {
      if (c.index == CLPT_INVALID_INDEX || c.count == 0) continue;
      const uint32_t f = new_first[c.index];
      bool contiguous = true;
      for (uint32_t i = 1; i < c.count; ++i) contiguous = contiguous && new_first[c.index + i] == f + i;
      if (!contiguous) throw std::logic_error("build_wide_bvh: a binary leaf's triangles were split apart");
      c.index = f;
    }
  bvh->triangle_order = out.triangle_order;
  return out;
}

}  // namespace clpt
