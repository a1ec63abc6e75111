#include "models/clipart/polish.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <optional>

namespace parsimony::models::clipart {
namespace {

using Stack = std::vector<int>;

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

// Adds `layer` above every opaque layer and below every semi-transparent
// one (either kind keeps the opaque-first order); returns its index.
int AddLayer(Decomposition& d, const LayerParams& layer) {
  const int id = static_cast<int>(d.layers.size());
  d.layers.push_back(layer);
  d.order.insert(d.order.begin() + FirstSemiTransparent(d), id);
  return id;
}

// The per-unit prices of eq. 5.2 on a complete decomposition: U changes by
// fidelity_per_error * area * (change of a region's mean error) and by
// simplicity_per_weight * (change of the layer weights).
struct UnitCosts {
  double fidelity_per_error, simplicity_per_weight;
};
UnitCosts Costs(const Decomposition& d, const Segmentation& seg, const SearchOptions& o) {
  double total_area = 0;
  for (const Region& r : seg.regions) total_area += r.area;
  return {(1 - o.lambda) * o.fidelity_scale / total_area, o.lambda / std::max(1, d.visited)};
}

// How many regions show each layer.
std::vector<int> LayerUses(const Decomposition& d) {
  std::vector<int> uses(d.layers.size(), 0);
  for (const Stack& s : d.stacks) {
    for (int l : s) ++uses[l];
  }
  return uses;
}

// Calls `f` on every stack of one of `bases` under at most two of `semis`
// (in their order), or the bases alone when `opaque_only`.
template <typename F>
void ForEachStack(const std::vector<int>& bases, const std::vector<int>& semis, bool opaque_only,
                  F&& f) {
  for (int b : bases) {
    f(Stack{b});
    if (opaque_only) continue;
    for (size_t i = 0; i < semis.size(); ++i) {
      f(Stack{b, semis[i]});
      for (size_t j = i + 1; j < semis.size(); ++j) f(Stack{b, semis[i], semis[j]});
    }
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
  // StackError of `stack` (bottom opaque first) at the samples, or infinity
  // as soon as it is sure to exceed `limit`: the squared errors only add
  // up, and most of the stacks a region could take are far off, so their
  // first samples say enough.
  double Error(const Stack& stack,
               double limit = std::numeric_limits<double>::infinity()) const {
    if (n_ == 0) return 0;
    // The margin keeps rounding from rejecting a stack the full sum keeps.
    const double stop = limit * n_ * (1 + 1e-9);
    double e = 0;
    for (size_t i = 0; i < n_; ++i) {
      if (e > stop) return std::numeric_limits<double>::infinity();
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
                    const std::vector<bool>& opaque_only,
                    const std::vector<bool>* only = nullptr) {
  const int n = static_cast<int>(seg.regions.size());
  std::vector<int> bases, semis;
  for (int l : d.order) (d.layers[l].opaque ? bases : semis).push_back(l);
  std::vector<int> uses = LayerUses(d);
  std::vector<int> regions(n);
  for (int r = 0; r < n; ++r) regions[r] = r;
  std::stable_sort(regions.begin(), regions.end(),
                   [&](int a, int b) { return seg.regions[a].area > seg.regions[b].area; });
  const auto [fidelity_per_error, simplicity_per_weight] = Costs(d, seg, o);
  bool changed = false;
  for (int r : regions) {
    if (!d.Visited(r) || (only && !(*only)[r])) continue;
    const Region& region = seg.regions[r];
    const Stack& current = d.stacks[r];
    // U saved by leaving the current stack: layers it alone shows.
    double freed = 0;
    for (int l : current) {
      if (uses[l] == 1) freed += LayerWeight(d.layers[l], o);
    }
    double best_delta = -1e-9;
    Stack best;
    const SampledLayers sampled(d, region.samples);
    auto consider = [&](const Stack& s) {
      if (s == current) return;
      double weight = freed;
      for (int l : s) {
        if (uses[l] == 1 && InStack(current, l)) weight -= LayerWeight(d.layers[l], o);
      }
      // The error above which s cannot beat the best stack so far.
      const double scale = fidelity_per_error * region.area;
      const double limit = scale > 0
                               ? d.error[r] + (best_delta + simplicity_per_weight * weight) / scale
                               : std::numeric_limits<double>::infinity();
      const double error = sampled.Error(s, limit);
      if (!std::isfinite(error)) return;
      const double delta = scale * (error - d.error[r]) - simplicity_per_weight * weight;
      if (delta < best_delta) {
        best_delta = delta;
        best = s;
      }
    };
    ForEachStack(bases, semis, opaque_only[r], consider);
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
        if (uses[l] == 1 && !InStack(above, l)) released += LayerWeight(d.layers[l], o);
      }
      const double delta =
          fidelity_per_error * region.area * (StackError(stack, region.samples) - d.error[r]) -
          simplicity_per_weight * (released - o.beta);
      if (delta < best_delta) {
        best_delta = delta;
        const int id = AddLayer(d, fresh);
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
    const double e = sampled.Error(s, *best_error);
    if (e < *best_error) {
      *best_error = e;
      *best = s;
    }
  };
  ForEachStack(bases, semis, opaque_only, consider);
  return !bases.empty();
}

// Deletes each layer whose regions are together better off with other
// layers, counting the weight the deletion saves: the move that relabelling
// one region at a time cannot make, since a layer's weight is saved only
// when its last region leaves. Returns whether any layer went.
bool DeleteLayers(Decomposition& d, const Segmentation& seg, const SearchOptions& o,
                  const std::vector<bool>& opaque_only,
                  const std::vector<bool>* candidates = nullptr) {
  const auto [fidelity_per_error, simplicity_per_weight] = Costs(d, seg, o);
  bool changed = false;
  for (int x = static_cast<int>(d.layers.size()) - 1; x >= 0; --x) {
    if (candidates && !(*candidates)[x]) continue;
    double delta = -simplicity_per_weight * LayerWeight(d.layers[x], o);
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
    if (!used[l]) unused += LayerWeight(d.layers[l], o);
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
      const int id = AddLayer(c, FitOpaque(seg.regions[r].samples, c.Layers(above)));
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
              SortAbove(c, more);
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

// Whether one colour c at one opacity a over the two backgrounds could
// explain both sides' mean colours (I = a c + (1 - a) B on each side, so
// their difference is (1 - a) times the backgrounds'): the test on region
// means that keeps the nonlinear fit for the pairs where a layer can exist.
// Samples [0, split) lie on one side, the rest on the other.
bool OneLayerOverBoth(const std::vector<Sample>& samples, const std::vector<Color>& background,
                      size_t split) {
  if (split == 0 || split >= samples.size()) return false;
  Color image[2] = {Color::Zero(), Color::Zero()}, under[2] = {Color::Zero(), Color::Zero()};
  for (size_t i = 0; i < samples.size(); ++i) {
    image[i >= split] += samples[i].color;
    under[i >= split] += background[i];
  }
  const double n[2] = {static_cast<double>(split), static_cast<double>(samples.size() - split)};
  for (int k = 0; k < 2; ++k) {
    image[k] /= n[k];
    under[k] /= n[k];
  }
  const Color d = under[0] - under[1], e = image[0] - image[1];
  // Nearly equal backgrounds leave the opacity undetermined.
  if (d.squaredNorm() < 1e-4) return false;
  const double transmission = e.dot(d) / d.squaredNorm();
  // Gradients make the means approximate: a loose bound (20 levels), which
  // on the generated cliparts kept every re-expression the polish made.
  constexpr double kResidual = 0.08;
  if (!(transmission > 0.02 && transmission < 0.98)) return false;
  if ((e - transmission * d).norm() > kResidual) return false;
  const Color colour = (image[0] - transmission * under[0]) / (1 - transmission);
  return colour.minCoeff() > -0.1 && colour.maxCoeff() < 1.1;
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
  const std::vector<const std::vector<Sample>*> samples =
      SamplesOf(seg, /*refit_samples=*/false).samples;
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
  // Pixels under each opaque layer, to rank the neighbouring bases.
  std::vector<int64_t> area(d.layers.size(), 0);
  for (size_t r = 0; r < d.stacks.size(); ++r) {
    if (d.Visited(r)) area[d.stacks[r][0]] += seg.regions[r].area;
  }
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
    // q's base: its own, or (where q is a layer of its own, the tree having
    // read the new layer's piece over q as opaque) that of a neighbour.
    auto bases_of = [&](int q) {
      std::vector<int> out = {d.stacks[q][0]};
      if (d.stacks[q].size() != 1) return out;
      for (int n : seg.neighbours[q]) {
        if (!d.Visited(n) || InStack(domain, n)) continue;
        const int nb = d.stacks[n][0];
        if (nb != static_cast<int>(x) && !InStack(out, nb)) out.push_back(nb);
      }
      // Each is a nonlinear fit: the bases of the two largest neighbours.
      std::sort(out.begin() + 1, out.end(), [&](int p, int q) { return area[p] > area[q]; });
      if (out.size() > 3) out.resize(3);
      return out;
    };
    for (int b : alone.empty() ? std::vector<int>{} : bases) {
      for (int q : others) {
        for (int qb : bases_of(q)) {
          if (qb == b) continue;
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
          const size_t on_x = fit_samples.size();
          add(q, qb);
          if (!OneLayerOverBoth(fit_samples, background, on_x)) continue;
          const LayerParams fit = FitTransparent(fit_samples, background, o.lm_iterations);
          if (SolidOver(fit, fit_samples)) continue;
          Decomposition c = d;
          const int id = AddLayer(c, fit);
          for (int r : domain) {
            Stack st{b, id};
            st.insert(st.end(), c.stacks[r].begin() + 1, c.stacks[r].end());
            c.stacks[r] = st;
          }
          c.stacks[q] = {qb, id};
          // Every region that changed (x's domain and q) now shows the new layer.
          UpdateErrors(c, seg, /*refit_samples=*/false, {id});
          RemoveLayer(c, static_cast<int>(x));
          DropUnused(c);
          const double unfitted = Energy(c, seg, o).total;
          const int renumbered = static_cast<int>(c.layers.size()) - 1;  // the new layer is last
          trials.push_back({unfitted, std::move(c), renumbered});
        }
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
            SortAbove(c, st);
            drawable = Drawable(c, st);
          }
          if (!drawable) continue;
          // The regions that changed are those that now show t.
          UpdateErrors(c, seg, /*refit_samples=*/false, {tl});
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

// Moves a semi-transparent layer to the other side of another that no
// region shows with it, which changes no composite, then relabels and
// deletes. Two overlapping semi-transparent layers that the tree search met
// in the wrong order can show their overlap only as a third layer (the
// overlap's colour is another semi-transparent colour) until they are
// swapped; relabelling alone never swaps them, since the swap gains nothing
// until the overlap's regions move. Keeps the best trial if it lowers U;
// returns whether one did.
bool ReorderSemiTransparent(Decomposition& d, const Segmentation& seg, const SearchOptions& o,
                            const std::vector<bool>& opaque_only) {
  const int n = static_cast<int>(d.layers.size());
  std::vector<std::vector<bool>> together(n, std::vector<bool>(n, false));
  std::vector<std::vector<bool>> touch(n, std::vector<bool>(n, false));
  for (size_t r = 0; r < d.stacks.size(); ++r) {
    for (int a : d.stacks[r]) {
      for (int b : d.stacks[r]) together[a][b] = true;
      for (int q : seg.neighbours[r]) {
        for (int b : d.stacks[q]) touch[a][b] = touch[b][a] = true;
      }
    }
  }
  // Layer colours at every region's samples, once: the order changes which
  // stacks exist, not what a layer looks like.
  std::vector<std::optional<SampledLayers>> sampled(d.stacks.size());
  const double fidelity_per_error = Costs(d, seg, o).fidelity_per_error;
  double best_energy = Energy(d, seg, o).total;
  std::optional<Decomposition> best;
  struct Trial {
    double score;
    int moved;
    std::vector<int> order;
    std::vector<bool> near;
  };
  constexpr size_t kTrials = 6;
  std::vector<Trial> trials;
  for (int a = 0; a < n; ++a) {
    for (int b = 0; b < n; ++b) {
      if (d.layers[a].opaque || d.layers[b].opaque || d.Position(a) >= d.Position(b) ||
          together[a][b] || !touch[a][b]) {
        continue;
      }
      // Only the regions that show a or b, and their neighbours, can gain
      // from the new order.
      std::vector<bool> near(d.stacks.size(), false);
      for (size_t r = 0; r < d.stacks.size(); ++r) {
        if (!InStack(d.stacks[r], a) && !InStack(d.stacks[r], b)) continue;
        near[r] = true;
        for (int q : seg.neighbours[r]) near[q] = true;
      }
      // b just below a, or a just above b: they differ in the layers
      // between them that each passes.
      for (const int moved : {b, a}) {
        std::vector<int> order = d.order;
        order.erase(std::find(order.begin(), order.end(), moved));
        const auto at = std::find(order.begin(), order.end(), moved == b ? a : b);
        order.insert(moved == b ? at : at + 1, moved);
        std::vector<int> position(n);
        for (int k = 0; k < n; ++k) position[order[k]] = k;
        auto sorted = [&](Stack st) {
          std::sort(st.begin() + 1, st.end(),
                    [&](int p, int q) { return position[p] < position[q]; });
          return st;
        };
        // The new order pays only through a region that comes to show both
        // (an overlap the search gave a third layer): screen on the stacks
        // that add a and b to a near region's own, or to its base alone,
        // over its base or a neighbour's, scoring the U the best of them
        // saves in each region.
        double score = 0;
        for (size_t r = 0; r < d.stacks.size(); ++r) {
          if (!near[r] || !d.Visited(r) || opaque_only[r]) continue;
          if (!sampled[r]) sampled[r].emplace(d, seg.regions[r].samples);
          const double current = sampled[r]->Error(sorted(d.stacks[r]));
          double lowest = current;
          std::vector<int> bases = {d.stacks[r][0]};
          for (int q : seg.neighbours[r]) {
            if (d.Visited(q) && !InStack(bases, d.stacks[q][0])) bases.push_back(d.stacks[q][0]);
          }
          for (int base : bases) {
            for (const bool keep : {true, false}) {
              Stack st = keep ? d.stacks[r] : Stack{d.stacks[r][0]};
              st[0] = base;
              for (int l : {a, b}) {
                if (!InStack(st, l)) st.push_back(l);
              }
              lowest = std::min(lowest, sampled[r]->Error(sorted(st)));
            }
          }
          score += fidelity_per_error * seg.regions[r].area * (current - lowest);
        }
        if (score > 0) trials.push_back({score, moved, std::move(order), near});
      }
    }
  }
  // Each trial relabels and deletes near the pair: only the best screened
  // are tried (all of them cost 80 % of the polish at 90 regions).
  std::stable_sort(trials.begin(), trials.end(),
                   [](const Trial& x, const Trial& y) { return x.score > y.score; });
  if (trials.size() > kTrials) trials.resize(kTrials);
  for (Trial& t : trials) {
    Decomposition c = d;
    c.order = std::move(t.order);
    for (Stack& st : c.stacks) {
      if (InStack(st, t.moved)) SortAbove(c, st);
    }
    UpdateErrors(c, seg, /*refit_samples=*/false, {t.moved});
    const std::vector<int> before = LayerUses(c);
    if (!RelabelRegions(c, seg, o, opaque_only, &t.near)) continue;
    // What the swap frees is a layer that the relabelling took regions
    // from (the overlap's third layer): only those may go.
    const std::vector<int> after = LayerUses(c);
    std::vector<bool> lost(c.layers.size(), false);
    for (size_t l = 0; l < before.size(); ++l) lost[l] = after[l] < before[l];
    DeleteLayers(c, seg, o, opaque_only, &lost);
    DropUnused(c);
    const double e = Energy(c, seg, o).total;
    if (e < best_energy) {
      best_energy = e;
      best = std::move(c);
    }
  }
  if (!best) return false;
  d = std::move(*best);
  return true;
}

}  // namespace

// Greedy merges of two layers of the same kind whose domains touch, each
// kept when the merged layer (refitted on both domains) lowers U. The tree
// search adds one region at a time and re-uses layers without refitting,
// so a shape seen first from two sides can end as two layers of almost the
// same gradient; this is where simplicity gets them back.
void MergeLayers(Decomposition& d, const Segmentation& seg, const SearchOptions& o,
                 bool any_pair) {
  const RegionSamples samples = SamplesOf(seg, /*refit_samples=*/false);
  // Refits weigh samples by the pixels they stand for, as U does.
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
      RefitLayers(t.c.layers, {t.kept}, t.c.stacks, samples.samples, 2 * o.lm_iterations,
                  &samples.areas);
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

// Local search from the tree search's best leaf: relabel the regions,
// delete and re-express layers, refit every layer jointly on its new
// domain, drop what no region uses, merge layers; while U falls.
void PolishDecomposition(Decomposition& d, const Segmentation& seg, const SearchOptions& o,
                         const std::vector<bool>& opaque_only) {
  const RegionSamples samples = SamplesOf(seg, /*refit_samples=*/false);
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
    moved = ReorderSemiTransparent(c, seg, o, opaque_only) || moved;
    moved = GrowLayers(c, seg, o, opaque_only) || moved;
    if (!moved) break;
    std::vector<int> all(c.layers.size());
    for (size_t l = 0; l < all.size(); ++l) all[l] = static_cast<int>(l);
    // The joint refit (its samples weighed by the pixels they stand for,
    // as in U) minimizes unclamped colours and opacities with soft range
    // penalties; on many layers it can settle where the clamped composite
    // is worse (an opacity pushed below 0 in regions that then lose their
    // colour: U 0.099 to 0.53 on a 106-region clipart). Where the round
    // ends above where it began, it ends again without the refit. (Keeping
    // a refit only where U falls at once lost emoji up to 0.014 SSIM: a
    // refit that costs a little lets the merges after it gain more.)
    Decomposition unfitted = c;
    RefitLayers(c.layers, all, c.stacks, samples.samples, o.lm_iterations, &samples.areas);
    UpdateErrors(c, seg, /*refit_samples=*/false);
    MergeLayers(c, seg, o, /*any_pair=*/true);
    OpaqueFirst(c);
    if (!(Energy(c, seg, o).total < energy)) {
      c = std::move(unfitted);
      MergeLayers(c, seg, o, /*any_pair=*/true);
      OpaqueFirst(c);
    }
    const double e = Energy(c, seg, o).total;
    if (!(e < energy)) break;
    energy = e;
    d = std::move(c);
  }
}

}  // namespace parsimony::models::clipart
