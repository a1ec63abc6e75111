// Monte Carlo Tree Search as the clipart model uses it (thesis 5.2,
// Algorithm 2): nodes are partial solutions with energies; a leaf is
// selected by descending from the root, each step drawn from the
// parent-to-child probabilities
//   P(t -> t_i) ∝ exp(-U(t_i) / T)  restricted to the k best children (5.8),
// the selected node is expanded by a model-provided generator, and the lowest
// energy of the new children is back-propagated towards the root,
// U(t) <- min_i U(t_i) (5.9). The search stops after a budget of complete
// solutions (leaves), or when the whole tree has been explored.
//
// The tree is a forest: several initial nodes may be given (one per
// X-junction in the clipart model) and hang under a virtual root.
#ifndef PARSIMONY_ENGINE_TREE_SEARCH_H_
#define PARSIMONY_ENGINE_TREE_SEARCH_H_

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <utility>
#include <vector>

#include "engine/rng.h"
#include "engine/status.h"
#include "engine/summary.h"

namespace parsimony {

struct TreeSearchOptions {
  // Selection keeps only the k lowest-energy children of a node; >= 1.
  int k_best = 3;
  // Stop after this many complete solutions (terminal nodes); >= 1. The
  // thesis uses 4N for N regions.
  int64_t max_leaves = 1000;
  // Safety cap on expansions, for generators that rarely terminate; >= 1.
  int64_t max_expansions = 1000000;
  // Temperature of the selection probabilities; > 0. Energies are shifted by
  // the minimum among siblings before exponentiation, so any scale is safe.
  double temperature = 1.0;
  uint64_t seed = 0;
  // Asked before each expansion; true ends the search as a spent budget
  // does (USER_ABORTED; the best complete solution so far, or a greedy
  // completion of the most promising node). Searches on several threads
  // may share one, so it must be thread-safe. Empty: never.
  std::function<bool()> should_stop;

  Status Check() const;
};

template <class Payload>
class TreeSearch {
 public:
  // A node a generator produces: its partial solution, the energy of that
  // partial solution, and whether it is complete (has no children).
  struct Candidate {
    Payload payload;
    double energy = 0;
    bool terminal = false;
  };
  // Children of a partial solution; empty means it cannot be extended (it is
  // then treated as terminal with its own energy).
  using Generator = std::function<std::vector<Candidate>(const Payload&, Rng&)>;

  struct Result {
    Payload best;             // the lowest-energy complete solution
    double best_energy = std::numeric_limits<double>::infinity();
    bool found = false;       // false when no complete solution was reached
    int64_t leaves = 0;
    int64_t expansions = 0;
    int64_t nodes = 0;
    // (leaves so far, energy) each time the best complete solution
    // improved: the run's energy trace.
    std::vector<std::pair<int64_t, double>> improvements;
    RunSummary summary;
  };

  explicit TreeSearch(TreeSearchOptions options) : options_(options) {
    const Status s = options_.Check();
    CHECK(s.ok()) << s.ToString();
  }

  Result Run(std::vector<Candidate> roots, const Generator& generate) {
    const auto start = std::chrono::steady_clock::now();
    nodes_.clear();
    nodes_.push_back(Node{});  // virtual root, index 0
    nodes_[0].expanded = true;
    Result result;
    for (auto& c : roots) AddChild(0, std::move(c), &result);
    // Roots that are complete already (a one-region image) leave nothing
    // to select.
    BackPropagate(0);
    result.summary.initial_energy = nodes_[0].value;
    Rng rng(StreamKey{options_.seed, 0, 0, 0, 0x4d435453});  // "MCTS"

    result.summary.termination = Termination::kConverged;
    result.summary.message = "tree explored completely";
    while (!nodes_[0].exhausted) {
      if (result.leaves >= options_.max_leaves) {
        result.summary.termination = Termination::kBudgetExhausted;
        result.summary.message = "leaf budget spent";
        break;
      }
      if (result.expansions >= options_.max_expansions) {
        result.summary.termination = Termination::kBudgetExhausted;
        result.summary.message = "expansion budget spent";
        break;
      }
      if (options_.should_stop && options_.should_stop()) {
        result.summary.termination = Termination::kUserAborted;
        result.summary.message = "stopped by the caller";
        break;
      }
      Expand(Select(rng), generate, rng, &result);
    }
    // A budget spent before any leaf: the most promising node is completed
    // by always taking its lowest-energy child, so that a solution exists.
    if (!result.found && !nodes_[0].children.empty()) CompleteGreedily(generate, rng, &result);
    result.nodes = static_cast<int64_t>(nodes_.size()) - 1;
    result.summary.best_energy = result.best_energy;
    result.summary.proposals = result.expansions;
    result.summary.wall_seconds = std::chrono::duration<double>(
        std::chrono::steady_clock::now() - start).count();
    if (!result.found) {
      result.summary.termination = Termination::kFailed;
      result.summary.message = "no complete solution reached";
    }
    return result;
  }

 private:
  struct Node {
    Payload payload{};
    double energy = std::numeric_limits<double>::infinity();  // U(x/t)
    double value = std::numeric_limits<double>::infinity();   // min below
    int parent = -1;
    std::vector<int> children;
    bool expanded = false;
    bool terminal = false;
    bool exhausted = false;  // terminal, or every child exhausted
  };

  void AddChild(int parent, Candidate c, Result* result) {
    Node n;
    n.payload = std::move(c.payload);
    n.energy = n.value = c.energy;
    n.parent = parent;
    nodes_.push_back(std::move(n));
    const int id = static_cast<int>(nodes_.size()) - 1;
    nodes_[parent].children.push_back(id);
    nodes_[parent].value = std::min(nodes_[parent].value, c.energy);
    if (c.terminal) MakeTerminal(id, result);
  }

  void MakeTerminal(int id, Result* result) {
    Node& n = nodes_[id];
    n.terminal = n.exhausted = n.expanded = true;
    ++result->leaves;
    if (!result->found || n.energy < result->best_energy) {
      result->found = true;
      result->best_energy = n.energy;
      result->best = n.payload;
      result->improvements.emplace_back(result->leaves, n.energy);
    }
  }

  void CompleteGreedily(const Generator& generate, Rng& rng, Result* result) {
    auto lowest = [&](int t) {
      int best = -1;
      for (int c : nodes_[t].children) {
        if (best < 0 || nodes_[c].value < nodes_[best].value) best = c;
      }
      return best;
    };
    int t = 0;
    while (nodes_[t].expanded && !nodes_[t].terminal) {
      const int c = lowest(t);
      if (c < 0) break;
      t = c;
    }
    while (!nodes_[t].terminal) {
      Expand(t, generate, rng, result);
      if (!nodes_[t].terminal) t = lowest(t);
    }
  }

  // Children of node t from the generator (none: t is complete), then the
  // minimum back-propagated.
  void Expand(int t, const Generator& generate, Rng& rng, Result* result) {
    ++result->expansions;
    std::vector<Candidate> children = generate(nodes_[t].payload, rng);
    nodes_[t].expanded = true;
    if (children.empty()) {
      MakeTerminal(t, result);
    } else {
      for (auto& c : children) AddChild(t, std::move(c), result);
    }
    BackPropagate(t);
  }

  // Descends from the root to an unexpanded node.
  int Select(Rng& rng) {
    int t = 0;
    std::vector<int> open;
    std::vector<double> weights;
    while (nodes_[t].expanded) {
      open.clear();
      for (int c : nodes_[t].children) {
        if (!nodes_[c].exhausted) open.push_back(c);
      }
      CHECK(!open.empty()) << "selection entered an exhausted subtree";
      // Stable order by value, then creation, so draws are reproducible.
      std::stable_sort(open.begin(), open.end(), [&](int a, int b) {
        return nodes_[a].value < nodes_[b].value;
      });
      if (static_cast<int>(open.size()) > options_.k_best) open.resize(options_.k_best);
      const double lo = nodes_[open.front()].value;
      weights.clear();
      for (int c : open) {
        weights.push_back(std::exp(-(nodes_[c].value - lo) / options_.temperature));
      }
      t = open[rng.Discrete(weights)];
    }
    return t;
  }

  void BackPropagate(int t) {
    while (t >= 0) {
      Node& n = nodes_[t];
      if (!n.children.empty()) {
        double v = std::numeric_limits<double>::infinity();
        bool all_exhausted = true;
        for (int c : n.children) {
          v = std::min(v, nodes_[c].value);
          all_exhausted = all_exhausted && nodes_[c].exhausted;
        }
        n.value = v;
        n.exhausted = n.terminal || all_exhausted;
      }
      t = n.parent;
    }
  }

  TreeSearchOptions options_;
  std::vector<Node> nodes_;
};

}  // namespace parsimony

#endif  // PARSIMONY_ENGINE_TREE_SEARCH_H_
