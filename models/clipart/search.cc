#include "models/clipart/search.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <sstream>

#include <glog/logging.h>

#include "engine/rng.h"
#include "engine/tree_search.h"

namespace parsimony::models::clipart {
namespace {

using Stack = std::vector<int>;
using Search = TreeSearch<Decomposition>;
using Candidate = Search::Candidate;

bool InStack(const Stack& s, int l) { return std::find(s.begin(), s.end(), l) != s.end(); }

// Region errors (eq. 5.3 per region) from `samples` of each region, for
// every visited region whose stack holds one of `layers` (all when empty):
// the others' stacks did not change.
void UpdateErrors(Decomposition& d, const Segmentation& seg, bool refit_samples,
                  const std::vector<int>& layers = {}) {
  for (size_t r = 0; r < d.stacks.size(); ++r) {
    if (!d.Visited(r)) continue;
    bool changed = layers.empty();
    for (int l : layers) changed = changed || InStack(d.stacks[r], l);
    if (!changed) continue;
    const Region& region = seg.regions[r];
    d.error[r] = StackError(d.Layers(d.stacks[r]),
                            refit_samples ? region.refit_samples : region.samples);
  }
}

// A stack is drawable when its bottom layer is opaque and everything above
// it is semi-transparent and above it in the global order.
bool Drawable(const Decomposition& d, const Stack& s) {
  if (s.empty() || !d.layers[s[0]].opaque) return false;
  int last = d.Position(s[0]);
  for (size_t i = 1; i < s.size(); ++i) {
    if (d.layers[s[i]].opaque) return false;
    const int p = d.Position(s[i]);
    if (p <= last) return false;
    last = p;
  }
  return true;
}

// The subsets of `items` (at most 2^|items|), smallest first.
std::vector<std::vector<int>> Subsets(const std::vector<int>& items) {
  std::vector<std::vector<int>> out;
  const int n = static_cast<int>(items.size());
  for (int mask = 0; mask < (1 << n); ++mask) {
    std::vector<int> s;
    for (int k = 0; k < n; ++k) {
      if (mask & (1 << k)) s.push_back(items[k]);
    }
    out.push_back(std::move(s));
  }
  std::stable_sort(out.begin(), out.end(),
                   [](const auto& a, const auto& b) { return a.size() < b.size(); });
  return out;
}

class Searcher {
 public:
  Searcher(const Segmentation& seg, const SearchOptions& o) : seg_(seg), o_(o) {
    opaque_only_.assign(seg.regions.size(), false);
    for (int r : o.opaque_regions) opaque_only_[r] = true;
  }

  Decomposition Empty() const {
    Decomposition d;
    d.stacks.resize(seg_.regions.size());
    d.error.assign(seg_.regions.size(), 0);
    return d;
  }

  Candidate Make(Decomposition d) const {
    Candidate c;
    c.energy = Energy(d, seg_, o_).total;
    c.terminal = d.visited == static_cast<int>(seg_.regions.size());
    c.payload = std::move(d);
    return c;
  }

  std::vector<Candidate> Expand(const Decomposition& d, Rng& rng) {
    std::vector<Candidate> children;
    if (o_.use_xjunctions) {
      std::vector<int> open;
      for (size_t j = 0; j < seg_.xjunctions.size(); ++j) {
        int seen = 0;
        for (int r : seg_.xjunctions[j].regions) seen += d.Visited(r);
        if (seen > 0 && seen < 4) open.push_back(static_cast<int>(j));
      }
      while (!open.empty() && children.empty()) {
        const size_t k = rng.UniformInt(static_cast<uint64_t>(open.size()));
        children = XExpand(d, seg_.xjunctions[open[k]]);
        open.erase(open.begin() + k);
      }
    }
    if (children.empty()) {
      std::vector<int> frontier;
      for (size_t r = 0; r < seg_.regions.size(); ++r) {
        if (d.Visited(r)) continue;
        for (int q : seg_.neighbours[r]) {
          if (d.Visited(q)) {
            frontier.push_back(static_cast<int>(r));
            break;
          }
        }
      }
      if (frontier.empty()) return {};
      children = SingleExpand(d, frontier[rng.UniformInt(static_cast<uint64_t>(frontier.size()))]);
    }
    Prune(children);
    return children;
  }

  // The X-junction interpretations (Figure 5.5) consistent with what is
  // already visited: for each pair of consecutive regions (i, i+1), a
  // semi-transparent layer T over them, region i+3 showing what is under
  // T in region i (A) and region i+2 what is under it in region i+1 (B).
  std::vector<Candidate> XExpand(const Decomposition& d, const XJunction& j) {
    std::vector<Candidate> out;
    for (int i = 0; i < 4; ++i) {
      const int rt1 = j.regions[i], rt2 = j.regions[(i + 1) % 4];
      const int rb = j.regions[(i + 2) % 4], ra = j.regions[(i + 3) % 4];
      if (opaque_only_[rt1] || opaque_only_[rt2]) continue;
      Decomposition c = d;
      // What is under T on each side, and T itself, from visited regions.
      std::optional<Stack> sa, sb;
      int t = -1;
      bool consistent = true;
      auto from_covered = [&](int r, std::optional<Stack>& under) {
        if (!c.Visited(r)) return;
        const Stack& s = c.stacks[r];
        if (s.size() < 2) {
          consistent = false;
          return;
        }
        const int top = s.back();
        if (t >= 0 && t != top) consistent = false;
        t = top;
        Stack rest(s.begin(), s.end() - 1);
        if (under && *under != rest) consistent = false;
        under = rest;
      };
      if (c.Visited(ra)) sa = c.stacks[ra];
      if (c.Visited(rb)) sb = c.stacks[rb];
      from_covered(rt1, sa);
      from_covered(rt2, sb);
      if (!consistent) continue;
      if ((opaque_only_[ra] && sa && sa->size() != 1) || (opaque_only_[rb] && sb && sb->size() != 1)) {
        continue;
      }
      std::vector<int> extended;
      if (!sa) sa = Stack{NewOpaque(c, ra, {})};
      if (!sb) sb = Stack{NewOpaque(c, rb, {})};
      if (t < 0) {
        t = DeriveOver(c, rt1, *sa, rt2, *sb);
        if (t < 0) continue;
      } else if (!c.Visited(rt1) || !c.Visited(rt2)) {
        extended.push_back(t);
      }
      Stack s1 = *sa, s2 = *sb;
      s1.push_back(t);
      s2.push_back(t);
      if (!Drawable(c, s1) || !Drawable(c, s2) || !Drawable(c, *sa) || !Drawable(c, *sb)) continue;
      const std::pair<int, const Stack*> roles[4] = {{ra, &*sa}, {rb, &*sb}, {rt1, &s1}, {rt2, &s2}};
      std::vector<int> added;
      for (const auto& [r, s] : roles) {
        if (!c.Visited(r)) {
          Assign(c, r, *s);
          added.push_back(r);
        }
      }
      Refit(c, extended, added);
      out.push_back(Make(std::move(c)));
    }
    return out;
  }

  std::vector<Candidate> SingleExpand(const Decomposition& d, int r) {
    std::vector<int> bases, transparent;
    for (int q : seg_.neighbours[r]) {
      if (!d.Visited(q)) continue;
      const Stack& s = d.stacks[q];
      if (std::find(bases.begin(), bases.end(), s[0]) == bases.end()) bases.push_back(s[0]);
      for (size_t k = 1; k < s.size(); ++k) {
        if (std::find(transparent.begin(), transparent.end(), s[k]) == transparent.end()) {
          transparent.push_back(s[k]);
        }
      }
    }
    // Keep the enumeration small: the most recent semi-transparent layers.
    std::sort(transparent.begin(), transparent.end(),
              [&](int a, int b) { return d.Position(a) > d.Position(b); });
    if (transparent.size() > 2) transparent.resize(2);
    std::sort(transparent.begin(), transparent.end(),
              [&](int a, int b) { return d.Position(a) < d.Position(b); });
    const bool opaque_only = opaque_only_[r];
    const std::vector<std::vector<int>> subsets =
        opaque_only ? std::vector<std::vector<int>>{{}} : Subsets(transparent);
    std::vector<Candidate> out;
    for (const std::vector<int>& subset : subsets) {
      for (int b : bases) {
        Stack s{b};
        s.insert(s.end(), subset.begin(), subset.end());
        if (!Drawable(d, s)) continue;
        {
          Decomposition c = d;
          Assign(c, r, s);
          Refit(c, subset, {r});
          out.push_back(Make(std::move(c)));
        }
        // A new layer over at most one known semi-transparent one: deeper
        // stacks under a new layer are rare and each costs a nonlinear fit.
        if (!opaque_only && subset.size() <= 1) {
          Decomposition c = d;
          const int t = NewOver(c, r, s);
          Stack st = s;
          if (c.layers[t].opaque) {
            st = {t};
          } else {
            st.push_back(t);
          }
          Assign(c, r, st);
          Refit(c, subset, {r});
          out.push_back(Make(std::move(c)));
        }
      }
      if (subset.size() > 1) continue;
      Decomposition c = d;
      Stack s{NewOpaque(c, r, subset)};
      s.insert(s.end(), subset.begin(), subset.end());
      Assign(c, r, s);
      Refit(c, subset, {r});
      out.push_back(Make(std::move(c)));
    }
    return out;
  }

  // A new opaque layer for region r under the semi-transparent layers
  // `above`, placed just below the lowest of them (or at the bottom).
  int NewOpaque(Decomposition& c, int r, const std::vector<int>& above) {
    const LayerParams l = FitOpaque(seg_.regions[r].samples, c.Layers(above));
    c.layers.push_back(l);
    const int id = static_cast<int>(c.layers.size()) - 1;
    int at = 0;
    if (!above.empty()) {
      at = static_cast<int>(c.order.size());
      for (int t : above) at = std::min(at, c.Position(t));
    }
    c.order.insert(c.order.begin() + at, id);
    return id;
  }

  // A new semi-transparent layer on top of stack `below` in region r (made
  // opaque when its fit leaves no transparency).
  int NewOver(Decomposition& c, int r, const Stack& below) {
    const std::vector<Sample>& samples = seg_.regions[r].samples;
    std::vector<Color> background;
    background.reserve(samples.size());
    const auto stack = c.Layers(below);
    for (const Sample& s : samples) background.push_back(Composite(stack, s.q));
    LayerParams l = FitTransparent(samples, background, o_.lm_iterations);
    if (SolidOver(l, samples)) l.MakeOpaque();
    c.layers.push_back(l);
    const int id = static_cast<int>(c.layers.size()) - 1;
    c.order.push_back(id);
    return id;
  }

  // Eq. 5.6-5.8: the layer over two known backgrounds, or -1.
  int DeriveOver(Decomposition& c, int r1, const Stack& s1, int r2, const Stack& s2) {
    const auto& x1 = seg_.regions[r1].samples;
    const auto& x2 = seg_.regions[r2].samples;
    const auto lower1 = c.Layers(s1), lower2 = c.Layers(s2);
    const PolynomialField& p1 = Poly(r1, std::min<int>(3, s1.size() + 1));
    const PolynomialField& p2 = Poly(r2, std::min<int>(3, s2.size() + 1));
    std::vector<Color> u1, u2, l1, l2, background;
    std::vector<Sample> samples;
    for (const auto* x : {&x1, &x2}) {
      for (const Sample& s : *x) {
        u1.push_back(p1.At(s.q));
        u2.push_back(p2.At(s.q));
        l1.push_back(Composite(lower1, s.q));
        l2.push_back(Composite(lower2, s.q));
        samples.push_back(s);
        background.push_back(x == &x1 ? l1.back() : l2.back());
      }
    }
    LayerParams l;
    if (!DeriveXJunctionLayer(samples, u1, u2, l1, l2, background, &l) || l.opaque) {
      return -1;
    }
    c.layers.push_back(l);
    const int id = static_cast<int>(c.layers.size()) - 1;
    c.order.push_back(id);
    return id;
  }

  void Assign(Decomposition& c, int r, const Stack& s) const {
    if (!c.Visited(r)) ++c.visited;
    c.stacks[r] = s;
    c.error[r] = StackError(c.Layers(s), seg_.regions[r].samples);
  }

  // Layer re-use (5.2.3) keeps a parent's layers as they are. A
  // semi-transparent layer that reaches a new region is refitted on all of
  // its regions: its opacity was guessed from one background, the new
  // region shows it over another, which is what determines it.
  // Only when the new regions show it over a base it was not seen over: over
  // the same base its fit cannot change.
  void Refit(Decomposition& c, const std::vector<int>& extended, const std::vector<int>& added) const {
    std::vector<int> free;
    if (o_.refit_all) {
      for (size_t l = 0; l < c.layers.size(); ++l) free.push_back(static_cast<int>(l));
    } else {
      for (int l : extended) {
        if (c.layers[l].opaque) continue;
        std::vector<int> old_bases, new_bases;
        for (size_t r = 0; r < c.stacks.size(); ++r) {
          const Stack& s = c.stacks[r];
          if (!InStack(s, l)) continue;
          const bool is_new = InStack(added, static_cast<int>(r));
          (is_new ? new_bases : old_bases).push_back(s[0]);
        }
        bool unseen = false;
        for (int b : new_bases) {
          unseen = unseen || std::find(old_bases.begin(), old_bases.end(), b) == old_bases.end();
        }
        if (unseen) free.push_back(l);
      }
    }
    if (free.empty()) return;
    std::vector<const std::vector<Sample>*> samples;
    for (const Region& region : seg_.regions) samples.push_back(&region.samples);
    RefitLayers(c.layers, free, c.stacks, samples, std::max(2, o_.lm_iterations / 2));
    UpdateErrors(c, seg_, /*refit_samples=*/false, free);
  }

  const PolynomialField& Poly(int r, int degree) {
    auto it = poly_.find({r, degree});
    if (it == poly_.end()) {
      it = poly_.emplace(std::make_pair(r, degree),
                         PolynomialField(seg_.regions[r].refit_samples, degree)).first;
    }
    return it->second;
  }

  void Prune(std::vector<Candidate>& children) const {
    if (children.empty()) return;
    double best = children[0].energy;
    for (const auto& c : children) best = std::min(best, c.energy);
    children.erase(std::remove_if(children.begin(), children.end(),
                                  [&](const Candidate& c) {
                                    return c.energy > o_.prune_ratio * best;
                                  }),
                   children.end());
  }

  // Roots (5.2.5): per X-junction its interpretation of lowest fidelity
  // energy; without junctions, the user's opaque regions, or else the
  // region that holds most of the image's edge (the background).
  std::vector<Candidate> Roots() {
    std::vector<Candidate> roots;
    const Decomposition empty = Empty();
    if (o_.use_xjunctions) {
      for (const XJunction& j : seg_.xjunctions) {
        std::vector<Candidate> c = XExpand(empty, j);
        if (c.empty()) continue;
        auto best = std::min_element(c.begin(), c.end(), [&](const auto& a, const auto& b) {
          return Energy(a.payload, seg_, o_).fidelity < Energy(b.payload, seg_, o_).fidelity;
        });
        roots.push_back(std::move(*best));
      }
      std::stable_sort(roots.begin(), roots.end(),
                       [](const auto& a, const auto& b) { return a.energy < b.energy; });
      if (static_cast<int>(roots.size()) > o_.max_roots) roots.resize(o_.max_roots);
    }
    if (roots.empty()) {
      std::vector<int> seeds = o_.opaque_regions;
      if (seeds.empty()) {
        int best = 0;
        for (size_t r = 1; r < seg_.regions.size(); ++r) {
          const Region& a = seg_.regions[r];
          const Region& b = seg_.regions[best];
          if (a.image_border_px > b.image_border_px ||
              (a.image_border_px == b.image_border_px && a.area > b.area)) {
            best = static_cast<int>(r);
          }
        }
        seeds.push_back(best);
      }
      for (int r : seeds) {
        if (static_cast<int>(roots.size()) >= o_.max_roots) break;
        Decomposition c = empty;
        Assign(c, r, {NewOpaque(c, r, {})});
        roots.push_back(Make(std::move(c)));
      }
    }
    return roots;
  }

 private:
  const Segmentation& seg_;
  const SearchOptions& o_;
  std::vector<bool> opaque_only_;
  std::map<std::pair<int, int>, PolynomialField> poly_;
};

// Removes layer `id` (in no stack any more), renumbering the rest.
void RemoveLayer(Decomposition& d, int id) {
  d.layers.erase(d.layers.begin() + id);
  d.order.erase(std::find(d.order.begin(), d.order.end(), id));
  for (int& l : d.order) l -= l > id;
  for (Stack& s : d.stacks) {
    for (int& l : s) l -= l > id;
  }
}

// Greedy merges of two layers of the same kind whose domains touch, each
// kept when the merged layer (refitted on both domains) lowers U. The tree
// search adds one region at a time and re-uses layers without refitting,
// so a shape seen first from two sides can end as two layers of almost the
// same gradient; this is where simplicity gets them back.
void MergeLayers(Decomposition& d, const Segmentation& seg, const SearchOptions& o,
                 bool any_pair = false) {
  std::vector<const std::vector<Sample>*> samples;
  for (const Region& region : seg.regions) samples.push_back(&region.samples);
  // Each trial costs a refit: only the pairs whose merge looks best before
  // refitting (the kept layer's gradient extended over the other's domain)
  // are refitted.
  constexpr size_t kRefitsPerRound = 4;
  struct Trial {
    double unfitted;
    Decomposition c;
    int kept;
  };
  double best = Energy(d, seg, o).total;
  for (bool merged = true; merged;) {
    merged = false;
    const int n = static_cast<int>(d.layers.size());
    // Past the caller's stop the layers stay as they are.
    if (o.should_stop && o.should_stop()) break;
    std::vector<Trial> trials;
    for (int a = 0; a < n; ++a) {
      for (int b = 0; b < n; ++b) {
        if (a == b || d.layers[a].opaque != d.layers[b].opaque) continue;
        bool touch = any_pair;
        for (size_t r = 0; r < d.stacks.size() && !touch; ++r) {
          if (!InStack(d.stacks[r], a)) continue;
          for (int q : seg.neighbours[r]) touch = touch || InStack(d.stacks[q], b);
        }
        if (!touch) continue;
        Decomposition c = d;
        bool drawable = true;
        for (Stack& s : c.stacks) {
          if (!InStack(s, b)) continue;
          std::replace(s.begin(), s.end(), b, a);
          std::sort(s.begin(), s.end(),
                    [&](int x, int y) { return c.Position(x) < c.Position(y); });
          s.erase(std::unique(s.begin(), s.end()), s.end());
          drawable = drawable && Drawable(c, s);
        }
        if (!drawable) continue;
        RemoveLayer(c, b);
        const int kept = a - (a > b);
        UpdateErrors(c, seg, /*refit_samples=*/false, {kept});
        const double unfitted = Energy(c, seg, o).total;
        trials.push_back({unfitted, std::move(c), kept});
      }
    }
    std::stable_sort(trials.begin(), trials.end(),
                     [](const Trial& x, const Trial& y) { return x.unfitted < y.unfitted; });
    for (size_t i = 0; i < trials.size() && i < kRefitsPerRound; ++i) {
      Trial& t = trials[i];
      RefitLayers(t.c.layers, {t.kept}, t.c.stacks, samples, 2 * o.lm_iterations);
      UpdateErrors(t.c, seg, /*refit_samples=*/false, {t.kept});
      const double e = Energy(t.c, seg, o).total;
      if (e < best) {
        best = e;
        d = std::move(t.c);
        merged = true;
        break;
      }
    }
  }
}

// Opaque layers below every semi-transparent one, each kind in its order.
// Every stack stays drawable (a stack is one opaque layer under
// semi-transparent ones), and every opaque layer can then be a base under
// every semi-transparent one, which is what the relabelling below tries.
void OpaqueFirst(Decomposition& d) {
  std::stable_partition(d.order.begin(), d.order.end(),
                        [&](int l) { return d.layers[l].opaque; });
}

// Position in the order of the lowest semi-transparent layer (the order's
// size when there is none): where a new layer goes to stay above every
// opaque layer and below every semi-transparent one.
int FirstSemiTransparent(const Decomposition& d) {
  int at = 0;
  while (at < static_cast<int>(d.order.size()) && d.layers[d.order[at]].opaque) ++at;
  return at;
}

// Drops layers that no stack shows.
void DropUnused(Decomposition& d) {
  for (int l = static_cast<int>(d.layers.size()) - 1; l >= 0; --l) {
    bool used = false;
    for (const Stack& s : d.stacks) used = used || InStack(s, l);
    if (!used) RemoveLayer(d, l);
  }
}

// Every layer's colour and opacity at a region's samples, so that the
// error of many candidate stacks costs arithmetic only (a layer's gradient
// evaluation, its orientation's cosine and sine, is most of StackError).
class SampledLayers {
 public:
  SampledLayers(const Decomposition& d, const std::vector<Sample>& samples)
      : samples_(samples), n_(samples.size()) {
    rgba_.resize(d.layers.size() * n_);
    for (size_t l = 0; l < d.layers.size(); ++l) {
      const LayerParams& layer = d.layers[l];
      const double c = std::cos(layer.theta()), s = std::sin(layer.theta());
      for (size_t i = 0; i < n_; ++i) {
        const double t = c * samples[i].q.x() + s * samples[i].q.y();
        const Color rgb = layer.ColorAt(t);
        rgba_[l * n_ + i] = {rgb[0], rgb[1], rgb[2], layer.AlphaAt(t)};
      }
    }
  }
  // StackError of `stack` (bottom opaque first) at the samples.
  double Error(const Stack& stack) const {
    if (n_ == 0) return 0;
    double e = 0;
    for (size_t i = 0; i < n_; ++i) {
      const auto& bottom = rgba_[stack[0] * n_ + i];
      double r = bottom[0], g = bottom[1], b = bottom[2];
      for (size_t k = 1; k < stack.size(); ++k) {
        const auto& p = rgba_[stack[k] * n_ + i];
        r = p[3] * p[0] + (1 - p[3]) * r;
        g = p[3] * p[1] + (1 - p[3]) * g;
        b = p[3] * p[2] + (1 - p[3]) * b;
      }
      const Color& want = samples_[i].color;
      e += (r - want[0]) * (r - want[0]) + (g - want[1]) * (g - want[1]) +
           (b - want[2]) * (b - want[2]);
    }
    return e / n_;
  }

 private:
  const std::vector<Sample>& samples_;
  size_t n_;
  std::vector<std::array<double, 4>> rgba_;
};

// One sweep of iterated conditional modes over the regions, largest first:
// each region takes the stack of existing layers (an opaque base under at
// most two semi-transparent layers) that lowers U most, counting the layer
// weight saved when a layer loses its last region. The tree search commits
// to a region's layers when it first reaches it, from the few layers it has
// fitted by then (a background seen first through a band, a shape's
// gradient fitted on one piece); once every layer exists, a region often
// fits another better, and the joint refit that follows moves the layers to
// their new domains. Returns whether any region changed.
bool RelabelRegions(Decomposition& d, const Segmentation& seg, const SearchOptions& o,
                    const std::vector<bool>& opaque_only) {
  const int n = static_cast<int>(seg.regions.size());
  double total_area = 0;
  for (const Region& r : seg.regions) total_area += r.area;
  std::vector<int> bases, semis;
  for (int l : d.order) (d.layers[l].opaque ? bases : semis).push_back(l);
  std::vector<int> uses(d.layers.size(), 0);
  for (const Stack& s : d.stacks) {
    for (int l : s) ++uses[l];
  }
  std::vector<int> regions(n);
  for (int r = 0; r < n; ++r) regions[r] = r;
  std::stable_sort(regions.begin(), regions.end(),
                   [&](int a, int b) { return seg.regions[a].area > seg.regions[b].area; });
  const double fidelity_per_error = (1 - o.lambda) * o.fidelity_scale / total_area;
  const double simplicity_per_weight = o.lambda / std::max(1, d.visited);
  bool changed = false;
  for (int r : regions) {
    if (!d.Visited(r)) continue;
    const Region& region = seg.regions[r];
    const Stack& current = d.stacks[r];
    // U saved by leaving the current stack: layers it alone shows.
    double freed = 0;
    for (int l : current) {
      if (uses[l] == 1) freed += d.layers[l].opaque ? o.beta : 1.0;
    }
    double best_delta = -1e-9;
    Stack best;
    const SampledLayers sampled(d, region.samples);
    auto consider = [&](const Stack& s) {
      if (s == current) return;
      double weight = freed;
      for (int l : s) {
        if (uses[l] == 1 && InStack(current, l)) weight -= d.layers[l].opaque ? o.beta : 1.0;
      }
      const double error = sampled.Error(s);
      const double delta = fidelity_per_error * region.area * (error - d.error[r]) -
                           simplicity_per_weight * weight;
      if (delta < best_delta) {
        best_delta = delta;
        best = s;
      }
    };
    for (int b : bases) {
      consider({b});
      if (opaque_only[r]) continue;
      for (size_t i = 0; i < semis.size(); ++i) {
        consider({b, semis[i]});
        for (size_t j = i + 1; j < semis.size(); ++j) consider({b, semis[i], semis[j]});
      }
    }
    // A layer of its own, under the semi-transparent layers it has or
    // alone: the search may have left no layer that fits it (the merges
    // that follow join new layers that turn out to be one).
    for (bool keep_above : {true, false}) {
      if (current.empty() || (!keep_above && current.size() == 1)) continue;
      const Stack above = keep_above ? Stack(current.begin() + 1, current.end()) : Stack{};
      LayerParams fresh = FitOpaque(region.samples, d.Layers(above));
      std::vector<const LayerParams*> stack = d.Layers(above);
      stack.insert(stack.begin(), &fresh);
      // Weight freed: the layers of the current stack this region alone
      // shows and the new stack leaves out.
      double released = 0;
      for (int l : current) {
        if (uses[l] == 1 && !InStack(above, l)) released += d.layers[l].opaque ? o.beta : 1.0;
      }
      const double delta =
          fidelity_per_error * region.area * (StackError(stack, region.samples) - d.error[r]) -
          simplicity_per_weight * (released - o.beta);
      if (delta < best_delta) {
        best_delta = delta;
        const int id = static_cast<int>(d.layers.size());
        d.layers.push_back(fresh);
        d.order.insert(d.order.begin() + FirstSemiTransparent(d), id);
        bases.push_back(id);
        uses.push_back(0);
        best = Stack{id};
        best.insert(best.end(), above.begin(), above.end());
      }
    }
    if (best.empty()) continue;
    for (int l : current) --uses[l];
    for (int l : best) ++uses[l];
    d.stacks[r] = best;
    d.error[r] = StackError(d.Layers(best), region.samples);
    changed = true;
  }
  return changed;
}

// The region's best stack of existing layers without layer `without`, and
// its error; false when there is none (an opaque-only region whose every
// base is `without`).
bool BestStackWithout(const Decomposition& d, const Region& region, bool opaque_only, int without,
                      Stack* best, double* best_error) {
  std::vector<int> bases, semis;
  for (int l : d.order) {
    if (l != without) (d.layers[l].opaque ? bases : semis).push_back(l);
  }
  *best_error = std::numeric_limits<double>::infinity();
  const SampledLayers sampled(d, region.samples);
  auto consider = [&](const Stack& s) {
    const double e = sampled.Error(s);
    if (e < *best_error) {
      *best_error = e;
      *best = s;
    }
  };
  for (int b : bases) {
    consider({b});
    if (opaque_only) continue;
    for (size_t i = 0; i < semis.size(); ++i) {
      consider({b, semis[i]});
      for (size_t j = i + 1; j < semis.size(); ++j) consider({b, semis[i], semis[j]});
    }
  }
  return !bases.empty();
}

// Deletes each layer whose regions are together better off with other
// layers, counting the weight the deletion saves: the move that relabelling
// one region at a time cannot make, since a layer's weight is saved only
// when its last region leaves. Returns whether any layer went.
bool DeleteLayers(Decomposition& d, const Segmentation& seg, const SearchOptions& o,
                  const std::vector<bool>& opaque_only) {
  double total_area = 0;
  for (const Region& r : seg.regions) total_area += r.area;
  const double fidelity_per_error = (1 - o.lambda) * o.fidelity_scale / total_area;
  const double simplicity_per_weight = o.lambda / std::max(1, d.visited);
  bool changed = false;
  for (int x = static_cast<int>(d.layers.size()) - 1; x >= 0; --x) {
    double delta = -simplicity_per_weight * (d.layers[x].opaque ? o.beta : 1.0);
    std::vector<std::pair<int, Stack>> moves;
    bool possible = true;
    for (size_t r = 0; r < d.stacks.size() && possible; ++r) {
      if (!InStack(d.stacks[r], x)) continue;
      Stack s;
      double e = 0;
      possible = BestStackWithout(d, seg.regions[r], opaque_only[r], x, &s, &e);
      delta += fidelity_per_error * seg.regions[r].area * (e - d.error[r]);
      moves.emplace_back(static_cast<int>(r), std::move(s));
    }
    if (!possible || !(delta < 0)) continue;
    for (auto& [r, s] : moves) {
      d.stacks[r] = std::move(s);
      d.error[r] = StackError(d.Layers(d.stacks[r]), seg.regions[r].samples);
    }
    RemoveLayer(d, x);
    changed = true;
  }
  return changed;
}

// U as if the layers no stack shows were dropped.
double EnergyOfUsed(const Decomposition& d, const Segmentation& seg, const SearchOptions& o) {
  std::vector<bool> used(d.layers.size(), false);
  for (const Stack& s : d.stacks) {
    for (int l : s) used[l] = true;
  }
  double unused = 0;
  for (size_t l = 0; l < d.layers.size(); ++l) {
    if (!used[l]) unused += d.layers[l].opaque ? o.beta : 1.0;
  }
  return Energy(d, seg, o).total - o.lambda * unused / std::max(1, d.visited);
}

// Grows a new opaque layer from one region over its neighbours: the layer
// is fitted on the region (under its semi-transparent layers or alone),
// then every region next to the layer's domain takes it as its base (with
// the semi-transparent layers it has, or those and one more, or none) where
// that lowers U, until none does. A shape that the tree search explained
// in pieces (a piece over the background, a piece by a layer of its own)
// comes back whole, which no single region's relabelling can do: each step
// alone adds a layer. Keeps the first growth that lowers U; returns whether
// one did.
bool GrowLayers(Decomposition& d, const Segmentation& seg, const SearchOptions& o,
                const std::vector<bool>& opaque_only) {
  const double start = Energy(d, seg, o).total;
  std::vector<int> semis;
  for (int l : d.order) {
    if (!d.layers[l].opaque) semis.push_back(l);
  }
  for (size_t r = 0; r < d.stacks.size(); ++r) {
    if (!d.Visited(r)) continue;
    for (bool keep_above : {true, false}) {
      const Stack& current = d.stacks[r];
      if (!keep_above && current.size() == 1) continue;
      const Stack above = keep_above ? Stack(current.begin() + 1, current.end()) : Stack{};
      Decomposition c = d;
      const int id = static_cast<int>(c.layers.size());
      c.layers.push_back(FitOpaque(seg.regions[r].samples, c.Layers(above)));
      c.order.insert(c.order.begin() + FirstSemiTransparent(c), id);
      Stack s{id};
      s.insert(s.end(), above.begin(), above.end());
      c.stacks[r] = s;
      c.error[r] = StackError(c.Layers(s), seg.regions[r].samples);
      double energy = Energy(c, seg, o).total;
      std::vector<bool> in_domain(c.stacks.size(), false);
      in_domain[r] = true;
      for (bool grew = true; grew;) {
        grew = false;
        for (size_t q = 0; q < c.stacks.size(); ++q) {
          if (in_domain[q] || !c.Visited(q)) continue;
          bool next = false;
          for (int p : seg.neighbours[q]) next = next || in_domain[p];
          if (!next) continue;
          const Stack old = c.stacks[q];
          const double old_error = c.error[q];
          std::vector<Stack> options = {{id}};
          if (!opaque_only[q]) {
            Stack kept{id};
            kept.insert(kept.end(), old.begin() + 1, old.end());
            options.push_back(kept);
            for (int t : semis) {
              if (InStack(kept, t)) continue;
              Stack more = kept;
              more.push_back(t);
              std::sort(more.begin() + 1, more.end(),
                        [&](int a, int b) { return c.Position(a) < c.Position(b); });
              options.push_back(more);
            }
          }
          double best = energy;
          Stack chosen;
          for (const Stack& option : options) {
            if (option == old || !Drawable(c, option)) continue;
            c.stacks[q] = option;
            c.error[q] = StackError(c.Layers(option), seg.regions[q].samples);
            // Layers this region alone showed are gone with its old stack.
            const double e = EnergyOfUsed(c, seg, o);
            if (e < best) {
              best = e;
              chosen = option;
            }
          }
          c.stacks[q] = chosen.empty() ? old : chosen;
          c.error[q] = chosen.empty() ? old_error
                                      : StackError(c.Layers(chosen), seg.regions[q].samples);
          if (chosen.empty()) continue;
          energy = best;
          in_domain[q] = true;
          grew = true;
        }
      }
      DropUnused(c);
      if (Energy(c, seg, o).total < start - 1e-12) {
        d = std::move(c);
        return true;
      }
    }
  }
  return false;
}

// Re-expresses an opaque layer as an existing semi-transparent layer over
// the base of a neighbouring region, that layer refitted over both
// domains. A semi-transparent layer of constant opacity over a linear
// gradient is itself a linear gradient, so where the tree search first met
// such a layer over one base it could explain those regions by an opaque
// layer of their own; seen together with the layer's other regions (over
// other bases), the semi-transparent reading is the one that explains both
// with one layer fewer. (Re-expressing an opaque layer as a new
// semi-transparent layer over one base alone would be ambiguous, since any
// colour is some layer over any base, and only cheaper by beta.) Keeps the
// best re-expression if it lowers U; returns whether it did.
bool ReexpressOpaque(Decomposition& d, const Segmentation& seg, const SearchOptions& o,
                     const std::vector<bool>& opaque_only) {
  std::vector<const std::vector<Sample>*> samples;
  for (const Region& region : seg.regions) samples.push_back(&region.samples);
  double best_energy = Energy(d, seg, o).total;
  std::optional<Decomposition> best;
  constexpr size_t kRefits = 8;
  constexpr size_t kTrialSamples = 32;
  struct Trial {
    double unfitted;
    Decomposition c;
    int layer;  // t, renumbered
  };
  std::vector<Trial> trials;
  for (size_t x = 0; x < d.layers.size(); ++x) {
    if (!d.layers[x].opaque) continue;
    std::vector<int> domain;
    bool allowed = true;
    for (size_t r = 0; r < d.stacks.size(); ++r) {
      if (d.stacks[r].empty() || d.stacks[r][0] != static_cast<int>(x)) continue;
      allowed = allowed && !opaque_only[r];
      domain.push_back(static_cast<int>(r));
    }
    if (!allowed || domain.empty()) continue;
    std::vector<int> bases;
    for (int r : domain) {
      for (int q : seg.neighbours[r]) {
        if (!d.Visited(q)) continue;
        const int b = d.stacks[q][0];
        if (b != static_cast<int>(x) && !InStack(bases, b)) bases.push_back(b);
      }
    }
    // A new semi-transparent layer over b in x's domain and over the base
    // of one neighbouring region q on the other side of a boundary: seen
    // over two bases, its opacity is determined (what an X-junction shows
    // the tree search). q keeps only its base under the new layer.
    std::vector<int> alone;
    for (int r : domain) {
      if (d.stacks[r].size() == 1) alone.push_back(r);
    }
    std::vector<int> others;
    for (int r : alone) {
      for (int q : seg.neighbours[r]) {
        if (d.Visited(q) && d.stacks[q][0] != static_cast<int>(x) && !opaque_only[q] &&
            !InStack(others, q)) {
          others.push_back(q);
        }
      }
    }
    for (int b : alone.empty() ? std::vector<int>{} : bases) {
      for (int q : others) {
        if (d.stacks[q][0] == b) continue;
        std::vector<Sample> fit_samples;
        std::vector<Color> background;
        // A few dozen pixels per region determine the nine parameters; the
        // trials that look best are refitted on all of them.
        auto add = [&](int r, int base) {
          const std::vector<const LayerParams*> under = {&d.layers[base]};
          const std::vector<Sample>& all = seg.regions[r].samples;
          const size_t stride = std::max<size_t>(1, all.size() / kTrialSamples);
          for (size_t k = 0; k < all.size(); k += stride) {
            fit_samples.push_back(all[k]);
            background.push_back(Composite(under, all[k].q));
          }
        };
        for (int r : alone) add(r, b);
        add(q, d.stacks[q][0]);
        const LayerParams fit = FitTransparent(fit_samples, background, o.lm_iterations);
        if (SolidOver(fit, fit_samples)) continue;
        Decomposition c = d;
        const int id = static_cast<int>(c.layers.size());
        c.layers.push_back(fit);
        c.order.insert(c.order.begin() + FirstSemiTransparent(c), id);
        for (int r : domain) {
          Stack st{b, id};
          st.insert(st.end(), c.stacks[r].begin() + 1, c.stacks[r].end());
          c.stacks[r] = st;
        }
        c.stacks[q] = {c.stacks[q][0], id};
        UpdateErrors(c, seg, /*refit_samples=*/false);
        RemoveLayer(c, static_cast<int>(x));
        DropUnused(c);
        const double unfitted = Energy(c, seg, o).total;
        const int renumbered = static_cast<int>(c.layers.size()) - 1;  // the new layer is last
        trials.push_back({unfitted, std::move(c), renumbered});
      }
    }
    for (int b : bases) {
      for (size_t t = 0; t < d.layers.size(); ++t) {
        if (d.layers[t].opaque) continue;
        const int tl = static_cast<int>(t);
        // Where t goes in the global order: where it is, or just below or
        // just above the semi-transparent layers it joins in x's domain
        // (a layer met in pieces may sit on the wrong side of them).
        int low = static_cast<int>(d.order.size()), high = -1;
        for (int r : domain) {
          for (size_t k = 1; k < d.stacks[r].size(); ++k) {
            low = std::min(low, d.Position(d.stacks[r][k]));
            high = std::max(high, d.Position(d.stacks[r][k]));
          }
        }
        std::vector<int> placements = {-1};
        if (high >= 0) placements = {-1, low, high + 1};
        for (int at : placements) {
          Decomposition c = d;
          if (at >= 0) {
            const int from = c.Position(tl);
            if (from == at || from + 1 == at) continue;
            c.order.erase(c.order.begin() + from);
            c.order.insert(c.order.begin() + (at > from ? at - 1 : at), tl);
          }
          bool drawable = true;
          for (size_t r = 0; r < c.stacks.size() && drawable; ++r) {
            Stack& st = c.stacks[r];
            const bool in_domain = InStack(domain, static_cast<int>(r));
            if (!in_domain && !InStack(st, tl)) continue;
            if (in_domain) {
              st[0] = b;
              if (!InStack(st, tl)) st.push_back(tl);
            }
            std::sort(st.begin() + 1, st.end(),
                      [&](int p, int q) { return c.Position(p) < c.Position(q); });
            drawable = Drawable(c, st);
          }
          if (!drawable) continue;
          UpdateErrors(c, seg, /*refit_samples=*/false);
          RemoveLayer(c, static_cast<int>(x));
          const double unfitted = Energy(c, seg, o).total;
          trials.push_back({unfitted, std::move(c), tl - (tl > static_cast<int>(x))});
        }
      }
    }
  }
  // A refit per trial would dominate the polish: only the trials that look
  // best with t as it is are refitted.
  std::stable_sort(trials.begin(), trials.end(),
                   [](const Trial& a, const Trial& b) { return a.unfitted < b.unfitted; });
  for (size_t i = 0; i < trials.size() && i < kRefits; ++i) {
    Trial& t = trials[i];
    RefitLayers(t.c.layers, {t.layer}, t.c.stacks, samples, o.lm_iterations);
    UpdateErrors(t.c, seg, /*refit_samples=*/false, {t.layer});
    const double e = Energy(t.c, seg, o).total;
    if (e < best_energy) {
      best_energy = e;
      best = std::move(t.c);
    }
  }
  if (!best) return false;
  d = std::move(*best);
  return true;
}

// Local search from the tree search's best leaf: relabel the regions,
// delete and re-express layers, refit every layer jointly on its new
// domain, drop what no region uses, merge layers; while U falls.
void PolishDecomposition(Decomposition& d, const Segmentation& seg, const SearchOptions& o,
                         const std::vector<bool>& opaque_only) {
  std::vector<const std::vector<Sample>*> samples;
  for (const Region& region : seg.regions) samples.push_back(&region.samples);
  OpaqueFirst(d);
  double energy = Energy(d, seg, o).total;
  for (int round = 0; round < 8; ++round) {
    if (o.should_stop && o.should_stop()) break;
    Decomposition c = d;
    bool moved = RelabelRegions(c, seg, o, opaque_only);
    DropUnused(c);
    moved = DeleteLayers(c, seg, o, opaque_only) || moved;
    DropUnused(c);
    OpaqueFirst(c);
    moved = ReexpressOpaque(c, seg, o, opaque_only) || moved;
    OpaqueFirst(c);
    moved = GrowLayers(c, seg, o, opaque_only) || moved;
    if (!moved) break;
    std::vector<int> all(c.layers.size());
    for (size_t l = 0; l < all.size(); ++l) all[l] = static_cast<int>(l);
    RefitLayers(c.layers, all, c.stacks, samples, o.lm_iterations);
    UpdateErrors(c, seg, /*refit_samples=*/false);
    MergeLayers(c, seg, o, /*any_pair=*/true);
    OpaqueFirst(c);
    const double e = Energy(c, seg, o).total;
    if (!(e < energy)) break;
    energy = e;
    d = std::move(c);
  }
}

}  // namespace

Status SearchOptions::Check() const {
  std::ostringstream err;
  if (!(lambda >= 0 && lambda <= 1)) {
    err << "SearchOptions.lambda = " << lambda << " must be in [0, 1]";
  } else if (!(fidelity_scale > 0)) {
    err << "SearchOptions.fidelity_scale = " << fidelity_scale << " must be > 0";
  } else if (!(beta >= 1 && beta <= 10)) {
    err << "SearchOptions.beta = " << beta << " must be in [1, 10]";
  } else if (k_best < 1) {
    err << "SearchOptions.k_best = " << k_best << " must be >= 1";
  } else if (!(selection_temperature > 0)) {
    err << "SearchOptions.selection_temperature = " << selection_temperature << " must be > 0";
  } else if (!(leaves_per_region > 0)) {
    err << "SearchOptions.leaves_per_region = " << leaves_per_region << " must be > 0";
  } else if (!(prune_ratio > 1)) {
    err << "SearchOptions.prune_ratio = " << prune_ratio << " must be > 1";
  } else if (max_roots < 1) {
    err << "SearchOptions.max_roots = " << max_roots << " must be >= 1";
  } else if (lm_iterations < 1) {
    err << "SearchOptions.lm_iterations = " << lm_iterations << " must be >= 1";
  } else {
    return Status::Ok();
  }
  return InvalidArgument(err.str());
}

EnergyTerms Energy(const Decomposition& d, const Segmentation& seg, const SearchOptions& o) {
  double area = 0, error = 0;
  for (size_t r = 0; r < d.stacks.size(); ++r) {
    if (!d.Visited(r)) continue;
    area += seg.regions[r].area;
    error += seg.regions[r].area * d.error[r];
  }
  double weights = 0;
  for (const LayerParams& l : d.layers) weights += l.opaque ? o.beta : 1.0;
  EnergyTerms t;
  t.fidelity = area > 0 ? o.fidelity_scale * error / area : 0;
  t.simplicity = d.visited > 0 ? weights / d.visited : 0;
  t.total = (1 - o.lambda) * t.fidelity + o.lambda * t.simplicity;
  return t;
}

StatusOr<SearchResult> SearchLayers(const Segmentation& seg, const SearchOptions& options,
                                    ParallelExecutor& executor) {
  PARSIMONY_RETURN_IF_ERROR(options.Check());
  const auto start = std::chrono::steady_clock::now();
  const int n = static_cast<int>(seg.regions.size());
  for (int r : options.opaque_regions) CHECK(r >= 0 && r < n);
  std::vector<Candidate> roots = Searcher(seg, options).Roots();
  CHECK(!roots.empty());
  const int num_roots = static_cast<int>(roots.size());
  std::vector<Search::Result> results(num_roots);

  executor.ParallelFor(num_roots, [&](int i) {
    Searcher searcher(seg, options);
    TreeSearchOptions t;
    t.k_best = options.k_best;
    t.temperature = options.selection_temperature;
    t.max_leaves = std::max<int64_t>(
        1, static_cast<int64_t>(std::ceil(options.leaves_per_region * n / num_roots)));
    // The leaf budget alone does not bound the work where siblings are
    // nearly equal (small regions) and the tree grows wide. 10 per region:
    // with the polish after it, 30 gave the same layers on the generated
    // cliparts and the same SSIM on the emoji, at up to twice the time.
    t.max_expansions = int64_t{10} * n / num_roots + 100;
    t.seed = SplitMix64(options.seed ^ SplitMix64(0x434c4950ULL + i));  // "CLIP"
    t.should_stop = options.should_stop;
    Search search(t);
    results[i] = search.Run({roots[i]}, [&](const Decomposition& d, Rng& rng) {
      return searcher.Expand(d, rng);
    });
  });

  SearchResult out;
  out.roots = num_roots;
  int best = -1;
  for (int i = 0; i < num_roots; ++i) {
    for (const auto& [leaves, energy] : results[i].improvements) {
      const double best_so_far = out.trace.empty() ? energy : std::min(out.trace.back().second, energy);
      out.trace.emplace_back(out.leaves + leaves, best_so_far);
    }
    out.nodes += results[i].nodes;
    out.leaves += results[i].leaves;
    out.expansions += results[i].expansions;
    if (results[i].found && (best < 0 || results[i].best_energy < results[best].best_energy)) {
      best = i;
    }
  }
  if (best < 0) return Internal("the clipart search reached no complete decomposition");
  out.trace.emplace_back(out.leaves, results[best].best_energy);
  out.found = true;
  out.summary = results[best].summary;
  Decomposition d = results[best].best;
  auto seconds_since = [](std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
  };
  out.tree_seconds = seconds_since(start);
  auto t = std::chrono::steady_clock::now();
  MergeLayers(d, seg, options);
  {
    std::vector<bool> opaque_only(n, false);
    for (int r : options.opaque_regions) opaque_only[r] = true;
    PolishDecomposition(d, seg, options, opaque_only);
  }
  out.merge_seconds = seconds_since(t);
  t = std::chrono::steady_clock::now();

  // Final joint refit of every layer on the denser samples, then layers
  // whose opacity reached 1 become opaque (5.1: above 0.999).
  std::vector<const std::vector<Sample>*> samples;
  for (const Region& region : seg.regions) samples.push_back(&region.refit_samples);
  std::vector<int> all;
  for (size_t l = 0; l < d.layers.size(); ++l) all.push_back(static_cast<int>(l));
  RefitLayers(d.layers, all, d.stacks, samples, 30);
  for (size_t l = 0; l < d.layers.size(); ++l) {
    LayerParams& layer = d.layers[l];
    if (layer.opaque) continue;
    bool solid = true;
    for (size_t r = 0; r < d.stacks.size() && solid; ++r) {
      solid = !InStack(d.stacks[r], static_cast<int>(l)) ||
              SolidOver(layer, seg.regions[r].refit_samples);
    }
    if (!solid) continue;
    layer.MakeOpaque();
    for (Stack& s : d.stacks) {
      auto it = std::find(s.begin(), s.end(), static_cast<int>(l));
      if (it != s.end()) s.erase(s.begin(), it);
    }
  }
  // Drop layers no stack shows any more.
  for (int l = static_cast<int>(d.layers.size()) - 1; l >= 0; --l) {
    bool used = false;
    for (const Stack& s : d.stacks) used = used || InStack(s, l);
    if (!used) RemoveLayer(d, l);
  }
  UpdateErrors(d, seg, /*refit_samples=*/true);
  out.best = std::move(d);
  out.refit_seconds = seconds_since(t);
  out.terms = Energy(out.best, seg, options);
  out.summary.best_energy = out.terms.total;
  out.summary.proposals = out.expansions;
  out.summary.wall_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

}  // namespace parsimony::models::clipart
