// Hardware and software performance counters: libpfm4 names and encodes the events, perf_event_open
// counts them for the calling thread, in user space only.
//
// What we compare with the simulator is named by a key (l1d_demand_misses, l1d_fills, l2_demand_misses,
// l2_fills, l2_prefetch_requests, instructions, cycles, dtlb_misses) and mapped onto real events by one
// table per PMU family, each key with candidate event strings tried in order on the PMU libpfm detects.
// Without a matching table the generic perf cache events stand in, marked generic. Events are encoded with
// pfm_get_os_event_encoding (PFM_OS_PERF_EVENT_EXT) and the full string libpfm returns is kept.
//
// Groups hold at most as many events as the PMU has general counters; each is read with GROUP | ID |
// TOTAL_TIME_ENABLED | TOTAL_TIME_RUNNING. A count whose time running fell short of time enabled
// (multiplexed) or that is zero where it cannot be is flagged, never scaled. Every failure has its own
// readable reason: no PMU, not permitted (with perf_event_paranoid), event unknown to libpfm, group that
// cannot be scheduled. Software events (task-clock, page-faults, context-switches, cpu-migrations) go
// through the same code, so the plumbing is exercised on every machine.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace raycurve {

struct EventChoice {
  std::string key;       // what it measures, e.g. "l1d_demand_misses"
  std::string request;   // the string given to libpfm
  std::string encoded;   // the full event string libpfm returned (empty when encoding failed)
  bool generic = false;  // a generic perf event standing in for a PMU-specific one
};

struct PmuInfo {
  std::string name, description;  // libpfm's, e.g. "amd64_fam19h_zen3"
  int counters = 0, fixed_counters = 0;
};

// The libpfm view of this machine. Throws nothing: when libpfm cannot initialise, pmu is empty and
// `reason` says why.
struct CounterSupport {
  std::string libpfm_version;
  std::optional<PmuInfo> pmu;         // the core PMU libpfm detected, if any
  std::string family;                 // the event table chosen: "intel_core", "amd_zen3", ... or "generic"
  std::vector<EventChoice> hardware;  // the table's events, encoded (or not) for this PMU
  std::string reason;                 // why hardware counting is impossible, empty when it may work
};
CounterSupport counter_support();

// The tables, for inspection and tests: family -> PMU names it covers.
struct EventTableInfo {
  std::string family;
  std::vector<std::string> pmus;
  std::vector<std::pair<std::string, std::vector<std::string>>> events;  // key -> candidates
};
const std::vector<EventTableInfo>& event_tables();

inline const std::vector<std::string> kSoftwareEvents = {"task-clock", "page-faults", "context-switches",
                                                         "cpu-migrations"};

struct CounterValue {
  std::string key, event;
  uint64_t value = 0, time_enabled = 0, time_running = 0;
  std::vector<std::string> flags;  // "multiplexed", "not_counted", "zero"
  bool generic = false;
};

// key + libpfm event string, per event of a group.
using EventList = std::vector<std::pair<std::string, std::string>>;

// The software events as a group's event list.
EventList software_events();

// One perf_event group: the first event leads. Opening failures are kept as a reason, not thrown.
class CounterGroup {
 public:
  // max_events: the PMU's counters (0: no limit, as for software events).
  explicit CounterGroup(const EventList& events, size_t max_events = 0);
  ~CounterGroup();
  CounterGroup(CounterGroup&&) noexcept;
  CounterGroup& operator=(CounterGroup&&) noexcept;
  CounterGroup(const CounterGroup&) = delete;
  CounterGroup& operator=(const CounterGroup&) = delete;

  bool ok() const { return reason_.empty(); }
  const std::string& reason() const { return reason_; }

  void start();  // reset and enable the whole group
  void stop();   // disable it
  // Reads the group (ok() only). Costs one read() system call.
  std::vector<CounterValue> read() const;

 private:
  struct Member {
    std::string key, event;
    int fd = -1;
    uint64_t id = 0;
    bool must_count = false;  // zero would be impossible for any real work (cycles, instructions, clock)
    bool generic = false;
  };
  std::vector<Member> members_;
  std::string reason_;
};

// Why perf_event_open failed, in words, for an errno (perf_event_paranoid read when relevant).
std::string explain_open_error(int err, const std::string& event);

// Measurement facts that decide whether counts can be trusted and compared.
struct ProtocolFacts {
  std::string kernel, transparent_hugepages, nmi_watchdog;
  std::optional<int> perf_event_paranoid;
  bool hypervisor = false;
  int pinned_cpu = -1;  // after pin_to_current_cpu()
};
ProtocolFacts protocol_facts();
// Pins the calling thread to the CPU it runs on now; returns that CPU (-1 when it could not).
int pin_to_current_cpu();

nlohmann::json to_json(const CounterSupport& s);
nlohmann::json to_json(const ProtocolFacts& p);
nlohmann::json to_json(const CounterValue& v);

}  // namespace raycurve
