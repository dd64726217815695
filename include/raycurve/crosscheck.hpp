// The cachegrind cross-check: an experiment's native render run under valgrind's cachegrind, an
// independent whole-program cache simulator, beside the same render traced into raycurve's simulator with
// the same two levels (cachegrind's D1 and LL, both LRU, non-inclusive, the LL fed by the D1's misses).
//
// What is compared is the render alone. A child process builds the volume, reads a buffer twice the LL's
// size (so that the render starts with neither cache holding any of its lines, as a simulation starts
// empty) and renders; nothing else. Its misses less those of the same child rendering one pixel are the
// render's, and the simulated side subtracts its one-pixel render too. The child reports where its voxels
// lie, and the traced voxel loads are moved there, so that both sides map them to the same sets; the
// lookup tables sit at 2 MiB boundaries in both processes (LookupAllocator), the same sets wherever a way
// of the cache spans at most 2 MiB.
#pragma once

#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "raycurve/sim/spec.hpp"
#include "raycurve/suite.hpp"

namespace raycurve {

// The totals of a cachegrind output file (its "events:" line names the columns of its "summary:" line).
struct CachegrindCounts {
  uint64_t ir = 0;    // instructions
  uint64_t dr = 0;    // data reads
  uint64_t d1mr = 0;  // D1 read misses
  uint64_t dlmr = 0;  // LL data read misses
  uint64_t dw = 0, d1mw = 0, dlmw = 0;
};

// Throws InputError naming `where` when the text has no events or summary line, or they disagree.
CachegrindCounts parse_cachegrind(const std::string& text, const std::string& where);

// What valgrind's output says about a failure, as one line: its line about an instruction it cannot
// decode, else an error or bad option of its own, else how the program ended; the "==pid==" prefixes
// dropped.
std::string valgrind_reason(const std::string& log);

// valgrind's option for a level, e.g. cachegrind_option("--D1", 48K:12:64) = "--D1=49152,12,64".
std::string cachegrind_option(const char* flag, const sim::LevelSpec& level);

// The child's part: the experiment's volume built, `flush_bytes` read once, every camera rendered
// natively. Returns the address and bytes of its voxels.
struct Placement {
  uint64_t voxels = 0, bytes = 0;
};
Placement crosscheck_render(const Experiment& e, uint64_t flush_bytes);

// The same render traced here into L1 + LL (LRU, non-inclusive), the voxel loads moved to the child's
// `voxels` address: misses of every load, and of the voxel loads alone.
struct LevelMisses {
  uint64_t loads = 0, l1 = 0, ll = 0;
};
struct CrosscheckSimulated {
  LevelMisses all, voxels;
  // Every load into an L1 of one way less (the same sets): where this differs much from all.l1, a few
  // more lines in each set, which the native program has (its stack, say) and the traced stream has not,
  // move the count by as much.
  uint64_t l1_one_way_less = 0;
};
CrosscheckSimulated simulate_crosscheck(const Experiment& e, const sim::LevelSpec& l1,
                                        const sim::LevelSpec& ll, uint64_t voxels);

// One experiment's row of the report: cachegrind's render misses (image run less one-pixel run), the
// simulated ones (the same difference) and their ratios.
struct CrosscheckRow {
  Experiment experiment;
  CachegrindCounts image, pixel;  // cachegrind, the two runs
  CrosscheckSimulated sim_image, sim_pixel;
};
nlohmann::json to_json(const CrosscheckRow& row);

// The layouts of each group (scene, filter, gradient, rays) in order of their L1 misses, cachegrind's and
// the full stream's, and whether they agree.
nlohmann::json crosscheck_ranking(const nlohmann::json& experiments);

}  // namespace raycurve
