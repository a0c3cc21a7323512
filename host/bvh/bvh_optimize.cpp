// host/bvh/bvh_optimize.cpp — SAH-lowering reinsertion of subtrees in a built binary BVH
// (after Bittner, Hapala & Havran 2013, "Fast insertion-based optimization of bounding volume
// hierarchies"). The builder's binned SAH decides each split greedily from the top; a subtree that
// ended up under the wrong parent inflates every box above it. Each pass takes the subtrees whose
// removal would shrink the tree's boxes most, takes each out, and puts it back as the sibling of the
// node where it adds least area (a branch-and-bound search from the root). A move is kept only when
// it lowers the SAH cost, so the cost never rises; the leaves (their triangles and boxes) stay as
// they are, only the inner structure above them changes.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <queue>
#include <vector>

#include "bvh/bvh.h"

namespace clpt {
namespace {

constexpr uint32_t kNone = 0xffffffffu;

struct Box {
  float lo[3], hi[3];
};

inline Box join(const Box& a, const Box& b) {
  Box r;
  for (int i = 0; i < 3; ++i) {
    r.lo[i] = std::min(a.lo[i], b.lo[i]);
    r.hi[i] = std::max(a.hi[i], b.hi[i]);
  }
  return r;
}

inline bool same(const Box& a, const Box& b) {
  for (int i = 0; i < 3; ++i)
    if (a.lo[i] != b.lo[i] || a.hi[i] != b.hi[i]) return false;
  return true;
}

// Half the surface area; 0 for an empty (inverted) box, such as a leaf of NaN triangles.
inline double area(const Box& b) {
  const double dx = double(b.hi[0]) - b.lo[0], dy = double(b.hi[1]) - b.lo[1], dz = double(b.hi[2]) - b.lo[2];
  if (!(dx >= 0.0 && dy >= 0.0 && dz >= 0.0)) return 0.0;
  return dx * dy + dy * dz + dz * dx;
}

struct Node {
  Box box;
  uint32_t parent = kNone;
  uint32_t child[2] = {kNone, kNone};
  uint32_t first = 0, count = 0;  // count > 0: a leaf over triangle_order[first, first + count)
  bool leaf() const { return count > 0; }
};

Box slot_box(const BvhChild& c) { return Box{{c.min_x, c.min_y, c.min_z}, {c.max_x, c.max_y, c.max_z}}; }

class Optimizer {
 public:
  // False when the tree has an empty child slot (fewer than two leaves: nothing to move).
  bool load(const Bvh& bvh) {
    nodes_.clear();
    nodes_.reserve(bvh.nodes.size() * 2 + 1);
    nodes_.push_back(Node{});
    struct Item {
      uint32_t flat, node;
    };
    std::vector<Item> stack{{0, 0}};
    std::vector<uint32_t> post;
    while (!stack.empty()) {
      const Item it = stack.back();
      stack.pop_back();
      post.push_back(it.node);
      for (int k = 0; k < 2; ++k) {
        const BvhChild& c = bvh.nodes[it.flat].child[k];
        if (c.index == CLPT_INVALID_INDEX) return false;
        Node n;
        n.box = slot_box(c);
        // NaN or infinite bounds (hostile input) make areas meaningless: such a tree stays as built.
        for (int a = 0; a < 3; ++a)
          if (!std::isfinite(n.box.lo[a]) || !std::isfinite(n.box.hi[a])) return false;
        n.parent = it.node;
        n.first = c.count > 0 ? c.index : 0;
        n.count = c.count;
        const uint32_t id = uint32_t(nodes_.size());
        nodes_.push_back(n);
        nodes_[it.node].child[k] = id;
        if (c.count == 0) {
          if (c.index >= bvh.nodes.size()) return false;
          stack.push_back({c.index, id});
        }
      }
    }
    // Inner boxes as the union of their children (what the builder wrote, recomputed so that every
    // refit below starts from the same exact boxes).
    for (auto i = post.rbegin(); i != post.rend(); ++i) refit_one(*i);
    return true;
  }

  size_t pops() const { return total_pops_; }

  double inner_area() const {
    double s = 0.0;
    for (const Node& n : nodes_)
      if (!n.leaf()) s += area(n.box);
    return s;
  }

  // One pass: the `budget` subtrees with the largest removal gain, each moved where it adds least.
  // Returns the number of moves kept.
  size_t pass(size_t budget) {
    std::vector<std::pair<double, uint32_t>> cand;
    cand.reserve(nodes_.size());
    for (uint32_t x = 1; x < nodes_.size(); ++x) {
      if (movable(x)) {
        const double g = removal_gain(x);
        if (g > 0.0) cand.push_back({g, x});
      }
    }
    budget = std::min(budget, cand.size());
    std::partial_sort(cand.begin(), cand.begin() + std::ptrdiff_t(budget), cand.end(),
                      [](const auto& a, const auto& b) { return a.first > b.first || (a.first == b.first && a.second < b.second); });
    size_t moved = 0;
    for (size_t i = 0; i < budget; ++i) {
      const uint32_t x = cand[i].second;
      if (!movable(x)) continue;
      if (move(x)) moved++;
    }
    return moved;
  }

  // Writes the tree back in depth-first order (each node's first child right after it), the
  // leaves' triangles in the same order.
  void store(const Bvh& built, const BvhBuildSettings& s, Bvh* out) const {
    std::vector<BvhNode> flat;
    flat.reserve(built.nodes.size());
    std::vector<uint32_t> order;
    order.reserve(built.triangle_order.size());
    struct Item {
      uint32_t node, flat, level;
    };
    flat.push_back(BvhNode{});
    std::vector<Item> stack{{0, 0, 0}};
    const double root_area = area(nodes_[0].box);
    double sah = s.traversal_cost * root_area;
    uint32_t depth = 0, leaves = 0;
    while (!stack.empty()) {
      const Item it = stack.back();
      stack.pop_back();
      depth = std::max(depth, it.level);
      Item later[2];
      int n_later = 0;
      for (int k = 0; k < 2; ++k) {
        const Node& c = nodes_[nodes_[it.node].child[k]];
        BvhChild& slot = flat[it.flat].child[k];
        slot.min_x = c.box.lo[0], slot.min_y = c.box.lo[1], slot.min_z = c.box.lo[2];
        slot.max_x = c.box.hi[0], slot.max_y = c.box.hi[1], slot.max_z = c.box.hi[2];
        slot.count = c.count;
        if (c.leaf()) {
          slot.index = uint32_t(order.size());
          order.insert(order.end(), built.triangle_order.begin() + c.first,
                       built.triangle_order.begin() + c.first + c.count);
          sah += s.triangle_cost * double(c.count) * area(c.box);
          leaves++;
        } else {
          const uint32_t index = uint32_t(flat.size());
          slot.index = index;
          flat.push_back(BvhNode{});  // (slot is not used after this: the push may move the array)
          sah += s.traversal_cost * area(c.box);
          later[n_later++] = {nodes_[it.node].child[k], index, it.level + 1};
        }
      }
      // Child 0 is popped first, so its subtree follows its parent.
      for (int k = n_later - 1; k >= 0; --k) stack.push_back(later[k]);
    }
    out->nodes = std::move(flat);
    out->triangle_order = std::move(order);
    out->depth = depth;
    out->leaf_count = leaves;
    out->sah_cost = root_area > 0.0 && std::isfinite(root_area) ? sah / root_area : sah;
  }

 private:
  // A subtree can move when neither it nor its parent is the root (the root's box is the scene's).
  bool movable(uint32_t x) const { return x != 0 && nodes_[x].parent != 0 && nodes_[x].parent != kNone; }

  uint32_t sibling(uint32_t x) const {
    const Node& p = nodes_[nodes_[x].parent];
    return p.child[0] == x ? p.child[1] : p.child[0];
  }

  void refit_one(uint32_t i) {
    Node& n = nodes_[i];
    if (!n.leaf()) n.box = join(nodes_[n.child[0]].box, nodes_[n.child[1]].box);
  }

  // Refits from node i up to the root, stopping where a box no longer changes.
  void refit_up(uint32_t i) {
    while (i != kNone) {
      const Box old = nodes_[i].box;
      refit_one(i);
      if (same(old, nodes_[i].box) && i != 0) {
        // Unchanged here, so unchanged above.
        return;
      }
      i = nodes_[i].parent;
    }
  }

  // The inner area that taking x out would save: its parent node, and what the ancestors shrink.
  double removal_gain(uint32_t x) const {
    const uint32_t p = nodes_[x].parent;
    double gain = area(nodes_[p].box);
    Box cur = nodes_[sibling(x)].box;
    uint32_t below = p;
    for (uint32_t z = nodes_[p].parent; z != kNone; below = z, z = nodes_[z].parent) {
      const Node& zn = nodes_[z];
      const uint32_t other = zn.child[0] == below ? zn.child[1] : zn.child[0];
      const Box nb = join(nodes_[other].box, cur);
      if (same(nb, zn.box)) break;
      gain += area(zn.box) - area(nb);
      cur = nb;
    }
    return gain;
  }

  // Takes x out of the tree: its sibling takes its parent's place, and the parent is free.
  void detach(uint32_t x) {
    const uint32_t p = nodes_[x].parent, s = sibling(x), g = nodes_[p].parent;
    Node& gn = nodes_[g];
    gn.child[gn.child[0] == p ? 0 : 1] = s;
    nodes_[s].parent = g;
    refit_up(g);
  }

  // Puts x back as the sibling of y, under the free node p (in y's place).
  void attach(uint32_t x, uint32_t y, uint32_t p) {
    const uint32_t q = nodes_[y].parent;
    Node& qn = nodes_[q];
    qn.child[qn.child[0] == y ? 0 : 1] = p;
    Node& pn = nodes_[p];
    pn.parent = q;
    pn.child[0] = y;
    pn.child[1] = x;
    nodes_[y].parent = p;
    nodes_[x].parent = p;
    refit_one(p);
    refit_up(q);
  }

  // The sibling y for the detached x that adds least inner area, cost(y) = A(y ∪ x) + Σ over y's
  // ancestors z of (A(z ∪ x) − A(z)), searched by branch and bound; *cost is left as it was (and
  // kNone returned) when no place costs less than it.
  uint32_t search(uint32_t x, double* cost) {
    const Box& xb = nodes_[x].box;
    const double ax = area(xb);
    uint32_t best = kNone;
    double best_cost = *cost;
    heap_.clear();
    auto push = [&](uint32_t node, double induced) {
      heap_.push_back({induced + ax, induced, node});
      std::push_heap(heap_.begin(), heap_.end());
    };
    // The root is no place of its own; its children are, with what the root grows by (x may have
    // been what set the root's box before it was taken out).
    const double root_growth = area(join(nodes_[0].box, xb)) - area(nodes_[0].box);
    push(nodes_[0].child[0], root_growth);
    push(nodes_[0].child[1], root_growth);
    size_t pops = 0;
    while (!heap_.empty() && pops++ < kMaxPops) {
      total_pops_++;
      std::pop_heap(heap_.begin(), heap_.end());
      const Entry e = heap_.back();
      heap_.pop_back();
      if (e.bound >= best_cost) break;
      const Node& y = nodes_[e.node];
      const double direct = e.induced + area(join(y.box, xb));
      if (direct < best_cost) best_cost = direct, best = e.node;
      if (!y.leaf()) {
        const double induced = direct - area(y.box);
        if (induced + ax < best_cost) push(y.child[0], induced), push(y.child[1], induced);
      }
    }
    *cost = best_cost;
    return best;
  }

  // Takes x out and puts it back where it adds least inner area; false (and the tree as it was) when
  // no place is better than its own by a margin.
  bool move(uint32_t x) {
    const uint32_t p = nodes_[x].parent, s = sibling(x);
    const double gain = removal_gain(x);
    detach(x);
    // Kept only when it saves more than rounding could account for.
    double cost = gain * (1.0 - 1e-9) - 1e-30;
    const uint32_t best = search(x, &cost);
    const bool better = best != kNone && best != s;
    attach(x, better ? best : s, p);
    return better;
  }

  // A search entry: the least cost any place in node's subtree could have, and what the boxes above
  // it grow by; the heap pops the smallest bound first.
  struct Entry {
    double bound, induced;
    uint32_t node;
    bool operator<(const Entry& o) const { return bound > o.bound || (bound == o.bound && node > o.node); }
  };
  static constexpr size_t kMaxPops = 1 << 16;  // a search's limit (it stops with the best so far)
  std::vector<Node> nodes_;
  std::vector<Entry> heap_;
  size_t total_pops_ = 0;
};

}  // namespace

void optimize_bvh(Bvh* bvh, const BvhBuildSettings& settings) {
  if (settings.optimize_passes == 0 || bvh->nodes.size() < 3) return;
  Optimizer opt;
  if (!opt.load(*bvh)) return;
  // Each pass tries every subtree, those whose removal gains most first, then recomputes the gains;
  // it stops early once a pass keeps almost nothing. (Trying only the best eighth per pass gave half
  // the gain: SAH cost −3 % against −6 % on DamagedHelmetGrid.)
  const size_t budget = bvh->nodes.size() * 2;
  const auto t0 = std::chrono::steady_clock::now();
  for (uint32_t i = 0; i < settings.optimize_passes; ++i) {
    const size_t moved = opt.pass(budget);
    if (std::getenv("CLPT_BVH_OPTIMIZE_LOG"))
      std::fprintf(stderr, "optimize_bvh: pass %u moved %zu of %zu, inner area %.6g, %.3f s, %zu pops\n", i, moved, budget,
                   opt.inner_area(), std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), opt.pops());
    if (moved * 1000 < budget) break;
  }
  Bvh out;
  opt.store(*bvh, settings, &out);
  // A deeper tree needs a larger traversal stack in every kernel; keep the builder's tree when the
  // moves made it deeper than the builder's own limit allows.
  if (out.depth > std::max(bvh->depth, settings.max_depth)) return;
  *bvh = std::move(out);
}

}  // namespace clpt
