#include "raycurve/coherence.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "raycurve/error.hpp"
#include "raycurve/random.hpp"

namespace raycurve {

namespace {

struct BallOffset {
  int dx, dy, dz;
  uint32_t dist2;
};

// Every integer offset within `radius`, nearest first, so that the ball of any smaller radius is a prefix.
std::vector<BallOffset> ball(uint32_t radius) {
  std::vector<BallOffset> b;
  const int r = int(radius);
  for (int dz = -r; dz <= r; ++dz)
    for (int dy = -r; dy <= r; ++dy)
      for (int dx = -r; dx <= r; ++dx) {
        const uint32_t d2 = uint32_t(dx * dx + dy * dy + dz * dz);
        if (d2 <= radius * radius) b.push_back({dx, dy, dz, d2});
      }
  std::stable_sort(b.begin(), b.end(),
                   [](const BallOffset& a, const BallOffset& c) { return a.dist2 < c.dist2; });
  return b;
}

// A set of line numbers for one neighbourhood at a time: open addressing over at least twice as many
// slots as lines, emptied in O(1) by a new generation. Counting distinct lines by insertion in ball order
// replaced two sorts per neighbourhood (the study of the three scenes at 400 samples: 2.4 s to 0.38 s,
// same counts).
class NeighbourhoodLines {
 public:
  explicit NeighbourhoodLines(size_t capacity) {
    size_t n = 16;
    while (n < 2 * capacity) n *= 2;
    slots_.assign(n, Slot{0, 0});
    mask_ = n - 1;
  }
  void clear() {
    if (++generation_ == 0) {  // wrapped: every stale slot would look current
      for (Slot& s : slots_) s.generation = 0;
      generation_ = 1;
    }
  }
  // Whether the line was new.
  bool insert(uint64_t line) {
    for (size_t h = size_t((line * 0x9e3779b97f4a7c15ull) >> 40) & mask_;; h = (h + 1) & mask_) {
      Slot& s = slots_[h];
      if (s.generation != generation_) {
        s = {line, generation_};
        return true;
      }
      if (s.line == line) return false;
    }
  }

 private:
  struct Slot {
    uint64_t line;
    uint32_t generation;
  };
  std::vector<Slot> slots_;
  size_t mask_ = 0;
  uint32_t generation_ = 0;
};

void check(const CoherenceOptions& o) {
  validate_dims(o.dims);
  if (o.radii.empty()) throw InputError("coherence: no radii given");
  if (o.voxel_bytes.empty()) throw InputError("coherence: no voxel sizes given");
  if (o.layouts.empty()) throw InputError("coherence: no layouts given");
  if (o.samples == 0) throw InputError("coherence: samples must be at least 1");
  if (o.line_bytes == 0 || (o.line_bytes & (o.line_bytes - 1)) != 0)
    throw InputError("coherence: line size " + std::to_string(o.line_bytes) + " is not a power of two");
  for (uint32_t b : o.voxel_bytes)
    if (b == 0 || b > 4096)
      throw InputError("coherence: voxel size " + std::to_string(b) + " not in 1..4096");
  const uint32_t rmax = *std::max_element(o.radii.begin(), o.radii.end());
  const uint32_t dmin = std::min({o.dims.x, o.dims.y, o.dims.z});
  for (uint32_t r : o.radii)
    if (r == 0) throw InputError("coherence: radius 0 has no neighbours");
  if (rmax > 64 || uint64_t{2} * rmax + 1 > dmin)
    throw InputError("coherence: radius " + std::to_string(rmax) + " does not fit dims " +
                     std::to_string(o.dims.x) + "x" + std::to_string(o.dims.y) + "x" +
                     std::to_string(o.dims.z) + " (needs 2r+1 voxels on every axis, and r <= 64)");
}

}  // namespace

std::vector<CoherenceRow> coherence_study(const CoherenceOptions& o,
                                          const std::function<void(size_t, size_t)>& progress) {
  check(o);
  std::vector<uint32_t> radii = o.radii;
  std::sort(radii.begin(), radii.end());
  radii.erase(std::unique(radii.begin(), radii.end()), radii.end());
  const uint32_t rmax = radii.back();
  const std::vector<BallOffset> offsets = ball(rmax);
  // prefix[i]: size of the ball of radii[i], centre included.
  std::vector<size_t> prefix;
  for (uint32_t r : radii)
    prefix.push_back(size_t(std::count_if(offsets.begin(), offsets.end(),
                                          [r](const BallOffset& b) { return b.dist2 <= r * r; })));

  SplitMix64 rng(o.seed);
  auto draw = [&](uint32_t dim) { return rmax + uint32_t(rng.below(dim - 2 * rmax)); };
  std::vector<Coord3> centres(o.samples);
  for (Coord3& c : centres) c = {draw(o.dims.x), draw(o.dims.y), draw(o.dims.z)};

  std::vector<CoherenceRow> rows;
  std::vector<uint64_t> off(offsets.size());
  NeighbourhoodLines seen(offsets.size());
  for (size_t li = 0; li < o.layouts.size(); ++li) {
    const Layout layout = Layout::make(o.layouts[li], o.dims, o.brick);
    std::vector<double> diff_sum(radii.size(), 0.0);
    std::vector<std::vector<double>> line_sum(radii.size(), std::vector<double>(o.voxel_bytes.size(), 0.0));
    layout.visit([&](const auto& l) {
      for (const Coord3& c : centres) {
        for (size_t i = 0; i < offsets.size(); ++i)
          off[i] = l.offset(uint32_t(int(c.x) + offsets[i].dx), uint32_t(int(c.y) + offsets[i].dy),
                            uint32_t(int(c.z) + offsets[i].dz));
        const uint64_t centre = off[0];  // offsets[0] is (0,0,0): the only point at distance 0
        // Offset differences: running sum over the distance-ordered ball, read at each radius's prefix.
        double sum = 0;
        size_t next = 0;
        for (size_t ri = 0; ri < radii.size(); ++ri) {
          for (; next < prefix[ri]; ++next)
            sum += double(off[next] > centre ? off[next] - centre : centre - off[next]);
          diff_sum[ri] += sum / double(prefix[ri] - 1);
        }
        // Distinct lines of each prefix: a line counts from the first ball position that touches it.
        for (size_t vi = 0; vi < o.voxel_bytes.size(); ++vi) {
          seen.clear();
          size_t i = 0, distinct = 0;
          for (size_t ri = 0; ri < radii.size(); ++ri) {
            for (; i < prefix[ri]; ++i) distinct += seen.insert(off[i] * o.voxel_bytes[vi] / o.line_bytes);
            line_sum[ri][vi] += double(distinct);
          }
        }
      }
    });
    for (size_t ri = 0; ri < radii.size(); ++ri) {
      CoherenceRow row{
          o.layouts[li], o.dims, o.brick, radii[ri], prefix[ri] - 1, diff_sum[ri] / double(o.samples), {}};
      for (double s : line_sum[ri]) row.mean_lines.push_back(s / double(o.samples));
      rows.push_back(std::move(row));
    }
    if (progress) progress(li + 1, o.layouts.size());
  }
  return rows;
}

nlohmann::json to_json(const CoherenceRow& row, const CoherenceOptions& o) {
  nlohmann::json lines = nlohmann::json::object();
  for (size_t i = 0; i < o.voxel_bytes.size(); ++i)
    lines[std::to_string(o.voxel_bytes[i])] = row.mean_lines[i];
  nlohmann::json j = {{"study", "coherence"},
                      {"layout", layout_name(row.layout)},
                      {"dims", {row.dims.x, row.dims.y, row.dims.z}},
                      {"radius", row.radius},
                      {"neighbours", row.neighbours},
                      {"samples", o.samples},
                      {"line_bytes", o.line_bytes},
                      {"mean_abs_offset_difference", row.mean_abs_offset_difference},
                      {"mean_distinct_lines_by_voxel_bytes", lines}};
  if (row.layout == LayoutKind::bricked) j["brick"] = row.brick;
  return j;
}

}  // namespace raycurve
