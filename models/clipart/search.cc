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
#include "models/clipart/polish.h"

namespace parsimony::models::clipart {
namespace {

using Stack = std::vector<int>;
using Search = TreeSearch<Decomposition>;
using Candidate = Search::Candidate;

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
  // Where a covered region is known, its boundary with its uncovered
  // 4-neighbour is the end of one of its layers (the thesis' M + 1): T is
  // any one of its semi-transparent layers, not only the top one, and the
  // others continue across. An unknown A or B is a new opaque layer, and an
  // unknown T is derived over A and B (eq. 5.8).
  std::vector<Candidate> XExpand(const Decomposition& d, const XJunction& j) {
    std::vector<Candidate> out;
    for (int i = 0; i < 4; ++i) {
      const int rt1 = j.regions[i], rt2 = j.regions[(i + 1) % 4];
      const int rb = j.regions[(i + 2) % 4], ra = j.regions[(i + 3) % 4];
      if (opaque_only_[rt1] || opaque_only_[rt2]) continue;
      // Which layer T is, where a covered region is known.
      std::vector<int> choices;
      for (int r : {rt1, rt2}) {
        if (!d.Visited(r)) continue;
        for (size_t k = 1; k < d.stacks[r].size(); ++k) {
          if (!InStack(choices, d.stacks[r][k])) choices.push_back(d.stacks[r][k]);
        }
      }
      if (!d.Visited(rt1) && !d.Visited(rt2)) choices.push_back(-1);
      for (const int choice : choices) {
        Decomposition c = d;
        // What is under T on each side, from visited regions.
        std::optional<Stack> sa, sb;
        bool consistent = true;
        auto from_covered = [&](int r, std::optional<Stack>& under) {
          if (!c.Visited(r)) return;
          const Stack& s = c.stacks[r];
          if (s.size() < 2 || !InStack(s, choice)) {
            consistent = false;
            return;
          }
          Stack rest;
          for (int l : s) {
            if (l != choice) rest.push_back(l);
          }
          if (under && *under != rest) consistent = false;
          under = rest;
        };
        if (c.Visited(ra)) sa = c.stacks[ra];
        if (c.Visited(rb)) sb = c.stacks[rb];
        from_covered(rt1, sa);
        from_covered(rt2, sb);
        if (!consistent) continue;
        if ((opaque_only_[ra] && sa && sa->size() != 1) ||
            (opaque_only_[rb] && sb && sb->size() != 1)) {
          continue;
        }
        std::vector<int> extended;
        if (!sa) sa = Stack{NewOpaque(c, ra, {})};
        if (!sb) sb = Stack{NewOpaque(c, rb, {})};
        int t = choice;
        if (t < 0) {
          t = DeriveOver(c, rt1, *sa, rt2, *sb);
          if (t < 0) continue;
        } else if (!c.Visited(rt1) || !c.Visited(rt2)) {
          extended.push_back(t);
        }
        Stack s1 = *sa, s2 = *sb;
        for (Stack* st : {&s1, &s2}) {
          if (InStack(*st, t)) {
            consistent = false;
            break;
          }
          st->push_back(t);
          SortAbove(c, *st);
        }
        if (!consistent || !Drawable(c, s1) || !Drawable(c, s2) || !Drawable(c, *sa) ||
            !Drawable(c, *sb)) {
          continue;
        }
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
    const std::vector<Color> background = Composite(c.Layers(below), samples);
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
      const std::vector<Color> under1 = Composite(lower1, *x), under2 = Composite(lower2, *x);
      for (size_t i = 0; i < x->size(); ++i) {
        const Sample& s = (*x)[i];
        u1.push_back(p1.At(s.q));
        u2.push_back(p2.At(s.q));
        l1.push_back(under1[i]);
        l2.push_back(under2[i]);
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
    RefitLayers(c.layers, free, c.stacks, SamplesOf(seg_, /*refit_samples=*/false).samples,
                std::max(2, o_.lm_iterations / 2));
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

}  // namespace

bool InStack(const std::vector<int>& s, int l) {
  return std::find(s.begin(), s.end(), l) != s.end();
}

void UpdateErrors(Decomposition& d, const Segmentation& seg, bool refit_samples,
                  const std::vector<int>& layers) {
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

bool Drawable(const Decomposition& d, const std::vector<int>& s) {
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

RegionSamples SamplesOf(const Segmentation& seg, bool refit_samples) {
  RegionSamples out;
  for (const Region& region : seg.regions) {
    out.samples.push_back(refit_samples ? &region.refit_samples : &region.samples);
    out.areas.push_back(static_cast<double>(region.area));
  }
  return out;
}

void SortAbove(const Decomposition& d, std::vector<int>& s) {
  if (s.size() < 2) return;
  std::sort(s.begin() + 1, s.end(), [&](int p, int q) { return d.Position(p) < d.Position(q); });
}

void RemoveLayer(Decomposition& d, int id) {
  d.layers.erase(d.layers.begin() + id);
  d.order.erase(std::find(d.order.begin(), d.order.end(), id));
  for (int& l : d.order) l -= l > id;
  for (Stack& s : d.stacks) {
    for (int& l : s) l -= l > id;
  }
}

void DropUnused(Decomposition& d) {
  for (int l = static_cast<int>(d.layers.size()) - 1; l >= 0; --l) {
    bool used = false;
    for (const Stack& s : d.stacks) used = used || InStack(s, l);
    if (!used) RemoveLayer(d, l);
  }
}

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
  for (const LayerParams& l : d.layers) weights += LayerWeight(l, o);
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
  auto seconds_since = [](std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
  };
  out.tree_seconds = seconds_since(start);
  auto t = std::chrono::steady_clock::now();
  // Every root's best leaf is polished, and the lowest U kept: a leaf's
  // energy says little of where its polish ends (on a generated clipart,
  // leaves at 0.30 and 0.12 polished to 0.049 and 0.066). Over 30 generated
  // cliparts (seeds 100, 300, 500 of the quality test) polishing every root
  // gave the true layer count on 29 against 26, the true layers' energy
  // reached on 26 against 22, the opacity of 50 of 57 semi-transparent
  // layers within 0.05 against 45. Past
  // kPolishEveryRootRegions the polish (which grows with the square of the
  // layer count) is kept to the best leaf: at 106 regions four polishes on
  // one core would take 80 s of the 60 s the issue allows.
  constexpr int kPolishEveryRootRegions = 64;
  std::vector<bool> opaque_only(n, false);
  for (int r : options.opaque_regions) opaque_only[r] = true;
  std::vector<Decomposition> polished(num_roots);
  std::vector<double> polished_energy(num_roots, std::numeric_limits<double>::infinity());
  executor.ParallelFor(num_roots, [&](int i) {
    if (!results[i].found || (i != best && n > kPolishEveryRootRegions)) return;
    Decomposition x = results[i].best;
    MergeLayers(x, seg, options);
    PolishDecomposition(x, seg, options, opaque_only);
    polished_energy[i] = Energy(x, seg, options).total;
    polished[i] = std::move(x);
  });
  // Ties go to the best leaf, then to the first root: the same result for
  // any thread count.
  int chosen = best;
  for (int i = 0; i < num_roots; ++i) {
    if (polished_energy[i] < polished_energy[chosen]) chosen = i;
  }
  Decomposition d = std::move(polished[chosen]);
  out.merge_seconds = seconds_since(t);
  t = std::chrono::steady_clock::now();

  // Final joint refit of every layer on the denser samples, then layers
  // whose opacity reached 1 become opaque (5.1: above 0.999).
  const RegionSamples refit = SamplesOf(seg, /*refit_samples=*/true);
  std::vector<int> all;
  for (size_t l = 0; l < d.layers.size(); ++l) all.push_back(static_cast<int>(l));
  {
    // Kept only where it lowers U on the refit samples: the fit minimizes
    // unclamped colours and opacities with soft range penalties, and on
    // many layers it can settle where the clamped composite U measures is
    // worse (seen at 100 regions; polish.cc redoes such a round without
    // its refit).
    UpdateErrors(d, seg, /*refit_samples=*/true);
    const double before = Energy(d, seg, options).total;
    const std::vector<LayerParams> layers = d.layers;
    RefitLayers(d.layers, all, d.stacks, refit.samples, 30, &refit.areas);
    UpdateErrors(d, seg, /*refit_samples=*/true);
    if (!(Energy(d, seg, options).total <= before)) d.layers = layers;
  }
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
  DropUnused(d);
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
