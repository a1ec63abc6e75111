// Stage 4 of the sketch model (thesis 4.1.2-4.2): the hypergraph of the
// topological graph, its energy (eq. 4.2-4.4) and the three reversible
// perturbation operators, as a Markov chain model for engine/tempering.h.
//
// A hyperedge is a path of adjacent edges of the graph (each traversed in a
// direction) with a Bézier degree; every edge is covered by at least one
// hyperedge, and edges may be shared (that is how extraneous branches at
// junctions collapse). Energy:
//   U = (1 - λ) Σ_h ε(h) + λ Σ_h (1 + µ deg(h))
// with ε(h) the weighted mean squared distance (px²) of the hyperedge's
// pixels to its fitted curve. (The thesis writes ε as a sum over pixels; a
// mean makes λ independent of the drawing's resolution and stroke length,
// which is what lets one default serve every scan. docs/sketch.md.)
//
// Moves (Proposal::move): 0 merge, 1 split, 2 degree switch, 3 overlap,
// 4 dissociation. Overlap also adds a one-edge hyperedge on a covered edge,
// and dissociation of a hyperedge's last edge deletes it: the pair that lets
// a hyperedge made redundant by its neighbours disappear. Merge and split draw the new degrees from a softmax of the
// candidates' energies (an informed, exactly accounted proposal), so a
// merged curve need not start at a poor degree. All proposal ratios are
// computed from local counts only.
#ifndef PARSIMONY_MODELS_SKETCH_HYPERGRAPH_H_
#define PARSIMONY_MODELS_SKETCH_HYPERGRAPH_H_

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "engine/chain.h"
#include "engine/rng.h"
#include "engine/status.h"
#include "models/sketch/fit.h"
#include "models/sketch/graph.h"

namespace parsimony::models::sketch {

struct EnergyOptions {
  // λ of eq. 4.2: weight of simplicity against fidelity, in [0, 1].
  double lambda = 0.6;
  // µ of eq. 4.4: extra cost per degree, >= 0 (higher: more straight lines).
  double mu = 0.2;
  // Temperature of the degree softmax used by merge and split proposals; > 0.
  double degree_proposal_temperature = 0.05;

  Status Check() const;
};

// A dot (skeleton.h, InkDot) as one more term of U: kept, it is a curve of
// degree 1 fitted exactly, (1 - λ)·0 + λ(1 + µ); left out, its ink is
// unexplained, and the fidelity it loses is its squared radius (the
// distance from its centre to the paper, r = sqrt(area / π)): (1 - λ) r².
// So λ says what is noise: at the defaults (λ 0.6, µ 0.2) a blob is kept
// above r = 1.34 px (a dot 3 px across), at λ 0.9 above 3.3 px.
struct DotEnergy {
  double keep = 0, drop = 0;
  bool kept() const { return keep < drop; }
};
DotEnergy DotEnergyOf(double area_px, const EnergyOptions& energy);

// User constraints on initial segments (edge ids of the split graph).
struct Constraints {
  // Each group must end up inside one hyperedge (with the edges on the
  // shortest path between its two segments, added by the caller).
  std::vector<std::vector<int>> merge_groups;
  // Pairs that must end up in different hyperedges.
  std::vector<std::pair<int, int>> split_pairs;
  // Segments whose initial curves are kept: never perturbed.
  std::vector<int> frozen;
};

struct HyperEdge {
  std::vector<OrientedEdge> edges;
  int degree = 3;
};

// Immutable data shared by every replica (read-only, so replicas on other
// threads may share it).
struct HypergraphProblem {
  const TopoGraph* graph = nullptr;
  std::vector<EdgeMoments> moments;
  EnergyOptions energy;
  Constraints constraints;
  // Graph adjacency: for each node, its edge ends (edge, end: 0 from, 1 to).
  std::vector<std::vector<std::pair<int, int>>> node_edges;
  std::vector<bool> frozen_edge;
  // For each edge, the merge groups it belongs to.
  std::vector<std::vector<int>> edge_merge_groups;
  std::vector<std::vector<int>> edge_split_partners;
};

// Builds the shared problem; moments from the graph's pixel chains.
std::shared_ptr<const HypergraphProblem> MakeProblem(const TopoGraph& graph,
                                                     const EnergyOptions& energy,
                                                     const Constraints& constraints,
                                                     double max_thickness_px);

class HypergraphModel {
 public:
  using Snapshot = std::vector<HyperEdge>;

  // Starts from `initial` (typically one cubic hyperedge per edge; merge
  // groups as single hyperedges).
  HypergraphModel(std::shared_ptr<const HypergraphProblem> problem,
                  const std::vector<HyperEdge>& initial);

  // The chain contract of engine/chain.h.
  double Energy() const { return energy_; }
  Proposal Propose(Rng& rng);
  void Accept();
  void Reject();
  Snapshot Save() const;
  void Restore(const Snapshot& snapshot);

  // Energy recomputed from scratch (tests compare it with Energy()).
  double RecomputeEnergy() const;
  int num_hyperedges() const { return static_cast<int>(active_.size()); }
  // Checks every invariant (coverage, paths, bookkeeping); for tests.
  bool IsConsistent() const;

  // The energy terms of a state.
  struct Terms {
    double fidelity = 0;    // Σ ε(h)
    double simplicity = 0;  // Σ (1 + µ deg)
  };
  Terms EnergyTerms() const;

 private:
  struct Slot {
    HyperEdge h;
    std::array<double, 4> mse{};  // per degree
    int start_node = -1, end_node = -1;
    bool alive = false;
    int active_pos = -1;
  };

  double HyperedgeEnergy(const Slot& s) const;
  double HyperedgeEnergy(const std::array<double, 4>& mse, int degree) const;
  int AddHyperedge(HyperEdge h, const std::array<double, 4>& mse);
  void RemoveHyperedge(int id);
  void ComputeEnds(const HyperEdge& h, int* start, int* end) const;
  // Softmax over degrees of the energies; returns the drawn degree and the
  // log of its probability.
  int DrawDegree(const std::array<double, 4>& mse, Rng& rng, double* log_prob) const;
  double DegreeProbability(const std::array<double, 4>& mse, int degree) const;
  double LogDegreeProbability(const std::array<double, 4>& mse, int degree) const;
  bool ContainsEdge(const HyperEdge& h, int edge) const;
  bool SatisfiesConstraints(const std::vector<int>& removed,
                            const std::vector<HyperEdge>& added) const;
  bool TouchesFrozen(const HyperEdge& h) const;
  // Number of hyperedge ends at node v.
  int EndsAt(int v) const { return static_cast<int>(node_ends_[v].size()); }

  Proposal ProposeMerge(Rng& rng);
  Proposal ProposeSplit(Rng& rng);
  Proposal ProposeDegree(Rng& rng);
  Proposal ProposeOverlap(Rng& rng);
  Proposal ProposeDissociation(Rng& rng);
  Proposal ProposeDuplicate(Rng& rng);
  // Applies a tentative change: removes `removed`, adds `added`.
  double Apply(const std::vector<int>& removed, std::vector<HyperEdge> added,
               std::vector<std::array<double, 4>> added_mse);

  std::shared_ptr<const HypergraphProblem> problem_;
  std::vector<Slot> slots_;
  std::vector<int> free_slots_;
  std::vector<int> active_;
  // For each node, the hyperedge ends there: (slot id, 0 start / 1 end).
  std::vector<std::vector<std::pair<int, int>>> node_ends_;
  std::vector<int> coverage_;
  double energy_ = 0;

  // Undo log of the pending proposal.
  std::vector<std::pair<HyperEdge, std::array<double, 4>>> undo_removed_;
  std::vector<int> undo_added_;
  double undo_energy_ = 0;
};

}  // namespace parsimony::models::sketch

#endif  // PARSIMONY_MODELS_SKETCH_HYPERGRAPH_H_
