#include "raycurve/topology.hpp"

#include <hwloc.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <thread>
#include <utility>

#include "raycurve/error.hpp"

namespace raycurve {

namespace {

std::string mb(uint64_t bytes) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f MB", double(bytes) / double(1 << 20));
  return buf;
}

std::string level_name(const CacheInfo& c) {
  return "L" + std::to_string(c.level) +
         (c.type == CacheType::instruction ? "i"
          : c.type == CacheType::data      ? "d"
                                           : "");
}

bool has_flag(const CacheInfo& c, const std::string& f) {
  return std::find(c.flags.begin(), c.flags.end(), f) != c.flags.end();
}

void add_flag(std::vector<std::string>& flags, const std::string& f) {
  if (std::find(flags.begin(), flags.end(), f) == flags.end()) flags.push_back(f);
}

}  // namespace

const char* cache_type_name(CacheType t) noexcept {
  switch (t) {
    case CacheType::data:
      return "data";
    case CacheType::unified:
      return "unified";
    case CacheType::instruction:
      return "instruction";
  }
  return "?";
}

namespace {

// One topology as hwloc loads it now: the caches above `pu` (-1: this thread's), unsorted and unchecked.
Topology load_topology(int pu) {
  hwloc_topology_t topo;
  if (hwloc_topology_init(&topo) != 0) throw InputError("hwloc: cannot initialise a topology");
  hwloc_topology_set_icache_types_filter(topo, HWLOC_TYPE_FILTER_KEEP_ALL);
  if (hwloc_topology_load(topo) != 0) {
    hwloc_topology_destroy(topo);
    throw InputError("hwloc: cannot load the machine's topology");
  }
  Topology t;
  hwloc_obj_t root = hwloc_get_root_obj(topo);
  const char* backend = hwloc_obj_get_info_by_name(root, "Backend");
  const char* version = hwloc_obj_get_info_by_name(root, "hwlocVersion");
  t.source = std::string("hwloc ") + (version ? version : HWLOC_VERSION) +
             (backend ? std::string(", ") + backend + " backend" : "");
  if (pu < 0) {
    hwloc_bitmap_t set = hwloc_bitmap_alloc();
    if (hwloc_get_last_cpu_location(topo, set, HWLOC_CPUBIND_THREAD) == 0) pu = hwloc_bitmap_first(set);
    hwloc_bitmap_free(set);
  }
  hwloc_obj_t obj = hwloc_get_pu_obj_by_os_index(topo, unsigned(pu < 0 ? 0 : pu));
  if (!obj) obj = hwloc_get_obj_by_type(topo, HWLOC_OBJ_PU, 0);
  t.pu = obj ? int(obj->os_index) : -1;
  for (; obj; obj = obj->parent) {
    if (!hwloc_obj_type_is_cache(obj->type)) continue;
    CacheInfo c;
    c.level = obj->attr->cache.depth;
    c.type = obj->attr->cache.type == HWLOC_OBJ_CACHE_DATA          ? CacheType::data
             : obj->attr->cache.type == HWLOC_OBJ_CACHE_INSTRUCTION ? CacheType::instruction
                                                                    : CacheType::unified;
    c.size = obj->attr->cache.size;
    c.line = obj->attr->cache.linesize;
    c.ways = obj->attr->cache.associativity;
    if (const char* inc = hwloc_obj_get_info_by_name(obj, "Inclusive")) c.inclusive = std::string(inc) == "1";
    c.shared_by = obj->cpuset ? uint32_t(std::max(1, hwloc_bitmap_weight(obj->cpuset))) : 1;
    c.source = "hwloc";
    t.caches.push_back(c);
  }
  hwloc_topology_destroy(topo);
  return t;
}

bool has_data_cache(const Topology& t) {
  return std::any_of(t.caches.begin(), t.caches.end(),
                     [](const CacheInfo& c) { return c.type != CacheType::instruction; });
}

}  // namespace

Topology discover_topology(int pu) {
  static constexpr int kPauseMs[kTopologyAttempts - 1] = {50, 200, 750};
  Topology t = load_topology(pu);
  while (!has_data_cache(t) && t.attempts < kTopologyAttempts) {
    std::this_thread::sleep_for(std::chrono::milliseconds(kPauseMs[t.attempts - 1]));
    const int attempts = t.attempts + 1;
    t = load_topology(pu);
    t.attempts = attempts;
  }
  if (t.attempts > 1) add_flag(t.flags, has_data_cache(t) ? "caches_found_on_retry" : "no_caches_found");
  // Nearest the core first; at one level data before instruction.
  std::stable_sort(t.caches.begin(), t.caches.end(), [](const CacheInfo& a, const CacheInfo& b) {
    return std::pair(a.level, a.type == CacheType::instruction) <
           std::pair(b.level, b.type == CacheType::instruction);
  });
  check_plausibility(t);
  return t;
}

void check_plausibility(Topology& t) {
  for (CacheInfo& c : t.caches) {
    if (c.source == "override") continue;
    if (c.size == 0) add_flag(c.flags, "size_unknown");
    if (c.size / std::max<uint32_t>(1, c.shared_by) > kImplausibleBytesPerPu)
      add_flag(c.flags, "size_implausible");
    if (c.line == 0)
      add_flag(c.flags, "line_unknown");
    else if ((c.line & (c.line - 1)) != 0)
      add_flag(c.flags, "line_not_power_of_two");
    if (c.ways == 0) add_flag(c.flags, "ways_unknown");
    if (c.ways > 0 && c.line > 0 && c.size % (uint64_t(c.ways) * c.line) != 0)
      add_flag(c.flags, "sets_not_whole");
  }
  auto has = [&t](unsigned level, bool data) {
    return std::any_of(t.caches.begin(), t.caches.end(), [&](const CacheInfo& c) {
      return c.level == level && (data ? c.type != CacheType::instruction : true);
    });
  };
  if (!has(1, true)) add_flag(t.flags, "no_L1_data_cache");
  if (!has(2, true)) add_flag(t.flags, "no_L2_cache");
}

void apply_overrides(Topology& t, const std::vector<sim::LevelSpec>& overrides) {
  for (const sim::LevelSpec& o : overrides) {
    if (o.name.size() != 2 || o.name[0] != 'L' || o.name[1] < '1' || o.name[1] > '9')
      throw InputError("cache override '" + o.name + "': name the level L1 .. L9");
    const unsigned level = unsigned(o.name[1] - '0');
    CacheInfo c;
    c.level = level;
    c.type = level == 1 ? CacheType::data : CacheType::unified;
    c.size = o.size;
    c.line = o.line;
    c.ways = o.fully_associative && o.sets() == 1 ? -1 : int(o.ways);
    c.source = "override";
    auto it = std::find_if(t.caches.begin(), t.caches.end(), [&](const CacheInfo& x) {
      return x.level == level && x.type != CacheType::instruction;
    });
    if (it != t.caches.end())
      *it = c;
    else
      t.caches.push_back(c);
  }
  std::stable_sort(t.caches.begin(), t.caches.end(),
                   [](const CacheInfo& a, const CacheInfo& b) { return a.level < b.level; });
  t.flags.clear();
  check_plausibility(t);
}

SimulatedHierarchy to_simulated(const Topology& t, sim::Policy policy, uint64_t footprint_bytes) {
  SimulatedHierarchy h;
  if (!has_data_cache(t))
    h.notes.push_back(
        "no caches: hwloc found no data or unified cache above processing unit " + std::to_string(t.pu) +
        (t.attempts > 1 ? " in " + std::to_string(t.attempts) + " attempts" : "") +
        " (where the kernel does not list them, as in many virtual machines, hwloc reads them by cpuid"
        " on each processing unit, which can come back empty); nothing is simulated: give the levels"
        " with --cache L1=SIZE:WAYS:LINE --cache L2=... to simulate them");
  bool holds_all = false;
  for (const CacheInfo& c : t.caches) {
    if (c.type == CacheType::instruction) continue;
    const std::string name = "L" + std::to_string(c.level);
    if (has_flag(c, "size_implausible") || has_flag(c, "size_unknown")) {
      h.notes.push_back(
          name + ": " +
          (c.size ? mb(c.size) + " per " + std::to_string(c.shared_by) + " processing unit(s) is implausible"
                  : std::string("size unknown")) +
          "; not simulated");
      continue;
    }
    uint32_t line = c.line;
    if (c.line < 2 || (c.line & (c.line - 1)) != 0) {  // the simulator's lines are at least 2 bytes
      line = 64;
      h.notes.push_back(name + ": line size " + (c.line ? std::to_string(c.line) : std::string("unknown")) +
                        ", assumed 64 bytes");
    }
    if (holds_all || (footprint_bytes > 0 && c.size >= footprint_bytes)) {
      holds_all = true;
      h.counted_only.push_back(name);
      h.counted_line.push_back(line);
      h.notes.push_back(name + ": holds the whole footprint (" + mb(footprint_bytes) +
                        "), so it misses only compulsorily; its distinct lines are counted, not simulated");
      continue;
    }
    sim::LevelSpec s;
    s.name = name;
    s.policy = policy;
    s.line = line;
    uint64_t lines = c.size / s.line;
    uint64_t ways = uint64_t(c.ways);
    if (c.ways == 0) {
      ways = 8;
      h.notes.push_back(name + ": associativity unknown, assumed 8 ways");
    } else if (c.ways < 0) {
      ways = lines <= (uint64_t{1} << 20) ? lines : 16;
      if (ways == 16)
        h.notes.push_back(name + ": fully associative with " + std::to_string(lines) +
                          " lines, modelled as 16-way");
    }
    ways = std::min<uint64_t>(std::max<uint64_t>(ways, 1), std::max<uint64_t>(lines, 1));
    const uint64_t sets = std::max<uint64_t>(1, lines / ways);
    s.ways = uint32_t(ways);
    s.size = sets * ways * s.line;
    s.fully_associative = sets == 1;
    if (s.size != c.size)
      h.notes.push_back(name + ": " + std::to_string(c.size) + " bytes do not divide into " +
                        std::to_string(ways) + "-way sets of " + std::to_string(s.line) +
                        "-byte lines; modelled as " + std::to_string(s.size) + " bytes");
    // Legal (an override may want it), but seldom meant: the level only sees what the one above misses.
    if (!h.levels.empty() && s.size <= h.levels.back().size)
      h.notes.push_back(name + ": " + sim::size_text(s.size) + ", no larger than " + h.levels.back().name +
                        " above it (" + sim::size_text(h.levels.back().size) +
                        "); simulated as given, seeing only what " + h.levels.back().name + " misses");
    h.levels.push_back(s);
  }
  return h;
}

nlohmann::json to_json(const Topology& t) {
  nlohmann::json caches = nlohmann::json::array();
  for (const CacheInfo& c : t.caches) {
    nlohmann::json j = {
        {"level", c.level},         {"name", level_name(c)}, {"type", cache_type_name(c.type)},
        {"size", c.size},           {"line", c.line},        {"ways", c.ways},
        {"shared_by", c.shared_by}, {"source", c.source},    {"flags", c.flags}};
    j["inclusive"] = c.inclusive ? nlohmann::json(*c.inclusive) : nlohmann::json(nullptr);
    caches.push_back(j);
  }
  return {
      {"caches", caches}, {"flags", t.flags}, {"source", t.source}, {"pu", t.pu}, {"attempts", t.attempts}};
}

}  // namespace raycurve
