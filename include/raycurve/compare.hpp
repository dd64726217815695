// Two reports compared (docs/commands.md, "compare"): experiments matched by what defines them, each
// one's median time B/A against its noise, its simulated misses and its measured hardware counts; the
// two contexts' differences; what a load cost in each report's memory; and, shown beside them and not
// counted in worse(), the two speed against error studies, thesis sweeps and cost models. Like Google
// Benchmark's compare tool, but with the spread each report carries.
//
// Time: the ratio B/A of the medians with its noise, the larger relative spread (max - min) / median of
//   the two, flagged beyond the noise when |ratio - 1| exceeds both the noise and the threshold.
// Simulated misses: per level and policy, flagged beyond the threshold. With every load traced they
//   move by a fraction of a percent with where address randomization puts the program's constant
//   tables, and not at all under --fixed-addresses.
// Measured counts (L1 and L2 demand misses, L1 fills) that both reports measured: each with its ratio
//   and noise as the time has them, marked where they moved beyond both; shown, not counted as worse,
//   since a measured L1 count can move with the process alone (docs/methodology.md).
// Memory: every pointer chase of context.miss_costs (the levels', the one past the last level, and past
//   it at each volume's size before and after that volume's experiments), matched by size, dependent
//   and at the overlapped floor. A host whose share of a cache or whose memory moved between the runs
//   may move the times with it: each row says whether its volume's chase differed, so that a slower row
//   is not read as a slower layout.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include <nlohmann/json.hpp>

#include "raycurve/report_read.hpp"

namespace raycurve {

struct CompareOptions {
  double threshold = 0.05;  // relative change that counts, on top of the noise
};

struct ComparisonRow {
  std::string key;  // "engine hilbert f32 tricubic central bent 24x24 step 1 cams 17"
  double time_a = 0, time_b = 0, ratio = 1, noise = 0;
  bool slower = false, faster = false;  // beyond noise and threshold
  // level@policy -> misses in A and B
  std::vector<std::tuple<std::string, uint64_t, uint64_t>> misses;
  bool misses_worse = false, misses_better = false;
  // The hardware counts both reports measured, by key (l1d_demand_misses, l1d_fills, l2_demand_misses).
  struct Measured {
    std::string key;
    double a = 0, b = 0, ratio = 1, noise = 0;  // noise: the larger relative spread (max - min) / value
    bool moved = false;                         // |ratio - 1| beyond both the noise and the threshold
  };
  std::vector<Measured> measured;
  // The chase past the last level at this experiment's volume size, B's latency over A's, dependent and
  // at the overlapped floor; 0 where either report lacks it (reports from before volume sizes or floors
  // were chased, or without miss costs).
  double memory_ratio = 0, memory_floor_ratio = 0;
  bool memory_differs = false;  // either differed beyond kMemoryChange (latency.hpp)
};

// The chases of one size that both reports took: their latencies (ns per load, each the median of its
// passes) over the readings of that size in each report, the dependent ones and the overlapped floors
// (latency.hpp).
struct LatencyRange {
  bool present = false;  // both reports have such readings at this size
  double a_min = 0, a_max = 0, b_min = 0, b_max = 0;
  double ratio = 1;      // the median of B's readings over the median of A's
  bool differs = false;  // the two ranges lie more than kMemoryChange apart
};
struct MemoryReading {
  uint64_t bytes = 0;
  LatencyRange dependent, floor;
  PauseVerdict paused_a, paused_b;
  bool differs() const { return dependent.differs || floor.differs; }
};

// A field of the reports' contexts that differs: what was measured where, how, with what.
struct ContextDifference {
  std::string field;  // "host", "suite.repetition_order", "simulated_hierarchy.lru.levels", ...
  std::string a, b;   // the values as text; "-" where a report lacks the field
};

// A row of the speed against error study (analysis.hpp) that both reports made, matched by what it
// varies: a simulator row by its fraction of sets (the full simulation's seconds, a sampled row's
// speed-up over it), a renderer row by filter and step (its seconds). B over A, judged as the times
// are, against the larger spread of the two reports' runs where both pooled several (`runs`,
// `speedup_runs`) and the threshold; one run's study has no spread (its seconds are a median of 3 in
// one process), and then the threshold alone judges. Each side's error beside it: the largest relative
// error of the sampled misses over the levels, or the image's RMSE against the reference.
struct StudyRow {
  std::string part;     // "simulator" or "renderer"
  std::string key;      // "1/16", "trilinear step 0.5"
  std::string reading;  // "seconds" or "speedup"
  double a = 0, b = 0, ratio = 1;
  std::optional<double> noise;  // none unless both reports pooled their runs
  bool moved = false;           // |ratio - 1| beyond both the noise and the threshold
  double error_a = 0, error_b = 0;
  // Deterministic for one trace and hierarchy, so any difference is a change: the simulator's over the
  // levels both reports simulated (by name), the renderer's RMSE.
  bool error_differs = false;
  bool same_work = true;    // the same accesses (simulator) or samples (renderer) in both
  bool same_levels = true;  // the simulator's errors are of the same levels in both
};
struct StudyComparison {
  // Per part, "" where its rows were compared, otherwise why not ("A has none", "another scene, ...").
  std::string simulator, renderer;
  std::vector<StudyRow> rows;
  std::vector<std::string> only_a, only_b;  // rows one report made and the other did not ("renderer ...")
};

// Two thesis sweeps (`raycurve run --sweep thesis`), row by row: rows matched by their configuration
// (volume, layout, filter, rays, cache size, ways, line), each row's misses per filter application B
// over A. Simulated, so deterministic: where the sweeps' settings (sweep, image, cameras, step, voxel,
// gradient) are the same, any change is the code's, and more misses beyond the threshold count as worse;
// where they differ, the rows are other experiments (denser rays, other views), shown and not counted.
struct ThesisComparison {
  std::string why;                          // "" where compared, otherwise why not ("A has none", ...)
  std::vector<ContextDifference> settings;  // the settings that differ ("thesis.image", ...)
  // The ratios B/A of the rows of one layout at one cache size (over volumes, filters, rays, ways).
  struct Cell {
    std::string layout;
    uint64_t cache_bytes = 0;
    size_t rows = 0;
    double median = 1, min = 1, max = 1;
  };
  std::vector<Cell> cells;  // layouts in the order scanline, morton, hilbert, bricked; sizes ascending
  // A row whose misses differ, where the settings are the same (a change of the code to look at).
  struct Changed {
    std::string key;  // "brain hilbert trilinear straight 16K 2-way 16B"
    uint64_t misses_a = 0, misses_b = 0;
  };
  std::vector<Changed> changed;
  size_t matched = 0, only_a = 0, only_b = 0, more_misses = 0, fewer_misses = 0;
  // Each claim of either sweep: "holds", "does not hold", "not judged" or "-" where that sweep lacks it.
  struct Claim {
    std::string id, claim, a, b;
  };
  std::vector<Claim> claims;
  bool worse() const { return why.empty() && settings.empty() && more_misses > 0; }
};

// The two reports' cost models (analysis.hpp), fit by fit: each model both fitted (`fitted`, the free
// fit over measured or simulated misses; `calibrated`, `overlapped`, `bounded` and `by volume size`, the
// calibrated ones), matched by filter, with each layout's cost of a sample, each price of a miss and each
// fit's R^2 side by side. The free fit carries standard errors: a cost differs where A and B lie more
// than two standard errors of their difference apart and beyond the threshold. The calibrated fits have
// none (their prices are the chases', compared under memory, and each layout's cost is what remains of
// its time): shown, not judged. None of it counts in worse(): the costs are fitted to the times, which
// the experiments compare.
struct CostModelComparison {
  std::string why;                          // "" where compared, otherwise why not ("A has none", ...)
  std::vector<ContextDifference> settings;  // "cost_model.misses": one fitted measured misses, one simulated
  struct Fit {
    std::string model, filter;         // filter "" for prices that every filter's fit shares
    std::optional<double> r2_a, r2_b;  // none for shared prices, or where a side's fit has none
    std::string reason_a, reason_b;    // why a side did not fit ("" where it did)
    std::string note;                  // of shared prices: levels not held, fits that repeat another's
  };
  std::vector<Fit> fits;  // models in the order above, filters in A's order
  struct Cost {
    std::string model, filter;
    std::string what;  // "scanline ns per sample", "ns per L1 miss", "L2 ns per miss", "last level at 4M"
    double a = 0, b = 0;
    std::optional<double> ratio;             // B/A, where A is positive
    std::optional<double> se_a, se_b;        // the free fit's standard errors
    std::optional<double> share_a, share_b;  // a layout's memory share
    bool differs = false;                    // beyond two standard errors of the difference and the threshold
  };
  std::vector<Cost> costs;
  std::vector<std::string> only_a,
      only_b;             // fits one report made and the other did not ("calibrated nearest")
  size_t judged() const;  // costs with standard errors on both sides
  size_t differing() const;
};

struct Comparison {
  std::vector<ComparisonRow> rows;
  std::vector<std::string> only_a, only_b;  // unmatched experiments
  std::vector<ContextDifference> context;   // machine, build and protocol fields that differ
  std::vector<MemoryReading> memory;        // every chase size both took, smallest first
  StudyComparison study;                    // speed_vs_error: shown, not counted in worse()
  ThesisComparison thesis;                  // the thesis sweeps, where both reports have one
  CostModelComparison cost_model;           // shown, not counted in worse()
  bool worse() const;           // any experiment slower or with more misses, or a thesis row with more misses
  bool memory_differs() const;  // any chase size differs
};

Comparison compare_reports(const nlohmann::json& a, const nlohmann::json& b, const CompareOptions& o = {});

}  // namespace raycurve
