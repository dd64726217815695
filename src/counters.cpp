#include "raycurve/counters.hpp"

#include <dlfcn.h>
#include <fcntl.h>
#include <linux/perf_event.h>
#include <perfmon/pfmlib.h>
#include <perfmon/pfmlib_perf_event.h>
#include <sched.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <sys/personality.h>
#include <sys/syscall.h>
#include <sys/utsname.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <climits>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <mutex>

#include "raycurve/error.hpp"
#include "raycurve/statistics.hpp"

namespace raycurve {

namespace {

// Events that Zen 2, 3 and 4 share in libpfm4.
using TableEvent = std::pair<std::string, std::vector<std::string>>;
const TableEvent kZenL2Demand{"l2_demand_misses", {"CORE_TO_L2_CACHEABLE_REQUEST_ACCESS_STATUS:LS_RD_BLK_C"}};
const TableEvent kZenL2Prefetch{"l2_prefetch_requests", {"REQUESTS_TO_L2_GROUP1:L2_HW_PF"}};
const TableEvent kZenInstructions{"instructions", {"RETIRED_INSTRUCTIONS"}};
const TableEvent kZenCycles{"cycles", {"CYCLES_NOT_IN_HALT"}};
const TableEvent kZenDtlb{"dtlb_misses",
                          {"L1_DTLB_MISS:TLB_RELOAD_4K_L2_MISS:TLB_RELOAD_2M_L2_MISS:TLB_RELOAD_1G_L2_MISS:"
                           "TLB_RELOAD_COALESCED_PAGE_MISS:TLB_RELOAD_4K_L2_HIT:TLB_RELOAD_2M_L2_HIT:"
                           "TLB_RELOAD_1G_L2_HIT:TLB_RELOAD_COALESCED_PAGE_HIT"}};

// One table per PMU family: key -> candidate libpfm strings, tried in order. Names checked against the
// libpfm4 that Debian ships (tests/counters_test.cpp encodes every one with its PMU forced).
const std::vector<EventTableInfo> kTables = {
    {"intel_core",
     {"skl", "skx", "clx", "icl", "icx", "spr"},
     {{"l1d_demand_misses", {"MEM_LOAD_RETIRED:L1_MISS"}},
      {"l1d_fills", {"L1D:REPLACEMENT"}},
      {"l2_demand_misses", {"L2_RQSTS:DEMAND_DATA_RD_MISS"}},
      {"l2_fills", {"L2_LINES_IN:ALL"}},
      {"instructions", {"INST_RETIRED:ANY_P"}},
      {"cycles", {"CPU_CLK_UNHALTED:THREAD_P", "CPU_CLK_UNHALTED"}},
      {"dtlb_misses", {"DTLB_LOAD_MISSES:WALK_COMPLETED"}}}},
    {"amd_zen3",
     {"amd64_fam19h_zen3", "amd64_fam19h_zen4"},
     {{"l1d_demand_misses", {"MAB_ALLOCATION_BY_TYPE:LS"}},
      {"l1d_fills",
       {"ANY_DATA_CACHE_FILLS_FROM_SYSTEM:LCL_L2:INT_CACHE:EXT_CACHE_LCL:MEM_IO_LCL:EXT_CACHE_RMT:MEM_IO_RMT",
        "ANY_DATA_CACHE_FILLS_FROM_SYSTEM:LCL_L2:LOCAL_CCX:NEAR_CACHE_NEAR_FAR:DRAM_IO_NEAR:FAR_CACHE_NEAR_"
        "FAR:"
        "DRAM_IO_FAR:ALT_MEM_NEAR_FAR"}},
      kZenL2Demand,
      kZenL2Prefetch,
      kZenInstructions,
      kZenCycles,
      kZenDtlb}},
    {"amd_zen2",
     {"amd64_fam17h_zen2"},  // Zen 1 lacks a data-cache fill event in libpfm 4.13: generic there
     {{"l1d_fills",
       {"DATA_CACHE_REFILLS_FROM_SYSTEM:MABRESP_LCL_L2:LS_MABRESP_LCL_CACHE:LS_MABRESP_LCL_DRAM:LS_MABRESP_"
        "RMT_CACHE:"
        "LS_MABRESP_RMT_DRAM"}},
      kZenL2Demand,
      kZenL2Prefetch,
      kZenInstructions,
      kZenCycles,
      kZenDtlb}},
    // The kernel's generic events, when no table knows the PMU: coarser, marked generic in reports.
    {"generic",
     {},
     {{"l1d_demand_misses", {"perf::L1-DCACHE-LOAD-MISSES"}},
      {"instructions", {"perf::INSTRUCTIONS"}},
      {"cycles", {"perf::CYCLES"}},
      {"dtlb_misses", {"perf::DTLB-LOAD-MISSES"}}}},
};

bool init_libpfm(std::string& error) {
  static int rc = [] { return pfm_initialize(); }();
  if (rc != PFM_SUCCESS) error = std::string("libpfm could not initialise: ") + pfm_strerror(rc);
  return rc == PFM_SUCCESS;
}

std::string read_first_line(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  if (!std::getline(in, line)) return "";
  return line;
}

std::optional<int> read_int(const std::string& path) {
  const std::string s = read_first_line(path);
  if (s.empty()) return std::nullopt;
  char* end = nullptr;
  const long v = std::strtol(s.c_str(), &end, 10);
  if (end == s.c_str()) return std::nullopt;
  return int(v);
}

// Encodes one event for perf_event_open; returns the libpfm error (PFM_SUCCESS on success).
int encode(const std::string& request, perf_event_attr& attr, std::string& full) {
  std::memset(&attr, 0, sizeof attr);
  char* fstr = nullptr;
  pfm_perf_encode_arg_t arg;
  std::memset(&arg, 0, sizeof arg);
  arg.size = sizeof arg;
  arg.attr = &attr;
  arg.fstr = &fstr;
  const int rc = pfm_get_os_event_encoding(request.c_str(), PFM_PLM3, PFM_OS_PERF_EVENT_EXT, &arg);
  if (rc == PFM_SUCCESS && fstr) full = fstr;
  std::free(fstr);
  return rc;
}

bool is_must_count(const std::string& key) {
  return key == "instructions" || key == "cycles" || key == "task-clock";
}

std::string libpfm_version() {
  std::string v = "API " + std::to_string(PFM_MAJ_VERSION(pfm_get_version())) + "." +
                  std::to_string(PFM_MIN_VERSION(pfm_get_version()));
  Dl_info info;
  if (dladdr(reinterpret_cast<void*>(&pfm_initialize), &info) && info.dli_fname) {
    std::error_code ec;
    const auto real = std::filesystem::canonical(info.dli_fname, ec);
    if (!ec) v += ", " + real.filename().string();
  }
  return v;
}

}  // namespace

const std::vector<EventTableInfo>& event_tables() {
  return kTables;
}

EventList software_events() {
  EventList e;
  for (const std::string& s : kSoftwareEvents) e.push_back({s, s});
  return e;
}

size_t hardware_counter_limit(const CounterSupport& s) {
  return s.pmu && s.pmu->counters > 0 ? size_t(s.pmu->counters) : 4;
}

EventList hardware_events(const CounterSupport& s, const std::vector<std::string>& keys) {
  EventList out;
  if (!s.reason.empty()) return out;
  const size_t limit = hardware_counter_limit(s);
  auto take = [&](const EventChoice& e) {
    if (!e.encoded.empty() && out.size() < limit) out.push_back({e.key, e.request});
  };
  if (keys.empty())
    for (const EventChoice& e : s.hardware) take(e);
  for (const std::string& key : keys)
    for (const EventChoice& e : s.hardware)
      if (e.key == key) take(e);
  return out;
}

std::string explain_open_error(int err, const std::string& event) {
  const std::string what = "perf_event_open(" + event + "): " + std::strerror(err);
  switch (err) {
    case ENOENT:
    case ENODEV:
    case EOPNOTSUPP:
      return "no PMU: the kernel offers no such hardware event here (" + what +
             "); virtual machines usually expose no hardware counters";
    case EACCES:
    case EPERM: {
      const auto paranoid = read_int("/proc/sys/kernel/perf_event_paranoid");
      return "not permitted (" + what + "): perf_event_paranoid is " +
             (paranoid ? std::to_string(*paranoid) : std::string("unreadable")) +
             " (counting one's own threads needs 2 or less, or CAP_PERFMON); a container's seccomp profile "
             "can also "
             "forbid perf_event_open";
    }
    case ENOSYS:
      return "perf_event_open is not available (" + what + "): a kernel without perf events, or seccomp";
    case EINVAL:
      return "the kernel refused the event's encoding (" + what + ")";
    case ENOSPC:
    case E2BIG:
      return "group too large for the PMU (" + what + ")";
    case EMFILE:
      return "too many open files (" + what + ")";
    default:
      return what;
  }
}

CounterSupport counter_support() {
  CounterSupport s;
  std::string error;
  if (!init_libpfm(error)) {
    s.reason = error;
    s.family = "generic";
    return s;
  }
  s.libpfm_version = libpfm_version();
  pfm_pmu_info_t info;
  for (int p = PFM_PMU_NONE; p < PFM_PMU_MAX; ++p) {
    std::memset(&info, 0, sizeof info);
    info.size = sizeof info;
    if (pfm_get_pmu_info(pfm_pmu_t(p), &info) != PFM_SUCCESS || !info.is_present ||
        info.type != PFM_PMU_TYPE_CORE)
      continue;
    s.pmu = PmuInfo{info.name, info.desc ? info.desc : "", info.num_cntrs, info.num_fixed_cntrs};
    break;
  }
  const EventTableInfo* table = &kTables.back();
  if (s.pmu)
    for (const EventTableInfo& t : kTables)
      if (std::find(t.pmus.begin(), t.pmus.end(), s.pmu->name) != t.pmus.end()) table = &t;
  s.family = table->family;
  for (const auto& [key, candidates] : table->events) {
    EventChoice c{key, candidates.front(), "", table->family == "generic"};
    for (const std::string& cand : candidates) {
      perf_event_attr attr;
      std::string full;
      if (encode(cand, attr, full) == PFM_SUCCESS) {
        c.request = cand;
        c.encoded = full;
        break;
      }
    }
    s.hardware.push_back(c);
  }
  if (!s.pmu && s.family == "generic" &&
      std::none_of(s.hardware.begin(), s.hardware.end(),
                   [](const EventChoice& c) { return !c.encoded.empty(); }))
    s.reason = "no core PMU known to libpfm " + s.libpfm_version + " (a CPU newer than the library?)";
  // Whether the kernel lets us count: open the first encodable event alone.
  for (const EventChoice& c : s.hardware) {
    if (c.encoded.empty()) continue;
    CounterGroup probe(EventList{{c.key, c.request}});
    if (!probe.ok()) s.reason = probe.reason();
    break;
  }
  if (s.reason.empty() && std::all_of(s.hardware.begin(), s.hardware.end(),
                                      [](const EventChoice& c) { return c.encoded.empty(); }))
    s.reason = "no event of the " + s.family + " table is known to libpfm " + s.libpfm_version;
  return s;
}

CounterGroup::CounterGroup(const EventList& events, size_t max_events) {
  std::string error;
  if (!init_libpfm(error)) {
    reason_ = error;
    return;
  }
  if (events.empty()) {
    reason_ = "an empty counter group";
    return;
  }
  if (max_events > 0 && events.size() > max_events) {
    reason_ = "group too large: " + std::to_string(events.size()) + " events for " +
              std::to_string(max_events) + " counters";
    return;
  }
  for (const auto& [key, request] : events) {
    perf_event_attr attr;
    std::string full;
    const int rc = encode(request, attr, full);
    if (rc != PFM_SUCCESS) {
      reason_ = "event '" + request + "' unknown to libpfm " + libpfm_version() + ": " + pfm_strerror(rc) +
                " (a CPU newer than the library?)";
      break;
    }
    attr.size = sizeof attr;
    attr.read_format =
        PERF_FORMAT_GROUP | PERF_FORMAT_ID | PERF_FORMAT_TOTAL_TIME_ENABLED | PERF_FORMAT_TOTAL_TIME_RUNNING;
    attr.disabled = members_.empty() ? 1 : 0;
    attr.exclude_kernel = 1;
    attr.exclude_hv = 1;
    const int leader = members_.empty() ? -1 : members_.front().fd;
    const int fd = int(syscall(SYS_perf_event_open, &attr, 0, -1, leader, PERF_FLAG_FD_CLOEXEC));
    if (fd < 0) {
      reason_ = explain_open_error(errno, full);
      break;
    }
    Member m{key, full, fd, 0, is_must_count(key), request.rfind("perf::", 0) == 0};
    if (ioctl(fd, PERF_EVENT_IOC_ID, &m.id) != 0) {
      reason_ = "perf_event ioctl(ID) failed: " + std::string(std::strerror(errno));
      ::close(fd);
      break;
    }
    members_.push_back(m);
  }
  if (!reason_.empty()) {
    for (Member& m : members_) ::close(m.fd);
    members_.clear();
  }
  buffer_.assign(3 + 2 * members_.size(), 0);
  // User-space reading: map each event's control page; keep them only when every one offers rdpmc.
  const size_t page = size_t(sysconf(_SC_PAGESIZE));
  for (const Member& m : members_) {
    void* p = mmap(nullptr, page, PROT_READ, MAP_SHARED, m.fd, 0);
    if (p == MAP_FAILED) break;
    pages_.push_back(p);
    if (!static_cast<const perf_event_mmap_page*>(p)->cap_user_rdpmc) break;
  }
  if (pages_.empty() || pages_.size() != members_.size() ||
      !static_cast<const perf_event_mmap_page*>(pages_.back())->cap_user_rdpmc)
    unmap();
}

void CounterGroup::unmap() {
  const size_t page = size_t(sysconf(_SC_PAGESIZE));
  for (void* p : pages_) munmap(p, page);
  pages_.clear();
}

bool CounterGroup::read_user(uint64_t* values) const {
#if defined(__x86_64__) || defined(__i386__)
  if (pages_.empty()) return false;
  for (size_t m = 0; m < pages_.size(); ++m) {
    const volatile perf_event_mmap_page* pc = static_cast<const volatile perf_event_mmap_page*>(pages_[m]);
    uint32_t seq;
    uint64_t value;
    do {  // the kernel's sequence lock: retry when the page changed under us
      seq = pc->lock;
      std::atomic_signal_fence(std::memory_order_seq_cst);
      const uint32_t index = pc->index;
      if (!pc->cap_user_rdpmc || index == 0) return false;  // not on a counter right now
      int64_t count = int64_t(__builtin_ia32_rdpmc(int(index - 1)));
      const unsigned width = pc->pmc_width;
      count = int64_t(uint64_t(count) << (64 - width)) >> (64 - width);
      value = uint64_t(int64_t(pc->offset) + count);
      std::atomic_signal_fence(std::memory_order_seq_cst);
    } while (pc->lock != seq);
    values[m] = value;
  }
  return true;
#else
  (void)values;
  return false;
#endif
}

CounterGroup::~CounterGroup() {
  unmap();
  for (Member& m : members_)
    if (m.fd >= 0) ::close(m.fd);
}

CounterGroup::CounterGroup(CounterGroup&& o) noexcept
    : members_(std::move(o.members_)),
      buffer_(std::move(o.buffer_)),
      pages_(std::move(o.pages_)),
      reason_(std::move(o.reason_)) {
  o.members_.clear();
  o.pages_.clear();
}

CounterGroup& CounterGroup::operator=(CounterGroup&& o) noexcept {
  if (this != &o) {
    unmap();
    for (Member& m : members_) ::close(m.fd);
    members_ = std::move(o.members_);
    buffer_ = std::move(o.buffer_);
    pages_ = std::move(o.pages_);
    o.pages_.clear();
    reason_ = std::move(o.reason_);
    o.members_.clear();
  }
  return *this;
}

bool CounterGroup::start() {
  if (members_.empty()) return false;
  return ioctl(members_.front().fd, PERF_EVENT_IOC_RESET, PERF_IOC_FLAG_GROUP) == 0 &&
         ioctl(members_.front().fd, PERF_EVENT_IOC_ENABLE, PERF_IOC_FLAG_GROUP) == 0;
}

bool CounterGroup::stop() {
  if (members_.empty()) return false;
  return ioctl(members_.front().fd, PERF_EVENT_IOC_DISABLE, PERF_IOC_FLAG_GROUP) == 0;
}

MeasuredSummary summarize_repetitions(const std::vector<std::vector<CounterValue>>& reps) {
  if (reps.empty()) return {nullptr, "no repetition was measured"};
  for (size_t r = 0; r < reps.size(); ++r) {
    if (reps[r].size() != reps[0].size() || reps[r].empty())
      return {nullptr, "repetition " + std::to_string(r + 1) + " read " + std::to_string(reps[r].size()) +
                           " events where the first read " + std::to_string(reps[0].size())};
    for (size_t i = 0; i < reps[r].size(); ++i) {
      const CounterValue& v = reps[r][i];
      if (v.key != reps[0][i].key)
        return {nullptr, "repetition " + std::to_string(r + 1) + " read " + v.key + " where the first read " +
                             reps[0][i].key};
      if (std::find(v.flags.begin(), v.flags.end(), "not_counted") != v.flags.end())
        return {nullptr,
                "the hardware group stopped counting in repetition " + std::to_string(r + 1) + " of " +
                    std::to_string(reps.size()) + " (" + v.key +
                    " not counted: the group could not be scheduled, was disabled, or its read failed)"};
    }
  }
  nlohmann::json m = nlohmann::json::object();
  for (size_t i = 0; i < reps[0].size(); ++i) {
    std::vector<uint64_t> values;
    std::vector<std::string> flags;
    for (const auto& rep : reps) {
      values.push_back(rep[i].value);
      for (const std::string& f : rep[i].flags)
        if (std::find(flags.begin(), flags.end(), f) == flags.end()) flags.push_back(f);
    }
    CounterValue last = reps.back()[i];
    last.flags = flags;
    nlohmann::json x = to_json(last);
    x["value"] = median(std::vector<double>(values.begin(), values.end()));  // over the repetitions
    x["min"] = *std::min_element(values.begin(), values.end());
    x["max"] = *std::max_element(values.begin(), values.end());
    m[last.key] = x;
  }
  return {m, ""};
}

bool CounterGroup::read_raw(uint64_t* values, uint64_t& time_enabled, uint64_t& time_running) const {
  if (members_.empty()) return false;
  const ssize_t want = ssize_t(buffer_.size() * sizeof(uint64_t));
  if (::read(members_.front().fd, buffer_.data(), size_t(want)) != want || buffer_[0] != members_.size())
    return false;
  time_enabled = buffer_[1];
  time_running = buffer_[2];
  for (size_t m = 0; m < members_.size(); ++m) {
    // The kernel returns the members in the order they joined the group; the ids confirm it.
    size_t i = m;
    if (buffer_[4 + 2 * i] != members_[m].id)
      for (i = 0; i < members_.size() && buffer_[4 + 2 * i] != members_[m].id; ++i) {
      }
    if (i == members_.size()) return false;
    values[m] = buffer_[3 + 2 * i];
  }
  return true;
}

std::vector<CounterValue> CounterGroup::read() const {
  std::vector<CounterValue> out;
  if (members_.empty()) return out;
  std::vector<uint64_t> values(members_.size(), 0);
  uint64_t enabled = 0, running = 0;
  const bool whole = read_raw(values.data(), enabled, running);
  for (size_t i = 0; i < members_.size(); ++i) {
    const Member& m = members_[i];
    CounterValue v{m.key, m.event, values[i], enabled, running, 0, {}, m.generic};
    if (!whole || v.time_running == 0)
      v.flags.push_back("not_counted");
    else if (v.time_running < v.time_enabled)
      v.flags.push_back("multiplexed");
    if (whole && m.must_count && v.value == 0) v.flags.push_back("zero");
    out.push_back(v);
  }
  return out;
}

std::vector<CounterValue> CounterGroup::measure_empty(int repetitions) {
  std::vector<CounterValue> best;
  for (int r = 0; r < std::max(1, repetitions); ++r) {
    start();
    stop();
    std::vector<CounterValue> v = read();
    if (best.empty()) {
      best = std::move(v);
      continue;
    }
    for (size_t i = 0; i < v.size() && i < best.size(); ++i)
      if (v[i].value < best[i].value) best[i].value = v[i].value;
  }
  return best;
}

std::vector<CounterValue> subtract_empty(std::vector<CounterValue> measured,
                                         const std::vector<CounterValue>& empty) {
  for (CounterValue& v : measured)
    for (const CounterValue& e : empty) {
      if (e.key != v.key) continue;
      v.empty_region = e.value;
      if (v.value >= e.value) {
        v.value -= e.value;
      } else {
        v.value = 0;
        v.flags.push_back("below_empty_region");
      }
    }
  return measured;
}

ProtocolFacts protocol_facts() {
  ProtocolFacts p;
  utsname u{};
  if (uname(&u) == 0) p.kernel = std::string(u.sysname) + " " + u.release;
  p.transparent_hugepages = read_first_line("/sys/kernel/mm/transparent_hugepage/enabled");
  if (p.transparent_hugepages.empty()) p.transparent_hugepages = "unknown";
  const auto nmi = read_int("/proc/sys/kernel/nmi_watchdog");
  p.nmi_watchdog = nmi ? (*nmi ? "on" : "off") : "unknown";
  p.perf_event_paranoid = read_int("/proc/sys/kernel/perf_event_paranoid");
  const auto aslr = read_int("/proc/sys/kernel/randomize_va_space");
  p.address_randomization =
      !addresses_randomized() ? "off for this process (ADDR_NO_RANDOMIZE)"
      : !aslr                 ? "unknown"
              : std::string(*aslr ? "on" : "off") + " (randomize_va_space " + std::to_string(*aslr) + ")";
  std::ifstream cpuinfo("/proc/cpuinfo");
  std::string line;
  while (std::getline(cpuinfo, line))
    if (line.rfind("flags", 0) == 0) {
      p.hypervisor = line.find(" hypervisor") != std::string::npos;
      break;
    }
  cpu_set_t set;
  if (sched_getaffinity(0, sizeof set, &set) == 0 && CPU_COUNT(&set) == 1)
    for (int c = 0; c < CPU_SETSIZE; ++c)
      if (CPU_ISSET(c, &set)) p.pinned_cpu = c;
  return p;
}

CounterGroup::ReadCost CounterGroup::measure_read_cost(int reads) {
  ReadCost cost;
  if (!ok() || reads <= 0) return cost;
  start();
  std::vector<uint64_t> values(size());
  uint64_t enabled = 0, running = 0;
  // The median of `reads` timed reads; none where a read fails.
  const auto median_us = [&](auto&& read_once) -> std::optional<double> {
    std::vector<double> us;
    for (int i = 0; i < reads; ++i) {
      const auto t0 = std::chrono::steady_clock::now();
      const bool done = read_once();
      const auto t1 = std::chrono::steady_clock::now();
      if (!done) return std::nullopt;
      us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    }
    return median(us);
  };
  const std::optional<double> by_read = median_us([&] { return read_raw(values.data(), enabled, running); });
  if (!by_read) return cost;  // reads == 0: the group could not be read
  cost.read_us = *by_read;
  cost.reads = reads;
  if (user_readable()) cost.user_us = median_us([&] { return read_user(values.data()); });
  return cost;
}

nlohmann::json read_costs(const CounterSupport& counters, const EventList& hardware) {
  const auto one = [](CounterGroup g) -> nlohmann::json {
    if (!g.ok()) return {{"reason", g.reason()}};
    const CounterGroup::ReadCost c = g.measure_read_cost();
    g.stop();
    return {{"events", g.size()},
            {"reads", c.reads},
            {"read_us", c.read_us},
            {"user_us", c.user_us ? nlohmann::json(*c.user_us) : nlohmann::json(nullptr)}};
  };
  nlohmann::json out = {{"software", one(CounterGroup(software_events()))}};
  out["hardware"] = !counters.reason.empty() ? nlohmann::json{{"reason", counters.reason}}
                    : hardware.empty()       ? nlohmann::json{{"reason", "no hardware event to read"}}
                                             : one(CounterGroup(hardware, hardware_counter_limit(counters)));
  return out;
}

bool addresses_randomized() {
  const int persona = ::personality(0xffffffff);  // the query form: changes nothing
  return persona == -1 || (persona & ADDR_NO_RANDOMIZE) == 0;
}

void run_again_with_fixed_addresses() {
  if (!addresses_randomized()) return;
  // The command line as the kernel holds it, NUL-separated.
  std::ifstream in("/proc/self/cmdline", std::ios::binary);
  const std::string all((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::vector<std::string> words;
  for (size_t at = 0; at < all.size();) {
    const size_t end = all.find('\0', at);
    words.push_back(all.substr(at, end == std::string::npos ? std::string::npos : end - at));
    if (end == std::string::npos) break;
    at = end + 1;
  }
  if (words.empty()) throw InputError("--fixed-addresses: cannot read this process's command line");
  const int persona = ::personality(0xffffffff);
  if (persona == -1 || ::personality(static_cast<unsigned long>(persona) | ADDR_NO_RANDOMIZE) == -1)
    throw InputError(std::string("--fixed-addresses: cannot turn address randomization off (personality: ") +
                     std::strerror(errno) + ")");
  std::vector<char*> argv;
  for (std::string& w : words) argv.push_back(w.data());
  argv.push_back(nullptr);
  std::fflush(nullptr);
  ::execv("/proc/self/exe", argv.data());
  const int err = errno;
  ::personality(static_cast<unsigned long>(persona));
  throw InputError(std::string("--fixed-addresses: cannot run this program again (") + std::strerror(err) +
                   ")");
}

int pin_to_current_cpu() {
  const int cpu = sched_getcpu();
  if (cpu < 0) return -1;
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  return sched_setaffinity(0, sizeof set, &set) == 0 ? cpu : -1;
}

nlohmann::json to_json(const CounterSupport& s) {
  nlohmann::json events = nlohmann::json::array();
  for (const EventChoice& e : s.hardware)
    events.push_back({{"key", e.key},
                      {"request", e.request},
                      {"event", e.encoded.empty() ? nlohmann::json(nullptr) : nlohmann::json(e.encoded)},
                      {"generic", e.generic}});
  nlohmann::json pmu = nullptr;
  if (s.pmu)
    pmu = {{"name", s.pmu->name},
           {"description", s.pmu->description},
           {"counters", s.pmu->counters},
           {"fixed_counters", s.pmu->fixed_counters}};
  return {{"available", s.reason.empty()},
          {"reason", s.reason.empty() ? nlohmann::json(nullptr) : nlohmann::json(s.reason)},
          {"pmu", pmu},
          {"family", s.family},
          {"libpfm", s.libpfm_version},
          {"events", events}};
}

nlohmann::json to_json(const ProtocolFacts& p) {
  return {{"kernel", p.kernel},
          {"transparent_hugepages", p.transparent_hugepages},
          {"nmi_watchdog", p.nmi_watchdog},
          {"perf_event_paranoid",
           p.perf_event_paranoid ? nlohmann::json(*p.perf_event_paranoid) : nlohmann::json(nullptr)},
          {"hypervisor", p.hypervisor},
          {"pinned_cpu", p.pinned_cpu},
          {"address_randomization", p.address_randomization}};
}

nlohmann::json to_json(const CounterValue& v) {
  return {{"key", v.key},
          {"event", v.event},
          {"value", v.value},
          {"time_enabled", v.time_enabled},
          {"time_running", v.time_running},
          {"empty_region", v.empty_region},
          {"flags", v.flags},
          {"generic", v.generic}};
}

}  // namespace raycurve
