#include "raycurve/crosscheck.hpp"

#include <algorithm>
#include <map>
#include <sstream>
#include <vector>

#include "raycurve/error.hpp"
#include "raycurve/layout.hpp"
#include "raycurve/render.hpp"
#include "raycurve/sim/hierarchy.hpp"
#include "raycurve/transfer.hpp"
#include "raycurve/volume.hpp"
#include "raycurve/volume_io.hpp"

namespace raycurve {

CachegrindCounts parse_cachegrind(const std::string& text, const std::string& where) {
  std::istringstream in(text);
  std::string line;
  std::vector<std::string> events;
  std::vector<uint64_t> totals;
  bool summary = false;
  while (std::getline(in, line)) {
    std::istringstream words(line);
    std::string key;
    words >> key;
    if (key == "events:") {
      events.clear();
      for (std::string w; words >> w;) events.push_back(w);
    } else if (key == "summary:") {
      summary = true;
      totals.clear();
      for (std::string w; words >> w;) {
        uint64_t v = 0;
        size_t used = 0;
        try {
          v = std::stoull(w, &used);
        } catch (const std::exception&) {
          used = 0;
        }
        if (used != w.size() || w.empty() || w[0] == '-')
          throw InputError(where + ": summary: '" + w + "' is not a count");
        totals.push_back(v);
      }
    }
  }
  if (events.empty()) throw InputError(where + ": no 'events:' line (not a cachegrind output file)");
  if (!summary) throw InputError(where + ": no 'summary:' line (cachegrind did not finish)");
  if (totals.size() != events.size())
    throw InputError(where + ": the summary has " + std::to_string(totals.size()) + " counts for " +
                     std::to_string(events.size()) + " events");
  CachegrindCounts c;
  const std::map<std::string, uint64_t*> slots = {{"Ir", &c.ir},     {"Dr", &c.dr}, {"D1mr", &c.d1mr},
                                                  {"DLmr", &c.dlmr}, {"Dw", &c.dw}, {"D1mw", &c.d1mw},
                                                  {"DLmw", &c.dlmw}};
  for (size_t i = 0; i < events.size(); ++i)
    if (auto it = slots.find(events[i]); it != slots.end()) *it->second = totals[i];
  for (const char* needed : {"Dr", "D1mr", "DLmr"})
    if (std::find(events.begin(), events.end(), needed) == events.end())
      throw InputError(where + ": no " + needed + " event (cachegrind ran without --cache-sim=yes)");
  return c;
}

// What valgrind said about a failure: its line about an instruction it cannot decode, or an error or bad
// option of its own, or how the program ended; the "==pid==" prefixes dropped.
std::string valgrind_reason(const std::string& log) {
  std::vector<std::string> lines;
  std::istringstream in(log);
  for (std::string line; std::getline(in, line);) {
    if (line.size() > 2 && line.rfind("==", 0) == 0) {
      const size_t end = line.find("== ", 2);
      if (end != std::string::npos) line = line.substr(end + 3);
    }
    if (!line.empty()) lines.push_back(line);
  }
  for (const char* key :
       {"unhandled instruction bytes", "valgrind: ", "Bad option", "error", "Error", "Process terminating"})
    for (const std::string& l : lines)
      if (l.find(key) != std::string::npos) return l;
  return lines.empty() ? "no message" : lines.back();
}

std::string cachegrind_option(const char* flag, const sim::LevelSpec& level) {
  return std::string(flag) + "=" + std::to_string(level.size) + "," + std::to_string(level.ways) + "," +
         std::to_string(level.line);
}

namespace {

// A volume of the experiment's scene in its layout, held as its concrete type.
template <class F>
auto with_volume(const Experiment& e, F&& f) {
  const ScalarField field = load_scene(e.scene);
  return Layout::make(e.layout, field.dims).visit([&](const auto& l) {
    using L = std::decay_t<decltype(l)>;
    const Volume<float, L> volume(field, l);
    return f(volume);
  });
}

// Passes accesses on with those in [from, from + bytes) moved to `to` + the same offset.
class Relocate final : public sim::AccessSink {
 public:
  Relocate(sim::AccessSink& next, uint64_t from, uint64_t bytes, uint64_t to)
      : next_(next), from_(from), bytes_(bytes), delta_(to - from) {}
  void access(uint64_t address, uint32_t size, bool write) override {
    next_.access(move(address), size, write);
  }
  void reads(const uint64_t* addresses, size_t n, uint32_t size) override {
    for (size_t i = 0; i < n; i += kChunk) {
      const size_t m = std::min(kChunk, n - i);
      for (size_t j = 0; j < m; ++j) moved_[j] = move(addresses[i + j]);
      next_.reads(moved_, m, size);
    }
  }
  void sized_reads(const uint64_t* addresses, const uint8_t* sizes, size_t n) override {
    for (size_t i = 0; i < n; i += kChunk) {
      const size_t m = std::min(kChunk, n - i);
      for (size_t j = 0; j < m; ++j) moved_[j] = move(addresses[i + j]);
      next_.sized_reads(moved_, sizes + i, m);
    }
  }

 private:
  static constexpr size_t kChunk = 256;
  uint64_t move(uint64_t a) const { return a - from_ < bytes_ ? a + delta_ : a; }
  sim::AccessSink& next_;
  uint64_t from_, bytes_, delta_;
  uint64_t moved_[kChunk];
};

}  // namespace

Placement crosscheck_render(const Experiment& e, uint64_t flush_bytes) {
  const TransferFunction tf = TransferFunction::for_scene(e.scene);
  return with_volume(e, [&](const auto& volume) {
    {
      // Evicts every line of the volume and its tables from both levels (LRU): the render then starts
      // as the simulation does, with none of its lines held.
      std::vector<unsigned char> flush(flush_bytes, 1);
      uint64_t acc = 0;
      for (size_t i = 0; i < flush.size(); i += 64) acc += flush[i];
      asm volatile("" : : "r"(acc));
    }
    for (int c : e.cameras) render_volume(volume, render_options(e, c), tf);
    return Placement{reinterpret_cast<uint64_t>(volume.voxels()), uint64_t(volume.bytes())};
  });
}

CrosscheckSimulated simulate_crosscheck(const Experiment& e, const sim::LevelSpec& l1,
                                        const sim::LevelSpec& ll, uint64_t voxels) {
  const TransferFunction tf = TransferFunction::for_scene(e.scene);
  sim::HierarchyOptions options;
  options.classify_misses = false;
  options.inclusion = sim::Inclusion::non_inclusive;
  return with_volume(e, [&](const auto& volume) {
    sim::Hierarchy all({l1, ll}, options), alone({l1, ll}, options);
    sim::LevelSpec narrower = l1;
    narrower.ways = std::max<uint32_t>(1, l1.ways - 1);
    narrower.size = l1.sets() * narrower.ways * l1.line;
    narrower.fully_associative = false;
    sim::Hierarchy less({narrower}, options);
    sim::TeeSink every({&all, &less});
    const uint64_t base = reinterpret_cast<uint64_t>(volume.voxels());
    Relocate to_all(every, base, volume.bytes(), voxels), to_alone(alone, base, volume.bytes(), voxels);
    for (int c : e.cameras) render_volume(volume, render_options(e, c), tf, {&to_all, &to_alone});
    CrosscheckSimulated s;
    s.all = {all.stats(0).accesses, all.stats(0).misses, all.stats(1).misses};
    s.voxels = {alone.stats(0).accesses, alone.stats(0).misses, alone.stats(1).misses};
    s.l1_one_way_less = less.stats(0).misses;
    return s;
  });
}

namespace {

int64_t difference(uint64_t a, uint64_t b) {
  return int64_t(a) - int64_t(b);
}

nlohmann::json ratio(int64_t simulated, int64_t measured) {
  return measured > 0 ? nlohmann::json(double(simulated) / double(measured)) : nlohmann::json(nullptr);
}

}  // namespace

nlohmann::json to_json(const CrosscheckRow& row) {
  const Experiment& e = row.experiment;
  const int64_t d1 = difference(row.image.d1mr, row.pixel.d1mr),
                ll = difference(row.image.dlmr, row.pixel.dlmr);
  const auto counts = [](const CachegrindCounts& c) {
    return nlohmann::json{{"instructions", c.ir},     {"data_reads", c.dr},  {"d1_read_misses", c.d1mr},
                          {"ll_read_misses", c.dlmr}, {"data_writes", c.dw}, {"d1_write_misses", c.d1mw},
                          {"ll_write_misses", c.dlmw}};
  };
  const auto stream = [&](const LevelMisses& image, const LevelMisses& pixel) {
    const int64_t s1 = difference(image.l1, pixel.l1), sl = difference(image.ll, pixel.ll);
    return nlohmann::json{{"loads", difference(image.loads, pixel.loads)},
                          {"l1_misses", s1},
                          {"ll_misses", sl},
                          {"l1_ratio", ratio(s1, d1)},
                          {"ll_ratio", ratio(sl, ll)}};
  };
  nlohmann::json all = stream(row.sim_image.all, row.sim_pixel.all);
  const int64_t less = difference(row.sim_image.l1_one_way_less, row.sim_pixel.l1_one_way_less);
  all["l1_misses_one_way_less"] = less;
  all["l1_ratio_one_way_less"] = ratio(less, d1);
  nlohmann::json j = experiment_json(e);
  j["cachegrind"] = {{"d1_read_misses", d1},
                     {"ll_read_misses", ll},
                     {"data_reads", difference(row.image.dr, row.pixel.dr)},
                     {"image_run", counts(row.image)},
                     {"one_pixel_run", counts(row.pixel)}};
  j["simulated"] = {{"all", all}, {"voxels", stream(row.sim_image.voxels, row.sim_pixel.voxels)}};
  return j;
}

nlohmann::json crosscheck_ranking(const nlohmann::json& experiments) {
  // group -> [(layout, cachegrind, simulated all)]
  std::map<std::string, std::vector<std::tuple<std::string, int64_t, int64_t>>> groups;
  for (const nlohmann::json& x : experiments) {
    const std::string group = x["scene"].get<std::string>() + " " + x["filter"].get<std::string>() + " " +
                              x["gradient"].get<std::string>() + " " + x["rays"].get<std::string>();
    groups[group].emplace_back(x["layout"].get<std::string>(),
                               x["cachegrind"]["d1_read_misses"].get<int64_t>(),
                               x["simulated"]["all"]["l1_misses"].get<int64_t>());
  }
  nlohmann::json out = nlohmann::json::array();
  for (const auto& entry : groups) {  // not a structured binding: clang 14 captures none in a lambda
    const std::string& group = entry.first;
    const auto& rows = entry.second;
    const auto order = [&](int which) {
      std::vector<std::tuple<std::string, int64_t, int64_t>> r = rows;
      std::stable_sort(r.begin(), r.end(), [&](const auto& a, const auto& b) {
        return which == 0 ? std::get<1>(a) < std::get<1>(b) : std::get<2>(a) < std::get<2>(b);
      });
      std::vector<std::string> names;
      for (const auto& t : r) names.push_back(std::get<0>(t));
      return names;
    };
    const std::vector<std::string> measured = order(0), simulated = order(1);
    out.push_back({{"group", group},
                   {"cachegrind", measured},
                   {"simulated_all", simulated},
                   {"agree", measured == simulated}});
  }
  return out;
}

}  // namespace raycurve
